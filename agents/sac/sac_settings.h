// The SAC family's hyperparameters (sac, baseline and its ablations, curl, sac-ae, dbc): defaults,
// valid ranges and presets, in one table. Torch-free, so the registry checks a run's settings
// without loading the learners' module.
#pragma once

#include <cstdint>
#include <nlohmann/json.hpp>
#include <string>

#include "agents/settings_table.h"
#include "common/enum_names.h"
#include "common/status.h"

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

}  // namespace eh::agents

namespace eh::agents::sac {

/// Hyperparameters; defaults are the paper's (sources in docs/agents.md).
struct Hyper {
  int latent = 50;
  int hidden = 1024;  ///< actor and critic MLP width (2 hidden layers)
  int conv_filters = 32;
  int conv_layers = 4;        ///< 3×3, first stride 2, ReLU
  int state_hidden = 256;     ///< state mode: encoder MLP width instead of the conv stack
  int transition_layers = 6;  ///< linear layers of P
  int transition_hidden = 128;
  int reward_layers = 3;  ///< linear layers of R
  int reward_hidden = 512;
  /// Pixels: 1 puts a tanh after the encoder's LayerNorm (SAC-AE); 0, the default, leaves the
  /// LayerNorm's output as it is, as the paper's code and CURL's do (output_logits=True).
  int latent_tanh = 0;
  double lr = 1e-3;  ///< encoder, critic, actor, heads (cheetah-run: 2e-4)
  double alpha_lr = 1e-4;
  double alpha_beta1 = 0.5;
  double init_temperature = 0.1;
  /// Critic EMA: 0.01 as RAD's and the paper's code run (train.py --critic_tau); the paper's
  /// appendix says 0.005 (docs/agents.md says why the code wins).
  double tau = 0.01;
  double encoder_tau = 0.05;  ///< target-encoder EMA (train.py --encoder_tau; appendix 0.005)
  int target_update_every = 2;
  int actor_update_every = 2;
  double discount = 0.99;
  double log_std_min = -10;
  double log_std_max = 2;
  // sac-ae's decoder (pytorch_sac_ae train.py's defaults); other flavours have no decoder.
  double decoder_lr = 1e-3;
  double decoder_latent_lambda = 1e-6;  ///< weight of the latent's L2 penalty
  double decoder_weight_lambda = 1e-7;  ///< the decoder's Adam weight decay
  int decoder_update_every = 1;
  /// dbc: weight of the bisimulation loss beside the transition and reward losses in the
  /// encoder's step (deep_bisim4control train.py --bisim_coef).
  double bisim_coef = 0.5;
  /// Latent rollout steps of the transition losses (the paper's code's --horizon): 1 for the
  /// Baseline, 3 for baseline-multistep and baseline-contrastive, 5 for spr.
  int horizon = 1;
  /// spr: the moving encoder's and projection's step toward the online ones per update (1, the
  /// reference's copy; below 1 an EMA).
  double spr_target_tau = 1;
  int spr_hidden = 128;  ///< spr: width of the projection and prediction heads
  /// baseline-contrastive: the energy's σ and the hinge margin of the negative term.
  double energy_sigma = 0.5;
  double energy_hinge = 1;  ///< see energy_sigma
  // Agent-level settings (not used by the learner itself).
  int batch_size = 128;
  int64_t init_steps = 1000;  ///< uniform-random agent steps before learning starts
  int64_t replay_capacity = 100000;
  int updates_per_step = 1;
  /// Convolutions (encoders, decoders) in fp32 or under bf16 autocast (agents/precision.h).
  Precision precision = Precision::kFp32;
};

/// Every setting of Hyper: key, field, range, doc.
const SettingsTable<Hyper>& Settings();

/// Reads the keys of `config` into `h` (unknown keys, wrong types and values out of range are
/// kInvalidArgument; `h` is unchanged then).
Status ApplyConfig(const nlohmann::json& config, Hyper* h);

/// Every hyperparameter as JSON (what a run used).
nlohmann::json ToJson(const Hyper& h);

/// The defaults for `task` (the paper's one per-task exception: cheetah-run learns at 2e-4).
Hyper DefaultsFor(const std::string& task);

/// CURL's defaults for `task` (curl/train.py's arguments, which equal the paper's code's: critic τ
/// 0.01, encoder τ 0.05; batch 128 as curl/scripts/run.sh passes it; cheetah-run 2e-4 as
/// curl/scripts/run_cheetah.sh).
Hyper CurlDefaultsFor(const std::string& task);

/// SAC-AE's defaults for `task` (pytorch_sac_ae train.py's arguments where they differ from the
/// paper's code's: tanh after the encoder's LayerNorm; its critic τ 0.01 and encoder τ 0.05 equal
/// the code's; cheetah-run keeps the paper's 2e-4).
Hyper SacAeDefaultsFor(const std::string& task);

/// DBC's defaults for `task` (deep_bisim4control train.py's arguments where they differ from the
/// paper's code's: critic and encoder τ 0.005, hidden 256, batch 512, initial α 0.01, α lr 1e-3 and
/// β₁ 0.9, no decoder weight decay; the transition model's and reward decoder's width 512 as
/// transition_model.py and bisim_agent.py fix them; cheetah-run keeps the paper's 2e-4).
Hyper DbcDefaultsFor(const std::string& task);

/// DrQ's defaults for `task` (denisyarats/drq config.yaml and drq.py where they differ from the
/// paper's code's: batch 512 as the config's comment asks for the paper's results, critic and
/// encoder τ 0.01 (one critic_tau for the whole target critic, encoder included), tanh after
/// the encoder's LayerNorm (output_logits False), α's Adam at lr 1e-3 with β (0.9, 0.999), and
/// one lr of 1e-3 for every task, cheetah-run included).
Hyper DrqDefaultsFor(const std::string& task);

/// The agent settings a budget preset uses ("quick": small batch and warm-up; others: none).
nlohmann::json PresetConfig(const std::string& preset);

}  // namespace eh::agents::sac
