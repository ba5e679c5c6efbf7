#include "agents/sac/sac_flavours.h"

#include <algorithm>

namespace eh::agents::sac {
namespace {

// The Baseline's heads: a transition head or not, and where the reward head reads from.
Variant Heads(bool transition, RewardHead reward) {
  Variant v;
  v.transition = transition;
  v.reward = reward;
  return v;
}

// `v` with each of `switches` turned on.
template <class... Switch>
Variant With(Variant v, Switch... switches) {
  ((v.*switches = true), ...);
  return v;
}

// The paper's code: train.py --horizon 3 by default (cases 5 to 7; case 5 reads only its first
// step), and case 8 (SPR) sets horizon 5.
Hyper HorizonThree(const std::string& task) {
  Hyper h = DefaultsFor(task);
  h.horizon = 3;
  return h;
}
Hyper HorizonFive(const std::string& task) {
  Hyper h = DefaultsFor(task);
  h.horizon = 5;
  return h;
}

constexpr RewardHead kNoReward = RewardHead::kNone;
constexpr RewardHead kThroughP = RewardHead::kAfterTransition;
constexpr const char* kDecodes = "its decoder reconstructs images";

// Version history: 2 for every learner — RAD's flip probability 0.2 (was 0.5) in C6; 3 for the
// pixel learners then registered — the actor's own linear + LayerNorm over the critic's convs,
// delta-orthogonal convs, no tanh after the LayerNorm (the paper's code), RAD's quarter-turn
// rotate with p = 0.3; 4 for those (2 for the flavours added at 3) — critic τ 0.01 and encoder
// τ 0.05 as RAD's and the paper's code run (was the appendix's 0.005). curl, sac-ae and dbc had
// their references' τ already and keep their versions.
std::vector<FlavourInfo> MakeFlavours() {
  using F = SacFlavour;
  return {
      {F::kSac, "Baseline-v0", "4",
       "pixel SAC, SAC-AE style (RAD under a cell's augmentation); libtorch", true, "", false,
       Heads(false, kNoReward), DefaultsFor},
      // The continuous Baseline family's version 2 also detached the transition target (the
      // encoding of s') and gave the heads their own optimiser step after the critic's.
      {F::kBaseline, "Baseline", "4",
       "sac + latent transition P(s,a) and reward R(P(s,a)) heads (the paper's Baseline)", true, "",
       false, Heads(true, kThroughP), DefaultsFor},
      {F::kNoReward, "Baseline", "4", "Baseline ablation: transition head only", false, "", false,
       Heads(true, kNoReward), DefaultsFor},
      {F::kNoTransition, "Baseline", "4", "Baseline ablation: reward head R(s,a) only", false, "",
       false, Heads(false, RewardHead::kStateAction), DefaultsFor},
      {F::kLinearReward, "Baseline", "4",
       "Baseline ablation: linear reward head after the transition", false, "", false,
       Heads(true, RewardHead::kLinearAfterTransition), DefaultsFor},
      {F::kRewardStateActionNext, "Baseline", "4",
       "Baseline ablation: reward head R(s,a,s') beside the transition head", false, "", false,
       Heads(true, RewardHead::kStateActionNext), DefaultsFor},
      // curl_sac.py: the InfoNCE step; encoders without tanh (output_logits=True); the actor's
      // own linear + LayerNorm over the critic's convs; weight_init's delta-orthogonal convs.
      {F::kCurl, "Contrastive", "1",
       "sac + CURL's InfoNCE between two augmented views (bilinear W, the target encoder as "
       "momentum key encoder), CURL's networks and settings; pixels",
       false, "its contrastive views are augmented images", false,
       [] {
         Variant v = With(Variant{}, &Variant::contrastive, &Variant::actor_head);
         v.conv_init = ConvInit::kDeltaOrthogonal;
         v.latent_tanh = false;
         return v;
       }(),
       CurlDefaultsFor},
      // sac_ae.py: the decoder and its step; the encoder's tanh comes from SAC-AE's defaults
      // (latent_tanh = 1) through VariantFor.
      {F::kSacAe, "Reconstruction", "1",
       "sac + SAC-AE's pixel decoder: reconstruction of the frames from the latent, L2 latent "
       "penalty, decoder weight decay, SAC-AE's settings; pixels",
       false, kDecodes, false, With(Variant{}, &Variant::reconstruction), SacAeDefaultsFor},
      // agent_sac_reconstruction.py: transition, reward and next-frame decoder; the
      // relevant-only variant weights the decoder's error by the environment's mask.
      {F::kReconstruction, "Reconstruction", "2",
       "baseline + a decoder of the next frames from the predicted latent P(s,a) (the paper's "
       "Baseline + Reconstruction); pixels",
       false, kDecodes, false, With(Heads(true, kThroughP), &Variant::next_frame_reconstruction),
       DefaultsFor},
      {F::kRelevantReconstruction, "Reconstruction", "2",
       "baseline-reconstruction with the decoder's error on the task's pixels only (the exact "
       "mask the environment renders beside the frames); pixels of control-suite tasks",
       false, kDecodes, true,
       With(Heads(true, kThroughP), &Variant::next_frame_reconstruction, &Variant::relevant_only),
       DefaultsFor},
      // bisim_agent.py: the bisimulation and model losses in their own step; the encoder has no
      // tanh (encoder.py PixelEncoder.forward returns the LayerNorm's output), which the pixel
      // networks already give with DBC's latent_tanh = 0.
      {F::kDbc, "State metric", "1",
       "sac + Deep Bisimulation for Control: latent distances matched to reward distance + "
       "discounted W2 of a Gaussian transition model's predictions, with its transition and "
       "reward models; pixels or state",
       false, "", false, With(Variant{}, &Variant::bisimulation), DbcDefaultsFor},
      // agent_sac_base.py's losses over the rollout that its update_transition_model unrolls.
      {F::kMultistep, "Baseline", "2",
       "baseline with its transition and reward losses over a K-step latent rollout (horizon, "
       "default 3; the paper's multi-step dynamics)",
       false, "", false, Heads(true, kThroughP), HorizonThree},
      // agent_sac_SPR.py ("Case 8: Baseline + Non-Contrastive"): transition, no reward.
      {F::kSpr, "Non-contrastive", "2",
       "sac + the paper's SPR: 5-step latent rollout, projection and prediction heads, moving "
       "target encoder and projection, negative cosine loss",
       false, "", false, With(Heads(true, kNoReward), &Variant::spr), HorizonFive},
      {F::kSprNoAug, "Non-contrastive", "2",
       "spr trained on unaugmented frames whatever the cell's augmentation (the paper's SPR**)",
       false, "", false, With(Heads(true, kNoReward), &Variant::spr), HorizonFive},
      // agent_sac_contrastive.py ("Case 7"): transition and reward, the energy loss.
      {F::kContrastiveTransition, "Contrastive", "2",
       "baseline with the transition's squared error replaced by a hinge energy loss against "
       "the batch's other latents (the paper's Baseline + Contrastive)",
       false, "", false, With(Heads(true, kThroughP), &Variant::energy_contrastive), HorizonThree},
      // agent_sac_value.py ("Case 5: Baseline + Value Aware") has no reward loss; the paper
      // also reports it with the Baseline's reward head, which baseline-value-aware keeps.
      {F::kValueAware, "Baseline", "2",
       "baseline with a value-aware transition loss: the critic at P(s,a) matches the soft value "
       "at s'; reward head kept",
       false, "", false, With(Heads(true, kThroughP), &Variant::value_aware), DefaultsFor},
      {F::kValueAwareNoReward, "Baseline", "2",
       "the value-aware transition loss alone, no reward head (the paper's code's Baseline + "
       "Value Aware)",
       false, "", false, With(Heads(true, kNoReward), &Variant::value_aware), DefaultsFor},
      // drq.py DRQAgent: SAC whose target averages K = 2 augmentations of s' and whose critic
      // loss sums M = 2 augmentations of s; the actor's own head over the critic's tied convs is
      // the pixel network VariantFor gives every flavour; utils.py weight_init makes the whole
      // conv kernel orthogonal (not only its centre tap, as RAD's and CURL's do).
      {F::kDrq, "Baseline-v0", "1",
       "DrQ: sac with the target averaged over 2 augmentations of s' and the Q loss over 2 of s "
       "(DrQ's settings; the cell's shift augmentation is DrQ's own); pixels",
       false, "its regularisers average over augmented images", false,
       [] {
         Variant v = With(Variant{}, &Variant::drq);
         v.conv_init = ConvInit::kOrthogonal;
         return v;
       }(),
       DrqDefaultsFor},
  };
}

}  // namespace

const std::vector<FlavourInfo>& Flavours() {
  static const std::vector<FlavourInfo> kFlavours = MakeFlavours();
  return kFlavours;
}

const FlavourInfo& InfoOf(SacFlavour flavour) {
  const auto& all = Flavours();
  const auto it = std::find_if(all.begin(), all.end(),
                               [&](const FlavourInfo& f) { return f.flavour == flavour; });
  return *it;  // every flavour has a row: SacFlavourTable.EveryFlavourHasOneRow pins it
}

bool RollsOut(const Variant& v) {
  return v.transition && !v.value_aware && !v.next_frame_reconstruction &&
         v.reward != RewardHead::kStateActionNext;
}

Variant VariantFor(SacFlavour flavour, bool pixels, const Hyper& h) {
  Variant variant = InfoOf(flavour).variant;
  if (pixels) {
    // The paper's code (agents/auxiliary_funcs.py, as RAD's and CURL's): the actor has its own
    // linear + LayerNorm over the critic's conv layers (copy_conv_weights_from), trained by the
    // actor loss with the convs detached; convs start delta-orthogonal (weight_init) unless the
    // flavour's reference initialises them otherwise; the LayerNorm's output goes on without
    // tanh unless latent_tanh asks for it.
    variant.actor_head = true;
    if (variant.conv_init == ConvInit::kDefault) variant.conv_init = ConvInit::kDeltaOrthogonal;
    variant.latent_tanh = h.latent_tanh != 0;
  }
  variant.horizon = h.horizon;
  return variant;
}

Hyper HyperFor(SacFlavour flavour, const std::string& task) {
  return InfoOf(flavour).defaults(task);
}

}  // namespace eh::agents::sac
