#include "common/module.h"

#include <dlfcn.h>
#include <fmt/format.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>

namespace eh {
namespace {

namespace fs = std::filesystem;

// The folder of the running binary, from /proc/self/exe ("" if it cannot be read).
std::string BinaryDir() {
  std::error_code ec;
  const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  return ec ? "" : exe.parent_path().string();
}

}  // namespace

const char* BuildId() { return EVALHARNESS_BUILD_ID; }

std::vector<std::string> ModuleCandidates(const ModuleSpec& spec) {
  std::vector<std::string> out;
  const std::string bin = BinaryDir();
  if (!bin.empty()) {
    out.push_back((fs::path(bin) / spec.file).string());
    out.push_back(
        (fs::path(bin) / ".." / "lib" / "evalharness" / spec.file).lexically_normal().string());
  }
  out.push_back((fs::path(EVALHARNESS_INSTALL_MODULE_DIR) / spec.file).string());
  if (const char* env = std::getenv(spec.variable); env && *env) out.emplace_back(env);
  return out;
}

Result<std::string> FindModule(const ModuleSpec& spec) {
  const auto candidates = ModuleCandidates(spec);
  for (const auto& c : candidates) {
    std::error_code ec;
    if (fs::is_regular_file(c, ec)) return c;
  }
  std::string looked;
  for (const auto& c : candidates) looked += (looked.empty() ? "" : ", ") + c;
  const char* env = std::getenv(spec.variable);
  return Fail(ErrorCode::kUnavailable,
              fmt::format("{} not found (looked in {}{}); build it, install it beside the binary, "
                          "or set ${}",
                          spec.file, looked,
                          env && *env ? "" : fmt::format("; ${} is not set", spec.variable),
                          spec.variable));
}

Result<const ModuleHeader*> LoadModule(const ModuleSpec& spec, uint32_t abi) {
  auto path = FindModule(spec);
  EH_TRY(path);
  dlerror();
  // RTLD_LOCAL: the module's symbols stay its own. The handle is never closed: objects the
  // module made (agents, decoders) need its code for as long as the process runs.
  void* handle = dlopen(path->c_str(), RTLD_NOW | RTLD_LOCAL);
  if (!handle) {
    const char* why = dlerror();
    return Fail(ErrorCode::kUnavailable,
                fmt::format("cannot load {}: {}", *path, why ? why : "unknown error"));
  }
  using EntryFn = const void* (*)();
  auto fn = reinterpret_cast<EntryFn>(dlsym(handle, spec.entry));
  const void* table = fn ? fn() : nullptr;
  if (!table) {
    return Fail(ErrorCode::kUnavailable,
                fmt::format("{} has no {} entry point", *path, spec.entry));
  }
  const auto* header = static_cast<const ModuleHeader*>(table);
  if (header->abi != abi || !header->build || std::string(header->build) != BuildId()) {
    return Fail(
        ErrorCode::kUnavailable,
        fmt::format("{} is from another build ({}, interface {}; this binary is {}, "
                    "interface {}): rebuild or install both together",
                    *path, header->build ? header->build : "?", header->abi, BuildId(), abi));
  }
  return header;
}

bool LibraryMapped(const std::string& name) {
  std::ifstream maps("/proc/self/maps");
  std::string line;
  while (std::getline(maps, line)) {
    if (line.find(name) != std::string::npos) return true;
  }
  return false;
}

}  // namespace eh
