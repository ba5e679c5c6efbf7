// The DER family's flavours as one table: a row per registered agent with its family, version,
// description, what it needs of observations, the encoder loss it adds to the RL loss, whether
// it trains on augmented batches, and its default settings. The registry, `list agents`, the
// settings checks and the learner's construction all read it, so a new discrete flavour is one
// row plus its loss code. Torch-free.
#pragma once

#include <vector>

#include "agents/der/der_settings.h"

namespace eh::agents::der {

/// The term a flavour trains its encoder with beside the RL loss: one at most.
enum class EncoderLoss {
  kNone,            ///< the RL loss alone
  kHeads,           ///< the Baseline's latent transition P(z, a) and reward R(P(z, a)) heads
  kContrastive,     ///< CURL-Rainbow's InfoNCE between two augmentations, momentum key encoder
  kSelfPrediction,  ///< SPR's K-step latent predictions of the target's projections
};

/// One DER-family flavour: everything about it but its loss code.
struct FlavourInfo {
  DerFlavour flavour;       ///< its name is kDerFlavourNames' entry
  const char* family;       ///< the paper's method family
  const char* version;      ///< bumped whenever its behaviour changes
  const char* description;  ///< one line for `list agents`
  bool in_default_set;      ///< `run` without --agents includes it
  /// Why it learns from pixels only ("" when state vectors work too).
  const char* pixels_only_because;
  EncoderLoss encoder_loss;
  /// false: trains on the evaluation transform, what acting sees (the paper's SPR**).
  bool augments_training;
  Hyper (*defaults)();  ///< its default settings
};

/// Every flavour, in the registry's order.
const std::vector<FlavourInfo>& Flavours();

/// The row of `flavour`.
const FlavourInfo& InfoOf(DerFlavour flavour);

/// Whether `flavour` learns SPR's self-predictions (SPR and SPR**).
inline bool UsesSpr(DerFlavour flavour) {
  return InfoOf(flavour).encoder_loss == EncoderLoss::kSelfPrediction;
}

}  // namespace eh::agents::der
