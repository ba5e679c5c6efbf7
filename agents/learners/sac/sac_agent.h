// The libtorch SAC agents: `sac` (Baseline-v0; RAD under a cell's augmentation), the paper's
// Baseline with its ablations and its multi-step, contrastive and value-aware losses, `curl`
// (Contrastive), `spr` (Non-contrastive), `sac-ae` and `baseline-reconstruction`
// (Reconstruction), `dbc` (State metric) and `drq` (Baseline-v0: DrQ's regularisers). This header
// has no torch dependency; the flavours themselves are named in agents/sac/sac_settings.h.
#pragma once

#include <memory>
#include <nlohmann/json.hpp>
#include <string>

#include "agents/agent.h"
#include "agents/sac/sac_settings.h"

namespace eh::agents {

/// Builds a SAC-family agent for `context` (pixels when the env has them, else state).
/// Settings in context.config override the paper's hyperparameters (docs/agents.md).
Result<std::unique_ptr<Agent>> MakeSacAgent(const AgentContext& context, SacFlavour flavour);

}  // namespace eh::agents
