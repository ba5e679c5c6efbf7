// Dreamer's and TIA's networks and update in libtorch: the recurrent state-space model (RSSM),
// the conv encoder and decoders, the dense heads, the tanh-normal or one-hot actor, imagination
// and the λ-returns. Internal to the torch agents, their tests and benches.
#pragma once

#include <torch/torch.h>

#include <cstdint>
#include <string>
#include <vector>

#include "agents/dreamer/dreamer_settings.h"
#include "agents/learners/common/torch_state.h"

namespace eh::agents::dreamer {

/// What the learner sees: square RGB frames of kImageSize and the action space.
struct Shapes {
  int channels = 3;
  int size = kImageSize;  ///< the frames' side after the cell's augmentation
  int action_dim = 1;     ///< continuous: the action's length; discrete: the number of actions
  bool discrete = false;  ///< one-hot actions (arcade) instead of [-1, 1]^action_dim
};

/// A batch of sequences, time-major, on the learner's device.
struct Batch {
  torch::Tensor obs;  ///< [T, B, C, H, W] uint8: the frames o_1..o_T
  torch::Tensor
      action;  ///< [T, B, A] float: the action that led to each frame (one-hot if discrete)
  torch::Tensor reward;    ///< [T, B] float: the reward received on arriving at each frame
  torch::Tensor discount;  ///< [T, B] float: 0 where the step into the frame terminated, else 1
};

/// Loss values of one update (0 where the term is absent).
struct Losses {
  double model = 0;         ///< the task world model's whole loss
  double kl = 0;            ///< KL(posterior ‖ prior), its batch-and-time mean before free nats
  double image = 0;         ///< negative image log-likelihood (TIA: of the joint image)
  double reward = 0;        ///< negative reward log-likelihood
  double pcont = 0;         ///< negative continuation log-likelihood, scaled
  double actor = 0;         ///< −E[discount-weighted λ-returns]
  double value = 0;         ///< the value head's negative log-likelihood of the returns
  double disen_kl = 0;      ///< TIA: the distractor model's KL
  double disen_image = 0;   ///< TIA: negative distractor-only image log-likelihood
  double disen_reward = 0;  ///< TIA: the adversarial head's last negative log-likelihood
};

/// One RSSM state for a batch of N: the stochastic state's distribution and sample, and the
/// deterministic state.
struct LatentState {
  torch::Tensor mean;   ///< [N, stoch]
  torch::Tensor std;    ///< [N, stoch]
  torch::Tensor stoch;  ///< [N, stoch]
  torch::Tensor deter;  ///< [N, deter]
};

/// The features the heads read: cat(stoch, deter) along the last dimension.
torch::Tensor Features(const LatentState& s);

/// Every field of `s` detached from the graph.
LatentState Detached(const LatentState& s);

/// KL(N(m1, s1) ‖ N(m2, s2)) of diagonal Gaussians, summed over the last dimension.
torch::Tensor GaussianKl(const torch::Tensor& m1, const torch::Tensor& s1, const torch::Tensor& m2,
                         const torch::Tensor& s2);

/// Free nats on the mean (dreamer.py: max(mean KL, free_nats)): the value, with no gradient
/// while the mean is below the floor.
torch::Tensor FreeNats(const torch::Tensor& mean_kl, double free_nats);

/// The λ-returns of tools.py lambda_return over time-major [H, N] rewards, values and discounts:
/// R_t = r_t + γ_t ((1 − λ) v_{t+1} + λ R_{t+1}), with v_{H} and R_{H} the bootstrap [N].
torch::Tensor LambdaReturn(const torch::Tensor& reward, const torch::Tensor& value,
                           const torch::Tensor& pcont, const torch::Tensor& bootstrap,
                           double lambda);

/// A one-hot sample of `logits` [N, A] with straight-through gradients (tools.py OneHotDist):
/// forward the sample, backward the softmax's gradient.
torch::Tensor StraightThroughOneHot(const torch::Tensor& logits, at::Generator& gen);

/// TIA's joint image: mask · task + (1 − mask) · distractor, the mask broadcast over channels.
torch::Tensor ComposeMasked(const torch::Tensor& task, const torch::Tensor& distractor,
                            const torch::Tensor& mask);

/// The Gaussian log-likelihood of `target` under N(mean, 1), summed over the dimensions from
/// `first_event_dim` on (the event), one value per leading element.
torch::Tensor UnitNormalLogProb(const torch::Tensor& mean, const torch::Tensor& target,
                                int64_t first_event_dim);

/// Four 4×4 stride-2 convs (depth, 2·depth, 4·depth, 8·depth; ReLU; no padding) over 64×64
/// frames: 64 → 31 → 14 → 6 → 2, flattened to 32·depth (models.py ConvEncoder).
struct ConvEncoderImpl : torch::nn::Module {
  ConvEncoderImpl(int channels, int depth, Precision precision);
  /// Frames [N, C, 64, 64] scaled to [−0.5, 0.5] → [N, 32·depth].
  torch::Tensor forward(const torch::Tensor& x);
  int64_t embed_size() const { return embed; }

