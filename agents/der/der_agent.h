// The libtorch discrete-action agents: `der` (data-efficient Rainbow, Baseline-v0; the paper's
// DER + Aug under a cell's augmentation) and `baseline-discrete` (the paper's Baseline on DER). No
// torch here.
#pragma once

#include <memory>
#include <nlohmann/json.hpp>
#include <string>

#include "agents/agent.h"
#include "common/enum_names.h"

namespace eh::agents {

/// Whether the Baseline's latent transition and reward heads train the encoder beside DER's loss.
enum class DerFlavour {
  kDer,       ///< plain data-efficient Rainbow
  kBaseline,  ///< + transition P(z, a) → ẑ' and reward R(ẑ')
};

/// The registry's agent name of each flavour.
inline constexpr auto kDerFlavourNames = MakeEnumNames<DerFlavour>(
    "DER agent", {{DerFlavour::kDer, "der"}, {DerFlavour::kBaseline, "baseline-discrete"}},
    "baseline-discrete");

/// Builds a DER-family agent for `context` (pixels when the env has them, else state). Settings
/// in context.config override DER's hyperparameters (docs/agents.md). Discrete actions only.
Result<std::unique_ptr<Agent>> MakeDerAgent(const AgentContext& context, DerFlavour flavour);

}  // namespace eh::agents
