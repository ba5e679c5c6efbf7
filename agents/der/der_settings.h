// The DER family's hyperparameters (der, baseline-discrete): defaults, valid ranges and presets,
// in one table. Torch-free, so the registry checks a run's settings without loading the
// learners' module.
#pragma once

#include <cstdint>
#include <nlohmann/json.hpp>
#include <string>

#include "agents/settings_table.h"
#include "common/status.h"

namespace eh::agents::der {

/// Hyperparameters; defaults are DER's 100k-step values (sources in docs/agents.md).
struct Hyper {
  int conv1_filters = 32;  ///< DER encoder: 5×5 stride 5, then
  int conv2_filters = 64;  ///< 5×5 stride 5 (84 → 16 → 3), ReLU
  int state_hidden = 256;  ///< state mode: encoder MLP width instead of the conv stack
  int hidden = 256;        ///< width of the dueling value and advantage streams (noisy)
  int atoms = 51;          ///< C51 support size
  double v_min = -10;
  double v_max = 10;
  double noisy_std = 0.1;  ///< σ0 of the noisy layers
  double lr = 1e-4;
  double adam_eps = 1.5e-4;
  double max_grad_norm = 10;
  int n_step = 20;
  double discount = 0.99;
  int target_update_period = 2000;  ///< updates between hard target copies
  int transition_layers = 6;        ///< the Baseline's P, as in `baseline`
  int transition_hidden = 128;
  int reward_layers = 3;  ///< the Baseline's R, as in `baseline`
  int reward_hidden = 512;
  // Agent-level settings (not used by the learner itself).
  int batch_size = 32;
  int64_t init_steps = 1600;  ///< agent steps stored before learning starts (min replay size)
  int64_t replay_capacity = 100000;
  int updates_per_step = 1;
  double priority_exponent = 0.5;  ///< ω
  double priority_weight = 0.4;    ///< β at the first update, annealed linearly to 1 at the budget
  double reward_clip = 1;          ///< rewards clipped to [−c, c]; 0 = no clipping
};

/// Every setting of Hyper: key, field, range, doc.
const SettingsTable<Hyper>& Settings();

/// Reads the keys of `config` into `h` (unknown keys, wrong types and values out of range are
/// kInvalidArgument; `h` is unchanged then).
Status ApplyConfig(const nlohmann::json& config, Hyper* h);

/// Every hyperparameter as JSON (what a run used).
nlohmann::json ToJson(const Hyper& h);

/// The agent settings a budget preset uses ("quick": small batch, short warm-up and target
/// period so a 1 000-step run learns at all; others: none).
nlohmann::json PresetConfig(const std::string& preset);

}  // namespace eh::agents::der
