#include "agents/learners/common/acting_input.h"

#include <fmt/format.h>

#include <utility>

namespace eh::agents {

Result<InputLayout> LayoutInput(const std::string& agent, const suites::ObservationSpec& o,
                                const Augmenter& augmenter, ReplayOptions* replay) {
  InputLayout layout;
  if (o.has_pixels) {
    if (o.frame_stack < 1 || o.channels % o.frame_stack != 0) {
      return Fail(ErrorCode::kInvalidArgument,
                  agent + ": channels are not a multiple of the stack");
    }
    const ImageShape raw{1, o.channels, o.height, o.width};
    EH_TRY(augmenter.Validate(raw));
    const ImageShape out = augmenter.OutputShape(raw);
    layout.pixels = true;
    layout.channels = o.channels;
    layout.height = out.h;
    layout.width = out.w;
    replay->frame_stack = o.frame_stack;
    replay->frame_channels = o.channels / o.frame_stack;
    replay->height = o.height;
    replay->width = o.width;
  } else if (o.state_dim > 0) {
    if (augmenter.spec().kind != categories::Augmentation::kNone) {
      return Fail(ErrorCode::kInvalidArgument,
                  agent + ": image augmentations need pixel observations");
    }
    layout.pixels = false;
    layout.state_dim = o.state_dim;
    replay->state_dim = o.state_dim;
  } else {
    return Fail(ErrorCode::kInvalidArgument,
                agent + ": the environment gives neither pixels nor state");
  }
  return layout;
}

ActingInput::ActingInput(std::string agent, const suites::ObservationSpec& spec, bool pixels,
                         int state_dim, const Augmenter& augmenter)
    : agent_(std::move(agent)), pixels_(pixels), state_dim_(state_dim) {
  if (pixels_) {
    raw_ = ImageShape{1, spec.channels, spec.height, spec.width};
    out_ = augmenter.OutputShape(raw_);
    pixel_bytes_ = raw_.bytes();
    pixel_buf_.resize(out_.bytes());
  }
}

Status ActingInput::Check(const suites::Observation& obs) const {
  const bool ok = pixels_ ? obs.pixels.size() == pixel_bytes_
                          : obs.state.size() == static_cast<size_t>(state_dim_);
  if (!ok) {
    return Fail(ErrorCode::kAgent,
                fmt::format("{}: observation does not match the environment's spec ({} {} "
                            "values, {} expected)",
                            agent_, pixels_ ? "pixel" : "state",
                            pixels_ ? obs.pixels.size() : obs.state.size(),
                            pixels_ ? pixel_bytes_ : static_cast<size_t>(state_dim_)));
  }
  return {};
}

torch::Tensor ActingInput::Tensor(const suites::Observation& obs, const Augmenter& augmenter) {
  if (pixels_) {
    augmenter.Eval(obs.pixels.data(), raw_, pixel_buf_.data());
    return torch::from_blob(pixel_buf_.data(), {1, out_.c, out_.h, out_.w}, torch::kUInt8);
  }
  state_buf_.assign(obs.state.begin(), obs.state.end());
  return torch::from_blob(state_buf_.data(), {1, state_dim_}, torch::kFloat);
}

}  // namespace eh::agents
