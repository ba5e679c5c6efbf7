#include "agents/learners/sac/sac_learner.h"

#include <ATen/CPUGeneratorImpl.h>
#include <fmt/format.h>

#include <array>
#include <cmath>

#include "agents/learners/common/autocast.h"

namespace eh::agents::sac {
namespace {

namespace nn = torch::nn;

// Orthogonal weights and zero biases for linear layers, as SAC-AE initialises them.
void InitLinear(nn::Module& m) {
  if (auto* lin = m.as<nn::Linear>()) {
    nn::init::orthogonal_(lin->weight);
    nn::init::zeros_(lin->bias);
  }
}

// Every tap of `w` zero but the centre one, an orthogonal matrix over its first two dimensions
// with ReLU's gain; `bias` zero (delta-orthogonal, Xiao et al. 2018).
void DeltaOrthogonal(torch::Tensor& w, torch::Tensor& bias) {
  torch::NoGradGuard no_grad;
  const int64_t mid = w.size(2) / 2;
  auto centre = torch::empty({w.size(0), w.size(1)}, w.options());
  nn::init::orthogonal_(centre, std::sqrt(2.0));
  w.zero_();
  w.select(3, mid).select(2, mid).copy_(centre);
  nn::init::zeros_(bias);
}

// Delta-orthogonal weights for convs and transposed convs, as CURL's and SAC-AE's weight_init
// do (sac_ae.py weight_init covers nn.ConvTranspose2d too, whose weight is [in, out, k, k]).
void InitConvDeltaOrthogonal(nn::Module& m) {
  if (auto* conv = m.as<nn::Conv2d>()) DeltaOrthogonal(conv->weight, conv->bias);
  if (auto* deconv = m.as<nn::ConvTranspose2d>()) DeltaOrthogonal(deconv->weight, deconv->bias);
}

// The whole kernel of every conv orthogonal over [out, in·k·k] with ReLU's gain, biases zero
// (DrQ's utils.py weight_init: nn.init.orthogonal_(m.weight.data, gain)).
void InitConvOrthogonal(nn::Module& m) {
  if (auto* conv = m.as<nn::Conv2d>()) {
    torch::NoGradGuard no_grad;
    nn::init::orthogonal_(conv->weight, std::sqrt(2.0));
    nn::init::zeros_(conv->bias);
  }
}

// Copies (tau = 1) or blends parameters of `from` into `to`, matched by registration order.
void Blend(nn::Module& to, const nn::Module& from, double tau) {
  torch::NoGradGuard no_grad;
  auto dst = to.parameters();
  auto src = from.parameters();
  for (size_t i = 0; i < dst.size(); ++i) {
    dst[i].mul_(1.0 - tau).add_(src[i], tau);
  }
}

}  // namespace

EncoderImpl::EncoderImpl(const Shapes& s, const Hyper& h, bool tanh)
    : pixels(s.pixels), tanh_out(tanh), precision(s.pixels ? h.precision : Precision::kFp32) {
  trunk = nn::Sequential();
  if (pixels) {
    int in = s.channels;
    for (int i = 0; i < h.conv_layers; ++i) {
      trunk->push_back(nn::Conv2d(nn::Conv2dOptions(in, h.conv_filters, 3).stride(i == 0 ? 2 : 1)));
      trunk->push_back(nn::ReLU());
      in = h.conv_filters;
    }
    trunk->push_back(nn::Flatten());
    side_h = (s.height - 3) / 2 + 1 - 2 * (h.conv_layers - 1);
    side_w = (s.width - 3) / 2 + 1 - 2 * (h.conv_layers - 1);
    flat = static_cast<int64_t>(h.conv_filters) * side_h * side_w;
  } else {
    trunk->push_back(nn::Linear(s.state_dim, h.state_hidden));
    trunk->push_back(nn::ReLU());
    flat = h.state_hidden;
  }
  register_module("trunk", trunk);
  fc = register_module("fc", nn::Linear(flat, h.latent));
  norm = register_module("norm", nn::LayerNorm(nn::LayerNormOptions({h.latent})));
}

torch::Tensor EncoderImpl::features(torch::Tensor x) {
  if (pixels) x = x.to(torch::kFloat).div(255.0);
  return RunInPrecision(trunk, x, precision);
}

torch::Tensor EncoderImpl::head(torch::Tensor f) {
  auto z = norm(RunInPrecision(fc, f, precision));
  return tanh_out ? torch::tanh(z) : z;
}

torch::Tensor EncoderImpl::forward(torch::Tensor x) { return head(features(x)); }

LatentHeadImpl::LatentHeadImpl(int64_t in, int latent, bool tanh, Precision p)
    : tanh_out(tanh), precision(p) {
  fc = register_module("fc", nn::Linear(in, latent));
  norm = register_module("norm", nn::LayerNorm(nn::LayerNormOptions({latent})));
}

torch::Tensor LatentHeadImpl::forward(torch::Tensor f) {
  auto z = norm(RunInPrecision(fc, f, precision));
  return tanh_out ? torch::tanh(z) : z;
}

DecoderImpl::DecoderImpl(const Shapes& s, const Hyper& h, int64_t sh, int64_t sw)
    : filters(h.conv_filters), side_h(sh), side_w(sw), precision(h.precision) {
  fc = register_module("fc", nn::Linear(h.latent, filters * side_h * side_w));
  deconvs = nn::Sequential();
  for (int i = 0; i < h.conv_layers - 1; ++i) {
    deconvs->push_back(nn::ConvTranspose2d(nn::ConvTranspose2dOptions(filters, filters, 3)));
    deconvs->push_back(nn::ReLU());
  }
  // The encoder's first conv maps H to (H − 3) / 2 + 1 (floored); a stride-2 transposed conv
  // maps s back to 2s + 1 + output_padding, so an even side needs padding 1 (84: 41 → 84, as
  // decoder.py's output_padding=1) and an odd side none.
  const auto first_side = [](int64_t n) { return (n - 3) / 2 + 1; };
  const int64_t pad_h = s.height - (2 * first_side(s.height) + 1);
  const int64_t pad_w = s.width - (2 * first_side(s.width) + 1);
  deconvs->push_back(nn::ConvTranspose2d(
      nn::ConvTranspose2dOptions(filters, s.channels, 3).stride(2).output_padding({pad_h, pad_w})));
  register_module("deconvs", deconvs);
}

torch::Tensor DecoderImpl::forward(torch::Tensor latent) {
  auto x = torch::relu(fc(latent)).view({-1, filters, side_h, side_w});
  return RunInPrecision(deconvs, x, precision);
}

NextFrameDecoderImpl::NextFrameDecoderImpl(const Shapes& s, int latent, Precision p)
    : precision(p) {
  constexpr int64_t kFilters = 32;
  // A stride-2 transposed 3×3 conv maps n to 2n + 1 + padding; walking back from the image,
  // n = (m − 1) / 2 (floored) and padding = m − 2n − 1, in {0, 1}.
  std::array<int64_t, 3> pad_h{}, pad_w{};
  int64_t h = s.height, w = s.width;
  for (int i = 2; i >= 0; --i) {
    const int64_t nh = (h - 1) / 2, nw = (w - 1) / 2;
    pad_h[static_cast<size_t>(i)] = h - 2 * nh - 1;
    pad_w[static_cast<size_t>(i)] = w - 2 * nw - 1;
    h = nh;
    w = nw;
  }
  side_h = h;
  side_w = w;
  fc = register_module("fc", nn::Linear(latent, kFilters * side_h * side_w));
  deconvs = nn::Sequential();
  for (size_t i = 0; i < 3; ++i) {
    const int64_t out = i == 2 ? s.channels : kFilters;
    deconvs->push_back(nn::ConvTranspose2d(nn::ConvTranspose2dOptions(kFilters, out, 3)
                                               .stride(2)
                                               .output_padding({pad_h[i], pad_w[i]})));
    if (i < 2) deconvs->push_back(nn::ReLU());
  }
  register_module("deconvs", deconvs);
}

torch::Tensor NextFrameDecoderImpl::forward(torch::Tensor latent) {
  return RunInPrecision(deconvs, fc(latent).view({-1, 32, side_h, side_w}), precision);
}

GaussianTransitionImpl::GaussianTransitionImpl(int latent, int action_dim, int width) {
  fc = register_module("fc", nn::Linear(latent + action_dim, width));
  norm = register_module("norm", nn::LayerNorm(nn::LayerNormOptions({width})));
  fc_mu = register_module("fc_mu", nn::Linear(width, latent));
  fc_sigma = register_module("fc_sigma", nn::Linear(width, latent));
}

std::pair<torch::Tensor, torch::Tensor> GaussianTransitionImpl::forward(torch::Tensor x) {
  auto hidden = torch::relu(norm(fc(x)));
  // σ in (kMinSigma, kMaxSigma): bounded below so the Gaussian loss's 1/σ stays finite.
  auto sigma = kMinSigma + (kMaxSigma - kMinSigma) * torch::sigmoid(fc_sigma(hidden));
  return {fc_mu(hidden), sigma};
}

nn::Sequential Mlp(int in, int hidden, int out, int layers) {
  nn::Sequential s;
  int width = in;
  for (int i = 0; i < layers - 1; ++i) {
    s->push_back(nn::Linear(width, hidden));
    s->push_back(nn::ReLU());
    width = hidden;
  }
  s->push_back(nn::Linear(width, out));
  return s;
}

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

// A batch's K future steps, each [K, N, ...]: its future fields, or a one-step batch's next_obs,
// action and reward as its single step.
struct Steps {
  torch::Tensor obs, action, reward;
};

Steps FutureSteps(const Batch& b, int horizon) {
  if (horizon > 1) return {b.future_obs, b.future_action, b.future_reward};
  return {b.next_obs.unsqueeze(0), b.action.unsqueeze(0), b.reward.unsqueeze(0)};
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

torch::Tensor Learner::EncodeSteps(Encoder& enc, const torch::Tensor& steps) {
  // One batch per step, not the K·N frames at once: the same values and, under evalharness's
  // malloc settings, the same CPU time (the four convolutions over 5 × 128 frames, one thread:
  // 0.37-0.38 s either way), with a K-th of the intermediate activations alive at once. Under
  // glibc's own settings the single pass costs 3.8 times as much, its large blocks faulted in
  // again at every call.
  std::vector<torch::Tensor> out;
  for (int64_t k = 0; k < steps.size(0); ++k) out.push_back(enc->forward(steps[k]));
  return torch::stack(out);
}

torch::Tensor Learner::Rollout(const torch::Tensor& z0, const torch::Tensor& actions) {
  std::vector<torch::Tensor> out;
  torch::Tensor z = z0;
  for (int64_t k = 0; k < actions.size(0); ++k) {
    z = transition->forward(torch::cat({z, actions[k]}, -1));
    out.push_back(z);
  }
  return torch::stack(out);
}

torch::Tensor Learner::AuxiliaryLoss(const Batch& b, Losses* losses) {
  auto latent = encoder->forward(b.obs);
  auto sa = torch::cat({latent, b.action}, -1);
  auto loss = torch::zeros({}, latent.options());
  // A rollout over K steps reads the batch's K future steps; one step, next_obs and the reward.
  const bool rollout = variant_.horizon > 1;
  const auto future_reward = rollout ? b.future_reward : b.reward;
  torch::Tensor next_latent;
  if (variant_.reward == RewardHead::kStateActionNext) {
    next_latent = encoder->forward(b.next_obs);  // R(s, a, s') trains the encoder through s'
  } else if (variant_.transition) {
    // The target is the online encoding of s', detached: only the prediction's side trains the
    // encoder, as in the paper's code (agents/agent_sac_base.py:166-167), which keeps the
    // latent from collapsing to make the transition trivially predictable.
    torch::NoGradGuard no_grad;
    next_latent = rollout ? EncodeSteps(encoder, b.future_obs) : encoder->forward(b.next_obs);
  }
  torch::Tensor predicted;
  if (variant_.transition) {
    // agent_sac_base.py update_transition_model: one MSE over every step, batch row and latent
    // dimension of the rollout.
    predicted = rollout ? Rollout(latent, b.future_action) : transition->forward(sa);
    auto tl = torch::mse_loss(predicted, next_latent.detach());
    losses->transition = tl.item<double>();
    loss = loss + tl;
  }
  torch::Tensor r_hat;
  switch (variant_.reward) {
    case RewardHead::kNone:
      break;
    case RewardHead::kAfterTransition:
    case RewardHead::kLinearAfterTransition:
      r_hat = reward->forward(predicted);
      break;
    case RewardHead::kStateAction:
      r_hat = reward->forward(sa);
      break;
    case RewardHead::kStateActionNext:
      r_hat = reward->forward(torch::cat({latent, b.action, next_latent}, -1));
      break;
  }
  if (r_hat.defined()) {
    auto rl = torch::mse_loss(r_hat, future_reward);
    losses->reward = rl.item<double>();
    loss = loss + rl;
  }
  if (next_frame_decoder) {
    // The target is s' as the replay holds it, in [0, 255]: the paper's code samples frames with
    // .float() and no scaling (multistep_replay.py sample_multistep) and takes their squared
    // error unweighted (agent_sac_reconstruction.py update_transition_model).
    auto nl = NextFrameLoss(next_frame_decoder->forward(predicted), b.next_obs.to(torch::kFloat),
                            b.next_mask);
    losses->next_frame = nl.item<double>();
    loss = loss + nl;
  }
  return loss;
}

torch::Tensor Learner::NextFrameLoss(const torch::Tensor& decoded, const torch::Tensor& target,
                                     const torch::Tensor& mask) const {
  if (!variant_.relevant_only) return torch::mse_loss(decoded, target);
  const int64_t per_frame = target.size(1) / mask.size(1);
  const auto m = mask.repeat_interleave(per_frame, 1);
  return ((decoded - target).pow(2) * m).sum() / m.sum().clamp_min(1.0);
}

void Learner::SprFollow() {
  Blend(*spr_target_encoder, *encoder, h_.spr_target_tau);
  Blend(*target_projection, *projection, h_.spr_target_tau);
}

torch::Tensor Learner::SprLoss(const Batch& b, Losses* losses) {
  const Steps steps = FutureSteps(b, variant_.horizon);
  auto predicted = Rollout(encoder->forward(b.obs), steps.action);
  // agent_sac_SPR.py update_transition_model applies the prediction head first and the
  // projection after it (online_projection(online_prediction(z))); the harness keeps that order.
  auto y_hat = projection->forward(prediction->forward(predicted));
  torch::Tensor y_target;
  {
    torch::NoGradGuard no_grad;
    y_target = target_projection->forward(EncodeSteps(spr_target_encoder, steps.obs));
  }
  namespace F = torch::nn::functional;
  auto cos =
      F::cosine_similarity(y_hat, y_target, F::CosineSimilarityFuncOptions().dim(-1).eps(1e-6));
  // cosine_similarity_loss: minus the batch mean of each step's similarity, summed over steps.
  auto loss = -cos.mean(1).sum();
  losses->spr = loss.item<double>();
  return loss;
}

torch::Tensor Learner::Energy(const torch::Tensor& x, const torch::Tensor& y) const {
  const double norm = 0.5 / (h_.energy_sigma * h_.energy_sigma);
  return norm * (x - y).pow(2).sum(1);
}

torch::Tensor Learner::EnergyContrastiveLoss(const torch::Tensor& z, const torch::Tensor& next_z,
                                             const torch::Tensor& action,
                                             const torch::Tensor& perm) {
  auto positive = Energy(transition->forward(torch::cat({z, action}, -1)), next_z).mean();
  auto negative = torch::relu(h_.energy_hinge - Energy(z, z.index_select(0, perm))).mean();
  return positive + negative;
}

torch::Tensor Learner::ValueAwareLoss(const Batch& b, Losses* losses) {
  auto z = encoder->forward(b.obs);
  auto predicted = transition->forward(torch::cat({z, b.action}, -1));
  torch::Tensor target, action2, log_prob2;
  {
    // agent_sac_value.py update: the soft value at s' from the online critic, under no_grad; the
    // second policy sample enters the prediction detached (policy_action.detach()), and its
    // log-probability reaches only the actor, whose optimiser this step does not hold.
    torch::NoGradGuard no_grad;
    // One conv pass over s' serves the critic's latent and the actor's (ActorLatent's two
    // cases: its own head over the same features, or the critic's latent itself).
    const auto features = encoder->features(b.next_obs);
    const auto next_latent = encoder->head(features);
    const auto next_actor_latent = actor_head ? actor_head->forward(features) : next_latent;
    auto [a1, lp1] = Sample(next_actor_latent);
    auto sa1 = torch::cat({next_latent, a1}, -1);
    target = torch::min(q1->forward(sa1), q2->forward(sa1)) - log_alpha_.exp() * lp1;
    std::tie(action2, log_prob2) = Sample(next_actor_latent);
  }
  auto sa2 = torch::cat({predicted, action2}, -1);
  auto pred =
      torch::min(q1->forward(sa2), q2->forward(sa2)) - log_alpha_.exp().detach() * log_prob2;
  auto loss = torch::mse_loss(pred, target);
  losses->value = loss.item<double>();
  if (reward) {
    auto rl = torch::mse_loss(reward->forward(predicted), b.reward);
    losses->reward = rl.item<double>();
    loss = loss + rl;
  }
  return loss;
}

void Learner::HeadsStep(const Batch& b, Losses* losses) {
  torch::Tensor loss;
  if (variant_.spr) {
    SprFollow();
    loss = SprLoss(b, losses);
  } else if (variant_.energy_contrastive) {
    // agent_sac_contrastive.py update: the energy loss on the first step, its target f(s')
    // encoded online with gradient (not detached in this file), and the reward head R(ẑ_k)
    // against r_{t+k} over the whole rollout. The file encodes every step of the sequence but
    // reads only the first; the others are not encoded here.
    const Steps steps = FutureSteps(b, variant_.horizon);
    auto z = encoder->forward(b.obs);
    auto next_z = encoder->forward(b.next_obs);
    auto cl = EnergyContrastiveLoss(z, next_z, b.action, Permutation(z.size(0)));
    losses->contrastive = cl.item<double>();
    auto predicted = Rollout(z, steps.action);
    auto rl = torch::mse_loss(reward->forward(predicted), steps.reward);
    losses->reward = rl.item<double>();
    loss = cl + rl;
  } else if (variant_.value_aware) {
    loss = ValueAwareLoss(b, losses);
  } else {
    loss = AuxiliaryLoss(b, losses);
  }
  aux_encoder_opt_->zero_grad();
  heads_opt_->zero_grad();
  loss.backward();
  aux_encoder_opt_->step();
  heads_opt_->step();
}

torch::Tensor Learner::ContrastiveLogits(const torch::Tensor& z_anchor,
                                         const torch::Tensor& z_pos) {
  auto logits = torch::matmul(z_anchor, torch::matmul(W, z_pos.t()));
  return logits - std::get<0>(logits.max(1, /*keepdim=*/true));
}

torch::Tensor Learner::ContrastiveLoss(const Batch& b, Losses* losses) {
  auto z_anchor = encoder->forward(b.obs);
  torch::Tensor z_pos;
  {
    torch::NoGradGuard no_grad;  // the key (momentum) encoder only follows by EMA
    z_pos = target_encoder->forward(b.obs_pos);
  }
  auto logits = ContrastiveLogits(z_anchor, z_pos);
  auto labels =
      torch::arange(logits.size(0), torch::TensorOptions().dtype(torch::kLong)).to(logits.device());
  auto loss = torch::nn::functional::cross_entropy(logits, labels);
  losses->contrastive = loss.item<double>();
  return loss;
}

torch::Tensor Learner::ReconstructionTarget(const torch::Tensor& obs) {
  constexpr double kBins = 32;  // 2^5
  auto x = torch::floor(obs.to(torch::kFloat) / (256.0 / kBins)) / kBins;
  auto noise = torch::rand(x.sizes(), gen_, x.options().device(torch::kCPU)).to(x.device());
  return x + noise / kBins - 0.5;
}

torch::Tensor Learner::ReconstructionLoss(const Batch& b, Losses* losses) {
  auto z = encoder->forward(b.obs);
  auto rec = decoder->forward(z);
  auto rec_loss = torch::mse_loss(rec, ReconstructionTarget(b.obs));
  // The L2 penalty on the latent (Ghosh et al. 2019), as sac_ae.py update_decoder adds it.
  auto latent_loss = (0.5 * z.pow(2).sum(1)).mean();
  auto loss = rec_loss + h_.decoder_latent_lambda * latent_loss;
  losses->reconstruction = loss.item<double>();
  return loss;
}

torch::Tensor Learner::BisimTarget(const torch::Tensor& r_i, const torch::Tensor& r_j,
                                   const torch::Tensor& mu_i, const torch::Tensor& sigma_i,
                                   const torch::Tensor& mu_j, const torch::Tensor& sigma_j,
                                   double discount) {
  namespace F = torch::nn::functional;
  // The reference measures reward distances with smooth L1 (Huber, β = 1), not |r_i − r_j| as the
  // paper's equation writes; the harness follows the code.
  auto r_dist = F::smooth_l1_loss(r_i, r_j, F::SmoothL1LossFuncOptions().reduction(torch::kNone));
  auto w2 = torch::sqrt((mu_i - mu_j).pow(2) + (sigma_i - sigma_j).pow(2));
  return r_dist + discount * w2;
}

torch::Tensor Learner::BisimMatch(const torch::Tensor& z_i, const torch::Tensor& z_j,
                                  const torch::Tensor& target) {
  namespace F = torch::nn::functional;
  auto z_dist = F::smooth_l1_loss(z_i, z_j, F::SmoothL1LossFuncOptions().reduction(torch::kNone));
  return (z_dist - target).pow(2).mean();
}

torch::Tensor Learner::Permutation(int64_t n) {
  return torch::randperm(n, gen_, torch::TensorOptions().dtype(torch::kLong)).to(device_);
}

torch::Tensor Learner::BisimulationLoss(const Batch& b, const torch::Tensor& perm, Losses* losses) {
  return BisimulationLossOn(encoder->forward(b.obs), b, perm, losses);
}

torch::Tensor Learner::BisimulationLossOn(const torch::Tensor& z, const Batch& b,
                                          const torch::Tensor& perm, Losses* losses) {
  auto z_j = z.index_select(0, perm);
  torch::Tensor target;
  {
    // bisim_agent.py update_encoder: the predicted next-latent Gaussians and the rewards are the
    // target side, computed under no_grad; only the latent distance trains the encoder.
    torch::NoGradGuard no_grad;
    auto [mu, sigma] = dbc_transition->forward(torch::cat({z, b.action}, -1));
    target = BisimTarget(b.reward, b.reward.index_select(0, perm), mu, sigma,
                         mu.index_select(0, perm), sigma.index_select(0, perm), h_.discount);
  }
  auto loss = BisimMatch(z, z_j, target);
  losses->bisimulation = loss.item<double>();
  return loss;
}

torch::Tensor Learner::GaussianTransitionLoss(const torch::Tensor& mu, const torch::Tensor& sigma,
                                              const torch::Tensor& target) {
  auto diff = (mu - target) / sigma;
  return (0.5 * diff.pow(2) + torch::log(sigma)).mean();
}

torch::Tensor Learner::DbcModelLoss(const Batch& b, Losses* losses) {
  return DbcModelLossOn(encoder->forward(b.obs), b, losses);
}

torch::Tensor Learner::DbcModelLossOn(const torch::Tensor& z, const Batch& b, Losses* losses) {
  auto za = torch::cat({z, b.action}, -1);
  auto [mu, sigma] = dbc_transition->forward(za);
  torch::Tensor next_z;
  {
    torch::NoGradGuard no_grad;  // the target: detached, as the reference's next_h.detach()
    next_z = encoder->forward(b.next_obs);
  }
  auto tl = GaussianTransitionLoss(mu, sigma, next_z);
  // transition_model.py sample_prediction: a reparameterised draw μ + σ·ε, so the reward loss
  // reaches the transition model's mean and σ and the encoder through them.
  auto eps = torch::randn(mu.sizes(), gen_, mu.options().device(torch::kCPU)).to(mu.device());
  auto rl = torch::mse_loss(reward_decoder->forward(mu + sigma * eps), b.reward);
  losses->transition = tl.item<double>();
  losses->reward = rl.item<double>();
  return tl + rl;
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
