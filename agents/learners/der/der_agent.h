// The libtorch discrete-action agents on the DER code: `der` (data-efficient Rainbow, Baseline-v0;
// the paper's DER + Aug under a cell's augmentation), `baseline-discrete` (the paper's Baseline on
// DER), `otr` (Overtrained Rainbow) and `drq` (DrQ(ε); DrQ itself under C2's shift + intensity).
// No torch here.
#pragma once

#include <memory>
#include <nlohmann/json.hpp>
#include <string>

#include "agents/agent.h"
#include "agents/der/der_settings.h"

namespace eh::agents {

/// Builds a DER-family agent for `context` (pixels when the env has them, else state). Settings
/// in context.config override DER's hyperparameters (docs/agents.md). Discrete actions only.
Result<std::unique_ptr<Agent>> MakeDerAgent(const AgentContext& context, DerFlavour flavour);

}  // namespace eh::agents
