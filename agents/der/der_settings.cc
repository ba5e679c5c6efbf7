#include "agents/der/der_settings.h"

namespace eh::agents::der {

const SettingsTable<Hyper>& Settings() {
  constexpr double kInf = kUnbounded;
  static const SettingsTable<Hyper> kTable = {
      {"conv1_filters", &Hyper::conv1_filters, 1, kInf, false, false,
       "filters of the first 5x5 stride-5 conv"},
      {"conv2_filters", &Hyper::conv2_filters, 1, kInf, false, false,
       "filters of the second 5x5 stride-5 conv"},
      {"state_hidden", &Hyper::state_hidden, 1, kInf, false, false,
       "state mode: encoder MLP width instead of the conv stack"},
      {"hidden", &Hyper::hidden, 1, kInf, false, false,
       "width of the noisy dueling value and advantage streams"},
      {"atoms", &Hyper::atoms, 2, kInf, false, false, "C51 support size"},
      {"v_min", &Hyper::v_min, -kInf, kInf, false, false, "lowest C51 support value"},
      {"v_max", &Hyper::v_max, -kInf, kInf, false, false, "highest C51 support value"},
      {"noisy_std", &Hyper::noisy_std, 0, kInf, false, false, "sigma0 of the noisy layers"},
      {"lr", &Hyper::lr, 0, kInf, true, false, "Adam learning rate"},
      {"adam_eps", &Hyper::adam_eps, 0, kInf, true, false, "Adam epsilon"},
      {"max_grad_norm", &Hyper::max_grad_norm, 0, kInf, true, false, "gradient-norm clip"},
      {"n_step", &Hyper::n_step, 1, kInf, false, false, "n of the n-step returns"},
      {"discount", &Hyper::discount, 0, 1, false, false, "discount gamma"},
      {"target_update_period", &Hyper::target_update_period, 1, kInf, false, false,
       "updates between hard target copies"},
      {"transition_layers", &Hyper::transition_layers, 1, kInf, false, false,
       "linear layers of the Baseline's transition head P"},
      {"transition_hidden", &Hyper::transition_hidden, 1, kInf, false, false,
       "width of the transition head"},
      {"reward_layers", &Hyper::reward_layers, 1, kInf, false, false,
       "linear layers of the Baseline's reward head R"},
      {"reward_hidden", &Hyper::reward_hidden, 1, kInf, false, false, "width of the reward head"},
      {"batch_size", &Hyper::batch_size, 1, kInf, false, false, "transitions per update"},
      {"init_steps", &Hyper::init_steps, 0, kInf, false, false,
       "agent steps stored before learning starts (min replay size)"},
      {"replay_capacity", &Hyper::replay_capacity, 2, kInf, false, false,
       "replay size in transitions (capped at what the budget can fill)"},
      {"updates_per_step", &Hyper::updates_per_step, 0, kInf, false, false,
       "updates per agent step once learning has started"},
      {"priority_exponent", &Hyper::priority_exponent, 0, kInf, false, false,
       "prioritised replay exponent omega"},
      {"priority_weight", &Hyper::priority_weight, 0, 1, false, false,
       "importance-weight exponent beta at the first update, annealed to 1 at the budget"},
      {"reward_clip", &Hyper::reward_clip, 0, kInf, false, false,
       "rewards clipped to [-c, c]; 0 = no clipping"},
  };
  return kTable;
}

Status ApplyConfig(const nlohmann::json& config, Hyper* h) {
  Hyper out = *h;
  if (auto st = ApplySettings("der", Settings(), config, &out); !st) return st;
  if (!(out.v_min < out.v_max)) {
    return Fail(ErrorCode::kInvalidArgument,
                fmt::format("der: v_min ({}) must be below v_max ({})", out.v_min, out.v_max));
  }
  *h = out;
  return {};
}

nlohmann::json ToJson(const Hyper& h) { return SettingsToJson(Settings(), h); }

nlohmann::json PresetConfig(const std::string& preset) {
  if (preset == "quick") {
    // The quick preset's 1 000 steps are shorter than DER's 1 600-step warm-up: learn from step
    // 200 on batches of 16 and copy the target every 100 updates, so the pipeline is exercised.
    return {{"batch_size", 16}, {"init_steps", 200}, {"target_update_period", 100}};
  }
  return nlohmann::json::object();
}

}  // namespace eh::agents::der