  Precision precision;
  int64_t embed;
  torch::nn::Sequential convs{nullptr};
};
TORCH_MODULE(ConvEncoder);

/// Linear to 32·depth as a 1×1 image, then transposed convs 5, 5, 6, 6 of stride 2 (4·depth,
/// 2·depth, depth, out; ReLU between): 1 → 5 → 13 → 30 → 64 (models.py ConvDecoder). TIA's mask
/// decoders have 6 output channels (3 of image, 3 of mask features).
struct ConvDecoderImpl : torch::nn::Module {
  ConvDecoderImpl(int64_t features, int depth, int out_channels, Precision precision);
  /// [N, features] → [N, out_channels, 64, 64].
  torch::Tensor forward(const torch::Tensor& features);

  int depth;
  Precision precision;
  torch::nn::Linear fc{nullptr};
  torch::nn::Sequential deconvs{nullptr};  ///< the whole stack, as the reference's layers
  torch::nn::Sequential rest{nullptr};  ///< deconvs after the first and its ReLU (not registered)
};
TORCH_MODULE(ConvDecoder);

/// `layers` ELU layers of `units`, then a linear output of `out` (models.py DenseDecoder).
struct DenseHeadImpl : torch::nn::Module {
  DenseHeadImpl(int64_t in, int layers, int units, int64_t out);
  torch::Tensor forward(const torch::Tensor& x);

  torch::nn::Sequential net{nullptr};
};
TORCH_MODULE(DenseHead);

/// The recurrent state-space model (models.py RSSM): a prior from the previous state and action,
/// a posterior from the prior's deterministic state and the frame's embedding.
struct RssmImpl : torch::nn::Module {
  RssmImpl(int stoch, int deter, int hidden, int action_dim, int64_t embed);
  /// Zeros for a batch of `n`.
  LatentState Initial(int64_t n, const torch::TensorOptions& options) const;
  /// The prior after `action` [N, A] from `prev`: cat(stoch, a) → dense → GRU → dense → N(μ, σ),
  /// σ = softplus + 0.1, sampled with `gen`.
  LatentState ImgStep(const LatentState& prev, const torch::Tensor& action, at::Generator& gen);
  /// The posterior and the prior of one step: the prior's deter with the embedding [N, E].
  std::pair<LatentState, LatentState> ObsStep(const LatentState& prev, const torch::Tensor& action,
                                              const torch::Tensor& embed, at::Generator& gen);

  int stoch, deter;
  torch::nn::Linear img1{nullptr}, img2{nullptr}, img3{nullptr}, obs1{nullptr}, obs2{nullptr};
  torch::nn::GRUCell cell{nullptr};
};
TORCH_MODULE(Rssm);

/// The posteriors and priors of a whole sequence, each field stacked time-major [T, B, ...].
struct Observed {
  LatentState post, prior;
};

/// Runs ObsStep over embeddings [T, B, E] and actions [T, B, A] from zeros.
Observed Observe(Rssm& rssm, const torch::Tensor& embed, const torch::Tensor& action,
                 at::Generator& gen);

/// The actor (models.py ActionDecoder): ELU layers, then a tanh-normal (mean scale·tanh(μ/scale),
/// σ softplus(x + softplus⁻¹(init_std)) + 1e-4) or, for discrete actions, one-hot logits.
struct ActorImpl : torch::nn::Module {
  ActorImpl(int64_t features, const Hyper& h, int action_dim, bool discrete);
  /// A reparameterised sample [N, A]: tanh of a Gaussian draw, or a straight-through one-hot.
  torch::Tensor Sample(const torch::Tensor& features, at::Generator& gen);
  /// The evaluation action: of 100 tanh-normal draws per row, the one with the highest density
  /// (tools.py SampleDist.mode, taken per row), or the one-hot argmax.
  torch::Tensor Mode(const torch::Tensor& features, at::Generator& gen);

