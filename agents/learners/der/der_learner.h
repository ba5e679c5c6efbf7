// Data-efficient Rainbow (van Hasselt et al. 2019) in libtorch: factorised-Gaussian noisy linear
// layers, a dueling C51 head, n-step double-Q distributional targets and prioritised-replay
// weights, with the Baseline's optional latent transition and reward heads. Each of noisy layers,
// dueling, double Q and C51 can be switched off (OTR, DrQ), as Dopamine's full Rainbow agent
// does. Internal to the torch agents and their tests: it includes torch headers.
#pragma once

#include <torch/torch.h>

#include <cstdint>
#include <nlohmann/json.hpp>
#include <vector>

#include "agents/der/der_flavours.h"
#include "agents/learners/common/input_shape.h"
#include "agents/learners/common/torch_state.h"
#include "common/status.h"

namespace eh::agents::der {

/// The learner's input sizes and its number of actions.
struct Shapes : InputShape {
  int num_actions = 2;
};

/// A linear layer y = (μ_w + σ_w ⊙ ε_w) x + μ_b + σ_b ⊙ ε_b with factorised Gaussian noise
/// (Fortunato et al. 2018): ε_w = f(ε_out) f(ε_in)ᵀ, ε_b = f(ε_out), f(x) = sign(x)·√|x|.
/// In eval mode (Module::eval()) it uses the means only. Built without noise it is a plain linear
/// layer (Dopamine's dense layers: Glorot-uniform weights, zero bias) with no σ or ε at all.
struct NoisyLinearImpl : torch::nn::Module {
  /// A layer of `in` → `out` with σ0 = `std0`; μ from torch's global generator, ε zero. With
  /// `noisy` false, a plain layer.
  NoisyLinearImpl(int in, int out, double std0, bool noisy = true);
  /// Noisy weights in training mode, the means in eval mode.
  torch::Tensor forward(const torch::Tensor& x);
  /// Draws new ε from `gen` (a CPU generator, so the noise is a function of its seed).
  void ResetNoise(at::Generator& gen);
  /// The layer with its means only, whatever the mode (SPR's projections, `eval_mode=True`).
  torch::Tensor Mean(const torch::Tensor& x);

  int in_features, out_features;  ///< layer sizes
  bool noisy;                     ///< false: a plain linear layer (σ and ε undefined)
  /// Learned means and scales (parameters) and the current noise (buffers, not trained).
  torch::Tensor weight_mu, weight_sigma, bias_mu, bias_sigma, weight_eps, bias_eps;
};
TORCH_MODULE(NoisyLinear);

/// Encoder (DER's or the Nature DQN conv stack, or a state MLP) → dueling (or one) noisy (or
/// plain) streams → logits over atoms for every action, [batch, actions, atoms]; one "atom",
/// Q itself, when not distributional.
struct NetworkImpl : torch::nn::Module {
  /// The DER network for `shapes` with the widths of `h`. `spr`: Dopamine's SPRNetwork instead
  /// (spr_networks.py): the Nature stack with SAME padding and Glorot-uniform kernels, latents
  /// renormalised to [0, 1] per sample, and one shared noisy projection (spr_hidden wide, the
  /// projection SPR predicts through) under final-layer value and advantage heads.
  NetworkImpl(const Shapes& shapes, const Hyper& h, bool spr = false);
  /// The encoder's output before flattening: [B, C, H, W] for pixels (SPR's transition model
  /// works on it), [B, F] for state; renormalised in the SPR network.
  torch::Tensor Latent(torch::Tensor x);
  /// The encoder's output, flattened: the latent the Baseline's heads work on. Pixels are uint8
  /// (divided by 255 here) or float; state is float.
  torch::Tensor Features(torch::Tensor x);
  /// Dueling combination V + A − mean(A) per atom (or the one stream's output), [B, A, atoms].
  torch::Tensor Logits(const torch::Tensor& features);
  /// Log-softmax of Logits over atoms (distributional networks).
  torch::Tensor LogProbs(const torch::Tensor& features);
  /// LogProbs(Features(x)).
  torch::Tensor forward(torch::Tensor x) { return LogProbs(Features(std::move(x))); }
  /// New noise in every noisy layer.
  void ResetNoise(at::Generator& gen);

