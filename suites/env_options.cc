#include "suites/env_options.h"

#include <string>

#include "suites/render/gl_settings.h"

namespace eh::suites {
namespace {

Status CheckRange(const char* what, int value, int lo, int hi) {
  if (value < lo || value > hi) {
    return Fail(ErrorCode::kInvalidArgument, std::string(what) + " must be in " +
                                                 std::to_string(lo) + ".." + std::to_string(hi) +
                                                 ", got " + std::to_string(value));
  }
  return {};
}

}  // namespace

Status ValidateEnvOptions(const EnvOptions& options) {
  if (!options.pixels && !options.state) {
    return Fail(ErrorCode::kInvalidArgument,
                "observation would be empty: enable pixels, state or both");
  }
  // Checked even when pixels are off: a bad value is a mistake in the run's settings either way.
  if (auto s = CheckRange("render width", options.render.width, kMinRenderSize, kMaxRenderSize);
      !s) {
    return s;
  }
  if (auto s = CheckRange("render height", options.render.height, kMinRenderSize, kMaxRenderSize);
      !s) {
    return s;
  }
  if (auto s = CheckRange("frame stack", options.frame_stack, 1, kMaxFrameStack); !s) return s;
  if (auto s = CheckRange("action repeat", options.action_repeat, 0, kMaxActionRepeat); !s) {
    return s;
  }
  if (auto s = CheckRange("distractor max frames per clip", options.distractor.max_frames_per_clip,
                          1, kMaxFramesPerClip);
      !s) {
    return s;
  }
  EH_TRY(render::LookupGlSettings(options.render.name));
  return {};
}

}  // namespace eh::suites
