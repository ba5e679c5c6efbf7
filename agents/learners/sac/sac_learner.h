// The SAC learner in libtorch (SAC-AE style, pixel or state input) with the Baseline's optional
// latent transition and reward heads. Internal to the torch agents, their tests and benches:
// it includes torch headers, so keep it out of widely included headers.
#pragma once

#include <torch/torch.h>

#include <cstdint>
#include <nlohmann/json.hpp>
#include <string>

#include "agents/learners/common/input_shape.h"
#include "agents/learners/common/torch_state.h"
#include "agents/learners/sac/sac_agent.h"
#include "agents/sac/sac_flavours.h"
#include "agents/sac/sac_settings.h"
#include "common/status.h"

namespace eh::agents::sac {

/// The learner's input sizes and its action's dimension.
struct Shapes : InputShape {
  int action_dim = 1;
};

/// Loss values of one update (0 where the term is absent or not updated this step).
struct Losses {
  double critic = 0;
  double actor = 0;
  double alpha = 0;
  double transition = 0;
  double reward = 0;
  double contrastive = 0;
  double reconstruction = 0;
  double next_frame = 0;    ///< the Baseline + Reconstruction's next-frame loss
  double bisimulation = 0;  ///< DBC's bisimulation loss (before bisim_coef)
  double spr = 0;           ///< SPR's summed negative cosine similarity
  double value = 0;         ///< the value-aware transition loss
};

/// Conv stack (pixels) or MLP (state) → linear → layer norm (→ tanh): the latent s.
struct EncoderImpl : torch::nn::Module {
  EncoderImpl(const Shapes& shapes, const Hyper& h, bool tanh_out = true);
  /// Pixels are uint8 (divided by 255 here) or float; state is float.
  torch::Tensor forward(torch::Tensor x);
  /// The trunk's flattened output (the conv features), before the linear layer.
  torch::Tensor features(torch::Tensor x);
  /// Linear → layer norm (→ tanh) of features(): forward(x) is head(features(x)).
  torch::Tensor head(torch::Tensor features);
  /// Size of features()' rows.
  int64_t feature_size() const { return flat; }

  bool pixels;
  bool tanh_out;
  /// Of the conv stack and the linear layer over its features (always fp32 in state mode, which
  /// has no convs); the LayerNorm (and tanh) run in fp32.
  Precision precision;
  int64_t flat = 0;
  int64_t side_h = 0, side_w = 0;  ///< pixels: the last conv layer's output height and width
  torch::nn::Sequential trunk{nullptr};
  torch::nn::Linear fc{nullptr};
  torch::nn::LayerNorm norm{nullptr};
};
TORCH_MODULE(Encoder);

/// The actor's own linear + layer norm (→ tanh) over an encoder's features (Variant::actor_head).
struct LatentHeadImpl : torch::nn::Module {
  LatentHeadImpl(int64_t in, int latent, bool tanh_out, Precision precision = Precision::kFp32);
  torch::Tensor forward(torch::Tensor features);

  bool tanh_out;
  Precision precision;  ///< of the linear layer (the encoder's: it reads the conv features)
  torch::nn::Linear fc{nullptr};
  torch::nn::LayerNorm norm{nullptr};
};
TORCH_MODULE(LatentHead);

/// SAC-AE's pixel decoder: linear → ReLU → [filters, side_h, side_w], then conv_layers − 1
/// transposed 3×3 convs of stride 1 with ReLU, and a last one of stride 2 back to the
/// observation's channels and size (decoder.py PixelDecoder); no output activation.
struct DecoderImpl : torch::nn::Module {
  DecoderImpl(const Shapes& shapes, const Hyper& h, int64_t side_h, int64_t side_w);
  torch::Tensor forward(torch::Tensor latent);