  bool pixels;              ///< conv encoder on uint8 images, else an MLP on state
  bool dueling;             ///< value and advantage streams, else advantage_* alone gives Q
  bool spr;                 ///< SPRNetwork: adv_hidden is the shared projection, no value_hidden
  int num_actions, atoms;   ///< output shape per sample (atoms 1 when not distributional)
  Precision precision;      ///< of the conv stack (always fp32 in state mode, which has none)
  int64_t feature_dim = 0;  ///< width of Features(): 576 for 84×84 pixels, state_hidden for state
  torch::nn::Sequential encoder{nullptr};  ///< conv stack or state MLP (not noisy)
  /// The dueling streams: value F → hidden → atoms, advantage F → hidden → actions × atoms
  /// (without dueling, the advantage stream alone, and no value stream).
  NoisyLinear value_hidden{nullptr}, value_out{nullptr}, adv_hidden{nullptr}, adv_out{nullptr};
};
TORCH_MODULE(Network);

/// CURL-Rainbow's contrastive head on the encoder's features (aravindsrinivas/curl_rainbow,
/// model.py): z = LN(relu(LN(x W_h + b_h)) W_c + b_c), LayerNorms without learned parameters, and
/// the bilinear W of the similarity qᵀ W k. Weights start U[0, 1), biases 0, as there.
struct ContrastiveHeadImpl : torch::nn::Module {
  /// A head from `features` inputs through `hidden` to `out` (CURL-Rainbow: 576, 256, 128).
  ContrastiveHeadImpl(int64_t features, int hidden, int out);
  /// z for features [B, features]: [B, out].
  torch::Tensor forward(const torch::Tensor& features);

  torch::Tensor w_h, b_h, w_c, b_c;  ///< the two affine maps
  torch::Tensor w;                   ///< bilinear similarity matrix, [out, out]
};
TORCH_MODULE(ContrastiveHead);

/// CURL-Rainbow's InfoNCE loss between anchors `q` [B, D] and keys `k` [B, D] under the bilinear
/// `w`: logits q W kᵀ, less each row's maximum, times `scale` (0.1 there), cross-entropy with the
/// diagonal as the positives.
torch::Tensor CurlLoss(const torch::Tensor& q, const torch::Tensor& k, const torch::Tensor& w,
                       double scale);

/// SPR's loss per sample (spr_agent.py): the mean over the K steps of ‖p/‖p‖ − t/‖t‖‖², each
/// step times `mask` [K, B]; `predictions` and `targets` are [K, B, D].
torch::Tensor SprLoss(const torch::Tensor& predictions, const torch::Tensor& targets,
                      const torch::Tensor& mask);

/// SPR's renormalisation (spr_networks.py `renormalize`): each sample's values mapped to [0, 1]
/// by its own minimum and maximum (+1e-5 against a constant sample).
torch::Tensor Renormalize(const torch::Tensor& x);

/// One training batch on the learner's device.
struct Batch {
  torch::Tensor obs;       ///< [B, ...] uint8 pixels or float state
  torch::Tensor action;    ///< [B] int64
  torch::Tensor reward;    ///< [B] n-step discounted (clipped) reward sum
  torch::Tensor discount;  ///< [B] bootstrap factor γ^m × env discounts
  torch::Tensor next_obs;  ///< observation n steps later
  torch::Tensor weight;    ///< [B] importance-sampling weights (ones without prioritisation)
  // The Baseline's heads only (undefined otherwise): the one-step successor and reward.
  torch::Tensor next1_obs, reward1;
  // curl-discrete only: two independent augmentations of obs, the anchor's and the key's.
  torch::Tensor view_q, view_k;
  // spr-discrete only: the K observations after obs [K, B, ...], the actions a_t..a_{t+K-1}
  // [K, B] and which steps are in the sample's episode [K, B].
  torch::Tensor seq_obs, seq_action, seq_mask;
};

/// Loss values of one update and the new priorities of its samples.
struct Losses {
  /// IS-weighted mean cross-entropy to the projected target (C51), or Huber TD loss (DQN)
  double distributional = 0;
  double transition = 0;
  double reward = 0;
  double contrastive = 0;         ///< curl-discrete: the InfoNCE loss (before its weight)
  double spr = 0;                 ///< spr-discrete: the SPR loss (before its weight)
  std::vector<float> priorities;  ///< per-sample loss (before IS weighting)
};

/// Projects the distribution `probs` [B, atoms] on the fixed support, shifted to r + d·z, back
/// onto the support (Bellemare et al. 2017, Algorithm 1): the C51 target.
torch::Tensor ProjectDistribution(const torch::Tensor& probs, const torch::Tensor& reward,
                                  const torch::Tensor& discount, double v_min, double v_max);

/// Networks, optimiser and the DER update rule.
class Learner {
 public:
  /// Seeds torch's global generator with `seed` before building the networks (so weights are a
  /// function of the seed) and keeps its own CPU generator for the noisy layers. The Baseline
  /// adds the transition P(z, a) → ẑ' and reward R(ẑ') heads on the encoder's latent; CURL its
  /// contrastive head and a momentum copy of the network and head.
  Learner(const Shapes& shapes, DerFlavour flavour, const Hyper& h, torch::Device device,
          uint64_t seed);

