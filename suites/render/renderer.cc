#include "suites/render/renderer.h"

#include <cstring>
#include <string>

#include "suites/mujoco/error_trap.h"

namespace eh::suites::render {
namespace {

// Upper bound on geoms in the scene: well above any control-suite model (dm_control uses 1000).
constexpr int kMaxGeoms = 1000;

}  // namespace

Result<std::unique_ptr<Renderer>> Renderer::Create(mjModel* model, const GlSettings& settings,
                                                   int width, int height) {
  if (model->ncam < 1) {
    return Fail(ErrorCode::kInvalidArgument, "model has no camera to render from");
  }
  auto gl = OsmesaContext::Create(width, height);
  EH_TRY(gl);

  ApplyToModel(settings, width, height, model);
  std::unique_ptr<Renderer> r(new Renderer(std::move(*gl), width, height));

  // mjr_makeContext reports GL problems (missing extensions, FBO incomplete) through mju_error
  // and then carries on; the trap records them so they become a clean kRender error.
  mujoco::ErrorScope scope;
  mjv_makeScene(model, &r->scene_, kMaxGeoms);
  r->scene_made_ = true;
  // The smallest font scale: text overlays are never drawn, fonts only cost set-up time.
  mjr_makeContext(model, &r->context_, mjFONTSCALE_50);
  r->context_made_ = true;
  EH_TRY(scope.Check(ErrorCode::kRender, "creating the MuJoCo GL context"));
  mjr_setBuffer(mjFB_OFFSCREEN, &r->context_);
  if (r->context_.currentBuffer != mjFB_OFFSCREEN) {
    return Fail(ErrorCode::kRender, "MuJoCo could not select its offscreen framebuffer");
  }
  if (r->context_.offWidth < width || r->context_.offHeight < height) {
    return Fail(ErrorCode::kRender, "offscreen buffer is " + std::to_string(r->context_.offWidth) +
                                        "x" + std::to_string(r->context_.offHeight) +
                                        ", smaller than the requested frame");
  }
  ApplyToScene(settings, &r->scene_);
  return r;
}

Renderer::Renderer(std::unique_ptr<OsmesaContext> gl, int width, int height)
    : gl_(std::move(gl)),
      width_(width),
      height_(height),
      readback_(static_cast<size_t>(width) * height * 3) {
  mjv_defaultScene(&scene_);
  mjr_defaultContext(&context_);
  mjv_defaultOption(&option_);
  mjv_defaultCamera(&camera_);
  camera_.type = mjCAMERA_FIXED;
  camera_.fixedcamid = 0;
}

Renderer::~Renderer() {
  // GL objects belong to our context: make it current before freeing them.
  if (context_made_ && gl_->MakeCurrent()) mjr_freeContext(&context_);
  if (scene_made_) mjv_freeScene(&scene_);
}

Status Renderer::Render(const mjModel& model, mjData* data, ImageLayout layout, uint8_t* out) {
  if (auto status = gl_->MakeCurrent(); !status) return status;
  const mjrRect viewport = {0, 0, width_, height_};
  mjv_updateScene(&model, data, &option_, nullptr, &camera_, mjCAT_ALL, &scene_);
  mjr_render(viewport, &scene_, &context_);
  mjr_readPixels(readback_.data(), nullptr, viewport, &context_);
  CopyOut(layout, out);
  return {};
}

Status Renderer::RenderOverBackground(const mjModel& model, mjData* data, ImageLayout layout,
                                      const uint8_t* background, uint8_t* out, uint8_t* mask) {
  if (auto status = gl_->MakeCurrent(); !status) return status;
  const mjrRect viewport = {0, 0, width_, height_};
  mjv_updateScene(&model, data, &option_, nullptr, &camera_, mjCAT_ALL, &scene_);
  mjr_render(viewport, &scene_, &context_);
  // Colour and depth come back in one call; the depth buffer is cleared to exactly 1.0, and any
  // drawn fragment inside the frustum is nearer, so `== 1.0f` is the exact "nothing drawn" test.
  depth_.resize(static_cast<size_t>(width_) * height_);
  mjr_readPixels(readback_.data(), depth_.data(), viewport, &context_);
  CopyOut(layout, out);

  const size_t plane = static_cast<size_t>(width_) * height_;
  for (int y = 0; y < height_; ++y) {
    const float* depth_row = depth_.data() + static_cast<size_t>(height_ - 1 - y) * width_;
    const size_t row = static_cast<size_t>(y) * width_;
    uint8_t* mask_row = mask != nullptr ? mask + row : nullptr;
    for (int x = 0; x < width_; ++x) {
      const bool empty = depth_row[x] == 1.0f;
      if (mask_row != nullptr) mask_row[x] = empty ? 1 : 0;
      if (!empty) continue;
      const size_t i = row + static_cast<size_t>(x);
      if (layout == ImageLayout::kChw) {
        out[i] = background[i];
        out[plane + i] = background[plane + i];
        out[2 * plane + i] = background[2 * plane + i];
      } else {
        out[3 * i] = background[3 * i];
        out[3 * i + 1] = background[3 * i + 1];
        out[3 * i + 2] = background[3 * i + 2];
      }
    }
  }
  return {};
}

Status Renderer::RenderSegmentation(const mjModel& model, mjData* data, int* geom_ids) {
  if (auto status = gl_->MakeCurrent(); !status) return status;
  const mjrRect viewport = {0, 0, width_, height_};
  mjv_updateScene(&model, data, &option_, nullptr, &camera_, mjCAT_ALL, &scene_);
  // Flat colours, each the scene-geom index + 1 in 24 bits, 0 where nothing is drawn; restored
  // afterwards so ordinary renders are unaffected.
  const mjtByte saved_segment = scene_.flags[mjRND_SEGMENT];
  const mjtByte saved_idcolor = scene_.flags[mjRND_IDCOLOR];
  scene_.flags[mjRND_SEGMENT] = 1;
  scene_.flags[mjRND_IDCOLOR] = 1;
  mjr_render(viewport, &scene_, &context_);
  scene_.flags[mjRND_SEGMENT] = saved_segment;
  scene_.flags[mjRND_IDCOLOR] = saved_idcolor;
  mjr_readPixels(readback_.data(), nullptr, viewport, &context_);

  // The colour encodes mjvGeom::segid + 1; map segids to model geom ids (-2: not a model geom)
  // rather than assume segid equals the position in scene_.geoms.
  segid_to_geom_.assign(static_cast<size_t>(scene_.ngeom), -2);
  for (int i = 0; i < scene_.ngeom; ++i) {
    const mjvGeom& g = scene_.geoms[i];
    if (g.segid >= 0 && g.segid < scene_.ngeom && g.objtype == mjOBJ_GEOM) {
      segid_to_geom_[static_cast<size_t>(g.segid)] = g.objid;
    }
  }
  for (int y = 0; y < height_; ++y) {
    const uint8_t* src = readback_.data() + static_cast<size_t>(height_ - 1 - y) * width_ * 3;
    int* dst = geom_ids + static_cast<size_t>(y) * width_;
    for (int x = 0; x < width_; ++x) {
      const int segid = src[3 * x] | (src[3 * x + 1] << 8) | (src[3 * x + 2] << 16);
      if (segid == 0) {
        dst[x] = -1;
        continue;
      }
      const int index = segid - 1;
      dst[x] = index < scene_.ngeom ? segid_to_geom_[static_cast<size_t>(index)] : -2;
    }
  }
  return {};
}

void Renderer::CopyOut(ImageLayout layout, uint8_t* out) const {
  // One pass that flips GL's bottom-up rows and, for kChw, splits the channels into planes.
  const size_t row_bytes = static_cast<size_t>(width_) * 3;
  const size_t plane = static_cast<size_t>(width_) * height_;
  for (int y = 0; y < height_; ++y) {
    const uint8_t* src = readback_.data() + static_cast<size_t>(height_ - 1 - y) * row_bytes;
    if (layout == ImageLayout::kHwc) {
      std::memcpy(out + static_cast<size_t>(y) * row_bytes, src, row_bytes);
      continue;
    }
    uint8_t* r = out + static_cast<size_t>(y) * width_;
    uint8_t* g = r + plane;
    uint8_t* b = g + plane;
    for (int x = 0; x < width_; ++x) {
      r[x] = src[3 * x];
      g[x] = src[3 * x + 1];
      b[x] = src[3 * x + 2];
    }
  }
}

}  // namespace eh::suites::render
