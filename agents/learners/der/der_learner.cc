#include "agents/learners/der/der_learner.h"

#include <ATen/CPUGeneratorImpl.h>
#include <fmt/format.h>

#include <cmath>

#include "agents/learners/common/autocast.h"
#include "agents/learners/sac/sac_learner.h"
#include "common/names.h"

namespace eh::agents::der {
namespace {

namespace nn = torch::nn;

// f(x) = sign(x)·√|x| of standard normal draws: the factorised-noise vectors.
torch::Tensor ScaledNoise(int64_t n, at::Generator& gen) {
  auto x = torch::randn({n}, gen, torch::TensorOptions().dtype(torch::kFloat));
  return x.sign() * x.abs().sqrt();
}

// Side length after a `k`×`k`, stride-`s` convolution without padding.
int ConvSide(int side, int k, int s) { return (side - k) / s + 1; }

// TensorFlow's SAME padding of a side `n` for a `k`×`k` kernel at stride `s`: the output has
// ceil(n / s) cells; the padding before is half the total, rounded down.
std::pair<int, int> SamePadding(int n, int k, int s) {
  const int out = (n + s - 1) / s;
  const int total = std::max((out - 1) * s + k - n, 0);
  return {total / 2, total - total / 2};
}

// A convolution with flax's Glorot-uniform kernel and zero bias (spr_networks.py).
nn::Conv2d GlorotConv(int in, int out, int k, int stride, int padding) {
  nn::Conv2d conv(nn::Conv2dOptions(in, out, k).stride(stride).padding(padding));
  nn::init::xavier_uniform_(conv->weight);
  nn::init::zeros_(conv->bias);
  return conv;
}

}  // namespace

NoisyLinearImpl::NoisyLinearImpl(int in, int out, double std0, bool noisy_layer)
    : in_features(in), out_features(out), noisy(noisy_layer) {
  if (!noisy) {
    // Dopamine's dense layers (jax/networks.py, feature_layer): Glorot-uniform weights, flax's
    // zero bias.
    const double bound = std::sqrt(6.0 / static_cast<double>(in + out));
    weight_mu = register_parameter("weight_mu", torch::empty({out, in}).uniform_(-bound, bound));
    bias_mu = register_parameter("bias_mu", torch::zeros({out}));
    return;
  }
  // Fortunato et al. 2018, factorised case: μ ~ U[−1/√p, 1/√p], σ = σ0/√p, p = inputs.
  const double bound = 1.0 / std::sqrt(static_cast<double>(in));
  weight_mu = register_parameter("weight_mu", torch::empty({out, in}).uniform_(-bound, bound));
  weight_sigma = register_parameter("weight_sigma", torch::full({out, in}, std0 * bound));
  bias_mu = register_parameter("bias_mu", torch::empty({out}).uniform_(-bound, bound));
  bias_sigma = register_parameter("bias_sigma", torch::full({out}, std0 * bound));
  weight_eps = register_buffer("weight_eps", torch::zeros({out, in}));
  bias_eps = register_buffer("bias_eps", torch::zeros({out}));
}

torch::Tensor NoisyLinearImpl::Mean(const torch::Tensor& x) {
  return torch::nn::functional::linear(x, weight_mu, bias_mu);
}

torch::Tensor NoisyLinearImpl::forward(const torch::Tensor& x) {
  if (!noisy || !is_training()) return torch::nn::functional::linear(x, weight_mu, bias_mu);
  return torch::nn::functional::linear(x, weight_mu + weight_sigma * weight_eps,
                                       bias_mu + bias_sigma * bias_eps);
}

void NoisyLinearImpl::ResetNoise(at::Generator& gen) {
  if (!noisy) return;
  torch::NoGradGuard no_grad;
  // Drawn on the CPU generator and copied into the buffers wherever they live, so the noise is
  // the same function of the seed on every device.
  auto e_in = ScaledNoise(in_features, gen);
  auto e_out = ScaledNoise(out_features, gen);
  weight_eps.copy_(torch::outer(e_out, e_in));
  bias_eps.copy_(e_out);
}

NetworkImpl::NetworkImpl(const Shapes& s, const Hyper& h, bool spr_network)
    : pixels(s.pixels),
      dueling(h.dueling != 0),
      spr(spr_network),
      num_actions(s.num_actions),
      atoms(h.distributional ? h.atoms : 1),
      precision(s.pixels ? h.precision : Precision::kFp32) {
  encoder = nn::Sequential();
  if (pixels) {
    // (filters, kernel, stride) of each convolution: DER's two (van Hasselt et al. 2019), or the
    // Nature DQN stack of Dopamine's FullRainbowNetwork and SPRNetwork's RainbowCNN.
    struct Conv {
      int filters, kernel, stride;
    };
    const std::vector<Conv> convs =
        h.nature_encoder || spr
            ? std::vector<Conv>{{32, 8, 4}, {64, 4, 2}, {64, 3, 1}}
            : std::vector<Conv>{{h.conv1_filters, 5, 5}, {h.conv2_filters, 5, 5}};
    int in = s.channels, height = s.height, width = s.width;
    for (const Conv& c : convs) {
      if (spr) {
        // RainbowCNN(padding='SAME'), Glorot-uniform: 84 → 21 → 11 → 11.
        const auto [top, bottom] = SamePadding(height, c.kernel, c.stride);
        const auto [left, right] = SamePadding(width, c.kernel, c.stride);
        encoder->push_back(nn::ZeroPad2d(nn::ZeroPad2dOptions({left, right, top, bottom})));
        encoder->push_back(GlorotConv(in, c.filters, c.kernel, c.stride, 0));
        height = (height + c.stride - 1) / c.stride;
        width = (width + c.stride - 1) / c.stride;
      } else {
        // No padding; torch's default initialisation is the variance-scaling(1/3, fan-in,
        // uniform) one Dopamine's network uses.
        encoder->push_back(nn::Conv2d(nn::Conv2dOptions(in, c.filters, c.kernel).stride(c.stride)));
        height = ConvSide(height, c.kernel, c.stride);
        width = ConvSide(width, c.kernel, c.stride);
      }
      encoder->push_back(nn::ReLU());
      in = c.filters;
    }
    // SPR's latent stays spatial for its transition model; Features flattens it.
    if (!spr) encoder->push_back(nn::Flatten());
    feature_dim = static_cast<int64_t>(in) * height * width;
  } else {
    encoder->push_back(nn::Linear(s.state_dim, h.state_hidden));
    encoder->push_back(nn::ReLU());
    feature_dim = h.state_hidden;
  }
  register_module("encoder", encoder);
  const auto f = static_cast<int>(feature_dim);
  const bool noisy = h.noisy != 0;
  if (spr) {
    // SPRNetwork: the projection is the Q head's one hidden layer, shared by the final-layer
    // value and advantage heads.
    adv_hidden = register_module("adv_hidden", NoisyLinear(f, h.spr_hidden, h.noisy_std, noisy));
    adv_out = register_module("adv_out",
                              NoisyLinear(h.spr_hidden, atoms * s.num_actions, h.noisy_std, noisy));
    if (dueling) {
      value_out =
          register_module("value_out", NoisyLinear(h.spr_hidden, atoms, h.noisy_std, noisy));
    }
    return;
  }
  if (dueling) {
    value_hidden = register_module("value_hidden", NoisyLinear(f, h.hidden, h.noisy_std, noisy));
    value_out = register_module("value_out", NoisyLinear(h.hidden, atoms, h.noisy_std, noisy));
  }
  adv_hidden = register_module("adv_hidden", NoisyLinear(f, h.hidden, h.noisy_std, noisy));
  adv_out =
      register_module("adv_out", NoisyLinear(h.hidden, atoms * s.num_actions, h.noisy_std, noisy));
}

torch::Tensor NetworkImpl::Latent(torch::Tensor x) {
  if (pixels) x = x.to(torch::kFloat).div(255.0);
  auto latent = RunInPrecision(encoder, x, precision);
  return spr ? Renormalize(latent) : latent;
}

torch::Tensor NetworkImpl::Features(torch::Tensor x) { return Latent(std::move(x)).flatten(1); }

torch::Tensor NetworkImpl::Logits(const torch::Tensor& features) {
  const auto adv_in = torch::relu(adv_hidden(features));
  auto a = adv_out(adv_in).view({-1, num_actions, atoms});
  if (!dueling) return a;
  // SPRNetwork's value head reads the shared projection; DER's has its own hidden layer.
  const auto value_in = spr ? adv_in : torch::relu(value_hidden(features));
  auto v = value_out(value_in).view({-1, 1, atoms});
  return v + a - a.mean(1, true);
}

torch::Tensor NetworkImpl::LogProbs(const torch::Tensor& features) {
  return torch::log_softmax(Logits(features), -1);
}

void NetworkImpl::ResetNoise(at::Generator& gen) {
  // Without dueling there is no value stream (empty holders, which must not be dereferenced).
  for (NoisyLinear* l : {&value_hidden, &value_out, &adv_hidden, &adv_out}) {
    if (!l->is_empty()) (*l)->ResetNoise(gen);
  }
}

ContrastiveHeadImpl::ContrastiveHeadImpl(int64_t features, int hidden, int out) {
  w_h = register_parameter("w_h", torch::rand({features, hidden}));
  b_h = register_parameter("b_h", torch::zeros({hidden}));
  w_c = register_parameter("w_c", torch::rand({hidden, out}));
  b_c = register_parameter("b_c", torch::zeros({out}));
  w = register_parameter("w", torch::rand({out, out}));
}

torch::Tensor ContrastiveHeadImpl::forward(const torch::Tensor& features) {
  namespace F = torch::nn::functional;
  // model.py builds a fresh nn.LayerNorm in every forward pass: its scale and shift are 1 and 0
  // and never trained, which is a LayerNorm without parameters.
  auto h = torch::matmul(features, w_h) + b_h;
  h = torch::relu(F::layer_norm(h, F::LayerNormFuncOptions({h.size(1)})));
  h = torch::matmul(h, w_c) + b_c;
  return F::layer_norm(h, F::LayerNormFuncOptions({h.size(1)}));
}

torch::Tensor CurlLoss(const torch::Tensor& q, const torch::Tensor& k, const torch::Tensor& w,
                       double scale) {
  // agent.py: logits = z_anch · (W · z_targetᵀ), less each row's maximum, times 0.1.
  auto logits = torch::matmul(q, torch::matmul(w, k.t()));
  logits = (logits - std::get<0>(logits.max(1, true))) * scale;
  auto labels = torch::arange(logits.size(0), torch::TensorOptions().dtype(torch::kLong));
  return torch::nn::functional::cross_entropy(logits, labels.to(logits.device()));
}

torch::Tensor Renormalize(const torch::Tensor& x) {
  auto flat = x.flatten(1);
  auto lo = std::get<0>(flat.min(1, true));
  auto hi = std::get<0>(flat.max(1, true));
  return ((flat - lo) / (hi - lo + 1e-5)).view_as(x);
}

torch::Tensor SprLoss(const torch::Tensor& predictions, const torch::Tensor& targets,
                      const torch::Tensor& mask) {
  auto p = predictions / predictions.norm(2, -1, true);
  auto t = targets / targets.norm(2, -1, true);
  return ((p - t).pow(2).sum(-1) * mask).mean(0);
}

torch::Tensor ProjectDistribution(const torch::Tensor& probs, const torch::Tensor& reward,
                                  const torch::Tensor& discount, double v_min, double v_max) {
  const int64_t n = probs.size(0);
  const int64_t k = probs.size(1);
  const double dz = (v_max - v_min) / static_cast<double>(k - 1);
  auto z = torch::linspace(v_min, v_max, k, probs.options());
  auto tz = (reward.view({n, 1}) + discount.view({n, 1}) * z.view({1, k})).clamp(v_min, v_max);
  auto b = (tz - v_min) / dz;
  auto lo = b.floor().clamp(0, k - 1);
  auto hi = b.ceil().clamp(0, k - 1);
  // Mass splits between the neighbouring atoms by distance; when b lands on an atom
  // (lo == hi) both weights would be zero, so that atom takes all of it.
  auto w_lo = hi - b + (lo == hi).to(probs.scalar_type());
  auto w_hi = b - lo;
  auto m = torch::zeros_like(probs);
  m.scatter_add_(1, lo.to(torch::kLong), probs * w_lo);
  m.scatter_add_(1, hi.to(torch::kLong), probs * w_hi);
  return m;
}

Learner::Learner(const Shapes& shapes, DerFlavour flavour, const Hyper& h, torch::Device device,
                 uint64_t seed)
    : shapes_(shapes),
      h_(h),
      device_(device),
      gen_(at::make_generator<at::CPUGeneratorImpl>(seed ^ 0x9e3779b97f4a7c15ULL)) {
  torch::manual_seed(seed);
  const bool spr = UsesSpr(flavour);
  online = Network(shapes, h, spr);
  target = Network(shapes, h, spr);
  const int64_t f = online->feature_dim;
  const bool heads = InfoOf(flavour).encoder_loss == EncoderLoss::kHeads;
  if (heads) {
    // The same shapes as `baseline`'s heads (sac::Mlp), on the DER latent and a one-hot action.
    transition = sac::Mlp(static_cast<int>(f) + shapes.num_actions, h.transition_hidden,
                          static_cast<int>(f), h.transition_layers);
    reward = sac::Mlp(static_cast<int>(f), h.reward_hidden, 1, h.reward_layers);
    transition->to(device);
    reward->to(device);
  }
  if (spr) {
    // spr_networks.py ConvTMCell: [latent, one-hot action planes] → 3×3 conv → ReLU → 3×3 conv
    // → ReLU (SAME, Glorot-uniform), renormalised; in state mode the same as linear layers.
    spr_transition = nn::Sequential();
    if (shapes.pixels) {
      const int c = 64;  // RainbowCNN's last stack size, the latent's channels
      spr_transition->push_back(GlorotConv(c + shapes.num_actions, c, 3, 1, 1));
      spr_transition->push_back(nn::ReLU());
      spr_transition->push_back(GlorotConv(c, c, 3, 1, 1));
      spr_transition->push_back(nn::ReLU());
    } else {
      spr_transition->push_back(
          nn::Linear(static_cast<int>(f) + shapes.num_actions, static_cast<int>(f)));
      spr_transition->push_back(nn::ReLU());
      spr_transition->push_back(nn::Linear(static_cast<int>(f), static_cast<int>(f)));
      spr_transition->push_back(nn::ReLU());
    }
    // SPRNetwork's predictor, nn.Dense(512): flax's LeCun-normal kernel (variance 1/fan-in,
    // here untruncated) and zero bias.
    spr_predictor = nn::Linear(h.spr_hidden, h.spr_hidden);
    nn::init::normal_(spr_predictor->weight, 0.0,
                      1.0 / std::sqrt(static_cast<double>(h.spr_hidden)));
    nn::init::zeros_(spr_predictor->bias);
    spr_transition->to(device);
    spr_predictor->to(device);
  }
  if (InfoOf(flavour).encoder_loss == EncoderLoss::kContrastive) {
    // agent.py: the momentum network starts as a copy of the online one (initialize_momentum_net)
    // and is never trained by gradients.
    curl_head = ContrastiveHead(f, h.hidden, h.curl_latent);
    momentum = Network(shapes, h);
    momentum_head = ContrastiveHead(f, h.hidden, h.curl_latent);
    curl_head->to(device);
    momentum->to(device);
    momentum_head->to(device);
    for (auto& p : momentum->parameters()) p.set_requires_grad(false);
    for (auto& p : momentum_head->parameters()) p.set_requires_grad(false);
  }
  online->to(device);
  target->to(device);
  for (auto& p : target->parameters()) p.set_requires_grad(false);
  CopyTarget();
  if (curl_head) FollowMomentum(1.0);
  online->ResetNoise(gen_);
  target->ResetNoise(gen_);
  support_ = torch::linspace(h.v_min, h.v_max, h.distributional ? h.atoms : 1,
                             torch::TensorOptions().dtype(torch::kFloat).device(device));
  params_ = online->parameters();
  if (heads) {
    for (auto& p : transition->parameters()) params_.push_back(p);
    for (auto& p : reward->parameters()) params_.push_back(p);
  }
  if (curl_head) {
    for (auto& p : curl_head->parameters()) params_.push_back(p);
  }
  if (spr_transition) {
    for (auto& p : spr_transition->parameters()) params_.push_back(p);
    for (auto& p : spr_predictor->parameters()) params_.push_back(p);
  }
  opt_ = std::make_unique<torch::optim::Adam>(
      params_, torch::optim::AdamOptions(h.lr).eps(h.adam_eps).betas({0.9, 0.999}));
}

void Learner::CopyTarget() {
  torch::NoGradGuard no_grad;
  auto dst = target->parameters();
  auto src = online->parameters();
  for (size_t i = 0; i < dst.size(); ++i) dst[i].copy_(src[i]);
}

void Learner::ResetNoise() { online->ResetNoise(gen_); }

torch::Tensor Learner::SprRollout(const torch::Tensor& latent, const torch::Tensor& actions) {
  std::vector<torch::Tensor> steps;
  auto z = latent;
  for (int64_t k = 0; k < actions.size(0); ++k) {
    auto one_hot = torch::one_hot(actions[k], shapes_.num_actions).to(z.options());
    if (z.dim() == 4) {
      // The action as constant one-hot planes over the latent's cells (ConvTMCell's broadcast).
      one_hot = one_hot.view({z.size(0), shapes_.num_actions, 1, 1})
                    .expand({z.size(0), shapes_.num_actions, z.size(2), z.size(3)});
    }
    z = Renormalize(spr_transition->forward(torch::cat({z, one_hot}, 1)));
    steps.push_back(z);
  }
  return torch::stack(steps);
}

void Learner::FollowMomentum(double tau) {
  torch::NoGradGuard no_grad;
  auto follow = [tau](const std::vector<torch::Tensor>& dst,
                      const std::vector<torch::Tensor>& src) {
    for (size_t i = 0; i < dst.size(); ++i) {
      auto d = dst[i];
      d.mul_(1.0 - tau).add_(src[i], tau);
    }
  };
  follow(momentum->parameters(), online->parameters());
  follow(momentum_head->parameters(), curl_head->parameters());
}

TorchParts Learner::Parts() {
  TorchParts p;
  p.modules = {{"online", online.ptr().get()},
               {"target", target.ptr().get()},
               {"transition", transition ? transition.ptr().get() : nullptr},
               {"reward", reward ? reward.ptr().get() : nullptr},
               {"curl_head", curl_head ? curl_head.ptr().get() : nullptr},
               {"momentum", momentum ? momentum.ptr().get() : nullptr},
               {"momentum_head", momentum_head ? momentum_head.ptr().get() : nullptr},
               {"spr_transition", spr_transition ? spr_transition.ptr().get() : nullptr},
               {"spr_predictor", spr_predictor ? spr_predictor.ptr().get() : nullptr}};
  p.optimisers = {{"adam", opt_.get()}};
  p.generators = {{"learner", &gen_}};
  p.counters = {{"updates", &updates_}};
  return p;
}

std::string Learner::SaveState() { return SaveTorchParts(Parts()); }

void Learner::LoadState(const std::string& bytes) { LoadTorchParts(bytes, Parts()); }

torch::Tensor Learner::QOf(const torch::Tensor& logits) {
  if (!h_.distributional) return logits.squeeze(-1);
  // exp(log-softmax), not softmax: the same operations as the loss's, bit for bit.
  return (torch::log_softmax(logits, -1).exp() * support_.view({1, 1, -1})).sum(-1);
}

torch::Tensor Learner::Q(Network& net, const torch::Tensor& obs) {
  return QOf(net->Logits(net->Features(obs)));
}

int Learner::Act(const torch::Tensor& obs, bool explore) {
  torch::NoGradGuard no_grad;
  if (!explore) online->eval();
  auto q = Q(online, obs.to(device_));
  if (!explore) online->train();
  return static_cast<int>(q.argmax(1).item<int64_t>());
}

torch::Tensor Learner::Target(const Batch& b) {
  torch::NoGradGuard no_grad;
  const int64_t n = b.obs.size(0);
  // The target network gets fresh noise (when it has any); with double Q the online network
  // picks a* at the n-step successor and the target network values it.
  target->ResetNoise(gen_);
  auto target_logits = target->Logits(target->Features(b.next_obs));
  auto best = (h_.double_q ? Q(online, b.next_obs) : QOf(target_logits)).argmax(1);
  if (!h_.distributional) {
    auto q_best = target_logits.squeeze(-1).gather(1, best.view({n, 1})).squeeze(1);
    return b.reward + b.discount * q_best;
  }
  const int64_t k = target_logits.size(2);
  auto next_p = torch::log_softmax(target_logits, -1).exp();
  auto p_best = next_p.gather(1, best.view({n, 1, 1}).expand({n, 1, k})).squeeze(1);
  return ProjectDistribution(p_best, b.reward, b.discount, h_.v_min, h_.v_max);
}

Losses Learner::Update(const Batch& b) {
  Losses losses;
  const int64_t n = b.obs.size(0);
  const torch::Tensor target_value = Target(b);
  auto latent = online->Latent(b.obs);
  auto features = latent.flatten(1);
  auto logits = online->Logits(features);
  torch::Tensor td;  // each sample's RL (TD) loss
  if (h_.distributional) {
    const int64_t k = logits.size(2);
    auto log_p = torch::log_softmax(logits, -1);
    auto log_p_a = log_p.gather(1, b.action.view({n, 1, 1}).expand({n, 1, k})).squeeze(1);
    td = -(target_value * log_p_a).sum(1);
  } else {
    // Dopamine's DQN loss (jax/losses.py huber_loss, δ = 1) on the chosen action's Q.
    auto q_a = logits.squeeze(-1).gather(1, b.action.view({n, 1})).squeeze(1);
    td = torch::smooth_l1_loss(q_a, target_value, at::Reduction::None, 1.0);
  }
  losses.distributional = (b.weight * td).mean().item<double>();
  // Each sample's whole loss: the RL loss and the flavour's own term, importance-weighted
  // together as both references do.
  torch::Tensor total = td;
  if (curl_head) {
    // agent.py: anchors from the online encoder and head on one augmentation, keys from the
    // momentum copies on another.
    auto zq = curl_head->forward(online->Features(b.view_q));
    torch::Tensor zk;
    {
      torch::NoGradGuard no_grad;
      zk = momentum_head->forward(momentum->Features(b.view_k));
    }
    auto contrastive = CurlLoss(zq, zk, curl_head->w, 0.1);
    losses.contrastive = contrastive.item<double>();
    total = total + h_.contrastive_weight * contrastive;
  }
  if (spr_transition) {
    // spr_agent.py: the online latent rolled out K steps under a_t..a_{t+K-1}, each step through
    // the projection without noise and the predictor; the targets are the target network's
    // projections (without noise) of o_{t+1..t+K}.
    const int64_t k = b.seq_action.size(0);
    auto rolled = SprRollout(latent, b.seq_action);
    auto predictions = spr_predictor->forward(online->adv_hidden->Mean(rolled.flatten(2)));
    torch::Tensor targets;
    {
      torch::NoGradGuard no_grad;
      targets =
          target->adv_hidden->Mean(target->Features(b.seq_obs.flatten(0, 1))).view({k, n, -1});
    }
    auto spr = SprLoss(predictions, targets, b.seq_mask);
    losses.spr = spr.mean().item<double>();
    total = total + h_.spr_weight * spr;
  }
  auto loss = (b.weight * total).mean();
  // The new priorities: the whole loss for CURL (agent.py), the RL loss alone otherwise
  // (spr_agent.py sets SPR's from dqn_loss).
  const torch::Tensor priorities = curl_head ? total : td;

  if (transition) {
    // The Baseline's heads on the latent: gradients reach the encoder through z and z'.
    auto next_features = online->Features(b.next1_obs);
    auto one_hot =
        torch::one_hot(b.action, shapes_.num_actions).to(features.options().dtype(torch::kFloat));
    auto predicted = transition->forward(torch::cat({features, one_hot}, -1));
    auto tl = torch::mse_loss(predicted, next_features);
    auto rl = torch::mse_loss(reward->forward(predicted).view({n}), b.reward1);
    losses.transition = tl.item<double>();
    losses.reward = rl.item<double>();
    loss = loss + tl + rl;
  }
  opt_->zero_grad();
  loss.backward();
  if (h_.max_grad_norm > 0) torch::nn::utils::clip_grad_norm_(params_, h_.max_grad_norm);
  opt_->step();
  ++updates_;
  // main.py: the momentum update follows every learning step.
  if (curl_head) FollowMomentum(h_.encoder_tau);
  if (updates_ % h_.target_update_period == 0) CopyTarget();

  auto pr = priorities.detach().to(torch::kCPU).contiguous();
  losses.priorities.assign(pr.data_ptr<float>(), pr.data_ptr<float>() + n);
  return losses;
}

}  // namespace eh::agents::der
