// Optional parts of evalharness that live in their own shared library (a "module") and are
// loaded with dlopen the first time they are needed, so that commands which never need them
// never pay for loading them or their dependencies: the libtorch learners (libtorch's static
// initialisers, about 1 s of CPU) and the video decoder (OpenCV's video and codec libraries and
// the ~200 libraries behind them).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "common/status.h"

namespace eh {

/// Where a module is looked for and what it exports.
struct ModuleSpec {
  const char* file;      ///< file name, e.g. "libeh_torch_agents.so"
  const char* variable;  ///< environment variable naming its path (the last place looked in)
  const char* entry;     ///< the entry point: an extern "C" `const void* f()` returning the table
};

/// The places looked in, in order: beside the running binary, the relocatable install layout
/// (<bin>/../lib/evalharness), the configured install prefix's lib/evalharness, then
/// $`spec.variable` if set.
std::vector<std::string> ModuleCandidates(const ModuleSpec& spec);

/// The first candidate that is a file, or kUnavailable naming every place looked in. Does not
/// load it.
Result<std::string> FindModule(const ModuleSpec& spec);

/// The first member of every module's table: which interface and which build it is.
struct ModuleHeader {
  uint32_t abi;       ///< the interface version the module was built against
  const char* build;  ///< the module's version and commit (BuildId() of its build)
};

/// Finds the module, dlopens it (RTLD_NOW | RTLD_LOCAL; never closed) and returns its table
/// (what its entry point returns, which begins with a ModuleHeader), or kUnavailable saying why:
/// missing, not loadable, no entry point, or another interface version (`abi`) or build.
Result<const ModuleHeader*> LoadModule(const ModuleSpec& spec, uint32_t abi);

/// This build's version and commit: a module must have been built with the same.
const char* BuildId();

/// Whether a shared object whose path contains `name` is mapped into this process
/// (/proc/self/maps), e.g. "libtorch" or "libopencv_videoio".
bool LibraryMapped(const std::string& name);

}  // namespace eh