  bool discrete;
  int action_dim;
  double mean_scale, raw_init_std;
  DenseHead net{nullptr};
};
TORCH_MODULE(Actor);

/// TIA's distractor stream and its parts (kyonofx/tia dreamers.py SeparationDreamer).
struct DistractorModel {
  ConvEncoder encoder{nullptr};
  Rssm rssm{nullptr};
  ConvDecoder only_decoder{nullptr};     ///< the distractor-only reconstruction
  DenseHead reward{nullptr};             ///< the adversarial reward head
  ConvDecoder mask_decoder{nullptr};     ///< its half of the joint image (6 channels)
  torch::nn::Conv2d mask_conv{nullptr};  ///< 1×1 over both mask features → sigmoid mask
};

/// The learner: world model(s), actor, value and their optimisers, one seeded generator.
class Learner {
 public:
  Learner(const Shapes& shapes, DreamerFlavour flavour, const Hyper& h, torch::Device device,
          uint64_t seed);

  /// The initial acting state: zeros for one row.
  LatentState InitialState() const;

  /// One acting step: the posterior after `prev_action` [1, A] and frame `obs` [1, C, H, W]
  /// uint8, written into `state`, and the action [1, A] the actor picks from it (a sample when
  /// `explore`, the mode otherwise; exploration noise is the caller's).
  torch::Tensor Act(const torch::Tensor& obs, const torch::Tensor& prev_action, bool explore,
                    LatentState* state);

  /// Exploration around `action` [1, A]: clip(a + N(0, amount), −1, 1), or for one-hot actions
  /// a uniformly random one with probability `amount` (dreamer.py _exploration).
  torch::Tensor Explore(const torch::Tensor& action, double amount);

  /// One update on `batch`: the world model(s), then the actor and value on imagined rollouts
  /// from every posterior state (all three from the same parameters, as dreamer.py).
  Losses Update(const Batch& batch);

  /// The actor's and the value's losses over horizon imagined steps from every state of `start`
  /// ([N, ...], detached first): the actor's from the discounted λ-returns through the model,
  /// the value's from the stopped returns on detached features (public for tests).
  std::pair<torch::Tensor, torch::Tensor> BehaviourLosses(const LatentState& start);

  /// What the world model makes of a sequence: frames [T, 1, C, H, W] uint8 observed after
  /// actions [T, 1, A], decoded from the posteriors, as named [T, 3, H, W] uint8 images (dreamer:
  /// the reconstruction; tia: the joint image, the task and distractor halves, the mask, the
  /// distractor-only reconstruction).
  std::vector<std::pair<std::string, torch::Tensor>> Views(const torch::Tensor& frames,
                                                           const torch::Tensor& actions);

  /// The learner's whole state (networks, optimisers, generator) as bytes, and back into a
  /// learner made with the same shapes, flavour and settings (throws c10::Error on mismatch).
  std::string SaveState();
  void LoadState(const std::string& bytes);

  /// The networks' parameter count (of everything the learner trains).
  int64_t ParameterCount() const;

  /// The networks, for tests.
  ConvEncoder& encoder() { return encoder_; }
  Rssm& rssm() { return rssm_; }
  Actor& actor() { return actor_; }
  DenseHead& value() { return value_; }
  DenseHead& reward() { return reward_; }

 private:
  torch::Tensor Preprocess(const torch::Tensor& frames) const;
  /// The world model's loss, its terms into `out` and the posteriors into `post`.
  torch::Tensor WorldModelLoss(const Batch& b, Losses* out, LatentState* post);
  /// TIA's three losses (task, distractor, joint decoder) after the adversarial head's updates.
  void TiaLosses(const Batch& b, Losses* out, LatentState* post, torch::Tensor* task,
                 torch::Tensor* disen, torch::Tensor* decode);
  TorchParts Parts();

  Shapes shapes_;
  DreamerFlavour flavour_;
  Hyper h_;
  torch::Device device_;
  at::Generator gen_;
  ConvEncoder encoder_{nullptr};
  Rssm rssm_{nullptr};
  ConvDecoder decoder_{nullptr};  ///< dreamer: the image; tia: the task half of the joint image
  DenseHead reward_{nullptr}, value_{nullptr}, pcont_{nullptr};
  Actor actor_{nullptr};
  DistractorModel disen_;
  std::vector<torch::Tensor> model_params_, actor_params_, value_params_;
  std::vector<torch::Tensor> disen_params_, decode_params_, disen_reward_params_;
  std::unique_ptr<torch::optim::Adam> model_opt_, actor_opt_, value_opt_;
  std::unique_ptr<torch::optim::Adam> disen_opt_, decode_opt_, disen_reward_opt_;
};

}  // namespace eh::agents::dreamer