  /// One gradient step on `b`; the target network is copied every target_update_period updates.
  Losses Update(const Batch& b);

  /// The n-step bootstrap target of `b` (no gradient): the projected C51 distribution [B, atoms]
  /// of the next action's, or DQN's r + d·Q_target(s', a*) [B]; a* by the online network with
  /// double Q, else by the target.
  torch::Tensor Target(const Batch& b);

  /// Q-values [B, actions] of `net` at `obs`: the expectation over the support, or the DQN
  /// output.
  torch::Tensor Q(Network& net, const torch::Tensor& obs);

  /// Q-values [B, actions] from a network's Logits.
  torch::Tensor QOf(const torch::Tensor& logits);

  /// Greedy action under the expected Q: with the current noise when `explore`, else with the
  /// noisy layers' means.
  int Act(const torch::Tensor& obs, bool explore);

  /// New noise for the online network (DER: every agent step).
  void ResetNoise();

  /// target ← online (hard copy).
  void CopyTarget();

  /// Updates done so far.
  int64_t updates() const { return updates_; }

  /// The support z_1..z_atoms on the device.
  const torch::Tensor& support() const { return support_; }

  /// The learner's complete state as checkpoint bytes: online and target networks (noise
  /// included), the heads, Adam's moments, its generator (and torch's global one), the count.
  std::string SaveState();

  /// Restores SaveState's bytes into a learner built with the same arguments. Throws c10::Error
  /// on a mismatch.
  void LoadState(const std::string& bytes);

  Network online{nullptr}, target{nullptr};  ///< the learned network and its periodic copy
  /// The Baseline's heads (null for plain DER).
  torch::nn::Sequential transition{nullptr}, reward{nullptr};
  /// curl-discrete: the online contrastive head, and the momentum (EMA) copies of the network
  /// and head that encode the keys (null otherwise).
  ContrastiveHead curl_head{nullptr}, momentum_head{nullptr};
  Network momentum{nullptr};

  /// momentum ← τ·online + (1 − τ)·momentum over the network and the head (CURL: τ = 0.001).
  void FollowMomentum(double tau);

  /// spr-discrete: the transition model's K latents from `latent` [B, ...] under `actions`
  /// [K, B], each renormalised: [K, B, ...].
  torch::Tensor SprRollout(const torch::Tensor& latent, const torch::Tensor& actions);

  /// spr-discrete: the transition model (two 3×3 convolutions on the latent and the actions'
  /// one-hot planes, or two linear layers in state mode) and the predictor (null otherwise).
  torch::nn::Sequential spr_transition{nullptr};
  torch::nn::Linear spr_predictor{nullptr};

 private:
  Shapes shapes_;
  Hyper h_;
  torch::Device device_;
  at::Generator gen_;
  torch::Tensor support_;
  int64_t updates_ = 0;
  std::vector<torch::Tensor> params_;
  /// What SaveState and LoadState hold, by name.
  TorchParts Parts();
  std::unique_ptr<torch::optim::Adam> opt_;
};

}  // namespace eh::agents::der
