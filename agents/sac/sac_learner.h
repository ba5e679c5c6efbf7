// The SAC learner in libtorch (SAC-AE style, pixel or state input) with the Baseline's optional
// latent transition and reward heads. Internal to the torch agents, their tests and benches:
// it includes torch headers, so keep it out of widely included headers.
#pragma once

#include <torch/torch.h>

#include <cstdint>
#include <nlohmann/json.hpp>
#include <string>

#include "agents/sac/sac_settings.h"
#include "common/status.h"

namespace eh::agents::sac {

/// Where the Baseline's reward head reads from, if there is one.
enum class RewardHead {
  kNone,                   ///< no reward prediction
  kAfterTransition,        ///< R(P(s, a)): the paper's "reward through transition" (MLP)
  kLinearAfterTransition,  ///< the same with a linear R (ablation)
  kStateAction,            ///< R(s, a): used when there is no transition head (ablation)
  kStateActionNext,        ///< R(s, a, s') beside the transition head (ablation "rsas")
};

/// Which auxiliary heads train the encoder beside the critic: all off is plain SAC.
struct Variant {
  bool transition = false;  ///< P(s, a) → ŝ', loss (s' − ŝ')²
  RewardHead reward = RewardHead::kNone;
};

/// The learner's input sizes: pixels [channels, height, width] (after augmentation) or state.
struct Shapes {
  bool pixels = true;
  int channels = 9;
  int height = 84;
  int width = 84;
  int state_dim = 0;
  int action_dim = 1;
};

/// Loss values of one update (0 where the term is absent or not updated this step).
struct Losses {
  double critic = 0;
  double actor = 0;
  double alpha = 0;
  double transition = 0;
  double reward = 0;
};

/// Conv stack (pixels) or MLP (state) → linear → layer norm → tanh: the latent s.
struct EncoderImpl : torch::nn::Module {
  EncoderImpl(const Shapes& shapes, const Hyper& h);
  /// Pixels are uint8 (divided by 255 here) or float; state is float.
  torch::Tensor forward(torch::Tensor x);

  bool pixels;
  torch::nn::Sequential trunk{nullptr};
  torch::nn::Linear fc{nullptr};
  torch::nn::LayerNorm norm{nullptr};
};
TORCH_MODULE(Encoder);

/// A ReLU MLP with `layers` linear layers (layers-1 hidden of width `hidden`).
torch::nn::Sequential Mlp(int in, int hidden, int out, int layers);

/// One training batch on the learner's device: obs/next_obs uint8 pixels or float state.
struct Batch {
  torch::Tensor obs, action, reward, discount, next_obs;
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
  /// actor_update_every; target EMA every target_update_every.
  Losses Update(const Batch& b);

  /// Action in [-1, 1]^A for one observation batch (mean when deterministic), as float CPU.
  torch::Tensor Act(const torch::Tensor& obs, bool deterministic);

  /// The actor's loss on `obs` (latent detached from the encoder) — exposed for tests.
  torch::Tensor ActorLoss(const torch::Tensor& obs, torch::Tensor* log_prob);

  /// target ← (1 − τ) target + τ online for the critic heads and the encoder.
  void SoftUpdateTargets();

  /// The critic's loss (filled into `losses`).
  torch::Tensor CriticLoss(const Batch& b, Losses* losses);

  /// The Baseline's head losses on a fresh encoding of the batch (transition onto the detached
  /// encoding of s', reward), filled into `losses`; 0 for plain SAC.
  torch::Tensor AuxiliaryLoss(const Batch& b, Losses* losses);

  /// The current temperature α.
  double alpha() const { return log_alpha_.exp().item<double>(); }

  Encoder encoder{nullptr}, target_encoder{nullptr};
  torch::nn::Sequential actor{nullptr}, q1{nullptr}, q2{nullptr}, q1_target{nullptr},
      q2_target{nullptr};
  torch::nn::Sequential transition{nullptr}, reward{nullptr};

 private:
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
};

}  // namespace eh::agents::sac
