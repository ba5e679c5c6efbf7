#include "agents/der/der_settings.h"

#include <algorithm>

#include "agents/der/der_flavours.h"

namespace eh::agents::der {

const SettingsTable<Hyper>& Settings() {
  constexpr double kInf = kUnbounded;
  static const SettingsTable<Hyper> kTable = {
      {"conv1_filters", &Hyper::conv1_filters, 1, kInf, false, false,
       "filters of the first 5x5 stride-5 conv"},
      {"conv2_filters", &Hyper::conv2_filters, 1, kInf, false, false,
       "filters of the second 5x5 stride-5 conv"},
      {"nature_encoder", &Hyper::nature_encoder, 0, 1, false, false,
       "1: the Nature DQN conv stack of Dopamine's Atari networks instead of DER's"},
      {"state_hidden", &Hyper::state_hidden, 1, kInf, false, false,
       "state mode: encoder MLP width instead of the conv stack"},
      {"hidden", &Hyper::hidden, 1, kInf, false, false,
       "width of the hidden layer of each stream (value, advantage; or Q without dueling)"},
      {"noisy", &Hyper::noisy, 0, 1, false, false,
       "1: noisy linear layers explore; 0: plain layers and epsilon-greedy"},
      {"dueling", &Hyper::dueling, 0, 1, false, false, "1: value and advantage streams"},
      {"double_q", &Hyper::double_q, 0, 1, false, false,
       "1: the online network picks the next action of the target"},
      {"distributional", &Hyper::distributional, 0, 1, false, false,
       "1: C51 over atoms; 0: one Q per action with a Huber loss (DQN)"},
      {"atoms", &Hyper::atoms, 2, kInf, false, false, "C51 support size"},
      {"v_min", &Hyper::v_min, -kInf, kInf, false, false, "lowest C51 support value"},
      {"v_max", &Hyper::v_max, -kInf, kInf, false, false, "highest C51 support value"},
      {"noisy_std", &Hyper::noisy_std, 0, kInf, false, false, "sigma0 of the noisy layers"},
      {"lr", &Hyper::lr, 0, kInf, true, false, "Adam learning rate"},
      {"adam_eps", &Hyper::adam_eps, 0, kInf, true, false, "Adam epsilon"},
      {"max_grad_norm", &Hyper::max_grad_norm, 0, kInf, false, false,
       "gradient-norm clip; 0 = none"},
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
      {"curl_latent", &Hyper::curl_latent, 1, kInf, false, false,
       "curl-discrete: width of the contrastive embedding"},
      {"contrastive_weight", &Hyper::contrastive_weight, 0, kInf, false, false,
       "curl-discrete: weight of the InfoNCE loss beside the RL loss"},
      {"encoder_tau", &Hyper::encoder_tau, 0, 1, false, false,
       "curl-discrete: EMA rate of the momentum key network"},
      {"jumps", &Hyper::jumps, 1, kInf, false, false,
       "spr-discrete: latent steps K the transition model predicts"},
      {"spr_weight", &Hyper::spr_weight, 0, kInf, false, false,
       "spr-discrete: weight of the SPR loss beside the RL loss"},
      {"spr_hidden", &Hyper::spr_hidden, 1, kInf, false, false,
       "spr-discrete: width of the projection (the Q head's first layer) and the predictor"},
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
      {"priority_anneal", &Hyper::priority_anneal, 0, 1, false, false,
       "1: beta rises to 1 over the budget; 0: it stays priority_weight"},
      {"reward_clip", &Hyper::reward_clip, 0, kInf, false, false,
       "rewards clipped to [-c, c]; 0 = no clipping"},
      {"noisy_epsilon", &Hyper::noisy_epsilon, 0, 1, false, false,
       "1: epsilon-greedy on top of noisy layers (as Dopamine's SPR agent)"},
      {"epsilon_train", &Hyper::epsilon_train, 0, 1, false, false,
       "epsilon-greedy rate after the decay (networks without noisy layers)"},
      {"epsilon_eval", &Hyper::epsilon_eval, 0, 1, false, false,
       "epsilon-greedy rate of evaluation episodes (networks without noisy layers)"},
      {"epsilon_decay_steps", &Hyper::epsilon_decay_steps, 1, kInf, false, false,
       "agent steps after init_steps over which epsilon falls from 1 to epsilon_train"},
      {"precision", &Hyper::precision, 0, 0, false, false,
       "convolutions in fp32 or under bf16 autocast; heads, losses, targets, "
       "optimiser state and replay stay fp32"},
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

double Epsilon(const Hyper& h, int64_t steps, bool eval) {
  if (h.noisy && !h.noisy_epsilon) return 0;
  if (eval) return h.epsilon_eval;
  // Dopamine's linearly_decaying_epsilon (jax/agents/dqn/dqn_agent.py): the bonus above ε
  // falls from 1 − ε at init_steps to 0 epsilon_decay_steps later.
  const double left = static_cast<double>(h.epsilon_decay_steps + h.init_steps - steps);
  const double bonus =
      std::clamp((1.0 - h.epsilon_train) * left / static_cast<double>(h.epsilon_decay_steps), 0.0,
                 1.0 - h.epsilon_train);
  return h.epsilon_train + bonus;
}

nlohmann::json PresetConfig(DerFlavour flavour, const std::string& preset) {
  if (preset == "quick") {
    // The quick preset's 1 000 steps are shorter than DER's 1 600-step warm-up: learn from step
    // 200 on batches of 16 and copy the target every 100 updates, so the pipeline is exercised.
    nlohmann::json c = {{"batch_size", 16}, {"init_steps", 200}, {"target_update_period", 100}};
    const Hyper h = HyperFor(flavour);
    // OTR's eight updates per step would make the quick run eight times dearer, and its ε would
    // not have left 1 by the end.
    if (h.updates_per_step != 1) c["updates_per_step"] = 1;
    if (!h.noisy || h.noisy_epsilon) c["epsilon_decay_steps"] = 500;
    // The flavours whose target follows every agent step keep doing so.
    if (h.target_update_period <= h.updates_per_step) c.erase("target_update_period");
    return c;
  }
  return nlohmann::json::object();
}

}  // namespace eh::agents::der
