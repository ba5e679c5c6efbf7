// The cell's data augmentations on uint8 image batches: one seeded implementation, used by the
// built-in learning agents and described (ToJson) to external ones.
#pragma once

#include <cstdint>
#include <nlohmann/json.hpp>
#include <random>

#include "categories/properties.h"
#include "common/status.h"

namespace eh::agents {

/// The parameters of every augmentation; the defaults are the paper's (RAD, DrQ).
struct AugmentSpec {
  categories::Augmentation kind = categories::Augmentation::kNone;
  int crop_size = 84;             ///< crop: output side (random in training, centre in eval)
  int shift_pad = 4;              ///< shift: replicate-padding before the random crop back (DrQ)
  double intensity_scale = 0.05;  ///< intensity: x * (1 + scale * clip(N(0,1), -2, 2)) (DrQ)
  /// rotate: chance that a sample is turned by 90, 180 or 270 degrees (equally likely), exactly
  /// (RAD's random_rotation, data_augs.py: p = .3, torch.rot90 k in {1, 2, 3}); square images
  double rotate_probability = 0.3;
  /// flip: chance that a sample is mirrored (RAD's random_flip, data_augs.py:117: p = .2)
  double flip_probability = 0.2;
};

/// Shape of a batch of channels-first images: n samples of c × h × w bytes.
struct ImageShape {
  int n = 0;
  int c = 0;
  int h = 0;
  int w = 0;

  /// Bytes of the whole batch.
  size_t bytes() const {
    return static_cast<size_t>(n) * static_cast<size_t>(c) * static_cast<size_t>(h) *
           static_cast<size_t>(w);
  }
};

/// Applies one AugmentSpec. Every sample gets one random transform, applied alike to all its
/// channels (so the stacked frames of an observation stay aligned); samples differ.
class Augmenter {
 public:
  /// An augmenter for `spec`; check with Validate before use.
  explicit Augmenter(AugmentSpec spec) : spec_(spec) {}

  /// kInvalidArgument when the spec cannot apply to images of `in` (e.g. crop larger than image).
  Status Validate(const ImageShape& in) const;

  /// Shape after augmentation (crop changes h and w; the others keep them).
  ImageShape OutputShape(const ImageShape& in) const;

  /// Training transform of a batch into `out` (OutputShape(in).bytes()), drawing from `rng`.
  void Train(const uint8_t* in, const ImageShape& shape, uint8_t* out, std::mt19937_64* rng) const;

  /// Evaluation/acting transform: centre crop for crop, identity otherwise (no randomness).
  void Eval(const uint8_t* in, const ImageShape& shape, uint8_t* out) const;

  /// The spec as JSON ({"kind": "crop", "crop_size": 84, ...}), handed to external agents.
  nlohmann::json ToJson() const;

  /// The spec this augmenter applies.
  const AugmentSpec& spec() const { return spec_; }

 private:
  AugmentSpec spec_;
};

}  // namespace eh::agents
