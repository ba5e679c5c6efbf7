// Checks of EnvOptions that do not depend on the task: sizes, stack depth, observation mode.
#pragma once

#include "common/status.h"
#include "suites/environment.h"

namespace eh::suites {

/// Smallest and largest rendered frame side, in pixels.
inline constexpr int kMinRenderSize = 16;
inline constexpr int kMaxRenderSize = 1024;

/// Largest frame stack.
inline constexpr int kMaxFrameStack = 16;

/// Largest explicit action repeat (an episode of any task is at most this many control steps).
inline constexpr int kMaxActionRepeat = 1000;

/// Largest number of decoded frames kept per distractor clip (100000 frames of 84×84 RGB are
/// 2 GiB: anything larger is a typo).
inline constexpr int kMaxFramesPerClip = 100000;

/// OK if the options are well formed: render width and height in 16..1024, frame_stack in
/// 1..16, action_repeat in 0..1000, distractor max_frames_per_clip in 1..100000, a known render
/// setting, and at least one of pixels and state. The videos folder is not looked at here
/// (CheckRunnable does that). Otherwise kInvalidArgument saying which value is wrong.
Status ValidateEnvOptions(const EnvOptions& options);

}  // namespace eh::suites
