#include "agents/learners/sac/sac_learner.h"

#include <ATen/CPUGeneratorImpl.h>
#include <fmt/format.h>

#include <array>
#include <cmath>

#include "agents/learners/common/autocast.h"
#include "agents/learners/sac/sac_init.h"

namespace eh::agents::sac {

namespace nn = torch::nn;

namespace {

// The module a holder holds, or null for an empty holder (a network the variant lacks).
template <class Holder>
nn::Module* ModuleOf(Holder& holder) {
  return holder ? holder.get() : nullptr;
}

// The parameters of `modules`, in order, for one optimiser.
std::vector<torch::Tensor> ParamsOf(std::initializer_list<nn::Module*> modules) {
  std::vector<torch::Tensor> out;
  for (const auto* m : modules) {
    if (m == nullptr) continue;
    for (auto& p : m->parameters()) out.push_back(p);
  }
  return out;
}

// Adam with the references' default β = (0.9, 0.999), as every optimiser here but α's uses.
std::unique_ptr<torch::optim::Adam> MakeAdam(std::vector<torch::Tensor> params, double lr,
                                             double weight_decay = 0) {
  return std::make_unique<torch::optim::Adam>(
      std::move(params),
      torch::optim::AdamOptions(lr).betas({0.9, 0.999}).weight_decay(weight_decay));
}

}  // namespace

Learner::Learner(const Shapes& shapes, const Variant& variant, const Hyper& h, torch::Device device,
                 uint64_t seed)
    : shapes_(shapes),
      variant_(variant),
      h_(h),
      device_(device),
      gen_(at::make_generator<at::CPUGeneratorImpl>(seed ^ 0x9e3779b97f4a7c15ULL)) {
  // The weights are a function of the seed: every network draws its initialisation from torch's
  // global generator, in the order below.
  torch::manual_seed(seed);
  BuildSacNetworks();
  BuildFamilyNetworks();
  PlaceAndCopyTargets();
  BuildOptimisers();
}

void Learner::BuildSacNetworks() {
  const int a = shapes_.action_dim;
  encoder = Encoder(shapes_, h_, variant_.latent_tanh);
  target_encoder = Encoder(shapes_, h_, variant_.latent_tanh);
  actor = Mlp(h_.latent, h_.hidden, 2 * a, 3);
  q1 = Mlp(h_.latent + a, h_.hidden, 1, 3);
  q2 = Mlp(h_.latent + a, h_.hidden, 1, 3);
  q1_target = Mlp(h_.latent + a, h_.hidden, 1, 3);
  q2_target = Mlp(h_.latent + a, h_.hidden, 1, 3);
  for (auto* m : {&actor, &q1, &q2}) (*m)->apply(InitLinear);
  encoder->fc->apply(InitLinear);
  if (variant_.conv_init == ConvInit::kDeltaOrthogonal) {
    encoder->trunk->apply(InitConvDeltaOrthogonal);
  } else if (variant_.conv_init == ConvInit::kOrthogonal) {
    encoder->trunk->apply(InitConvOrthogonal);
  }
  if (variant_.actor_head) {
    actor_head =
        LatentHead(encoder->feature_size(), h_.latent, variant_.latent_tanh, encoder->precision);
    actor_head->fc->apply(InitLinear);
  }
}

void Learner::BuildFamilyNetworks() {
  const int a = shapes_.action_dim;
  if (variant_.contrastive) {
    // curl_sac.py CURL.__init__: W = torch.rand(z_dim, z_dim), uniform on [0, 1).
    W = torch::rand({h_.latent, h_.latent}, torch::TensorOptions().dtype(torch::kFloat));
  }
  if (variant_.reconstruction) {
    decoder = Decoder(shapes_, h_, encoder->side_h, encoder->side_w);
    decoder->fc->apply(InitLinear);
    decoder->deconvs->apply(InitConvDeltaOrthogonal);
  }
  if (variant_.next_frame_reconstruction) {
    // libtorch's default initialisation: the reference applies no weight_init to this decoder.
    next_frame_decoder = NextFrameDecoder(shapes_, h_.latent, h_.precision);
  }
  if (variant_.bisimulation) {
    // bisim_agent.py BisimAgent.__init__: the probabilistic transition model and the reward
    // decoder linear → LayerNorm → ReLU → linear, both with PyTorch's default initialisation
    // (the reference applies no weight_init to them).
    dbc_transition = GaussianTransition(h_.latent, a, h_.transition_hidden);
    reward_decoder = nn::Sequential(nn::Linear(h_.latent, h_.reward_hidden),
                                    nn::LayerNorm(nn::LayerNormOptions({h_.reward_hidden})),
                                    nn::ReLU(), nn::Linear(h_.reward_hidden, 1));
  }
  if (variant_.transition) {
    transition = Mlp(h_.latent + a, h_.transition_hidden, h_.latent, h_.transition_layers);
  }
  if (variant_.spr) {
    // agent_sac_SPR.py PixelSacAgent.__init__: g = linear → LayerNorm → ReLU → linear →
    // LayerNorm and q = linear → LayerNorm → ReLU → linear, width 128, PyTorch's default
    // initialisation (no weight_init on them); the moving encoder and projection start as copies.
    const auto head = [&](bool norm_out) {
      nn::Sequential s(nn::Linear(h_.latent, h_.spr_hidden),
                       nn::LayerNorm(nn::LayerNormOptions({h_.spr_hidden})), nn::ReLU(),
                       nn::Linear(h_.spr_hidden, h_.latent));
      if (norm_out) s->push_back(nn::LayerNorm(nn::LayerNormOptions({h_.latent})));
      return s;
    };
    projection = head(true);
    prediction = head(false);
    target_projection = head(true);
    spr_target_encoder = Encoder(shapes_, h_, variant_.latent_tanh);
  }
  switch (variant_.reward) {
    case RewardHead::kNone:
      break;
    case RewardHead::kAfterTransition:
      reward = Mlp(h_.latent, h_.reward_hidden, 1, h_.reward_layers);
      break;
    case RewardHead::kLinearAfterTransition:
      reward = Mlp(h_.latent, h_.reward_hidden, 1, 1);
      break;
    case RewardHead::kStateAction:
      reward = Mlp(h_.latent + a, h_.reward_hidden, 1, h_.reward_layers);
      break;
    case RewardHead::kStateActionNext:
      reward = Mlp(2 * h_.latent + a, h_.reward_hidden, 1, h_.reward_layers);
      break;
  }
}

void Learner::PlaceAndCopyTargets() {
  for (nn::Module* m : std::initializer_list<nn::Module*>{
           ModuleOf(encoder), ModuleOf(target_encoder), ModuleOf(actor), ModuleOf(q1), ModuleOf(q2),
           ModuleOf(q1_target), ModuleOf(q2_target), ModuleOf(transition), ModuleOf(reward),
           ModuleOf(actor_head), ModuleOf(decoder), ModuleOf(next_frame_decoder),
           ModuleOf(dbc_transition), ModuleOf(reward_decoder), ModuleOf(projection),
           ModuleOf(prediction), ModuleOf(target_projection), ModuleOf(spr_target_encoder)}) {
    if (m != nullptr) m->to(device_);
  }
  if (variant_.spr) {
    Blend(*spr_target_encoder, *encoder, 1.0);
    Blend(*target_projection, *projection, 1.0);
    for (auto& p : ParamsOf({ModuleOf(spr_target_encoder), ModuleOf(target_projection)})) {
      p.set_requires_grad(false);
    }
  }
  if (W.defined()) W = W.to(device_).set_requires_grad(true);
  Blend(*target_encoder, *encoder, 1.0);
  Blend(*q1_target, *q1, 1.0);
  Blend(*q2_target, *q2, 1.0);
  for (auto& p : ParamsOf({ModuleOf(target_encoder), ModuleOf(q1_target), ModuleOf(q2_target)})) {
    p.set_requires_grad(false);
  }
  log_alpha_ = torch::full({1}, std::log(h_.init_temperature),
                           torch::TensorOptions().dtype(torch::kFloat).device(device_))
                   .set_requires_grad(true);
  target_entropy_ = -static_cast<double>(shapes_.action_dim);
}

void Learner::BuildOptimisers() {
  // The critic's optimiser holds the encoder and the Q heads; the actor's the actor MLP (and its
  // own head over the convs).
  critic_opt_ = MakeAdam(ParamsOf({ModuleOf(encoder), ModuleOf(q1), ModuleOf(q2)}), h_.lr);
  actor_opt_ = MakeAdam(ParamsOf({ModuleOf(actor), ModuleOf(actor_head)}), h_.lr);
  alpha_opt_ = std::make_unique<torch::optim::Adam>(
      std::vector<torch::Tensor>{log_alpha_},
      torch::optim::AdamOptions(h_.alpha_lr).betas({h_.alpha_beta1, 0.999}));
  // The Baseline's heads take their own step after the critic's, as the paper's code does
  // (agents/agent_sac_base.py:112-121, :179-185): one Adam over the encoder, one over the heads,
  // both at the learning rate, default betas, no weight decay. The reference's
  // obs_decoder_optimizer has the heads' learning rate and weight decay, and Adam is
  // elementwise, so one Adam over heads and next-frame decoder takes the same steps as two.
  // SPR's decoder_optimizer holds g, q and the transition model; the contrastive's and the
  // value-aware's hold the transition model (and the reward head); all at decoder_lr = 1e-3 with
  // no weight decay in the paper's code (agent_sac_SPR.py, agent_sac_contrastive.py,
  // agent_sac_value.py __init__), equal to the heads' settings here.
  if (transition || reward) {
    aux_encoder_opt_ = MakeAdam(encoder->parameters(), h_.lr);
    heads_opt_ =
        MakeAdam(ParamsOf({ModuleOf(transition), ModuleOf(reward), ModuleOf(next_frame_decoder),
                           ModuleOf(projection), ModuleOf(prediction)}),
                 h_.lr);
  }
  // CURL's contrastive step (curl_sac.py CurlSacAgent.__init__): encoder_optimizer over the
  // encoder and cpc_optimizer over the CURL module (W and the encoder; its key encoder never
  // gets a gradient), both Adam at the encoder learning rate with default betas.
  if (variant_.contrastive) {
    curl_encoder_opt_ = MakeAdam(encoder->parameters(), h_.lr);
    std::vector<torch::Tensor> cpc_params = {W};
    for (auto& p : encoder->parameters()) cpc_params.push_back(p);
    cpc_opt_ = MakeAdam(std::move(cpc_params), h_.lr);
  }
  // SAC-AE's reconstruction step (sac_ae.py SacAeAgent.__init__): encoder_optimizer over the
  // critic's encoder at the encoder learning rate, decoder_optimizer over the decoder with
  // weight_decay = decoder_weight_lambda; both default betas.
  if (decoder) {
    ae_encoder_opt_ = MakeAdam(encoder->parameters(), h_.lr);
    decoder_opt_ = MakeAdam(decoder->parameters(), h_.decoder_lr, h_.decoder_weight_lambda);
  }
  // DBC's step (bisim_agent.py BisimAgent.__init__): encoder_optimizer over the critic's encoder
  // at the encoder learning rate, decoder_optimizer over the reward decoder and the transition
  // model at decoder_lr with weight_decay = decoder_weight_lambda; both default betas.
  if (variant_.bisimulation) {
    dbc_encoder_opt_ = MakeAdam(encoder->parameters(), h_.lr);
    dbc_model_opt_ = MakeAdam(ParamsOf({ModuleOf(reward_decoder), ModuleOf(dbc_transition)}),
                              h_.decoder_lr, h_.decoder_weight_lambda);
  }
}

TorchParts Learner::Parts() {
  TorchParts p;
  p.modules = {{"encoder", ModuleOf(encoder)},
               {"target_encoder", ModuleOf(target_encoder)},
               {"actor", ModuleOf(actor)},
               {"q1", ModuleOf(q1)},
               {"q2", ModuleOf(q2)},
               {"q1_target", ModuleOf(q1_target)},
               {"q2_target", ModuleOf(q2_target)},
               {"transition", ModuleOf(transition)},
               {"reward", ModuleOf(reward)},
               {"actor_head", ModuleOf(actor_head)},
               {"decoder", ModuleOf(decoder)},
               {"next_frame_decoder", ModuleOf(next_frame_decoder)},
               {"dbc_transition", ModuleOf(dbc_transition)},
               {"reward_decoder", ModuleOf(reward_decoder)},
               {"projection", ModuleOf(projection)},
               {"prediction", ModuleOf(prediction)},
               {"target_projection", ModuleOf(target_projection)},
               {"spr_target_encoder", ModuleOf(spr_target_encoder)}};
  p.optimisers = {{"critic", critic_opt_.get()},
                  {"actor", actor_opt_.get()},
                  {"alpha", alpha_opt_.get()},
                  {"aux_encoder", aux_encoder_opt_.get()},
                  {"heads", heads_opt_.get()},
                  {"curl_encoder", curl_encoder_opt_.get()},
                  {"cpc", cpc_opt_.get()},
                  {"ae_encoder", ae_encoder_opt_.get()},
                  {"decoder", decoder_opt_.get()},
                  {"dbc_encoder", dbc_encoder_opt_.get()},
                  {"dbc_model", dbc_model_opt_.get()}};
  p.tensors = {{"log_alpha", &log_alpha_}, {"W", &W}};
  p.generators = {{"learner", &gen_}};
  p.counters = {{"steps", &steps_}};
  return p;
}

std::string Learner::SaveState() { return SaveTorchParts(Parts()); }

void Learner::LoadState(const std::string& bytes) { LoadTorchParts(bytes, Parts()); }

std::pair<torch::Tensor, torch::Tensor> Learner::MeanLogStd(const torch::Tensor& latent) {
  auto out = actor->forward(latent).chunk(2, -1);
  // Squash log σ into [min, max] smoothly, as SAC-AE does.
  auto log_std = torch::tanh(out[1]);
  log_std = h_.log_std_min + 0.5 * (h_.log_std_max - h_.log_std_min) * (log_std + 1);
  return {out[0], log_std};
}

std::pair<torch::Tensor, torch::Tensor> Learner::Sample(const torch::Tensor& latent) {
  auto [mu, log_std] = MeanLogStd(latent);
  torch::Tensor eps;
  if (device_.is_cpu()) {
    eps = torch::randn(mu.sizes(), gen_, mu.options());
  } else {
    eps = torch::randn(mu.sizes(), gen_, mu.options().device(torch::kCPU)).to(device_);
  }
  auto pre = mu + eps * log_std.exp();
  // Gaussian log-density of `pre`, then the change of variables through tanh:
  // log(1 - tanh(x)^2) = 2 (log 2 - x - softplus(-2x)), the numerically stable form.
  auto log_prob = (-0.5 * eps.pow(2) - log_std).sum(-1, true) -
                  0.5 * std::log(2 * M_PI) * static_cast<double>(shapes_.action_dim);
  log_prob =
      log_prob -
      (2.0 * (std::log(2.0) - pre - torch::nn::functional::softplus(-2.0 * pre))).sum(-1, true);
  return {torch::tanh(pre), log_prob};
}

torch::Tensor Learner::ActorLatent(const torch::Tensor& obs) {
  if (actor_head) return actor_head->forward(encoder->features(obs).detach());
  return encoder->forward(obs).detach();
}

torch::Tensor Learner::Act(const torch::Tensor& obs, bool deterministic) {
  torch::NoGradGuard no_grad;
  auto latent = ActorLatent(obs.to(device_));
  torch::Tensor a;
  if (deterministic) {
    a = torch::tanh(MeanLogStd(latent).first);
  } else {
    a = Sample(latent).first;
  }
  return a.to(torch::kCPU).contiguous();
}

torch::Tensor Learner::SoftTarget(const torch::Tensor& next_obs, const Batch& b) {
  torch::NoGradGuard no_grad;
  auto next_latent = ActorLatent(next_obs);
  auto [next_action, next_log_prob] = Sample(next_latent);
  auto next_target_latent = target_encoder->forward(next_obs);
  auto sa = torch::cat({next_target_latent, next_action}, -1);
  auto v =
      torch::min(q1_target->forward(sa), q2_target->forward(sa)) - log_alpha_.exp() * next_log_prob;
  return b.reward + b.discount * v;
}

torch::Tensor Learner::QLoss(const torch::Tensor& obs, const torch::Tensor& action,
                             const torch::Tensor& target) {
  auto sa = torch::cat({encoder->forward(obs), action}, -1);
  return torch::mse_loss(q1->forward(sa), target) + torch::mse_loss(q2->forward(sa), target);
}

torch::Tensor Learner::CriticLoss(const Batch& b, Losses* losses) {
  torch::Tensor target = SoftTarget(b.next_obs, b);
  // DrQ: the target is the mean over the K = 2 views of s', and the loss the sum over the M = 2
  // views of s (drq.py: (target_Q + target_Q_aug) / 2, critic_loss += the augmented terms).
  if (variant_.drq) target = (target + SoftTarget(b.next_obs_aug, b)) / 2;
  auto loss = QLoss(b.obs, b.action, target);
  if (variant_.drq) loss = loss + QLoss(b.obs_aug, b.action, target);
  losses->critic = loss.item<double>();
  return loss;
}

torch::Tensor Learner::ActorLoss(const torch::Tensor& obs, torch::Tensor* log_prob) {
  // Stop the actor's gradient at the latent (at the conv features, with an own head): only the
  // critic trains the encoder.
  auto latent = encoder->forward(obs).detach();
  auto [action, lp] = Sample(actor_head ? ActorLatent(obs) : latent);
  auto sa = torch::cat({latent, action}, -1);
  auto q = torch::min(q1->forward(sa), q2->forward(sa));
  *log_prob = lp;
  return (log_alpha_.exp().detach() * lp - q).mean();
}

void Learner::SoftUpdateTargets() {
  Blend(*q1_target, *q1, h_.tau);
  Blend(*q2_target, *q2, h_.tau);
  Blend(*target_encoder, *encoder, h_.encoder_tau);
}

Losses Learner::Update(const Batch& b) {
  Losses losses;
  auto critic_loss = CriticLoss(b, &losses);
  critic_opt_->zero_grad();
  critic_loss.backward();
  critic_opt_->step();

  // The contrastive and value-aware files step their heads after the actor and the targets;
  // the Baseline's and SPR's right after the critic (their update methods' orders).
  const bool heads_last = variant_.energy_contrastive || variant_.value_aware;
  if (heads_opt_ && !heads_last) HeadsStep(b, &losses);
  if (dbc_model_opt_) {
    // bisim_agent.py update: both losses on the encoder after the critic's step, one backward,
    // then the encoder's and the models' optimisers step. The reference encodes obs once per
    // loss with the same weights; one encoding here gives the same values and gradients.
    const auto z = encoder->forward(b.obs);
    auto model_loss = DbcModelLossOn(z, b, &losses);
    auto bisim_loss = BisimulationLossOn(z, b, Permutation(b.obs.size(0)), &losses);
    auto total = h_.bisim_coef * bisim_loss + model_loss;
    dbc_encoder_opt_->zero_grad();
    dbc_model_opt_->zero_grad();
    total.backward();
    dbc_encoder_opt_->step();
    dbc_model_opt_->step();
  }

  ++steps_;
  if (steps_ % h_.actor_update_every == 0) {
    torch::Tensor log_prob;
    auto actor_loss = ActorLoss(b.obs, &log_prob);
    actor_opt_->zero_grad();
    actor_loss.backward();
    actor_opt_->step();
    losses.actor = actor_loss.item<double>();

    auto alpha_loss = (log_alpha_.exp() * (-log_prob - target_entropy_).detach()).mean();
    alpha_opt_->zero_grad();
    alpha_loss.backward();
    alpha_opt_->step();
    losses.alpha = alpha_loss.item<double>();
  }
  if (steps_ % h_.target_update_every == 0) SoftUpdateTargets();
  if (heads_opt_ && heads_last) HeadsStep(b, &losses);
  if (cpc_opt_) {
    auto cpc_loss = ContrastiveLoss(b, &losses);
    curl_encoder_opt_->zero_grad();
    cpc_opt_->zero_grad();
    cpc_loss.backward();
    curl_encoder_opt_->step();
    cpc_opt_->step();
  }
  if (decoder_opt_ && steps_ % h_.decoder_update_every == 0) {
    auto ae_loss = ReconstructionLoss(b, &losses);
    ae_encoder_opt_->zero_grad();
    decoder_opt_->zero_grad();
    ae_loss.backward();
    ae_encoder_opt_->step();
    decoder_opt_->step();
  }
  return losses;
}

}  // namespace eh::agents::sac
