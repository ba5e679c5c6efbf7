// The libtorch learners live in a module, libeh_torch_agents.so, that the harness loads with
// dlopen the first time one of them is made. Commands that never train a learner (list, query,
// status, report, a random or external agent's run-cell) then never map libtorch or pay its
// static initialisers (about 1 s of CPU at every start). This header is torch-free.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "agents/agent.h"
#include "common/module.h"
#include "common/status.h"

namespace eh::agents {

/// The module's file name.
inline constexpr const char* kTorchModuleFile = "libeh_torch_agents.so";

/// The environment variable that names the module's path (the last place looked in).
inline constexpr const char* kTorchModuleVariable = "EVALHARNESS_TORCH_MODULE";

/// Bumped whenever TorchModuleV1, or a type that crosses it (AgentContext, Agent), changes.
inline constexpr uint32_t kTorchModuleAbi = 1;

/// What the module exports: one factory for every learner the registry names.
struct TorchModuleV1 {
  ModuleHeader header;  ///< kTorchModuleAbi and the module's build; must match this binary's
  /// Makes learner `name` for one run; never throws. Unknown names are kInvalidArgument.
  Result<std::unique_ptr<Agent>> (*make)(const std::string& name, const AgentContext& context);
};

/// The first place the module is found (common/module.h: beside the binary, the install layouts,
/// then $EVALHARNESS_TORCH_MODULE), or kUnavailable naming every place looked in. Does not load it.
Result<std::string> FindTorchModule();

/// Loads the module (once per process; later calls return the same entry or the same error):
/// kUnavailable when it is missing, cannot be loaded, or comes from another build.
Result<const TorchModuleV1*> LoadTorchModule();

/// Makes learner `name` through the module. Failure to load it is kUnavailable
/// "agent NAME needs libeh_torch_agents.so: <why>".
Result<std::unique_ptr<Agent>> MakeTorchAgent(const std::string& name, const AgentContext& context);

/// Whether libtorch is mapped into this process (read from /proc/self/maps).
bool LibtorchMapped();

}  // namespace eh::agents

/// The module's entry point, looked up with dlsym; defined in the module only. It returns its
/// TorchModuleV1 table as `const void*`, the type the generic loader calls every entry through
/// (calling a function through another function type is undefined behaviour).
extern "C" const void* evalharness_torch_agents_v1();
