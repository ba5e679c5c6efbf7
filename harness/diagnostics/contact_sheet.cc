#include "harness/diagnostics/contact_sheet.h"

#include <cairo.h>
#include <fmt/format.h>

#include <algorithm>
#include <cstdint>
#include <cstdio>
#include <memory>
#include <random>

#include "common/files.h"
#include "suites/registry.h"

namespace eh::harness {

RgbFrame NewestFrame(const suites::Observation& obs, const suites::ObservationSpec& spec) {
  RgbFrame f;
  f.width = spec.width;
  f.height = spec.height;
  const size_t plane = static_cast<size_t>(spec.width) * static_cast<size_t>(spec.height);
  f.rgb.resize(plane * 3);
  const size_t newest = static_cast<size_t>(spec.channels - 3) * plane;
  for (size_t p = 0; p < plane; ++p) {
    for (size_t c = 0; c < 3; ++c) f.rgb[p * 3 + c] = obs.pixels[newest + c * plane + p];
  }
  return f;
}

RgbFrame Tile(const std::vector<RgbFrame>& frames, int columns) {
  constexpr int kGap = 2;
  RgbFrame out;
  if (frames.empty()) return out;
  const int w = frames[0].width, h = frames[0].height;
  const int n = static_cast<int>(frames.size());
  const int cols = std::max(1, std::min(columns, n));
  const int rows = (n + cols - 1) / cols;
  out.width = cols * w + (cols - 1) * kGap;
  out.height = rows * h + (rows - 1) * kGap;
  out.rgb.assign(static_cast<size_t>(out.width) * static_cast<size_t>(out.height) * 3, 255);
  for (int i = 0; i < n; ++i) {
    const int x0 = (i % cols) * (w + kGap), y0 = (i / cols) * (h + kGap);
    for (int y = 0; y < h; ++y) {
      std::copy_n(
          frames[static_cast<size_t>(i)].rgb.begin() + static_cast<std::ptrdiff_t>(y) * w * 3,
          w * 3, out.rgb.begin() + (static_cast<std::ptrdiff_t>(y0 + y) * out.width + x0) * 3);
    }
  }
  return out;
}

Status WritePng(const RgbFrame& image, const std::string& path) {
  // cairo's PNG writer (cairo is already loaded for the report figures; OpenCV's codecs would
  // add ~200 libraries to every start). Its RGB24 pixels are native-endian 0x00RRGGBB words.
  std::unique_ptr<cairo_surface_t, decltype(&cairo_surface_destroy)> surface(
      cairo_image_surface_create(CAIRO_FORMAT_RGB24, image.width, image.height),
      cairo_surface_destroy);
  if (cairo_surface_status(surface.get()) != CAIRO_STATUS_SUCCESS) {
    return Fail(ErrorCode::kInternal,
                fmt::format("cannot make a {}x{} image for '{}'", image.width, image.height, path));
  }
  cairo_surface_flush(surface.get());
  unsigned char* data = cairo_image_surface_get_data(surface.get());
  const int stride = cairo_image_surface_get_stride(surface.get());
  for (int y = 0; y < image.height; ++y) {
    auto* row = reinterpret_cast<uint32_t*>(data + static_cast<std::ptrdiff_t>(y) * stride);
    const uint8_t* src = image.rgb.data() + static_cast<size_t>(y) * image.width * 3;
    for (int x = 0; x < image.width; ++x, src += 3) {
      row[x] = (uint32_t{src[0]} << 16) | (uint32_t{src[1]} << 8) | uint32_t{src[2]};
    }
  }
  cairo_surface_mark_dirty(surface.get());
  std::string png;
  const auto append = [](void* closure, const unsigned char* bytes, unsigned int n) {
    static_cast<std::string*>(closure)->append(reinterpret_cast<const char*>(bytes), n);
    return CAIRO_STATUS_SUCCESS;
  };
  if (cairo_surface_write_to_png_stream(surface.get(), append, &png) != CAIRO_STATUS_SUCCESS) {
    return Fail(ErrorCode::kInternal, fmt::format("cannot encode '{}' as PNG", path));
  }
  return WriteFileAtomically(path, png, 0644, FolderPolicy::kMustExist);
}

Result<RgbFrame> RenderContactSheet(const ContactSheetRequest& req,
                                    const suites::TaskCatalogue& tasks) {
  if (req.frames < 1) return Fail(ErrorCode::kInvalidArgument, "--frames must be at least 1");
  suites::EnvOptions options = req.env;
  options.pixels = true;
  EH_TRY(tasks.CheckRunnable(req.task, options));
  auto env = tasks.MakeEnvironment(req.task, options);
  EH_TRY(env);
  const auto& spec = (*env)->spec();
  const int episode_steps =
      (spec.max_env_steps + spec.action_repeat - 1) / std::max(1, spec.action_repeat);
  const int steps = req.steps > 0 ? std::min(req.steps, episode_steps) : episode_steps;
  // Frame k of the sheet shows agent step round(k * steps / (frames - 1)); step 0 is the reset.
  std::vector<int> wanted;
  for (int k = 0; k < req.frames; ++k) {
    wanted.push_back(req.frames == 1 ? 0
                                     : static_cast<int>(1.0 * k * steps / (req.frames - 1) + 0.5));
  }
  std::mt19937_64 rng(req.seed);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  suites::TimeStep ts;
  EH_TRY((*env)->Reset(req.seed, &ts));
  std::vector<RgbFrame> frames;
  suites::Action action;
  for (int t = 0; t <= steps; ++t) {
    while (static_cast<size_t>(frames.size()) < wanted.size() && wanted[frames.size()] == t) {
      frames.push_back(NewestFrame(ts.observation, spec.observation));
    }
    if (t == steps || ts.last()) break;
    action.continuous.resize(static_cast<size_t>(spec.action.dim));
    for (auto& a : action.continuous) a = u(rng);
    action.discrete = spec.action.num_actions > 0
                          ? static_cast<int>(rng() % static_cast<uint64_t>(spec.action.num_actions))
                          : 0;
    EH_TRY((*env)->Step(action, &ts));
  }
  return Tile(frames, req.columns);
}

}  // namespace eh::harness
