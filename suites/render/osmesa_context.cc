#include "suites/render/osmesa_context.h"

#include <GL/osmesa.h>
#include <dlfcn.h>

#include <string>

namespace eh::suites::render {
namespace {

// libOSMesa is opened on the first context, not linked: it pulls in LLVM (about 80 ms of
// dynamic loading at every start of a process that never renders). RTLD_GLOBAL, because
// MuJoCo's GL loader finds OSMesa (and through it every GL function) in the global scope.
struct OsmesaApi {
  decltype(&OSMesaCreateContextExt) create = nullptr;
  decltype(&OSMesaMakeCurrent) make_current = nullptr;
  decltype(&OSMesaGetCurrentContext) get_current = nullptr;
  decltype(&OSMesaDestroyContext) destroy = nullptr;
  std::string error;  ///< why it could not be loaded ("" when loaded)
};

OsmesaApi LoadOsmesa() {
  OsmesaApi api;
  void* handle = nullptr;
  for (const char* name : {EVALHARNESS_OSMESA_LIBRARY, "libOSMesa.so.8", "libOSMesa.so"}) {
    handle = dlopen(name, RTLD_NOW | RTLD_GLOBAL);
    if (handle) break;
    const char* why = dlerror();
    api.error += std::string(api.error.empty() ? "" : "; ") + (why ? why : name);
  }
  if (!handle) {
    api.error = "cannot load libOSMesa: " + api.error;
    return api;
  }
  api.create = reinterpret_cast<decltype(api.create)>(dlsym(handle, "OSMesaCreateContextExt"));
  api.make_current =
      reinterpret_cast<decltype(api.make_current)>(dlsym(handle, "OSMesaMakeCurrent"));
  api.get_current =
      reinterpret_cast<decltype(api.get_current)>(dlsym(handle, "OSMesaGetCurrentContext"));
  api.destroy = reinterpret_cast<decltype(api.destroy)>(dlsym(handle, "OSMesaDestroyContext"));
  if (!api.create || !api.make_current || !api.get_current || !api.destroy) {
    api.error = "libOSMesa lacks the OSMesa context functions";
    api.create = nullptr;
    return api;
  }
  api.error.clear();
  return api;
}

// Loaded once per process (thread-safe), never closed: contexts outlive any one caller.
const OsmesaApi& Osmesa() {
  static const OsmesaApi api = LoadOsmesa();
  return api;
}

}  // namespace

Result<std::unique_ptr<OsmesaContext>> OsmesaContext::Create(int width, int height) {
  if (width <= 0 || height <= 0) {
    return Fail(ErrorCode::kInternal, "OSMesa context size must be positive");
  }
  const OsmesaApi& api = Osmesa();
  if (!api.create) return Fail(ErrorCode::kRender, api.error);
  OSMesaContext context = api.create(OSMESA_RGBA, 24, 8, 8, nullptr);
  if (context == nullptr) {
    return Fail(ErrorCode::kRender, "OSMesaCreateContextExt failed (is libOSMesa working?)");
  }
  // Owned from here on: the destructor releases it on every later failure path.
  std::unique_ptr<OsmesaContext> owned(new OsmesaContext(context, width, height));
  EH_TRY(owned->MakeCurrent());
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
  const OsmesaApi& api = Osmesa();  // loaded: this context was made through it
  if (api.get_current() == context) api.make_current(nullptr, nullptr, GL_UNSIGNED_BYTE, 0, 0);
  api.destroy(context);
}

Status OsmesaContext::MakeCurrent() {
  OSMesaContext context = static_cast<OSMesaContext>(context_);
  const OsmesaApi& api = Osmesa();
  if (api.get_current() == context) return {};
  if (!api.make_current(context, buffer_.data(), GL_UNSIGNED_BYTE, width_, height_)) {
    return Fail(ErrorCode::kRender, "OSMesaMakeCurrent failed for a " + std::to_string(width_) +
                                        "x" + std::to_string(height_) + " buffer");
  }
  return {};
}

}  // namespace eh::suites::render
