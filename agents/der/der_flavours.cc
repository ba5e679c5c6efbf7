#include "agents/der/der_flavours.h"

#include <algorithm>

namespace eh::agents::der {
namespace {

// DER's 100k-step values, which curl_rainbow's main.py defaults repeat (data-efficient network,
// n 20, target 2 000, learning from 1 600 steps, lr 1e-4, Adam ε 1.5e-4, clip 10, σ0 0.1,
// ω 0.5, β 0.4 → 1).
Hyper DerDefaults() { return Hyper{}; }

// Dopamine's labs/atari_100k/configs/OTRainbow.gin: C51 on the Nature network without noisy
// layers, dueling or double Q; n = 3; learning from 20 000 steps, 8 updates per step, the target
// every 500 steps (4 000 updates); ε 1 → 0.01 over 50 000 steps; prioritised replay with
// Dopamine's fixed importance exponent 0.5; Rainbow's Adam.
Hyper OtrDefaults() {
  Hyper h;
  h.nature_encoder = 1;
  h.hidden = 512;
  h.noisy = 0;
  h.dueling = 0;
  h.double_q = 0;
  h.n_step = 3;
  h.init_steps = 20000;
  h.updates_per_step = 8;
  h.target_update_period = 4000;
  h.epsilon_decay_steps = 50000;
  h.lr = 6.25e-5;
  h.max_grad_norm = 0;
  h.priority_weight = 0.5;
  h.priority_anneal = 0;
  return h;
}

// Dopamine's DrQ_eps.gin: double dueling DQN (no C51, no noisy layers) on the Nature network;
// n = 10; learning from 1 600 steps, one update per step, the target every update; ε 1 → 0.01
// over 5 000 steps; uniform replay; DER's Adam.
Hyper DrqDefaults() {
  Hyper h;
  h.nature_encoder = 1;
  h.hidden = 512;
  h.noisy = 0;
  h.distributional = 0;
  h.n_step = 10;
  h.target_update_period = 1;
  h.epsilon_decay_steps = 5000;
  h.max_grad_norm = 0;
  h.priority_exponent = 0;
  h.priority_weight = 0;
  h.priority_anneal = 0;
  return h;
}

// Dopamine's labs/atari_100k/configs/SPR.gin and spr_networks.py: noisy (σ0 0.5) dueling double
// C51 on the SAME-padded Nature network with renormalised latents; n = 10; learning from 2 000
// steps, 2 updates per step, the target every step (2 updates); ε 1 → 0 over 2 001 steps on top
// of the noise, 0.001 in evaluation; K = 5, SPR weight 5; prioritised replay with the fixed
// exponent 0.5; DER's Adam, no clipping.
Hyper SprDefaults() {
  Hyper h;
  h.nature_encoder = 1;
  h.noisy_std = 0.5;
  h.n_step = 10;
  h.init_steps = 2000;
  h.updates_per_step = 2;
  h.target_update_period = 2;
  h.noisy_epsilon = 1;
  h.epsilon_train = 0;
  h.epsilon_decay_steps = 2001;
  h.max_grad_norm = 0;
  h.priority_weight = 0.5;
  h.priority_anneal = 0;
  return h;
}

// Version 3 of der and baseline-discrete: rotate is RAD's quarter turns with p = 0.3 (it was a
// small-angle rotation of every sample).
std::vector<FlavourInfo> MakeFlavours() {
  using F = DerFlavour;
  using L = EncoderLoss;
  return {
      {F::kDer, "Baseline-v0", "3",
       "data-efficient Rainbow (the paper's DER + Aug under a cell's augmentation); libtorch", true,
       "", L::kNone, true, DerDefaults},
      {F::kBaseline, "Baseline", "3",
       "der + latent transition P(z,a) and reward R(P(z,a)) heads (the paper's Baseline on DER)",
       true, "", L::kHeads, true, DerDefaults},
      {F::kOtr, "Baseline-v0", "1",
       "Overtrained Rainbow: epsilon-greedy C51 on the Nature DQN network, no "
       "noisy/dueling/double, 8 updates per step (Dopamine's OTRainbow settings)",
       false, "", L::kNone, true, OtrDefaults},
      {F::kDrq, "Baseline-v0", "1",
       "DrQ(epsilon): double dueling DQN on the Nature DQN network, epsilon-greedy, uniform "
       "replay, n = 10 (DrQ itself under C2's shift + intensity)",
       false, "", L::kNone, true, DrqDefaults},
      {F::kCurl, "Contrastive", "1",
       "CURL-Rainbow: der + InfoNCE between two augmentations of the frames, bilinear "
       "similarity, momentum key encoder (CURL-Rainbow's settings); pixels",
       false, "its contrastive loss compares two augmentations of an image", L::kContrastive, true,
       DerDefaults},
      {F::kSpr, "Non-contrastive", "1",
       "SPR: noisy dueling double C51 on the SAME-padded Nature network with renormalised "
       "latents + K = 5 latent predictions of the target's projections, cosine loss weight 5 "
       "(Dopamine's SPR settings)",
       false, "", L::kSelfPrediction, true, SprDefaults},
      {F::kSprNoAug, "Non-contrastive", "1",
       "spr-discrete trained on unaugmented batches (the paper's SPR**)", false, "",
       L::kSelfPrediction, false, SprDefaults},
  };
}

}  // namespace

const std::vector<FlavourInfo>& Flavours() {
  static const std::vector<FlavourInfo> kFlavours = MakeFlavours();
  return kFlavours;
}

const FlavourInfo& InfoOf(DerFlavour flavour) {
  const auto& all = Flavours();
  return *std::find_if(all.begin(), all.end(),
                       [flavour](const FlavourInfo& f) { return f.flavour == flavour; });
}

Hyper HyperFor(DerFlavour flavour) { return InfoOf(flavour).defaults(); }

}  // namespace eh::agents::der
