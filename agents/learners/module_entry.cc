// The entry point of libeh_torch_agents.so: the factories of the libtorch learners, looked up by
// the registry's names. Everything else in the module stays hidden (--exclude-libs), so its
// copies of the static libraries never interpose on the harness's.
#include <exception>

#include "agents/learners/der/der_agent.h"
#include "agents/learners/dreamer/dreamer_agent.h"
#include "agents/learners/sac/sac_agent.h"
#include "agents/module_loader.h"

namespace eh::agents {
namespace {

Result<std::unique_ptr<Agent>> Make(const std::string& name, const AgentContext& context) {
  try {
    if (auto sac = kSacFlavourNames.Find(name)) return MakeSacAgent(context, *sac);
    if (auto der = kDerFlavourNames.Find(name)) return MakeDerAgent(context, *der);
    if (auto world = kDreamerFlavourNames.Find(name)) return MakeDreamerAgent(context, *world);
  } catch (const std::exception& e) {
    // The factories catch their own; this keeps any other escape from crossing dlopen's boundary.
    return Fail(ErrorCode::kAgent, name + ": " + e.what());
  } catch (...) {
    return Fail(ErrorCode::kAgent, name + ": an unknown exception");
  }
  return Fail(ErrorCode::kInvalidArgument, "the torch module has no agent '" + name + "'");
}

const TorchModuleV1 kEntry = {{kTorchModuleAbi, EVALHARNESS_BUILD_ID}, Make};

}  // namespace
}  // namespace eh::agents

extern "C" __attribute__((visibility("default"))) const void* evalharness_torch_agents_v1() {
  return &eh::agents::kEntry;
}
