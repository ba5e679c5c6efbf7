#include "suites/render/osmesa_context.h"

#include <GL/osmesa.h>

#include <string>

namespace eh::suites::render {

Result<std::unique_ptr<OsmesaContext>> OsmesaContext::Create(int width, int height) {
  if (width <= 0 || height <= 0) {
    return Fail(ErrorCode::kInternal, "OSMesa context size must be positive");
  }
  OSMesaContext context = OSMesaCreateContextExt(OSMESA_RGBA, 24, 8, 8, nullptr);
  if (context == nullptr) {
    return Fail(ErrorCode::kRender, "OSMesaCreateContextExt failed (is libOSMesa working?)");
  }
  // Owned from here on: the destructor releases it on every later failure path.
  std::unique_ptr<OsmesaContext> owned(new OsmesaContext(context, width, height));
  if (auto status = owned->MakeCurrent(); !status) return tl::unexpected(status.error());
  return owned;
}

OsmesaContext::OsmesaContext(void* context, int width, int height)
    : context_(context),
      width_(width),
      height_(height),
      buffer_(static_cast<size_t>(width) * static_cast<size_t>(height) * 4) {}

OsmesaContext::~OsmesaContext() {
  OSMesaContext context = static_cast<OSMesaContext>(context_);
  // Unbind first if current, so the thread holds no dangling current context.
  if (OSMesaGetCurrentContext() == context) {
    OSMesaMakeCurrent(nullptr, nullptr, GL_UNSIGNED_BYTE, 0, 0);
  }
  OSMesaDestroyContext(context);
}

Status OsmesaContext::MakeCurrent() {
  OSMesaContext context = static_cast<OSMesaContext>(context_);
  if (OSMesaGetCurrentContext() == context) return {};
  if (!OSMesaMakeCurrent(context, buffer_.data(), GL_UNSIGNED_BYTE, width_, height_)) {
    return Fail(ErrorCode::kRender, "OSMesaMakeCurrent failed for a " + std::to_string(width_) +
                                        "x" + std::to_string(height_) + " buffer");
  }
  return {};
}

}  // namespace eh::suites::render
