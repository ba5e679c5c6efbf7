// The environment interface every suite implements: dm_env-like time steps over pixel frames.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "categories/properties.h"
#include "common/enum_names.h"
#include "common/status.h"

namespace eh::suites {

/// Position of a time step in its episode.
enum class StepType { kFirst, kMid, kLast };

/// What the agent may output: a box in R^dim, or one of num_actions choices.
struct ActionSpec {
  categories::ActionType type = categories::ActionType::kContinuous;
  int dim = 0;               ///< continuous: action dimension
  std::vector<double> low;   ///< continuous: per-dimension lower bound
  std::vector<double> high;  ///< continuous: per-dimension upper bound
  int num_actions = 0;       ///< discrete: number of actions
};

/// What an observation holds. Pixels are uint8, channels-first, frames stacked along channels:
/// shape [frame_stack * 3, height, width], oldest frame first.
struct ObservationSpec {
  bool has_pixels = true;
  int frame_stack = 3;
  int channels = 9;  ///< frame_stack * 3
  int height = 84;
  int width = 84;
  int state_dim = 0;  ///< low-dimensional state length (0 when not provided)
  /// Observations carry a relevance mask: one byte per pixel and stacked frame, frame_stack ×
  /// height × width, 255 where the task's own bodies are drawn (EnvOptions::mask).
  bool has_mask = false;
};

/// One observation: stacked frames and/or the low-dimensional state.
struct Observation {
  std::vector<uint8_t> pixels;  ///< channels*height*width bytes, empty when has_pixels is false
  std::vector<double> state;    ///< state_dim values, empty when state_dim is 0
  std::vector<uint8_t> mask;    ///< frame_stack*height*width bytes with has_mask, else empty
};

/// One agent-level action. Continuous actions are clipped to the spec by the environment.
struct Action {
  std::vector<double> continuous;
  int discrete = 0;
};

/// dm_env-like time step. `truncated` marks a time-limit end (discount stays 1); a true
/// termination has discount 0. Rewards are summed over the action repeat.
struct TimeStep {
  StepType type = StepType::kFirst;
  double reward = 0.0;
  double discount = 1.0;
  bool truncated = false;
  int env_steps = 0;  ///< environment (control) steps this time step consumed (0 on reset)
  Observation observation;

  bool first() const { return type == StepType::kFirst; }
  bool last() const { return type == StepType::kLast; }
};

/// Static description of an environment instance.
struct EnvSpec {
  std::string task;
  ObservationSpec observation;
  ActionSpec action;
  int action_repeat = 1;
  int max_env_steps = 1000;  ///< environment steps per episode before truncation
};

/// Named GL settings: "dmc" (the suite's look: 4x MSAA, shadows, reflection, skybox) or "fast".
struct RenderSettings {
  std::string name = "fast";
  int width = 84;
  int height = 84;
};

/// Where the natural-video distractor (categories::Distractor::kNaturalVideo) takes its clips
/// from; ignored for other distractor settings.
struct DistractorOptions {
  /// Folder whose *.avi/*.mp4/*.mkv/*.webm files are the clips (Debian's opencv-doc by default).
  std::string videos_dir = "/usr/share/doc/opencv-doc/examples/data";
  bool grayscale = false;          ///< grey frames replicated into R, G and B (as in DBC)
  int max_frames_per_clip = 1000;  ///< decoded frames kept per clip, bounding memory
};

/// Settings of the arcade (grid game) suite; ignored by other suites.
struct ArcadeOptions {
  /// Chance that the previous action is repeated instead of the agent's (MinAtar's default).
  double sticky_action_prob = 0.1;
  bool difficulty_ramping = true;  ///< the published difficulty ramp (MinAtar's default)
};

/// What a planned run observes: rendered pixels, or the low-dimensional state alone (for sanity
/// checks); EnvOptions records the choice as its pixels and state flags.
enum class ObservationMode { kPixels, kState };

/// The names `run --observation` takes.
inline constexpr auto kObservationModeNames = MakeEnumNames<ObservationMode>(
    "observation", {{ObservationMode::kPixels, "pixels"}, {ObservationMode::kState, "state"}});

/// How to build an environment: observation mode, sizes, repeat, pipeline.
struct EnvOptions {
  bool pixels = true;  ///< render pixel observations
  bool state = true;   ///< also provide the low-dimensional state
  /// Also render each frame's relevance mask (the pixels of the task's bodies, not the world's
  /// floor, rails or sky): one more segmentation pass per frame, for agents that ask for it
  /// (AgentInfo::wants_mask). The control suite renders it; other suites refuse it.
  bool mask = false;
  int frame_stack = 3;
  int action_repeat = 0;  ///< 0 = the task's default (cartpole 8, ...)
  RenderSettings render;
  categories::Pipeline pipeline;  ///< distractor and centring are the environment's business
  DistractorOptions distractor;   ///< video source when pipeline.distractor is natural-video
  ArcadeOptions arcade;           ///< sticky actions and ramping for arcade/ tasks
};

/// One environment; not thread-safe, one per worker. Reset/Step write into caller-owned
/// TimeSteps so the hot loop does not allocate.
class Environment {
 public:
  virtual ~Environment() = default;

  /// The environment's fixed description.
  virtual const EnvSpec& spec() const = 0;

  /// Starts an episode whose initial state is drawn from `seed` alone.
  virtual Status Reset(uint64_t seed, TimeStep* out) = 0;

  /// Applies `action` for action_repeat control steps. Stepping after a last step is an error.
  virtual Status Step(const Action& action, TimeStep* out) = 0;
};

}  // namespace eh::suites