  int64_t filters, side_h, side_w;
  Precision precision;  ///< of the transposed convs
  torch::nn::Linear fc{nullptr};
  torch::nn::Sequential deconvs{nullptr};
};
TORCH_MODULE(Decoder);

/// The paper's next-frame decoder (agent_sac_reconstruction.py obs_dec_fc and
/// multistep_utils.py conv_mlp_decoder, depth 2): linear → [32, s, s] without activation, then
/// three transposed 3×3 convs of stride 2 (ReLU after the first two) to the observation's
/// channels; s and the output paddings are solved from the image (84: 9 → 20 → 41 → 84, paddings
/// 1, 0, 1 as the reference's).
struct NextFrameDecoderImpl : torch::nn::Module {
  NextFrameDecoderImpl(const Shapes& shapes, int latent, Precision precision);
  torch::Tensor forward(torch::Tensor latent);

  Precision precision;  ///< of the transposed convs
  int64_t side_h, side_w;
  torch::nn::Linear fc{nullptr};
  torch::nn::Sequential deconvs{nullptr};
};
TORCH_MODULE(NextFrameDecoder);

/// DBC's probabilistic transition model (transition_model.py ProbabilisticTransitionModel):
/// [z, a] → linear → LayerNorm → ReLU, then a linear mean and a linear σ through a sigmoid scaled
/// to (kMinSigma, kMaxSigma).
struct GaussianTransitionImpl : torch::nn::Module {
  /// σ's bounds (transition_model.py's min_sigma and max_sigma defaults).
  static constexpr double kMinSigma = 1e-4;
  static constexpr double kMaxSigma = 10;  ///< see kMinSigma
  GaussianTransitionImpl(int latent, int action_dim, int width);
  /// The mean and σ of the next latent, each [N, latent].
  std::pair<torch::Tensor, torch::Tensor> forward(torch::Tensor latent_action);

  torch::nn::Linear fc{nullptr}, fc_mu{nullptr}, fc_sigma{nullptr};
  torch::nn::LayerNorm norm{nullptr};
};
TORCH_MODULE(GaussianTransition);

/// A ReLU MLP with `layers` linear layers (layers-1 hidden of width `hidden`).
torch::nn::Sequential Mlp(int in, int hidden, int out, int layers);

/// One training batch on the learner's device: obs/next_obs uint8 pixels or float state;
/// obs_pos, for Variant::contrastive, a second independently augmented view of obs. The
/// rollout learners (Variant::horizon > 1) also get the K steps after obs: future_obs
/// [K, N, ...] (future_obs[0] is next_obs), future_action [K, N, A] (future_action[0] is action)
/// and future_reward [K, N, 1]. next_mask, for Variant::relevant_only, is next_obs's relevance
/// mask as floats in {0, 1}, one channel per stacked frame [N, frames, H, W].
struct Batch {
  torch::Tensor obs, action, reward, discount, next_obs, obs_pos;
  /// Variant::drq: second, independent draws of the augmentation of obs and next_obs.
  torch::Tensor obs_aug, next_obs_aug;
  torch::Tensor future_obs, future_action, future_reward;
  torch::Tensor next_mask;
};

/// Networks, optimisers and the update rule.
class Learner {
 public:
  /// Seeds torch's global generator with `seed` before building the networks (so weights are a
  /// function of the seed), and keeps its own CPU generator for policy noise.
  Learner(const Shapes& shapes, const Variant& variant, const Hyper& h, torch::Device device,
          uint64_t seed);

  /// One gradient step, in the paper's order: the critic (and encoder) every call; then the
  /// Baseline's heads and the encoder on their own optimisers; actor and α every
  /// actor_update_every; target EMA every target_update_every; then CURL's contrastive step
  /// (curl_sac.py's order) or SAC-AE's reconstruction step every decoder_update_every
  /// (sac_ae.py's order). DBC's step (model and bisimulation losses on the encoder's and the
  /// models' optimisers) comes right after the critic's, as bisim_agent.py update does.
  Losses Update(const Batch& b);

  /// Action in [-1, 1]^A for one observation batch (mean when deterministic), as float CPU.
  torch::Tensor Act(const torch::Tensor& obs, bool deterministic);

