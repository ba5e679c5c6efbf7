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

  /// Frame width in pixels.
  int width() const { return width_; }

  /// Frame height in pixels.
  int height() const { return height_; }

  /// Bytes of one RGB frame.
  size_t frame_bytes() const { return static_cast<size_t>(width_) * height_ * 3; }

 private:
  Renderer(std::unique_ptr<OsmesaContext> gl, int width, int height);

  std::unique_ptr<OsmesaContext> gl_;
  int width_;
  int height_;
  bool scene_made_ = false;
  bool context_made_ = false;
  mjvScene scene_;
  mjrContext context_;
  mjvOption option_;
  mjvCamera camera_;
  std::vector<uint8_t> readback_;  ///< bottom-up HWC pixels as GL returns them
};

}  // namespace eh::suites::render
