// The libtorch SAC agents: `sac` (Baseline-v0; RAD under a cell's augmentation), the paper's
// Baseline with its ablations and its multi-step, contrastive and value-aware losses, `curl`
// (Contrastive), `spr` (Non-contrastive), `sac-ae` and `baseline-reconstruction`
// (Reconstruction), `dbc` (State metric) and `drq` (Baseline-v0: DrQ's regularisers). This header
// has no torch dependency.
#pragma once

#include <memory>
#include <nlohmann/json.hpp>
#include <string>

#include "agents/agent.h"
#include "common/enum_names.h"

namespace eh::agents {

/// Which of the Baseline's auxiliary heads an agent name turns on.
enum class SacFlavour {
  kSac,                     ///< plain SAC (Baseline-v0)
  kBaseline,                ///< transition P(s,a) and reward R(P(s,a)), MLPs
  kNoReward,                ///< transition only
  kNoTransition,            ///< reward R(s,a) only
  kLinearReward,            ///< transition and a linear R(P(s,a))
  kRewardStateActionNext,   ///< transition and R(s,a,s') beside it
  kCurl,                    ///< CURL: contrastive step, CURL's networks and settings (pixels only)
  kSacAe,                   ///< SAC-AE: pixel decoder and reconstruction step (pixels only)
  kReconstruction,          ///< the Baseline + a decoder of s' from P(s, a) (pixels only)
  kDbc,                     ///< DBC: bisimulation loss, Gaussian transition and reward models
  kMultistep,               ///< the Baseline's losses over a K-step latent rollout (K = 3)
  kSpr,                     ///< the paper's SPR: rollout, projection, prediction, cosine loss
  kSprNoAug,                ///< SPR trained on unaugmented frames (the paper's SPR**)
  kContrastiveTransition,   ///< the Baseline with P's loss replaced by a hinge energy loss
  kValueAware,              ///< the Baseline with P's loss replaced by a value-aware loss
  kValueAwareNoReward,      ///< the value-aware loss alone, no reward head
  kRelevantReconstruction,  ///< baseline-reconstruction's loss on the task's pixels only
  kDrq,                     ///< DrQ: SAC with K/M-averaged augmented targets and Q losses
};

/// The registry's agent name of each flavour.
inline constexpr auto kSacFlavourNames = MakeEnumNames<SacFlavour>(
    "SAC agent", {{SacFlavour::kSac, "sac"},
                  {SacFlavour::kBaseline, "baseline"},
                  {SacFlavour::kNoReward, "baseline-no-reward"},
                  {SacFlavour::kNoTransition, "baseline-no-transition"},
                  {SacFlavour::kLinearReward, "baseline-linear-reward"},
                  {SacFlavour::kRewardStateActionNext, "baseline-rsas"},
                  {SacFlavour::kCurl, "curl"},
                  {SacFlavour::kSacAe, "sac-ae"},
                  {SacFlavour::kReconstruction, "baseline-reconstruction"},
                  {SacFlavour::kDbc, "dbc"},
                  {SacFlavour::kMultistep, "baseline-multistep"},
                  {SacFlavour::kSpr, "spr"},
                  {SacFlavour::kSprNoAug, "spr-no-aug"},
                  {SacFlavour::kContrastiveTransition, "baseline-contrastive"},
                  {SacFlavour::kValueAware, "baseline-value-aware"},
                  {SacFlavour::kValueAwareNoReward, "baseline-value-aware-no-reward"},
                  {SacFlavour::kRelevantReconstruction, "baseline-relevant-reconstruction"},
                  {SacFlavour::kDrq, "drq"}});

/// Builds a SAC-family agent for `context` (pixels when the env has them, else state).
/// Settings in context.config override the paper's hyperparameters (docs/agents.md).
Result<std::unique_ptr<Agent>> MakeSacAgent(const AgentContext& context, SacFlavour flavour);

}  // namespace eh::agents
