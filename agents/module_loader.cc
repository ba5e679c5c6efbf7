#include "agents/module_loader.h"

#include <fmt/format.h>

#include "common/module.h"

namespace eh::agents {
namespace {

constexpr ModuleSpec kSpec = {kTorchModuleFile, kTorchModuleVariable,
                              "evalharness_torch_agents_v1"};

Result<const TorchModuleV1*> Load() {
  auto header = LoadModule(kSpec, kTorchModuleAbi);
  EH_TRY(header);
  // The header is the table's first member (common/module.h).
  return reinterpret_cast<const TorchModuleV1*>(*header);
}

}  // namespace

Result<std::string> FindTorchModule() { return FindModule(kSpec); }

Result<const TorchModuleV1*> LoadTorchModule() {
  // One load per process: the answer, good or bad, is kept, so every run of this process sees
  // the same one. Thread-safe once-only initialisation.
  static const Result<const TorchModuleV1*> loaded = Load();
  return loaded;
}

Result<std::unique_ptr<Agent>> MakeTorchAgent(const std::string& name,
                                              const AgentContext& context) {
  auto module = LoadTorchModule();
  if (!module) {
    return Fail(ErrorCode::kUnavailable, fmt::format("agent {} needs {}: {}", name,
                                                     kTorchModuleFile, module.error().message));
  }
  return (*module)->make(name, context);
}

bool LibtorchMapped() { return LibraryMapped("libtorch") || LibraryMapped("libc10"); }

}  // namespace eh::agents