  /// The actor's loss on `obs` (latent detached from the encoder) — exposed for tests.
  torch::Tensor ActorLoss(const torch::Tensor& obs, torch::Tensor* log_prob);

  /// target ← (1 − τ) target + τ online for the critic heads and the encoder.
  void SoftUpdateTargets();

  /// The critic's loss (filled into `losses`).
  torch::Tensor CriticLoss(const Batch& b, Losses* losses);
  /// The soft Bellman target r + γ (min Q̄(s', a') − α log π(a'|s')) with a' ~ π(·|s'), for the
  /// view `next_obs` of the batch's s' (no gradient).
  torch::Tensor SoftTarget(const torch::Tensor& next_obs, const Batch& b);
  /// The critic's error on the view `obs` of s: MSE(Q1(s, a), target) + MSE(Q2(s, a), target).
  torch::Tensor QLoss(const torch::Tensor& obs, const torch::Tensor& action,
                      const torch::Tensor& target);

  /// The Baseline's head losses on a fresh encoding of the batch (transition onto the detached
  /// encoding of s', reward, and with Variant::next_frame_reconstruction the squared error of
  /// the frames decoded from P(s, a) to s' in raw pixel values, as the paper's code computes it),
  /// filled into `losses`; 0 for plain SAC.
  torch::Tensor AuxiliaryLoss(const Batch& b, Losses* losses);

  /// P rolled out from z0 [N, L] under actions [K, N, A]: the predictions ẑ_1..ẑ_K, [K, N, L].
  torch::Tensor Rollout(const torch::Tensor& z0, const torch::Tensor& actions);

  /// SPR's loss: −Σ_k mean_i cos(projection(prediction(ẑ_k)), target_projection(
  /// target_encoder(s_{t+k}))), the target side without gradient (Variant::spr). Call after
  /// SprFollow. Filled into `losses`.
  torch::Tensor SprLoss(const Batch& b, Losses* losses);

  /// SPR's moving copies: target ← (1 − spr_target_tau) target + spr_target_tau online for the
  /// encoder and the projection (1, the reference's setting, copies them).
  void SprFollow();

  /// The contrastive energy 0.5/σ²·Σ_d (x − y)² per row, as agent_sac_contrastive.py energy.
  torch::Tensor Energy(const torch::Tensor& x, const torch::Tensor& y) const;

  /// The Baseline + Contrastive's loss on z = f(obs): Energy(P(z, a), f(s')) averaged, plus the
  /// hinge on Energy(z, z[perm]) averaged; both sides carry gradient, as in the reference.
  torch::Tensor EnergyContrastiveLoss(const torch::Tensor& z, const torch::Tensor& next_z,
                                      const torch::Tensor& action, const torch::Tensor& perm);

  /// The value-aware loss: MSE of min Q(P(f(s), a), a'') − α log π(a''|s') to the soft value
  /// min Q(f(s'), a') − α log π(a'|s') (a', a'' two policy samples at s'; the target side and
  /// the policy samples without gradient). Filled into `losses`.
  torch::Tensor ValueAwareLoss(const Batch& b, Losses* losses);

  /// The next-frame decoder's loss of `decoded` against the frames `target` (raw pixel values):
  /// the mean squared error, or with Variant::relevant_only the squared error summed over the
  /// pixels `mask` marks (each frame's mask covering its three colour channels) divided by
  /// their count (at least 1).
  torch::Tensor NextFrameLoss(const torch::Tensor& decoded, const torch::Tensor& target,
                              const torch::Tensor& mask) const;

  /// CURL's logits: z_a W z_posᵀ, each row minus its maximum (curl_sac.py compute_logits).
  torch::Tensor ContrastiveLogits(const torch::Tensor& z_anchor, const torch::Tensor& z_pos);

