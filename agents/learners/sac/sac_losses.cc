// The SAC family's encoder losses beside the critic's: the Baseline's heads over a latent
// rollout, SPR, the energy-contrastive and value-aware transitions, CURL, SAC-AE's
// reconstruction and DBC's bisimulation.
#include <fmt/format.h>

#include <cmath>

#include "agents/learners/common/autocast.h"
#include "agents/learners/sac/sac_init.h"
#include "agents/learners/sac/sac_learner.h"

namespace eh::agents::sac {
namespace {

namespace nn = torch::nn;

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

}  // namespace eh::agents::sac
