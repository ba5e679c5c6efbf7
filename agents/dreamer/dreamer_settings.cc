#include "agents/dreamer/dreamer_settings.h"

#include <algorithm>
#include <cmath>

namespace eh::agents::dreamer {
namespace {

Hyper DreamerDefaults() { return Hyper{}; }

// tia.yaml gives both streams deter 200, stoch 30 and conv depth 26 (its dreamer.yaml widens a
// lone Dreamer to 283 / 42 / 45 instead); every other setting is Dreamer's.
Hyper TiaDefaults() {
  Hyper h;
  h.cnn_depth = 26;
  return h;
}

}  // namespace

const std::vector<FlavourInfo>& Flavours() {
  static const std::vector<FlavourInfo> kRows = {
      {DreamerFlavour::kDreamer, "Reconstruction", "1",
       "Dreamer: RSSM world model (GRU 200, Gaussian 30, image and reward decoders) with actor "
       "and value learned on 15-step imagined lambda-returns (danijar/dreamer's settings); pixels",
       DreamerDefaults},
      {DreamerFlavour::kTia, "Reconstruction", "1",
       "TIA: Dreamer with a task and a distractor world model, a masked joint decoder and an "
       "adversarial reward head that keeps reward out of the distractor (kyonofx/tia's "
       "settings); pixels",
       TiaDefaults},
  };
  return kRows;
}

const FlavourInfo& InfoOf(DreamerFlavour flavour) {
  for (const auto& row : Flavours()) {
    if (row.flavour == flavour) return row;
  }
  return Flavours().front();  // unreachable: DreamerFlavourTable.EveryFlavourHasOneRow
}

const SettingsTable<Hyper>& Settings() {
  constexpr double kInf = kUnbounded;
  static const SettingsTable<Hyper> kTable = {
      {"cnn_depth", &Hyper::cnn_depth, 1, kInf, false, false,
       "channels of the first of four 4x4 stride-2 convs (then 2x, 4x, 8x); the decoder mirrors"},
      {"deter", &Hyper::deter, 1, kInf, false, false, "size of the GRU's deterministic state"},
      {"stoch", &Hyper::stoch, 1, kInf, false, false, "size of the Gaussian stochastic state"},
      {"hidden", &Hyper::hidden, 1, kInf, false, false, "width of the RSSM's dense layers"},
      {"units", &Hyper::units, 1, kInf, false, false,
       "width of the reward, value, actor and continuation heads"},
      {"reward_layers", &Hyper::reward_layers, 1, kInf, false, false,
       "hidden layers of the reward head"},
      {"value_layers", &Hyper::value_layers, 1, kInf, false, false,
       "hidden layers of the value head"},
      {"actor_layers", &Hyper::actor_layers, 1, kInf, false, false, "hidden layers of the actor"},
      {"pcont", &Hyper::pcont, 0, 1, false, false,
       "1: learn the continuation probability and discount imagined returns by it"},
      {"pcont_layers", &Hyper::pcont_layers, 1, kInf, false, false,
       "hidden layers of the continuation head"},
      {"pcont_scale", &Hyper::pcont_scale, 0, kInf, false, false,
       "weight of the continuation log-likelihood"},
      {"free_nats", &Hyper::free_nats, 0, kInf, false, false,
       "floor of the KL's batch-and-time mean (no gradient below it)"},
      {"kl_scale", &Hyper::kl_scale, 0, kInf, false, false, "weight of the KL term"},
      {"model_lr", &Hyper::model_lr, 0, kInf, true, false, "Adam rate of the world model"},
      {"value_lr", &Hyper::value_lr, 0, kInf, true, false, "Adam rate of the value head"},
      {"actor_lr", &Hyper::actor_lr, 0, kInf, true, false, "Adam rate of the actor"},
      {"adam_eps", &Hyper::adam_eps, 0, kInf, true, false, "Adam epsilon of every optimiser"},
      {"grad_clip", &Hyper::grad_clip, 0, kInf, false, false,
       "global gradient-norm clip of each optimiser; 0 = none"},
      {"batch_size", &Hyper::batch_size, 1, kInf, false, false, "sequences per update"},
      {"batch_length", &Hyper::batch_length, 2, kInf, false, false, "steps per sequence"},
      {"train_every", &Hyper::train_every, 1, kInf, false, false,
       "environment steps between training rounds"},
      {"train_steps", &Hyper::train_steps, 0, kInf, false, false, "updates per training round"},
      {"pretrain", &Hyper::pretrain, 0, kInf, false, false, "updates of the first round"},
      {"prefill", &Hyper::prefill, 0, kInf, false, false,
       "environment steps of uniform-random actions before learning"},
      {"horizon", &Hyper::horizon, 2, kInf, false, false,
       "imagined steps from every posterior state"},
      {"discount", &Hyper::discount, 0, 1, false, false, "discount gamma of imagined returns"},
      {"lambda", &Hyper::lambda, 0, 1, false, false, "lambda of the lambda-returns"},
      {"action_init_std", &Hyper::action_init_std, 0, kInf, true, false,
       "the actor's standard deviation at zero input"},
      {"action_mean_scale", &Hyper::action_mean_scale, 0, kInf, true, false,
       "the actor's mean is scale * tanh(mean / scale)"},
      {"expl_amount", &Hyper::expl_amount, 0, kInf, false, false,
       "exploration: Gaussian sigma added to actions (continuous) or epsilon (discrete)"},
      {"expl_decay", &Hyper::expl_decay, 0, kInf, false, false,
       "half-life of expl_amount in environment steps; 0 = constant"},
      {"expl_min", &Hyper::expl_min, 0, kInf, false, false, "floor of the decayed expl_amount"},
      {"clip_rewards", &Hyper::clip_rewards, 0, 1, false, false,
       "1: the world model learns tanh(reward) (dreamer.py's clip_rewards=tanh)"},
      {"replay_capacity", &Hyper::replay_capacity, 2, kInf, false, false,
       "transitions kept (capped at what the budget can fill)"},
      {"disen_cnn_depth", &Hyper::disen_cnn_depth, 1, kInf, false, false,
       "tia: conv depth of the distractor stream"},
      {"disen_deter", &Hyper::disen_deter, 1, kInf, false, false,
       "tia: deterministic state of the distractor RSSM"},
      {"disen_stoch", &Hyper::disen_stoch, 1, kInf, false, false,
       "tia: stochastic state of the distractor RSSM"},
      {"disen_kl_scale", &Hyper::disen_kl_scale, 0, kInf, false, false,
       "tia: weight of the distractor KL"},
      {"disen_neg_rew_scale", &Hyper::disen_neg_rew_scale, 0, kInf, false, false,
       "tia: weight of the reward likelihood the distractor features are trained to lower"},
      {"disen_rec_scale", &Hyper::disen_rec_scale, 0, kInf, false, false,
       "tia: weight of the distractor-only reconstruction"},
      {"num_reward_opt_iters", &Hyper::num_reward_opt_iters, 0, kInf, false, false,
       "tia: adversarial reward head updates per training update"},
      {"disen_reward_lr", &Hyper::disen_reward_lr, 0, kInf, true, false,
       "tia: Adam rate of the adversarial reward head"},
      {"reward_scale", &Hyper::reward_scale, 0, kInf, false, false,
       "tia: weight of the task reward log-likelihood"},
      {"precision", &Hyper::precision, 0, 0, false, false,
       "convolutions and transposed convolutions in fp32 or under bf16 autocast; the RSSM, "
       "heads, losses, optimiser state and replay stay fp32"},
  };
  return kTable;
}

Status ApplyConfig(const nlohmann::json& config, Hyper* h, DreamerFlavour flavour) {
  const std::string name(kDreamerFlavourNames.ToString(flavour));
  return ApplySettings(name.c_str(), Settings(), config, h);
}

nlohmann::json ToJson(const Hyper& h) { return SettingsToJson(Settings(), h); }

nlohmann::json PresetConfig(const std::string& preset) {
  if (preset == "quick") {
    // A 1 000-step run: a short prefill, then rounds of a few updates on small batches of short
    // sequences, so the whole pipeline (world model, imagination, actor, value) runs.
    return {
        {"batch_size", 4}, {"batch_length", 10}, {"train_every", 200}, {"train_steps", 2},
        {"pretrain", 2},   {"prefill", 300},     {"horizon", 5},       {"num_reward_opt_iters", 2}};
  }
  return nlohmann::json::object();
}

double ExplorationAmount(const Hyper& h, int64_t env_steps) {
  double amount = h.expl_amount;
  if (h.expl_decay > 0) amount *= std::pow(0.5, static_cast<double>(env_steps) / h.expl_decay);
  if (h.expl_min > 0) amount = std::max(h.expl_min, amount);
  return amount;
}

}  // namespace eh::agents::dreamer
