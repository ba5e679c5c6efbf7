// The SAC family's flavours as one table: a row per registered agent with its family, version,
// description, what it needs of observations, the switches of its learner (Variant) and its
// default settings. The registry, `list agents`, the settings checks and the learner's
// construction all read it, so a new flavour is one row plus its loss code. Torch-free.
#pragma once

#include <string>
#include <vector>

#include "agents/sac/sac_settings.h"

namespace eh::agents::sac {

/// Where the Baseline's reward head reads from, if there is one.
enum class RewardHead {
  kNone,                   ///< no reward prediction
  kAfterTransition,        ///< R(P(s, a)): the paper's "reward through transition" (MLP)
  kLinearAfterTransition,  ///< the same with a linear R (ablation)
  kStateAction,            ///< R(s, a): used when there is no transition head (ablation)
  kStateActionNext,        ///< R(s, a, s') beside the transition head (ablation "rsas")
};

/// How a learner's conv weights are initialised.
enum class ConvInit {
  kDefault,          ///< libtorch's default (kaiming-uniform)
  kDeltaOrthogonal,  ///< zero but an orthogonal centre tap, ReLU gain (CURL's, RAD's weight_init)
  kOrthogonal,       ///< the whole [out, in·k·k] kernel orthogonal, ReLU gain (DrQ's weight_init)
};

/// Which auxiliary heads train the encoder beside the critic, and the networks' shape: all off
/// (and tanh on) is plain SAC.
struct Variant {
  bool transition = false;  ///< P(s, a) → ŝ', loss (s' − ŝ')²
  RewardHead reward = RewardHead::kNone;
  /// CURL: InfoNCE between the anchor (the update's observations) and a second augmented view
  /// encoded by the target (momentum) encoder, with bilinear similarity z_aᵀ W z_pos.
  bool contrastive = false;
  /// tanh on the encoder's LayerNorm output (SAC-AE); CURL's encoders output the LayerNorm's
  /// values as they are (`output_logits=True`).
  bool latent_tanh = true;
  /// The actor reads its own linear + LayerNorm over the critic's conv features (gradient-
  /// stopped at the convs), as CURL's and RAD's actors do; else the critic's latent, detached.
  bool actor_head = false;
  /// How the conv weights start (VariantFor gives pixel networks kDeltaOrthogonal unless the
  /// flavour's row names another).
  ConvInit conv_init = ConvInit::kDefault;
  /// SAC-AE: a deconvolutional decoder reconstructs the observation from the critic encoder's
  /// latent (loss: squared error to the 5-bit dequantised frames + an L2 penalty on the latent),
  /// training the encoder on its own step after the critic's, actor's and targets'.
  bool reconstruction = false;
  /// The paper's Baseline + Reconstruction: a deconvolutional decoder reconstructs s' from the
  /// transition head's prediction P(s, a), its squared error added to the heads' loss.
  bool next_frame_reconstruction = false;
  /// With next_frame_reconstruction: the decoder's squared error counts only the task-relevant
  /// pixels of s' (Batch::next_mask), averaged over them: the paper's relevant-only
  /// reconstruction, with the exact mask the environment renders.
  bool relevant_only = false;
  /// DBC: a probabilistic transition model and a reward decoder on the critic encoder's latent,
  /// and the bisimulation loss matching latent distances to reward distances plus γ times the
  /// W₂ distance of the predicted next-latent Gaussians, in one step after the critic's.
  bool bisimulation = false;
  /// Steps of the latent rollout that P's losses run over: ẑ_{k+1} = P(ẑ_k, a_{t+k}) from
  /// ẑ_0 = f(s_t), against the encodings of s_{t+1..t+K} (and the reward head against
  /// r_t..r_{t+K−1}); 1 is the one-step Baseline. Needs a transition head.
  int horizon = 1;
  /// The paper's SPR: projection g and prediction q heads, targets from a moving copy of the
  /// encoder and of g, loss −Σ_k cos(g(q(ẑ_k)), ḡ(f̄(s_{t+k}))); replaces P's squared error
  /// and has no reward head.
  bool spr = false;
  /// The paper's Baseline + Contrastive: P's squared error replaced by a hinge energy loss
  /// (positive: 0.5/σ²·‖P(z, a) − f(s')‖²; negative: max(0, hinge − 0.5/σ²·‖z − z_perm‖²)),
  /// the reward head kept over the rollout; its step comes after the actor's and the targets'.
  bool energy_contrastive = false;
  /// The paper's Baseline + Value-aware: P trained so that the critic at P(z, a) with a policy
  /// action matches the soft value at s'; the reward head optional; its step comes after the
  /// actor's and the targets'.
  bool value_aware = false;
  /// DrQ's regularisers (denisyarats/drq, drq.py update_critic): the soft target averaged over
  /// K = 2 augmentations of s' (Batch::next_obs, next_obs_aug), and the critic's squared error
  /// summed over M = 2 augmentations of s (Batch::obs, obs_aug) against that one target.
  bool drq = false;
};

/// One SAC-family flavour: everything about it but its loss code.
struct FlavourInfo {
  SacFlavour flavour;       ///< its name is kSacFlavourNames' entry
  const char* family;       ///< the paper's method family
  const char* version;      ///< bumped whenever its behaviour changes
  const char* description;  ///< one line for `list agents`
  bool in_default_set;      ///< `run` without --agents includes it
  /// Why it learns from pixels only ("" when state vectors work too).
  const char* pixels_only_because;
  bool wants_mask;  ///< its pixel runs render the relevance mask beside the frames
  Variant variant;  ///< its learner's switches (VariantFor adds the pixel networks' shape)
  Hyper (*defaults)(const std::string& task);  ///< its default settings for a task
};

/// Every flavour, in the registry's order.
const std::vector<FlavourInfo>& Flavours();

/// The row of `flavour`.
const FlavourInfo& InfoOf(SacFlavour flavour);

/// Whether `v`'s losses can run over a rollout of more than one step: those of P's squared error,
/// SPR's and the contrastive's (R(s, a, s'), the next-frame decoder and the value-aware loss are
/// one-step losses).
bool RollsOut(const Variant& v);

/// The networks of `flavour`'s learner: its heads, and for pixels the paper's code's shape (the
/// actor's own head over the critic's convs, delta-orthogonal convs, tanh as h.latent_tanh says);
/// state inputs keep the MLP encoder with tanh and the critic's latent for the actor.
Variant VariantFor(SacFlavour flavour, bool pixels, const Hyper& h);

/// `flavour`'s default hyperparameters for `task`: CURL's, SAC-AE's and DBC's own where their code
/// differs from the paper's, the paper's for the others.
Hyper HyperFor(SacFlavour flavour, const std::string& task);

}  // namespace eh::agents::sac
