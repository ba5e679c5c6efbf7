// The world-model learners' flavours (dreamer, tia) and hyperparameters: a row per flavour with its
// metadata and defaults, one settings table, the presets. Torch-free, so the registry checks a
// run's settings without loading the learners' module.
#pragma once

#include <cstdint>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "agents/settings_table.h"
#include "common/enum_names.h"
#include "common/status.h"

namespace eh::agents {

/// The learners built on one recurrent state-space world model trained from pixels, whose
/// behaviour is learned in imagination.
enum class DreamerFlavour {
  kDreamer,  ///< Dreamer (v1): RSSM, image and reward heads, actor and value in imagination
  kTia,      ///< TIA: a task and a distractor RSSM, a masked joint decoder, an adversarial head
};

/// The registry's agent name of each flavour.
inline constexpr auto kDreamerFlavourNames = MakeEnumNames<DreamerFlavour>(
    "world-model agent", {{DreamerFlavour::kDreamer, "dreamer"}, {DreamerFlavour::kTia, "tia"}});

}  // namespace eh::agents

namespace eh::agents::dreamer {

/// The side of the square frames the world models see (their encoder and decoder are built for
/// it) and the frames per observation: the cell renders them at this size, one frame each.
inline constexpr int kImageSize = 64;
inline constexpr int kFrameStack = 1;  ///< see kImageSize

/// Why the world models learn from pixels only.
inline constexpr const char kPixelsOnlyBecause[] = "its world model reconstructs images";

/// Hyperparameters; defaults are danijar/dreamer's (dreamer.py define_config; docs/agents.md).
struct Hyper {
  int cnn_depth = 32;  ///< channels of the first conv (then 2x, 4x, 8x); the decoder mirrors it
  int deter = 200;     ///< the GRU's deterministic state
  int stoch = 30;      ///< the Gaussian stochastic state
  int hidden = 200;    ///< the RSSM's dense layers (dreamer.py passes deter_size)
  int units = 400;     ///< width of the reward, value, actor and continuation heads
  int reward_layers = 2;
  int value_layers = 3;
  int actor_layers = 4;
  int pcont = 0;  ///< 1: learn the continuation (Bernoulli) and discount imagination by it
  int pcont_layers = 3;
  double pcont_scale = 10;  ///< weight of the continuation log-likelihood
  double free_nats = 3;     ///< the KL's floor, on its batch-and-time mean
  double kl_scale = 1;
  double model_lr = 6e-4;
  double value_lr = 8e-5;
  double actor_lr = 8e-5;
  double adam_eps = 1e-7;      ///< Keras' Adam default, which tools.Adam keeps
  double grad_clip = 100;      ///< global gradient-norm clip of each optimiser
  int batch_size = 50;         ///< sequences per update
  int batch_length = 50;       ///< steps per sequence
  int64_t train_every = 1000;  ///< environment steps between training rounds
  int train_steps = 100;       ///< updates per training round
  int pretrain = 100;          ///< updates of the first round
  int64_t prefill = 5000;      ///< environment steps of uniform-random actions before learning
  int horizon = 15;            ///< imagined steps from every posterior state
  double discount = 0.99;
  double lambda = 0.95;               ///< of the λ-returns
  double action_init_std = 5;         ///< the actor's σ at zero input (softplus-shifted)
  double action_mean_scale = 5;       ///< the actor's mean is scale · tanh(mean / scale)
  double expl_amount = 0.3;           ///< exploration: Gaussian σ (continuous) or ε (discrete)
  double expl_decay = 0;              ///< half-life of expl_amount in environment steps; 0 = none
  double expl_min = 0;                ///< floor of the decayed expl_amount
  int clip_rewards = 0;               ///< 1: rewards through tanh (dreamer.py's clip_rewards=tanh)
  int64_t replay_capacity = 2000000;  ///< transitions kept (capped at what the budget fills)
  // TIA's second stream and its adversarial reward head (kyonofx/tia train_configs/tia.yaml).
  int disen_cnn_depth = 26;
  int disen_deter = 200;
  int disen_stoch = 30;
  double disen_kl_scale = 1;
  double disen_neg_rew_scale = 20000;  ///< weight of the distractor's reward likelihood it lowers
  double disen_rec_scale = 1.5;        ///< weight of the distractor-only reconstruction
  int num_reward_opt_iters = 20;       ///< adversarial head updates per training update
  double disen_reward_lr = 6e-4;
  double reward_scale = 1;  ///< weight of the task reward likelihood
  /// Convolutions and transposed convolutions in fp32 or under bf16 autocast (agents/precision.h).
  Precision precision = Precision::kFp32;
};

/// One flavour: its registry metadata and its defaults, the one place a flavour is described.
struct FlavourInfo {
  DreamerFlavour flavour;
  const char* family;       ///< the paper's method family
  const char* version;      ///< bumped whenever the flavour's behaviour changes
  const char* description;  ///< one line for `list agents`
  Hyper (*defaults)();      ///< the flavour's hyperparameters
};

/// Every flavour, in the registry's order.
const std::vector<FlavourInfo>& Flavours();

/// The row of `flavour`.
const FlavourInfo& InfoOf(DreamerFlavour flavour);

/// Every setting of Hyper: key, field, range, doc.
const SettingsTable<Hyper>& Settings();

/// Reads the keys of `config` into `h` for `flavour`, named in the messages (unknown keys, wrong
/// types and values out of range, a batch length or horizon under 2 included, are
/// kInvalidArgument; `h` is unchanged then).
Status ApplyConfig(const nlohmann::json& config, Hyper* h,
                   DreamerFlavour flavour = DreamerFlavour::kDreamer);

/// Every hyperparameter as JSON (what a run used).
nlohmann::json ToJson(const Hyper& h);

/// The agent settings a budget preset uses ("quick": short sequences, small batches, a short
/// prefill and frequent small training rounds, so a 1 000-step run trains at all; others: none).
nlohmann::json PresetConfig(const std::string& preset);

/// The exploration amount after `env_steps` of training (dreamer.py _exploration: halved every
/// expl_decay steps when set, never below expl_min when set).
double ExplorationAmount(const Hyper& h, int64_t env_steps);

}  // namespace eh::agents::dreamer