  /// CURL's InfoNCE loss: cross-entropy of ContrastiveLogits(encoder(obs), target_encoder(
  /// obs_pos)) against the diagonal (the positive of row i is column i); the key side carries
  /// no gradient. Filled into `losses`.
  torch::Tensor ContrastiveLoss(const Batch& b, Losses* losses);

  /// SAC-AE's reconstruction target for uint8 frames (utils.preprocess_obs, bits = 5): each value
  /// floored to 5 bits, scaled to [0, 1), plus uniform noise of one bin (from the learner's
  /// generator), minus 0.5.
  torch::Tensor ReconstructionTarget(const torch::Tensor& obs);

  /// SAC-AE's autoencoder loss on the batch's observations: mean squared error between the
  /// decoder's output from encoder(obs) and ReconstructionTarget(obs), plus
  /// decoder_latent_lambda × mean(½‖z‖²). Filled into `losses`.
  torch::Tensor ReconstructionLoss(const Batch& b, Losses* losses);

  /// DBC's bisimulation target per latent dimension: smooth-L1(r_i, r_j) + γ·sqrt((μ_i − μ_j)² +
  /// (σ_i − σ_j)²), the rewards [N, 1] broadcast over the latent, as bisim_agent.py
  /// update_encoder computes it (the W₂ distance of diagonal Gaussians, per dimension).
  static torch::Tensor BisimTarget(const torch::Tensor& r_i, const torch::Tensor& r_j,
                                   const torch::Tensor& mu_i, const torch::Tensor& sigma_i,
                                   const torch::Tensor& mu_j, const torch::Tensor& sigma_j,
                                   double discount);

  /// DBC's matching term: mean((smooth-L1(z_i, z_j) − target)²) over the batch and the latent.
  static torch::Tensor BisimMatch(const torch::Tensor& z_i, const torch::Tensor& z_j,
                                  const torch::Tensor& target);

  /// DBC's bisimulation loss on the batch with j = perm[i]: z = encoder(obs) carries the gradient
  /// on both sides; the transition model's prediction from z runs without gradient, as in the
  /// reference. Filled into `losses`.
  torch::Tensor BisimulationLoss(const Batch& b, const torch::Tensor& perm, Losses* losses);

  /// BisimulationLoss on a given encoding z = encoder(b.obs), so one encoder pass serves both of
  /// DBC's losses.
  torch::Tensor BisimulationLossOn(const torch::Tensor& z, const Batch& b,
                                   const torch::Tensor& perm, Losses* losses);

  /// DBC's Gaussian transition loss: mean(½((μ − target)/σ)² + log σ).
  static torch::Tensor GaussianTransitionLoss(const torch::Tensor& mu, const torch::Tensor& sigma,
                                              const torch::Tensor& target);

  /// DBC's model loss (bisim_agent.py update_transition_reward_model): GaussianTransitionLoss of
  /// the prediction from encoder(obs) against the detached encoder(next_obs), plus the squared
  /// error of the reward decoder's output on a sample μ + σ·ε (ε from the learner's generator)
  /// to the reward. Filled into `losses`.
  torch::Tensor DbcModelLoss(const Batch& b, Losses* losses);

  /// DbcModelLoss on a given encoding z = encoder(b.obs).
  torch::Tensor DbcModelLossOn(const torch::Tensor& z, const Batch& b, Losses* losses);

  /// A uniformly random permutation of 0..n−1 from the learner's generator, on its device.
  torch::Tensor Permutation(int64_t n);

  /// The latent the actor reads for `obs`: its own head over the detached conv features
  /// (Variant::actor_head) or the critic's latent, detached.
  torch::Tensor ActorLatent(const torch::Tensor& obs);

  /// The current temperature α.
  double alpha() const { return log_alpha_.exp().item<double>(); }

  /// The learner's complete state as checkpoint bytes: every network and target, every
  /// optimiser's moments, α, its generator (and torch's global one) and the update count.
  std::string SaveState();

