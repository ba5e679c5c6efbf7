#include "agents/sac/sac_settings.h"

namespace eh::agents::sac {

const SettingsTable<Hyper>& Settings() {
  constexpr double kInf = kUnbounded;
  static const SettingsTable<Hyper> kTable = {
      {"latent", &Hyper::latent, 1, kInf, false, false, "encoder output (latent) size"},
      {"hidden", &Hyper::hidden, 1, kInf, false, false, "actor and critic MLP width (2 layers)"},
      {"conv_filters", &Hyper::conv_filters, 1, kInf, false, false, "filters per conv layer"},
      {"conv_layers", &Hyper::conv_layers, 1, kInf, false, false,
       "3x3 conv layers, the first of stride 2"},
      {"state_hidden", &Hyper::state_hidden, 1, kInf, false, false,
       "state mode: encoder MLP width instead of the conv stack"},
      {"transition_layers", &Hyper::transition_layers, 1, kInf, false, false,
       "linear layers of the transition head P"},
      {"transition_hidden", &Hyper::transition_hidden, 1, kInf, false, false,
       "width of the transition head"},
      {"reward_layers", &Hyper::reward_layers, 1, kInf, false, false,
       "linear layers of the reward head R"},
      {"reward_hidden", &Hyper::reward_hidden, 1, kInf, false, false, "width of the reward head"},
      {"latent_tanh", &Hyper::latent_tanh, 0, 1, false, false,
       "pixels: 1 = tanh after the encoder's LayerNorm (SAC-AE), 0 = none (the paper's code)"},
      {"lr", &Hyper::lr, 0, kInf, true, false,
       "Adam learning rate of encoder, critic, actor and heads (cheetah-run: 2e-4)"},
      {"alpha_lr", &Hyper::alpha_lr, 0, kInf, true, false, "Adam learning rate of the temperature"},
      {"alpha_beta1", &Hyper::alpha_beta1, 0, 1, false, true, "Adam beta1 of the temperature"},
      {"init_temperature", &Hyper::init_temperature, 0, kInf, true, false,
       "initial entropy temperature alpha"},
      {"tau", &Hyper::tau, 0, 1, true, false, "critic target EMA rate"},
      {"encoder_tau", &Hyper::encoder_tau, 0, 1, true, false, "target-encoder EMA rate"},
      {"target_update_every", &Hyper::target_update_every, 1, kInf, false, false,
       "updates between target EMA steps"},
      {"actor_update_every", &Hyper::actor_update_every, 1, kInf, false, false,
       "updates between actor and temperature steps"},
      {"discount", &Hyper::discount, 0, 1, false, false, "discount gamma"},
      {"log_std_min", &Hyper::log_std_min, -kInf, kInf, false, false,
       "lower bound of the actor's log standard deviation"},
      {"log_std_max", &Hyper::log_std_max, -kInf, kInf, false, false,
       "upper bound of the actor's log standard deviation"},
      {"decoder_lr", &Hyper::decoder_lr, 0, kInf, true, false,
       "sac-ae: Adam learning rate of the pixel decoder; dbc: of the transition and reward models"},
      {"decoder_latent_lambda", &Hyper::decoder_latent_lambda, 0, kInf, false, false,
       "sac-ae: weight of the L2 penalty on the latent in the reconstruction loss"},
      {"decoder_weight_lambda", &Hyper::decoder_weight_lambda, 0, kInf, false, false,
       "sac-ae: Adam weight decay of the decoder; dbc: of the transition and reward models"},
      {"decoder_update_every", &Hyper::decoder_update_every, 1, kInf, false, false,
       "sac-ae: updates between reconstruction steps"},
      {"bisim_coef", &Hyper::bisim_coef, 0, kInf, false, false,
       "dbc: weight of the bisimulation loss in the encoder's step"},
      {"horizon", &Hyper::horizon, 1, 50, false, false,
       "latent rollout steps of the transition losses (agents with a transition head)"},
      {"spr_target_tau", &Hyper::spr_target_tau, 0, 1, true, false,
       "spr: step of the moving encoder and projection toward the online ones (1 = copy)"},
      {"spr_hidden", &Hyper::spr_hidden, 1, kInf, false, false,
       "spr: width of the projection and prediction heads"},
      {"energy_sigma", &Hyper::energy_sigma, 0, kInf, true, false,
       "baseline-contrastive: sigma of the energy 0.5/sigma^2 ||x - y||^2"},
      {"energy_hinge", &Hyper::energy_hinge, 0, kInf, false, false,
       "baseline-contrastive: hinge margin of the negative energy"},
      {"batch_size", &Hyper::batch_size, 1, kInf, false, false, "transitions per update"},
      {"init_steps", &Hyper::init_steps, 0, kInf, false, false,
       "uniform-random agent steps before learning starts"},
      {"replay_capacity", &Hyper::replay_capacity, 2, kInf, false, false,
       "replay size in transitions (capped at what the budget can fill)"},
      {"updates_per_step", &Hyper::updates_per_step, 0, kInf, false, false,
       "updates per agent step once learning has started"},
      {"precision", &Hyper::precision, 0, 0, false, false,
       "convolutions (encoders, decoders) and the encoders' projection to the latent in fp32 or "
       "under bf16 autocast; LayerNorms, heads, losses, targets, optimiser state and replay stay "
       "fp32"},
  };
  return kTable;
}

Status ApplyConfig(const nlohmann::json& config, Hyper* h) {
  Hyper out = *h;
  if (auto st = ApplySettings("sac", Settings(), config, &out); !st) return st;
  if (!(out.log_std_min < out.log_std_max)) {
    return Fail(ErrorCode::kInvalidArgument,
                fmt::format("sac: log_std_min ({}) must be below log_std_max ({})", out.log_std_min,
                            out.log_std_max));
  }
  *h = out;
  return {};
}

nlohmann::json ToJson(const Hyper& h) { return SettingsToJson(Settings(), h); }

Hyper DefaultsFor(const std::string& task) {
  Hyper h;
  // The paper's one per-task exception (appendix): cheetah-run learns at 2e-4.
  if (task == "dmc/cheetah-run") h.lr = 2e-4;
  return h;
}

Hyper CurlDefaultsFor(const std::string& task) {
  // curl train.py's --critic_tau 0.01 and --encoder_tau 0.05 are the defaults already.
  return DefaultsFor(task);
}

Hyper SacAeDefaultsFor(const std::string& task) {
  // pytorch_sac_ae train.py's --critic_tau 0.01 and --encoder_tau 0.05 are the defaults already.
  Hyper h = DefaultsFor(task);
  h.latent_tanh = 1;  // encoder.py PixelEncoder.forward: tanh of the LayerNorm's output
  return h;
}

Hyper DbcDefaultsFor(const std::string& task) {
  Hyper h = DefaultsFor(task);
  // deep_bisim4control train.py's argument defaults (lr 1e-3, betas 0.9, 4 x 32 convs, latent 50,
  // discount 0.99 and 1000 random steps equal the paper's code's).
  h.tau = 0.005;                // --critic_tau
  h.encoder_tau = 0.005;        // --encoder_tau
  h.hidden = 256;               // --hidden_dim
  h.batch_size = 512;           // --batch_size
  h.init_temperature = 0.01;    // --init_temperature
  h.alpha_lr = 1e-3;            // --alpha_lr
  h.alpha_beta1 = 0.9;          // --alpha_beta
  h.decoder_weight_lambda = 0;  // --decoder_weight_lambda
  h.bisim_coef = 0.5;           // --bisim_coef
  h.transition_hidden = 512;    // transition_model.py make_transition_model layer_width
  h.reward_hidden = 512;        // bisim_agent.py reward_decoder's hidden width
  return h;
}

Hyper DrqDefaultsFor(const std::string& task) {
  Hyper h = DefaultsFor(task);
  // config.yaml: lr 1e-3 for all (no per-task exception), batch_size 512 ("please use a batch
  // size of 512 to reproduce the results in the paper"), num_seed_steps 1000, critic_tau 0.01,
  // actor_update_frequency 2, critic_target_update_frequency 2, init_temperature 0.1, hidden
  // 1024 x 2, log_std_bounds [-10, 2], feature_dim 50, replay 100000; drq.py: four 3x3 convs of
  // 32 filters (the first stride 2), log_alpha_optimizer Adam(lr) with default betas.
  h.lr = 1e-3;
  h.batch_size = 512;
  h.tau = 0.01;
  h.encoder_tau = 0.01;  // critic_target holds the encoder: soft_update_params(critic, ..., tau)
  h.latent_tanh = 1;     // Encoder.output_logits = False: tanh after the LayerNorm
  h.alpha_lr = 1e-3;
  h.alpha_beta1 = 0.9;
  return h;
}

nlohmann::json PresetConfig(const std::string& preset) {
  if (preset == "quick") {
    // Sized so a whole quick C4 run fits 15 minutes on two cores (docs/agents.md).
    return {{"batch_size", 16}, {"init_steps", 200}};
  }
  return nlohmann::json::object();
}

}  // namespace eh::agents::sac
