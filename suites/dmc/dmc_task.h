// The control suite's episode loop (dm_control.rl.control.Environment) over one task definition.
#pragma once

#include <mujoco/mujoco.h>

#include <memory>
#include <optional>
#include <random>
#include <string>
#include <utility>
#include <vector>

#include "common/status.h"
#include "suites/distractor/video_library.h"
#include "suites/environment.h"
#include "suites/frame_stack.h"
#include "suites/mujoco/model.h"
#include "suites/render/renderer.h"

namespace eh::suites::dmc {

/// The dm_control revision whose models the control-suite tasks compile to (every compiled
/// quantity equal, tests/suites/dmc/conformance_test.cc). It is part of every control-suite run's
/// settings, so results from models before and after a change are never mixed or resumed.
inline constexpr const char* kModelRevision = "dm_control 985d094";

/// The fixed numbers of one control-suite task, given by its definition once.
struct DmcTaskFacts {
  std::string name;           ///< registry name, e.g. "dmc/cartpole-swingup"
  double control_timestep;    ///< seconds per control step (one agent action is held this long)
  double time_limit;          ///< seconds per episode (time_limit / control_timestep steps)
  int default_action_repeat;  ///< the pixel benchmarks' action repeat for this task
  int state_dim;              ///< length of the low-dimensional state observation
};

/// What one control-suite task adds to the shared loop: its model, initial state, observation and
/// reward. Bound to one model instance (it caches ids), so each environment owns its own.
class DmcTaskDefinition {
 public:
  /// A definition with the task's fixed numbers.
  explicit DmcTaskDefinition(DmcTaskFacts facts) : facts_(std::move(facts)) {}
  virtual ~DmcTaskDefinition() = default;

  /// Registry name, e.g. "dmc/cartpole-swingup".
  const std::string& name() const { return facts_.name; }

  /// Seconds per control step (one agent action is held this long).
  double control_timestep() const { return facts_.control_timestep; }

  /// Seconds per episode; episode length is time_limit / control_timestep control steps.
  double time_limit() const { return facts_.time_limit; }

  /// The pixel benchmarks' action repeat for this task.
  int default_action_repeat() const { return facts_.default_action_repeat; }

  /// Length of the low-dimensional state observation.
  int state_dim() const { return facts_.state_dim; }

  /// The task's complete MJCF document.
  virtual std::string ModelXml() const = 0;

  /// Looks up the joints and bodies the task reads; kSimulation if `model` lacks one.
  virtual Status Bind(const mjModel& model) = 0;

  /// Sets the initial state (after mj_resetData and a forward pass); randomness from `rng` only.
  /// `model` is the environment's own copy: tasks that change it per episode, as dm_control's
  /// do (reacher's target, finger's damping and hidden sites), write to it.
  virtual void InitializeEpisode(mjModel* model, mjData* data, std::mt19937_64* rng) = 0;

  /// Writes state_dim() values describing the current (forward-computed) state.
  virtual void Observe(const mjModel& model, const mjData& data, double* out) const = 0;

  /// Reward of the current state and control.
  virtual double Reward(const mjModel& model, const mjData& data) const = 0;

 private:
  DmcTaskFacts facts_;
};

/// A control-suite Environment: owns its model copy (so it may toggle the actuation flag during
/// reset), its data, renderer and frame stack. Not thread-safe; one per worker.
class DmcTask final : public Environment {
 public:
  /// Compiles the task's model and prepares rendering as `options` ask; options must pass
  /// ValidateEnvOptions (checked again here).
  static Result<std::unique_ptr<DmcTask>> Create(std::unique_ptr<DmcTaskDefinition> task,
                                                 const EnvOptions& options);

  ~DmcTask() override;
  DmcTask(const DmcTask&) = delete;
  DmcTask& operator=(const DmcTask&) = delete;

  /// The environment's fixed description.
  const EnvSpec& spec() const override { return spec_; }

  /// mj_resetData, forward without actuation, task init from `seed`, forward without actuation,
  /// observe. Writes a kFirst step with reward 0 and discount 1.
  Status Reset(uint64_t seed, TimeStep* out) override;

  /// Clips the action to [-1, 1] and runs action_repeat control steps (fewer if the episode's
  /// 1000th control step comes first), summing their rewards; renders once at the end.
  Status Step(const Action& action, TimeStep* out) override;

  /// Test hook: overwrites qpos/qvel mid-episode (after Reset) and recomputes derived quantities
  /// with a forward pass without actuation, as a reset does. The episode clock is untouched.
  Status SetStateForTest(const std::vector<double>& qpos, const std::vector<double>& qvel);

  /// The compiled model (read-only view, for tests and benchmarks).
  const mjModel& model() const { return *model_; }

  /// The current simulation state (read-only view, for tests).
  const mjData& data() const { return *data_; }

  /// Physics substeps per control step.
  int substeps() const { return substeps_; }

  /// The natural-video player (clip order, position, clips shown this episode); null unless the
  /// distractor is on and pixels are rendered.
  const distractor::VideoPlayer* video_player() const {
    return video_player_ ? &*video_player_ : nullptr;
  }

  /// The decoded clips behind video_player(); null when it is.
  const distractor::VideoLibrary* video_library() const { return video_library_.get(); }

  /// With the distractor on: width·height bytes, rows top-down, 1 where the newest frame shows
  /// the video. Empty otherwise.
  const std::vector<uint8_t>& background_mask() const { return background_mask_; }

  /// A segmentation render of the current state through this environment's renderer
  /// and model (geom id per pixel, -1 nothing drawn; see Renderer::RenderSegmentation).
  Status RenderSegmentationMask(std::vector<int>* geom_ids);

 private:
  DmcTask(std::unique_ptr<DmcTaskDefinition> task, const EnvOptions& options);

  /// The newest frame's relevance mask into `out` (width·height bytes, rows top-down as the
  /// frames): 255 where a geom of any body but the world's is drawn, else 0.
  Status RenderRelevanceMask(uint8_t* out);

  /// mj_forward with the actuation flag temporarily set, as dm_control's reset does.
  void ForwardWithoutActuation();

  /// Advances one control step: the substeps, then mj_step1 so positions-derived quantities
  /// (xmat, sensors) match qpos for reward and observation.
  void ControlStep();

  /// kSimulation if MuJoCo flagged a bad qpos/qvel/qacc (it resets the state when it does).
  Status CheckPhysics(const char* when) const;

  /// Fills the observation of `out` (state and/or pixels) from the current state; on a first
  /// step the frame stack is filled with the first frame.
  Status Observe(bool first, TimeStep* out);

  std::unique_ptr<DmcTaskDefinition> task_;
  bool pixels_;
  bool state_;
  EnvSpec spec_;
  mujoco::ModelPtr model_;
  mujoco::DataPtr data_;
  std::unique_ptr<render::Renderer> renderer_;
  std::optional<FrameStack> frames_;
  std::optional<FrameStack> masks_;  ///< EnvOptions::mask: one byte per pixel and frame
  std::vector<int> geom_ids_;        ///< scratch of the mask's segmentation render
  std::unique_ptr<const distractor::VideoLibrary> video_library_;  ///< before the player using it
  std::optional<distractor::VideoPlayer> video_player_;
  std::vector<uint8_t> background_mask_;
  std::mt19937_64 rng_;
  int substeps_ = 1;
  int env_steps_ = 0;     ///< control steps taken in the current episode
  bool running_ = false;  ///< an episode is in progress (Reset done, last step not reached)
};

}  // namespace eh::suites::dmc
