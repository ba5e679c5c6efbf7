// The observation a libtorch agent acts on, shared by the sac and der families: one checked
// conversion from the environment's observation to a (1, …) tensor.
#pragma once

#include <torch/torch.h>

#include <cstdint>
#include <string>
#include <vector>

#include "agents/common/augment.h"
#include "agents/common/replay.h"
#include "agents/learners/common/input_shape.h"
#include "common/status.h"
#include "suites/environment.h"

namespace eh::agents {

/// What a libtorch agent's networks see of an environment's observations.
struct InputLayout {
  bool pixels = true;  ///< pixels when the environment has them, else the state vector
  int channels = 0;    ///< pixels: stacked channels
  int height = 0;      ///< pixels: after the augmentation's output shape (84 under crop)
  int width = 0;
  int state_dim = 0;  ///< state mode: the vector's length
};

/// Picks pixels (when the environment has them) or state for agent `agent` (named in errors),
/// checks the frame stack and the augmentation against them (an image augmentation needs
/// pixels), and fills the observation fields of `replay`. kInvalidArgument otherwise.
Result<InputLayout> LayoutInput(const std::string& agent, const suites::ObservationSpec& spec,
                                const Augmenter& augmenter, ReplayOptions* replay);

/// Copies `layout` into a learner's input sizes; the image fields only for pixels, so a
/// state-mode struct keeps its defaults.
inline void ApplyLayout(const InputLayout& layout, InputShape* shapes) {
  shapes->pixels = layout.pixels;
  shapes->state_dim = layout.state_dim;
  if (layout.pixels) {
    shapes->channels = layout.channels;
    shapes->height = layout.height;
    shapes->width = layout.width;
  }
}

/// Component `k` of a continuous action in the learners' units, [-1, 1], mapped to the spec's box.
inline double FromUnitAction(const suites::ActionSpec& spec, size_t k, double unit) {
  return spec.low[k] + (unit + 1.0) * 0.5 * (spec.high[k] - spec.low[k]);
}

/// Component `k` of an environment action mapped from the spec's box to [-1, 1] (what the
/// replay stores).
inline float ToUnitAction(const suites::ActionSpec& spec, size_t k, double value) {
  return static_cast<float>(2.0 * (value - spec.low[k]) / (spec.high[k] - spec.low[k]) - 1.0);
}

/// Checks each observation against the environment's spec and turns it into the tensor a
/// network acts on: pixels (uint8) through the augmentation's evaluation view (the centre crop
/// for crop, identity otherwise), or the state vector as float. Owns the buffers the tensors
/// view, so acting allocates nothing per step.
class ActingInput {
 public:
  /// For agent `agent` (named in errors) on observations of `spec`. `pixels` says whether the
  /// agent reads pixels; otherwise it reads the `state_dim`-long state vector.
  ActingInput(std::string agent, const suites::ObservationSpec& spec, bool pixels, int state_dim,
              const Augmenter& augmenter);

  /// An error (kAgent) if `obs` does not have the size the spec promised.
  Status Check(const suites::Observation& obs) const;

  /// `obs` as a (1, C, H, W) uint8 or (1, state_dim) float tensor. It views this object's
  /// buffer: valid until the next call. Call Check first.
  torch::Tensor Tensor(const suites::Observation& obs, const Augmenter& augmenter);

 private:
  std::string agent_;
  bool pixels_;
  int state_dim_;
  size_t pixel_bytes_ = 0;  // one raw observation's bytes (pixel mode)
  ImageShape raw_;          // one raw observation (n = 1)
  ImageShape out_;          // after the evaluation view
  std::vector<uint8_t> pixel_buf_;
  std::vector<float> state_buf_;
};

}  // namespace eh::agents
