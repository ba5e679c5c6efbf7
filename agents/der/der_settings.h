// The DER family's flavours (der, baseline-discrete, otr, drq) and hyperparameters: defaults per
// flavour, valid ranges and presets, in one table. Torch-free, so the registry checks a run's
// settings without loading the learners' module.
#pragma once

#include <cstdint>
#include <nlohmann/json.hpp>
#include <string>

#include "agents/settings_table.h"
#include "common/enum_names.h"
#include "common/status.h"

namespace eh::agents {

/// The discrete-action learners built on the DER code: one Rainbow-family update rule whose
/// switches (noisy layers, dueling, double Q, C51, prioritisation, encoder) each flavour sets.
enum class DerFlavour {
  kDer,       ///< data-efficient Rainbow
  kBaseline,  ///< DER + transition P(z, a) → ẑ' and reward R(ẑ') heads
  kOtr,       ///< Overtrained Rainbow: ε-greedy C51 without noisy, dueling or double Q
  kDrq,       ///< DrQ(ε): double dueling DQN with ε-greedy exploration, uniform replay
  kCurl,      ///< CURL-Rainbow: DER + InfoNCE between two augmentations, momentum key encoder
  kSpr,       ///< SPR: Rainbow + K-step latent predictions of the target's projections
  kSprNoAug,  ///< SPR** (the paper's): SPR trained on unaugmented batches
};

/// The registry's agent name of each flavour.
inline constexpr auto kDerFlavourNames =
    MakeEnumNames<DerFlavour>("DER agent", {{DerFlavour::kDer, "der"},
                                            {DerFlavour::kBaseline, "baseline-discrete"},
                                            {DerFlavour::kOtr, "otr"},
                                            {DerFlavour::kDrq, "drq-discrete"},
                                            {DerFlavour::kCurl, "curl-discrete"},
                                            {DerFlavour::kSpr, "spr-discrete"},
                                            {DerFlavour::kSprNoAug, "spr-no-aug-discrete"}});

}  // namespace eh::agents

namespace eh::agents::der {

/// Hyperparameters; defaults are DER's 100k-step values (sources in docs/agents.md).
struct Hyper {
  int conv1_filters = 32;  ///< DER encoder: 5×5 stride 5, then
  int conv2_filters = 64;  ///< 5×5 stride 5 (84 → 16 → 3), ReLU
  int state_hidden = 256;  ///< state mode: encoder MLP width instead of the conv stack
  /// 1: Dopamine's Atari network (Nature DQN: 8×8 stride 4, 4×4 stride 2, 3×3 stride 1 convs
  /// of 32, 64, 64 filters) instead of DER's two 5×5 stride-5 convs
  int nature_encoder = 0;
  int hidden = 256;        ///< width of the dueling value and advantage streams (noisy)
  int noisy = 1;           ///< 1: noisy linear layers explore; 0: plain layers and ε-greedy
  int dueling = 1;         ///< 1: value and advantage streams; 0: one stream of Q
  int double_q = 1;        ///< 1: the online network picks the next action; 0: the target does
  int distributional = 1;  ///< 1: C51 over `atoms`; 0: one Q per action, Huber loss (DQN)
  int atoms = 51;          ///< C51 support size
  double v_min = -10;
  double v_max = 10;
  double noisy_std = 0.1;  ///< σ0 of the noisy layers
  double lr = 1e-4;
  double adam_eps = 1.5e-4;
  double max_grad_norm = 10;  ///< gradient-norm clip; 0 = none
  int n_step = 20;
  double discount = 0.99;
  int target_update_period = 2000;  ///< updates between hard target copies
  int transition_layers = 6;        ///< the Baseline's P, as in `baseline`
  int transition_hidden = 128;
  int reward_layers = 3;  ///< the Baseline's R, as in `baseline`
  int reward_hidden = 512;
  // curl-discrete's contrastive head (CURL-Rainbow).
  int curl_latent = 128;          ///< width of the contrastive embedding z
  double contrastive_weight = 1;  ///< weight of the InfoNCE loss beside the RL loss
  double encoder_tau = 0.001;     ///< momentum (key) network EMA rate, 1 − MoCo's 0.999
  // spr-discrete's self-prediction (Dopamine's SPR agent).
  int jumps = 5;          ///< K: latent steps the transition model predicts
  double spr_weight = 5;  ///< weight of the SPR loss beside the RL loss
  int spr_hidden = 512;   ///< width of the projection (the Q head's first layer) and predictor
  // Agent-level settings (not used by the learner itself).
  int batch_size = 32;
  int64_t init_steps = 1600;  ///< agent steps stored before learning starts (min replay size)
  int64_t replay_capacity = 100000;
  int updates_per_step = 1;
  double priority_exponent = 0.5;  ///< ω
  double priority_weight = 0.4;    ///< β at the first update, annealed linearly to 1 at the budget
  int priority_anneal = 1;         ///< 0: β stays priority_weight throughout
  double reward_clip = 1;          ///< rewards clipped to [−c, c]; 0 = no clipping
  // ε-greedy exploration, for networks without noisy layers (noisy ones act greedily).
  int noisy_epsilon = 0;               ///< 1: ε-greedy on top of noisy layers (Dopamine's SPR)
  double epsilon_train = 0.01;         ///< ε once the decay is over
  double epsilon_eval = 0.001;         ///< ε of evaluation episodes
  int64_t epsilon_decay_steps = 2000;  ///< agent steps after init_steps over which ε falls from 1
  /// Convolutions in fp32 or under bf16 autocast (agents/precision.h).
  Precision precision = Precision::kFp32;
};

/// The defaults of `flavour`, its row's in the flavour table (der_flavours.h): DER's for der and
/// baseline-discrete, OTRainbow's, DrQ(ε)'s and SPR's published Atari-100k settings for otr,
/// drq-discrete and the spr flavours (sources in docs/agents.md).
Hyper HyperFor(DerFlavour flavour);

/// The exploration rate after `steps` agent steps of training (Dopamine's linearly decaying ε:
/// 1 until init_steps, then linear to epsilon_train over epsilon_decay_steps); epsilon_eval
/// when `eval`; 0 for noisy networks, which explore through their noise, unless noisy_epsilon.
double Epsilon(const Hyper& h, int64_t steps, bool eval);

/// Every setting of Hyper: key, field, range, doc.
const SettingsTable<Hyper>& Settings();

/// Reads the keys of `config` into `h` (unknown keys, wrong types and values out of range are
/// kInvalidArgument; `h` is unchanged then).
Status ApplyConfig(const nlohmann::json& config, Hyper* h);

/// Every hyperparameter as JSON (what a run used).
nlohmann::json ToJson(const Hyper& h);

/// The agent settings a budget preset uses for `flavour` ("quick": small batch, short warm-up,
/// target period and ε decay, one update per step, so a 1 000-step run learns at all; others:
/// none).
nlohmann::json PresetConfig(DerFlavour flavour, const std::string& preset);

}  // namespace eh::agents::der