  /// Restores SaveState's bytes into a learner built with the same arguments, so its next update
  /// is the one the saved learner would have made. Throws c10::Error on a mismatch.
  void LoadState(const std::string& bytes);

  Encoder encoder{nullptr}, target_encoder{nullptr};
  torch::nn::Sequential actor{nullptr}, q1{nullptr}, q2{nullptr}, q1_target{nullptr},
      q2_target{nullptr};
  torch::nn::Sequential transition{nullptr}, reward{nullptr};
  LatentHead actor_head{nullptr};                 ///< Variant::actor_head only
  torch::Tensor W;                                ///< CURL's bilinear similarity [latent, latent]
  Decoder decoder{nullptr};                       ///< Variant::reconstruction only
  NextFrameDecoder next_frame_decoder{nullptr};   ///< Variant::next_frame_reconstruction only
  GaussianTransition dbc_transition{nullptr};     ///< Variant::bisimulation only
  torch::nn::Sequential reward_decoder{nullptr};  ///< Variant::bisimulation only
  /// Variant::spr only: the projection g, the prediction q and the moving copies of the encoder
  /// and of g (agent_sac_SPR.py online_projection, online_prediction, moving_encoder,
  /// moving_projection).
  torch::nn::Sequential projection{nullptr}, prediction{nullptr}, target_projection{nullptr};
  Encoder spr_target_encoder{nullptr};

 private:
  /// The encoders, actor and critics (and the actor's own head), initialised as SAC-AE / CURL.
  void BuildSacNetworks();
  /// The variant's own networks: CURL's W, the decoders, DBC's models, the Baseline's heads.
  void BuildFamilyNetworks();
  /// Moves every network to the device, copies the targets from the online networks and freezes
  /// them, and makes the temperature.
  void PlaceAndCopyTargets();
  /// One Adam per parameter group, as each reference groups them.
  void BuildOptimisers();
  /// What SaveState and LoadState hold, by name.
  TorchParts Parts();
  /// The encodings of the K future observations [K, N, ...] as [K, N, L].
  torch::Tensor EncodeSteps(Encoder& enc, const torch::Tensor& steps);
  /// The heads' step: the Baseline's, SPR's, the contrastive or the value-aware loss on the
  /// encoder's and the heads' optimisers.
  void HeadsStep(const Batch& b, Losses* losses);
  /// Tanh-squashed Gaussian sample and its log-probability (with the tanh correction).
  std::pair<torch::Tensor, torch::Tensor> Sample(const torch::Tensor& latent);
  std::pair<torch::Tensor, torch::Tensor> MeanLogStd(const torch::Tensor& latent);

  Shapes shapes_;
  Variant variant_;
  Hyper h_;
  torch::Device device_;
  at::Generator gen_;
  torch::Tensor log_alpha_;
  double target_entropy_;
  int64_t steps_ = 0;
  std::unique_ptr<torch::optim::Adam> critic_opt_, actor_opt_, alpha_opt_;
  /// The heads' step: the encoder and the heads, each on its own Adam (null for plain SAC).
  std::unique_ptr<torch::optim::Adam> aux_encoder_opt_, heads_opt_;
  /// CURL's step: one Adam over the encoder, one over W and the encoder (curl_sac.py's
  /// encoder_optimizer and cpc_optimizer; each keeps its own moments of the encoder).
  std::unique_ptr<torch::optim::Adam> curl_encoder_opt_, cpc_opt_;
  /// SAC-AE's step: one Adam over the encoder, one over the decoder with weight decay
  /// (sac_ae.py's encoder_optimizer and decoder_optimizer).
  std::unique_ptr<torch::optim::Adam> ae_encoder_opt_, decoder_opt_;
  /// DBC's step: one Adam over the encoder, one over the transition model and the reward decoder
  /// (bisim_agent.py's encoder_optimizer and decoder_optimizer).
  std::unique_ptr<torch::optim::Adam> dbc_encoder_opt_, dbc_model_opt_;
};

}  // namespace eh::agents::sac
