// Offscreen rendering of a MuJoCo model's camera 0 into uint8 RGB frames.
#pragma once

#include <mujoco/mujoco.h>

#include <cstdint>
#include <memory>
#include <vector>

#include "common/status.h"
#include "suites/render/gl_settings.h"
#include "suites/render/osmesa_context.h"

namespace eh::suites::render {

/// Memory order of a rendered frame.
enum class ImageLayout {
  kHwc,  ///< rows top to bottom, each pixel R,G,B (an ordinary image)
  kChw,  ///< three planes R, G, B, each rows top to bottom (what the frame stack holds)
};

/// Owns everything one rendering stream needs: its OSMesa context and MuJoCo's scene, GPU
/// context, option and camera. One per environment; not thread-safe.
class Renderer {
 public:
  /// Prepares rendering of `model`'s camera 0 at width×height with `settings`. Writes the
  /// offscreen size and MSAA into `model` first (mjr_makeContext reads them), so pass the
  /// caller's own copy. kRender if the GL context cannot be made; kInvalidArgument if the model
  /// has no camera.
  static Result<std::unique_ptr<Renderer>> Create(mjModel* model, const GlSettings& settings,
                                                  int width, int height);

  ~Renderer();
  Renderer(const Renderer&) = delete;
  Renderer& operator=(const Renderer&) = delete;

  /// Renders the current state of `data` into `out` (3·width·height bytes) in `layout`, with
  /// GL's bottom-up rows flipped to top-down. `data` is non-const only because
  /// mjv_updateScene's signature says so.
  Status Render(const mjModel& model, mjData* data, ImageLayout layout, uint8_t* out);

  /// Renders like Render, then replaces every pixel where nothing was drawn (depth read back at
  /// the far plane: sky/clear colour) by the same pixel of `background`, a frame in `layout`.
  /// The mask is exact per pixel (it equals the segmentation render's background without MSAA;
  /// with MSAA the resolved depth picks one sample, so an edge pixel keeps its blended colour or
  /// is replaced whole). If `mask` is non-null it receives width·height bytes, rows top-down, 1
  /// where the background was composited and 0 where a geom was drawn.
  Status RenderOverBackground(const mjModel& model, mjData* data, ImageLayout layout,
                              const uint8_t* background, uint8_t* out, uint8_t* mask = nullptr);

  /// Renders a segmentation image (flat id colours, no lighting) into `geom_ids` (width·height
  /// ints, rows top-down): the model geom id drawn at each pixel, -1 where nothing was drawn,
  /// -2 for scene elements that are not model geoms. Exact only without MSAA ("fast").
  Status RenderSegmentation(const mjModel& model, mjData* data, int* geom_ids);

  /// Frame width in pixels.
  int width() const { return width_; }

  /// Frame height in pixels.
  int height() const { return height_; }

  /// Bytes of one RGB frame.
  size_t frame_bytes() const { return static_cast<size_t>(width_) * height_ * 3; }

 private:
  Renderer(std::unique_ptr<OsmesaContext> gl, int width, int height);

  /// Flips the bottom-up readback_ into `out` in `layout`.
  void CopyOut(ImageLayout layout, uint8_t* out) const;

  std::unique_ptr<OsmesaContext> gl_;
  int width_;
  int height_;
  bool scene_made_ = false;
  bool context_made_ = false;
  mjvScene scene_;
  mjrContext context_;
  mjvOption option_;
  mjvCamera camera_;
  std::vector<uint8_t> readback_;   ///< bottom-up HWC pixels as GL returns them
  std::vector<float> depth_;        ///< bottom-up depth in [0, 1], read only when compositing
  std::vector<int> segid_to_geom_;  ///< scratch for RenderSegmentation
};

}  // namespace eh::suites::render
