// An owned software (OSMesa) OpenGL context, so rendering needs no display and no GPU.
#pragma once

#include <memory>
#include <vector>

#include "common/status.h"

namespace eh::suites::render {

/// An OSMesa RGBA context (24-bit depth, 8-bit stencil) bound to its own colour buffer. The
/// buffer only backs the default framebuffer; MuJoCo renders into its offscreen FBO.
class OsmesaContext {
 public:
  /// Creates a context with a width×height default framebuffer and makes it current on this
  /// thread; kRender if OSMesa refuses.
  static Result<std::unique_ptr<OsmesaContext>> Create(int width, int height);

  ~OsmesaContext();
  OsmesaContext(const OsmesaContext&) = delete;
  OsmesaContext& operator=(const OsmesaContext&) = delete;

  /// Makes this context current on the calling thread if it is not already (cheap when it is);
  /// several environments may share one thread.
  Status MakeCurrent();

 private:
  OsmesaContext(void* context, int width, int height);

  void* context_;  ///< OSMesaContext, kept opaque so <GL/osmesa.h> stays out of this header
  int width_;
  int height_;
  std::vector<unsigned char> buffer_;  ///< RGBA backing store of the default framebuffer
};

}  // namespace eh::suites::render
