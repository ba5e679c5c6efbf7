#include "agents/learners/dreamer/dreamer_learner.h"

#include <ATen/CPUGeneratorImpl.h>

#include <cmath>

#include "agents/learners/common/autocast.h"

namespace eh::agents::dreamer {
namespace {

namespace F = torch::nn::functional;

constexpr double kLog2Pi = 1.8378770664093453;  // log(2π)
constexpr double kMinStd = 0.1;                 // the RSSM's σ floor (models.py)
constexpr double kActorMinStd = 1e-4;           // the actor's σ floor (models.py ActionDecoder)
constexpr int kModeSamples = 100;               // tools.py SampleDist's samples

torch::Tensor Randn(const torch::Tensor& like, at::Generator& gen) {
  return torch::randn(like.sizes(), gen, like.options().device(torch::kCPU)).to(like.device());
}

// Keras' initialisers, which the references' layers use: Glorot-uniform kernels, orthogonal
// recurrent kernels, zero biases (libtorch's defaults are Kaiming-uniform with uniform biases).
void InitLikeKeras(torch::nn::Module& m) {
  torch::NoGradGuard no_grad;
  for (auto& sub : m.modules(/*include_self=*/true)) {
    if (auto* gru = sub->as<torch::nn::GRUCell>()) {
      torch::nn::init::xavier_uniform_(gru->weight_ih);
      // Keras' orthogonal recurrent kernel, one block per gate.
      for (const auto& block : gru->weight_hh.chunk(3, 0)) torch::nn::init::orthogonal_(block);
      gru->bias_ih.zero_();
      gru->bias_hh.zero_();
      continue;
    }
    for (auto& p : sub->named_parameters(/*recurse=*/false)) {
      if (p.key() == "weight") torch::nn::init::xavier_uniform_(p.value());
      if (p.key() == "bias") p.value().zero_();
    }
  }
}

LatentState Split(const torch::Tensor& stats, const torch::Tensor& deter, at::Generator& gen) {
  auto parts = stats.chunk(2, -1);
  LatentState s;
  s.mean = parts[0];
  s.std = F::softplus(parts[1]) + kMinStd;
  s.stoch = s.mean + s.std * Randn(s.mean, gen);
  s.deter = deter;
  return s;
}

LatentState Stack(const std::vector<LatentState>& steps) {
  std::vector<torch::Tensor> mean, std, stoch, deter;
  for (const auto& s : steps) {
    mean.push_back(s.mean);
    std.push_back(s.std);
    stoch.push_back(s.stoch);
    deter.push_back(s.deter);
  }
  return {torch::stack(mean), torch::stack(std), torch::stack(stoch), torch::stack(deter)};
}

LatentState Flatten(const LatentState& s) {
  return {s.mean.flatten(0, 1), s.std.flatten(0, 1), s.stoch.flatten(0, 1), s.deter.flatten(0, 1)};
}

LatentState DropLast(const LatentState& s) {
  const int64_t t = s.mean.size(0) - 1;
  return {s.mean.slice(0, 0, t), s.std.slice(0, 0, t), s.stoch.slice(0, 0, t),
          s.deter.slice(0, 0, t)};
}

// The module a holder holds, or null for an empty one (ModuleHolder::get refuses those).
template <class Holder>
torch::nn::Module* Ptr(Holder& h) {
  return h ? h.get() : nullptr;
}

std::vector<torch::Tensor> ParamsOf(std::initializer_list<torch::nn::Module*> modules) {
  std::vector<torch::Tensor> out;
  for (auto* m : modules) {
    if (!m) continue;
    for (auto& p : m->parameters()) out.push_back(p);
  }
  return out;
}

std::unique_ptr<torch::optim::Adam> AdamOver(const std::vector<torch::Tensor>& params, double lr,
                                             double eps) {
  if (params.empty()) return nullptr;
  return std::make_unique<torch::optim::Adam>(params, torch::optim::AdamOptions(lr).eps(eps));
}

// The gradients of `loss` for `params` alone, into their .grad (other parameters the loss
// reaches keep theirs): each optimiser applies only its own loss's gradient, as the references'
// separate tapes do.
void SetGrads(const torch::Tensor& loss, const std::vector<torch::Tensor>& params) {
  if (params.empty()) return;
  auto grads = torch::autograd::grad({loss}, params, /*grad_outputs=*/{}, /*retain_graph=*/true,
                                     /*create_graph=*/false, /*allow_unused=*/true);
  for (size_t i = 0; i < params.size(); ++i) {
    auto p = params[i];
    p.mutable_grad() = grads[i].defined() ? grads[i] : torch::zeros_like(p);
  }
}

void ClipAndStep(torch::optim::Adam* opt, const std::vector<torch::Tensor>& params, double clip) {
  if (!opt) return;
  if (clip > 0) torch::nn::utils::clip_grad_norm_(params, clip);
  opt->step();
}

}  // namespace

torch::Tensor Features(const LatentState& s) { return torch::cat({s.stoch, s.deter}, -1); }

LatentState Detached(const LatentState& s) {
  return {s.mean.detach(), s.std.detach(), s.stoch.detach(), s.deter.detach()};
}

torch::Tensor GaussianKl(const torch::Tensor& m1, const torch::Tensor& s1, const torch::Tensor& m2,
                         const torch::Tensor& s2) {
  auto var_ratio = (s1 / s2).pow(2);
  auto mean_term = ((m1 - m2) / s2).pow(2);
  return (0.5 * (var_ratio + mean_term - 1) - torch::log(s1 / s2)).sum(-1);
}

torch::Tensor FreeNats(const torch::Tensor& mean_kl, double free_nats) {
  return torch::clamp_min(mean_kl, free_nats);
}

torch::Tensor LambdaReturn(const torch::Tensor& reward, const torch::Tensor& value,
                           const torch::Tensor& pcont, const torch::Tensor& bootstrap,
                           double lambda) {
  const int64_t h = reward.size(0);
  auto next_values = torch::cat({value.slice(0, 1, h), bootstrap.unsqueeze(0)}, 0);
  auto inputs = reward + pcont * next_values * (1 - lambda);
  std::vector<torch::Tensor> out(static_cast<size_t>(h));
  auto last = bootstrap;
  for (int64_t t = h - 1; t >= 0; --t) {
    last = inputs[t] + pcont[t] * lambda * last;
    out[static_cast<size_t>(t)] = last;
  }
  return torch::stack(out);
}

torch::Tensor StraightThroughOneHot(const torch::Tensor& logits, at::Generator& gen) {
  auto probs = torch::softmax(logits, -1);
  auto index =
      torch::multinomial(probs.detach().to(torch::kCPU), 1, false, gen).to(logits.device());
  auto one_hot = F::one_hot(index.squeeze(-1), logits.size(-1)).to(probs.dtype());
  return one_hot + probs - probs.detach();
}

torch::Tensor ComposeMasked(const torch::Tensor& task, const torch::Tensor& distractor,
                            const torch::Tensor& mask) {
  return mask * task + (1 - mask) * distractor;
}

torch::Tensor UnitNormalLogProb(const torch::Tensor& mean, const torch::Tensor& target,
                                int64_t first_event_dim) {
  auto lp = -0.5 * (target - mean).pow(2) - 0.5 * kLog2Pi;
  std::vector<int64_t> dims;
  for (int64_t d = first_event_dim; d < lp.dim(); ++d) dims.push_back(d);
  return dims.empty() ? lp : lp.sum(dims);
}

ConvEncoderImpl::ConvEncoderImpl(int channels, int depth, Precision p)
    : precision(p), embed(32 * static_cast<int64_t>(depth)) {
  convs = register_module(
      "convs", torch::nn::Sequential(
                   torch::nn::Conv2d(torch::nn::Conv2dOptions(channels, depth, 4).stride(2)),
                   torch::nn::ReLU(),
                   torch::nn::Conv2d(torch::nn::Conv2dOptions(depth, 2 * depth, 4).stride(2)),
                   torch::nn::ReLU(),
                   torch::nn::Conv2d(torch::nn::Conv2dOptions(2 * depth, 4 * depth, 4).stride(2)),
                   torch::nn::ReLU(),
                   torch::nn::Conv2d(torch::nn::Conv2dOptions(4 * depth, 8 * depth, 4).stride(2)),
                   torch::nn::ReLU(), torch::nn::Flatten()));
}

torch::Tensor ConvEncoderImpl::forward(const torch::Tensor& x) {
  // Channels-last in either precision: oneDNN's kernels for a 3-channel first layer are about
  // twice as fast in that layout (2 500 frames, forward and backward, one thread, fp32: 6.0 s
  // against 12.8 s in NCHW). The values are the same.
  return RunInPrecision(convs, x.contiguous(torch::MemoryFormat::ChannelsLast), precision);
}

ConvDecoderImpl::ConvDecoderImpl(int64_t features, int d, int out_channels, Precision p)
    : depth(d), precision(p) {
  using Deconv = torch::nn::ConvTranspose2d;
  using Options = torch::nn::ConvTranspose2dOptions;
  fc = register_module("fc", torch::nn::Linear(features, 32 * static_cast<int64_t>(d)));
  deconvs = register_module(
      "deconvs",
      torch::nn::Sequential(Deconv(Options(32 * d, 4 * d, 5).stride(2)), torch::nn::ReLU(),
                            Deconv(Options(4 * d, 2 * d, 5).stride(2)), torch::nn::ReLU(),
                            Deconv(Options(2 * d, d, 6).stride(2)), torch::nn::ReLU(),
                            Deconv(Options(d, out_channels, 6).stride(2))));
  // The layers after the first (and its ReLU), which forward() runs as a product.
  rest = torch::nn::Sequential();
  for (auto it = deconvs->begin() + 2; it != deconvs->end(); ++it) rest->push_back(*it);
}

torch::Tensor ConvDecoderImpl::forward(const torch::Tensor& features) {
  // The first transposed conv reads a 1×1 image, where it is exactly a matrix product with its
  // kernel ([in, out·k·k]) plus the bias: computed so, it runs at the GEMM's speed instead of the
  // transposed convolution's (2 500 rows, forward and backward, one thread: 4.0 s as a conv).
  auto first = deconvs[0]->as<torch::nn::ConvTranspose2d>();
  const auto& w = first->weight;  // [in, out, k, k]
  const int64_t n = features.size(0), out = w.size(1), k = w.size(2);
  auto x = fc(features);
  torch::Tensor y;
  {
    ConvAutocast scope(precision);
    y = torch::mm(x, w.flatten(1)).view({n, out, k, k}) + first->bias.view({1, out, 1, 1});
  }
  y = torch::relu(y.to(torch::kFloat));
  return RunInPrecision(rest, y, precision);
}

DenseHeadImpl::DenseHeadImpl(int64_t in, int layers, int units, int64_t out) {
  torch::nn::Sequential seq;
  int64_t width = in;
  for (int i = 0; i < layers; ++i) {
    seq->push_back(torch::nn::Linear(width, units));
    seq->push_back(torch::nn::ELU());
    width = units;
  }
  seq->push_back(torch::nn::Linear(width, out));
  net = register_module("net", seq);
}

torch::Tensor DenseHeadImpl::forward(const torch::Tensor& x) { return net->forward(x); }

RssmImpl::RssmImpl(int stoch_size, int deter_size, int hidden, int action_dim, int64_t embed)
    : stoch(stoch_size), deter(deter_size) {
  img1 = register_module("img1", torch::nn::Linear(stoch_size + action_dim, hidden));
  cell = register_module("cell", torch::nn::GRUCell(hidden, deter_size));
  img2 = register_module("img2", torch::nn::Linear(deter_size, hidden));
  img3 = register_module("img3", torch::nn::Linear(hidden, 2 * stoch_size));
  obs1 = register_module("obs1", torch::nn::Linear(deter_size + embed, hidden));
  obs2 = register_module("obs2", torch::nn::Linear(hidden, 2 * stoch_size));
}

LatentState RssmImpl::Initial(int64_t n, const torch::TensorOptions& options) const {
  auto z = torch::zeros({n, stoch}, options);
  return {z, z.clone(), z.clone(), torch::zeros({n, deter}, options)};
}

LatentState RssmImpl::ImgStep(const LatentState& prev, const torch::Tensor& action,
                              at::Generator& gen) {
  auto x = F::elu(img1(torch::cat({prev.stoch, action}, -1)));
  auto h = cell(x, prev.deter);
  return Split(img3(F::elu(img2(h))), h, gen);
}

std::pair<LatentState, LatentState> RssmImpl::ObsStep(const LatentState& prev,
                                                      const torch::Tensor& action,
                                                      const torch::Tensor& embed,
                                                      at::Generator& gen) {
  LatentState prior = ImgStep(prev, action, gen);
  auto x = F::elu(obs1(torch::cat({prior.deter, embed}, -1)));
  LatentState post = Split(obs2(x), prior.deter, gen);
  return {post, prior};
}

Observed Observe(Rssm& rssm, const torch::Tensor& embed, const torch::Tensor& action,
                 at::Generator& gen) {
  const int64_t t_len = embed.size(0);
  LatentState state = rssm->Initial(embed.size(1), embed.options());
  std::vector<LatentState> posts, priors;
  for (int64_t t = 0; t < t_len; ++t) {
    auto [post, prior] = rssm->ObsStep(state, action[t], embed[t], gen);
    posts.push_back(post);
    priors.push_back(prior);
    state = post;
  }
  return {Stack(posts), Stack(priors)};
}

ActorImpl::ActorImpl(int64_t features, const Hyper& h, int actions, bool is_discrete)
    : discrete(is_discrete),
      action_dim(actions),
      mean_scale(h.action_mean_scale),
      raw_init_std(std::log(std::expm1(h.action_init_std))) {
  net = register_module(
      "net", DenseHead(features, h.actor_layers, h.units, discrete ? actions : 2 * actions));
}

torch::Tensor ActorImpl::Sample(const torch::Tensor& features, at::Generator& gen) {
  auto out = net(features);
  if (discrete) return StraightThroughOneHot(out, gen);
  auto parts = out.chunk(2, -1);
  auto mean = mean_scale * torch::tanh(parts[0] / mean_scale);
  auto std = F::softplus(parts[1] + raw_init_std) + kActorMinStd;
  return torch::tanh(mean + std * Randn(mean, gen));
}

torch::Tensor ActorImpl::Mode(const torch::Tensor& features, at::Generator& gen) {
  auto out = net(features);
  if (discrete) return F::one_hot(out.argmax(-1), action_dim).to(out.dtype());
  auto parts = out.chunk(2, -1);
  auto mean = mean_scale * torch::tanh(parts[0] / mean_scale);
  auto std = F::softplus(parts[1] + raw_init_std) + kActorMinStd;
  // [S, N, A] pre-tanh draws; the density of tanh(x) is N(x) / |d tanh / dx|, whose log-Jacobian
  // is 2 (log 2 − x − softplus(−2x)) (tools.py TanhBijector).
  auto eps = torch::randn({kModeSamples, mean.size(0), mean.size(1)}, gen,
                          mean.options().device(torch::kCPU))
                 .to(mean.device());
  auto x = mean.unsqueeze(0) + std.unsqueeze(0) * eps;
  auto log_prob = (-0.5 * eps.pow(2) - torch::log(std).unsqueeze(0) - 0.5 * kLog2Pi).sum(-1) -
                  (2 * (std::log(2.0) - x - F::softplus(-2 * x))).sum(-1);
  auto best = log_prob.argmax(0);  // [N]: per row, which the reference takes from row 0 alone
  auto rows = torch::arange(mean.size(0), best.options());
  return torch::tanh(x.index({best, rows}));
}

Learner::Learner(const Shapes& shapes, DreamerFlavour flavour, const Hyper& h, torch::Device device,
                 uint64_t seed)
    : shapes_(shapes),
      flavour_(flavour),
      h_(h),
      device_(device),
      gen_(at::make_generator<at::CPUGeneratorImpl>(seed ^ 0x9e3779b97f4a7c15ULL)) {
  // The initialisers draw from torch's global generator: seeded per run, as the sac and der
  // learners do.
  torch::manual_seed(seed);
  const bool tia = flavour == DreamerFlavour::kTia;
  const int c = shapes.channels;
  const int a = shapes.action_dim;
  encoder_ = ConvEncoder(c, h.cnn_depth, h.precision);
  rssm_ = Rssm(h.stoch, h.deter, h.hidden, a, encoder_->embed_size());
  const int64_t feat = h.stoch + h.deter;
  decoder_ = ConvDecoder(feat, h.cnn_depth, tia ? 2 * c : c, h.precision);
  reward_ = DenseHead(feat, h.reward_layers, h.units, 1);
  value_ = DenseHead(feat, h.value_layers, h.units, 1);
  if (h.pcont) pcont_ = DenseHead(feat, h.pcont_layers, h.units, 1);
  actor_ = Actor(feat, h, a, shapes.discrete);
  std::vector<torch::nn::Module*> all = {encoder_.get(), rssm_.get(),  decoder_.get(),
                                         reward_.get(),  value_.get(), actor_.get()};
  if (pcont_) all.push_back(pcont_.get());
  if (tia) {
    // tia.yaml: the distractor RSSM's hidden layers are as wide as its deterministic state.
    disen_.encoder = ConvEncoder(c, h.disen_cnn_depth, h.precision);
    disen_.rssm =
        Rssm(h.disen_stoch, h.disen_deter, h.disen_deter, a, disen_.encoder->embed_size());
    const int64_t dfeat = h.disen_stoch + h.disen_deter;
    disen_.only_decoder = ConvDecoder(dfeat, h.disen_cnn_depth, c, h.precision);
    disen_.reward = DenseHead(dfeat, 2, h.units, 1);
    disen_.mask_decoder = ConvDecoder(dfeat, h.disen_cnn_depth, 2 * c, h.precision);
    disen_.mask_conv = torch::nn::Conv2d(torch::nn::Conv2dOptions(2 * c, 1, 1));
    for (torch::nn::Module* m : std::initializer_list<torch::nn::Module*>{
             disen_.encoder.get(), disen_.rssm.get(), disen_.only_decoder.get(),
             disen_.reward.get(), disen_.mask_decoder.get(), disen_.mask_conv.get()}) {
      all.push_back(m);
    }
  }
  for (auto* m : all) {
    InitLikeKeras(*m);
    m->to(device_);
  }
  if (tia) {
    model_params_ = ParamsOf({encoder_.get(), rssm_.get(), reward_.get(), Ptr(pcont_)});
    disen_params_ = ParamsOf({disen_.encoder.get(), disen_.rssm.get(), disen_.only_decoder.get()});
    decode_params_ = ParamsOf({decoder_.get(), disen_.mask_decoder.get(), disen_.mask_conv.get()});
    disen_reward_params_ = ParamsOf({disen_.reward.get()});
  } else {
    model_params_ =
        ParamsOf({encoder_.get(), rssm_.get(), decoder_.get(), reward_.get(), Ptr(pcont_)});
  }
  actor_params_ = ParamsOf({actor_.get()});
  value_params_ = ParamsOf({value_.get()});
  model_opt_ = AdamOver(model_params_, h.model_lr, h.adam_eps);
  actor_opt_ = AdamOver(actor_params_, h.actor_lr, h.adam_eps);
  value_opt_ = AdamOver(value_params_, h.value_lr, h.adam_eps);
  disen_opt_ = AdamOver(disen_params_, h.model_lr, h.adam_eps);
  decode_opt_ = AdamOver(decode_params_, h.model_lr, h.adam_eps);
  disen_reward_opt_ = AdamOver(disen_reward_params_, h.disen_reward_lr, h.adam_eps);
}

LatentState Learner::InitialState() const {
  return rssm_->Initial(1, torch::TensorOptions().device(device_));
}

torch::Tensor Learner::Preprocess(const torch::Tensor& frames) const {
  return frames.to(device_, torch::kFloat) / 255.0 - 0.5;
}

torch::Tensor Learner::Act(const torch::Tensor& obs, const torch::Tensor& prev_action, bool explore,
                           LatentState* state) {
  torch::NoGradGuard no_grad;
  auto embed = encoder_(Preprocess(obs));
  auto steps = rssm_->ObsStep(*state, prev_action.to(device_), embed, gen_);
  *state = steps.first;
  auto feat = Features(steps.first);
  return explore ? actor_->Sample(feat, gen_) : actor_->Mode(feat, gen_);
}

torch::Tensor Learner::Explore(const torch::Tensor& action, double amount) {
  torch::NoGradGuard no_grad;
  if (amount <= 0) return action;
  if (!shapes_.discrete) return torch::clamp(action + amount * Randn(action, gen_), -1, 1);
  auto draw = torch::rand({1}, gen_).item<double>();
  if (draw >= amount) return action;
  auto pick =
      torch::randint(shapes_.action_dim, {1}, gen_, torch::TensorOptions().dtype(torch::kLong));
  return F::one_hot(pick, shapes_.action_dim).to(action.options());
}

torch::Tensor Learner::WorldModelLoss(const Batch& b, Losses* out, LatentState* post) {
  const int64_t t_len = b.obs.size(0), batch = b.obs.size(1);
  auto frames = Preprocess(b.obs.flatten(0, 1));
  auto embed = encoder_(frames).view({t_len, batch, -1});
  Observed seq = Observe(rssm_, embed, b.action, gen_);
  auto feat = Features(seq.post).flatten(0, 1);
  auto image_ll = UnitNormalLogProb(decoder_(feat), frames, 1).mean();
  auto target_r = b.reward.flatten(0, 1).unsqueeze(-1);
  if (h_.clip_rewards) target_r = torch::tanh(target_r);
  auto reward_ll = UnitNormalLogProb(reward_(feat), target_r, 1).mean();
  auto loss = -image_ll - reward_ll;
  if (pcont_) {
    auto target_c = (h_.discount * b.discount).flatten(0, 1).unsqueeze(-1);
    auto pcont_ll = -h_.pcont_scale * F::binary_cross_entropy_with_logits(pcont_(feat), target_c);
    loss = loss - pcont_ll;
    out->pcont = -pcont_ll.item<double>();
  }
  auto kl = GaussianKl(seq.post.mean, seq.post.std, seq.prior.mean, seq.prior.std).mean();
  loss = loss + h_.kl_scale * FreeNats(kl, h_.free_nats);
  out->kl = kl.item<double>();
  out->image = -image_ll.item<double>();
  out->reward = -reward_ll.item<double>();
  out->model = loss.item<double>();
  *post = seq.post;
  return loss;
}

void Learner::TiaLosses(const Batch& b, Losses* out, LatentState* post, torch::Tensor* task,
                        torch::Tensor* disen, torch::Tensor* decode) {
  const int64_t t_len = b.obs.size(0), batch = b.obs.size(1);
  const int64_t c = shapes_.channels;
  auto frames = Preprocess(b.obs.flatten(0, 1));
  Observed main = Observe(rssm_, encoder_(frames).view({t_len, batch, -1}), b.action, gen_);
  Observed dis =
      Observe(disen_.rssm, disen_.encoder(frames).view({t_len, batch, -1}), b.action, gen_);
  auto feat = Features(main.post).flatten(0, 1);
  auto dfeat = Features(dis.post).flatten(0, 1);
  auto target_r = b.reward.flatten(0, 1).unsqueeze(-1);
  if (h_.clip_rewards) target_r = torch::tanh(target_r);
  // The adversarial head first, on the distractor's features as constants (dreamers.py:
  // num_reward_opt_iters steps of its own optimiser).
  const auto fixed = dfeat.detach();
  for (int i = 0; i < h_.num_reward_opt_iters; ++i) {
    auto nll = -UnitNormalLogProb(disen_.reward(fixed), target_r, 1).mean();
    disen_reward_opt_->zero_grad();
    nll.backward();
    ClipAndStep(disen_reward_opt_.get(), disen_reward_params_, h_.grad_clip);
    out->disen_reward = nll.item<double>();
  }
  // Then the updated head's likelihood with gradient into the distractor's features, which the
  // distractor's loss lowers.
  auto reward_like_disen = UnitNormalLogProb(disen_.reward(dfeat), target_r, 1).mean();
  auto main_out = decoder_(feat);
  auto dis_out = disen_.mask_decoder(dfeat);
  auto mask = torch::sigmoid(
      disen_.mask_conv(torch::cat({main_out.slice(1, c, 2 * c), dis_out.slice(1, c, 2 * c)}, 1)));
  auto joint = ComposeMasked(main_out.slice(1, 0, c), dis_out.slice(1, 0, c), mask);
  auto joint_ll = UnitNormalLogProb(joint, frames, 1).mean();
  auto only_ll = UnitNormalLogProb(disen_.only_decoder(dfeat), frames, 1).mean();
  auto reward_ll = UnitNormalLogProb(reward_(feat), target_r, 1).mean();
  auto kl = GaussianKl(main.post.mean, main.post.std, main.prior.mean, main.prior.std).mean();
  auto dkl = GaussianKl(dis.post.mean, dis.post.std, dis.prior.mean, dis.prior.std).mean();
  auto task_loss =
      h_.kl_scale * FreeNats(kl, h_.free_nats) - joint_ll - h_.reward_scale * reward_ll;
  if (pcont_) {
    auto target_c = (h_.discount * b.discount).flatten(0, 1).unsqueeze(-1);
    auto pcont_nll = h_.pcont_scale * F::binary_cross_entropy_with_logits(pcont_(feat), target_c);
    task_loss = task_loss + pcont_nll;
    out->pcont = pcont_nll.item<double>();
  }
  auto disen_loss = h_.disen_kl_scale * FreeNats(dkl, h_.free_nats) +
                    h_.disen_neg_rew_scale * reward_like_disen - joint_ll -
                    h_.disen_rec_scale * only_ll;
  *task = task_loss;
  *disen = disen_loss;
  *decode = task_loss + disen_loss;
  out->kl = kl.item<double>();
  out->disen_kl = dkl.item<double>();
  out->image = -joint_ll.item<double>();
  out->disen_image = -only_ll.item<double>();
  out->reward = -reward_ll.item<double>();
  out->model = task_loss.item<double>();
  *post = main.post;
}

std::pair<torch::Tensor, torch::Tensor> Learner::BehaviourLosses(const LatentState& start) {
  LatentState state = Detached(start);
  std::vector<torch::Tensor> feats;
  for (int i = 0; i < h_.horizon; ++i) {
    auto action = actor_->Sample(Features(state).detach(), gen_);
    state = rssm_->ImgStep(state, action, gen_);
    feats.push_back(Features(state));
  }
  auto imag = torch::stack(feats);  // [H, N, F]: the imagined states after each action
  const int64_t hz = h_.horizon;
  auto reward = reward_(imag).squeeze(-1);
  auto value = value_(imag).squeeze(-1);
  auto pcont =
      pcont_ ? torch::sigmoid(pcont_(imag)).squeeze(-1) : torch::full_like(reward, h_.discount);
  auto returns = LambdaReturn(reward.slice(0, 0, hz - 1), value.slice(0, 0, hz - 1),
                              pcont.slice(0, 0, hz - 1), value[hz - 1], h_.lambda);
  // [1, γ_0, γ_0 γ_1, ...]: the chance of reaching each step, as a constant weight.
  auto weights =
      torch::cumprod(
          torch::cat({torch::ones_like(pcont.slice(0, 0, 1)), pcont.slice(0, 0, hz - 2)}), 0)
          .detach();
  auto actor_loss = -(weights * returns).mean();
  auto value_pred = value_(imag.detach()).slice(0, 0, hz - 1);
  auto value_loss =
      -(weights * UnitNormalLogProb(value_pred, returns.detach().unsqueeze(-1), 2)).mean();
  return {actor_loss, value_loss};
}

Losses Learner::Update(const Batch& batch) {
  Losses out;
  LatentState post;
  const bool tia = flavour_ == DreamerFlavour::kTia;
  torch::Tensor task, disen, decode;
  if (tia) {
    TiaLosses(batch, &out, &post, &task, &disen, &decode);
  } else {
    task = WorldModelLoss(batch, &out, &post);
  }
  // With a learned continuation, the last step's posterior starts no rollout (dreamer.py).
  LatentState start = Flatten(pcont_ ? DropLast(post) : post);
  auto [actor_loss, value_loss] = BehaviourLosses(start);
  // Every gradient from the same parameters, then every step.
  SetGrads(task, model_params_);
  if (tia) {
    SetGrads(disen, disen_params_);
    SetGrads(decode, decode_params_);
  }
  SetGrads(actor_loss, actor_params_);
  SetGrads(value_loss, value_params_);
  ClipAndStep(model_opt_.get(), model_params_, h_.grad_clip);
  ClipAndStep(disen_opt_.get(), disen_params_, h_.grad_clip);
  ClipAndStep(decode_opt_.get(), decode_params_, h_.grad_clip);
  ClipAndStep(actor_opt_.get(), actor_params_, h_.grad_clip);
  ClipAndStep(value_opt_.get(), value_params_, h_.grad_clip);
  out.actor = actor_loss.item<double>();
  out.value = value_loss.item<double>();
  return out;
}

std::vector<std::pair<std::string, torch::Tensor>> Learner::Views(const torch::Tensor& obs,
                                                                  const torch::Tensor& actions) {
  torch::NoGradGuard no_grad;
  const int64_t t_len = obs.size(0), batch = obs.size(1), c = shapes_.channels;
  auto frames = Preprocess(obs.flatten(0, 1));
  auto action = actions.to(device_);
  Observed main = Observe(rssm_, encoder_(frames).view({t_len, batch, -1}), action, gen_);
  auto feat = Features(main.post).flatten(0, 1);
  // Decoded means are in the frames' [−0.5, 0.5] scale.
  const auto image = [](const torch::Tensor& x) {
    return ((x + 0.5).clamp(0, 1) * 255).round().to(torch::kUInt8).to(torch::kCPU);
  };
  if (flavour_ != DreamerFlavour::kTia) return {{"reconstruction", image(decoder_(feat))}};
  Observed dis =
      Observe(disen_.rssm, disen_.encoder(frames).view({t_len, batch, -1}), action, gen_);
  auto dfeat = Features(dis.post).flatten(0, 1);
  auto main_out = decoder_(feat);
  auto dis_out = disen_.mask_decoder(dfeat);
  auto mask = torch::sigmoid(
      disen_.mask_conv(torch::cat({main_out.slice(1, c, 2 * c), dis_out.slice(1, c, 2 * c)}, 1)));
  auto task = main_out.slice(1, 0, c), distractor = dis_out.slice(1, 0, c);
  return {
      {"joint", image(ComposeMasked(task, distractor, mask))},
      {"task", image(task)},
      {"distractor", image(distractor)},
      {"mask",
       (mask * 255).round().to(torch::kUInt8).expand({-1, 3, -1, -1}).contiguous().to(torch::kCPU)},
      {"distractor alone", image(disen_.only_decoder(dfeat))}};
}

TorchParts Learner::Parts() {
  TorchParts p;
  p.modules = {{"encoder", encoder_.get()}, {"rssm", rssm_.get()},   {"decoder", decoder_.get()},
               {"reward", reward_.get()},   {"value", value_.get()}, {"actor", actor_.get()}};
  if (pcont_) p.modules.emplace_back("pcont", pcont_.get());
  if (flavour_ == DreamerFlavour::kTia) {
    p.modules.insert(p.modules.end(), {{"disen_encoder", disen_.encoder.get()},
                                       {"disen_rssm", disen_.rssm.get()},
                                       {"disen_only_decoder", disen_.only_decoder.get()},
                                       {"disen_reward", disen_.reward.get()},
                                       {"disen_mask_decoder", disen_.mask_decoder.get()},
                                       {"disen_mask_conv", disen_.mask_conv.get()}});
  }
  const std::pair<const char*, torch::optim::Adam*> opts[] = {
      {"model", model_opt_.get()},   {"actor", actor_opt_.get()},
      {"value", value_opt_.get()},   {"disen", disen_opt_.get()},
      {"decode", decode_opt_.get()}, {"disen_reward", disen_reward_opt_.get()}};
  for (const auto& [name, opt] : opts) {
    if (opt) p.optimisers.emplace_back(name, opt);
  }
  p.generators = {{"learner", &gen_}};
  return p;
}

std::string Learner::SaveState() { return SaveTorchParts(Parts()); }

void Learner::LoadState(const std::string& bytes) { LoadTorchParts(bytes, Parts()); }

int64_t Learner::ParameterCount() const {
  int64_t n = 0;
  for (const auto* group : {&model_params_, &actor_params_, &value_params_, &disen_params_,
                            &decode_params_, &disen_reward_params_}) {
    for (const auto& p : *group) n += p.numel();
  }
  return n;
}

}  // namespace eh::agents::dreamer
