// The libtorch world-model agents: `dreamer` (Dreamer) and `tia` (TIA), the paper's
// Reconstruction picks. This header has no torch dependency.
#pragma once

#include <memory>

#include "agents/agent.h"
#include "agents/dreamer/dreamer_settings.h"

namespace eh::agents {

/// Builds a world-model agent for `context`: pixels only, 64×64 RGB frames after the cell's
/// augmentation, continuous or discrete actions. Settings in context.config override the
/// flavour's (docs/agents.md).
Result<std::unique_ptr<Agent>> MakeDreamerAgent(const AgentContext& context,
                                                DreamerFlavour flavour);

}  // namespace eh::agents
