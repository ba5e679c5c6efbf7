// The Agent interface: what the runner asks of every learning method, built in or external.
#pragma once

#include <cstdint>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "categories/properties.h"
#include "common/enum_names.h"
#include "common/status.h"
#include "suites/environment.h"

namespace eh::agents {

/// Explore = training behaviour (may be stochastic, may learn); eval = deterministic policy.
enum class Mode { kExplore, kEval };

/// The modes' names, as the protocol's `episode_start` and `act` messages carry them.
inline constexpr auto kModeNames =
    MakeEnumNames<Mode>("mode", {{Mode::kExplore, "explore"}, {Mode::kEval, "eval"}}, "eval");

/// Everything an agent is told once, before its first episode.
struct AgentContext {
  suites::EnvSpec env;                    ///< observation and action specs
  categories::Augmentation augmentation;  ///< the cell's augmentation, applied by the agent
  uint64_t seed = 0;                      ///< the run's seed
  int64_t budget_steps = 0;               ///< training budget in environment steps
  int threads = 1;                        ///< compute threads the agent may use
  std::string device = "cpu";             ///< compute device (libtorch agents)
  nlohmann::json config = nlohmann::json::object();  ///< agent-specific settings
  int64_t run_id = -1;  ///< the database run (-1 outside a database), told to external agents
  /// The run's settings hash and seed ("<hash>:<seed>", "" outside a database): checkpoints carry
  /// it, so a checkpoint written for another run or other settings is refused on restore.
  std::string run_key;
  /// Where an agent in another process writes its stdout and stderr: the run's log beside the
  /// database (results_db/layout's AgentLogPath), appended to by every attempt; "" = nowhere
  /// kept (outside a database).
  std::string log_path;
};

/// One training transition; references are valid only during the Observe call.
struct Transition {
  const suites::Observation& observation;
  const suites::Action& action;
  double reward;
  double discount;  ///< 0 on termination, 1 otherwise (including time-limit truncation)
  bool last;        ///< the episode ended here (termination or truncation)
  const suites::Observation& next_observation;
};

/// A learning method. One instance per run; never shared between threads.
class Agent {
 public:
  virtual ~Agent() = default;

  /// Called at every episode start. `episode_seed` is derived from the run seed and the
  /// episode's phase and index, so any per-episode randomness is reproducible.
  virtual Status BeginEpisode(uint64_t episode_seed, Mode mode) = 0;

  /// Chooses an action for `observation`, writing it into `action`.
  virtual Status Act(const suites::Observation& observation, Mode mode, suites::Action* action) = 0;

  /// Learns from one training transition (explore mode only).
  virtual Status Observe(const Transition& transition) = 0;

  /// Called at every episode end.
  virtual Status EndEpisode() = 0;

  /// True if the agent's behaviour from episode k on depends only on the run seed and k (no
  /// learned state), so an interrupted run can continue after its last stored episode.
  /// Otherwise an interrupted run restarts from its first episode.
  virtual bool ResumableAtEpisodeBoundary() const = 0;
};

/// Optional, beside Agent: an agent that can save its complete training state when the runner
/// asks (after each evaluation block and every --checkpoint-every env steps, always between
/// episodes) and restore it when an interrupted run resumes. Kept out of Agent so plugins built
/// against the Agent vtable stay valid.
class Checkpointing {
 public:
  virtual ~Checkpointing() = default;

  /// Whether the agent wants to be asked (a protocol agent's hello advertised it).
  virtual bool WantsCheckpoints() const = 0;

  /// Asks the agent to save its state at `path` (a file or folder it creates). True if it
  /// did, false if it declined ("unsupported"); an error fails the run like any agent error.
  virtual Result<bool> Checkpoint(const std::string& path) = 0;

  /// Restores the state a Checkpoint call saved at `path`, into an agent just made for the same
  /// run (before its first episode); the run then continues after the checkpoint's episodes.
  /// kUnavailable if the agent cannot restore (it only saves); any error makes the runner start
  /// the run over with a fresh agent and a warning, so a failed restore may leave this agent in
  /// any state.
  virtual Status Restore(const std::string& path) = 0;
};

/// Optional, beside Agent (as Checkpointing): a learner that reports its training losses, so the
/// runner keeps a loss curve beside the episodes (docs/agents.md, "Loss log").
class TrainingStats {
 public:
  virtual ~TrainingStats() = default;

  /// Each loss's mean over the updates since the last call ({"critic": 0.41, "actor": -3.2,
  /// ...}, only the terms this learner has), and "updates": their count; an empty object when
  /// there were none.
  virtual nlohmann::json TakeTrainingStats() = 0;
};

/// One row of a world model's views: an image per frame shown to it, channels-first uint8.
struct ModelView {
  std::string name;  ///< what the row shows ("reconstruction", "task", "distractor", "mask", ...)
  int channels = 3;
  int height = 0;
  int width = 0;
  std::vector<std::vector<uint8_t>> images;  ///< one per frame, channels × height × width bytes
};

/// Optional, beside Agent (as Checkpointing): a learner with a world model that shows what the
/// model makes of frames, for a person to look at (`render --run`).
class ModelViews {
 public:
  virtual ~ModelViews() = default;

  /// The model's rows of images for `frames`, observed in order after `actions` (actions[t] led
  /// to frames[t]; actions[0] is ignored), one image per frame in every row.
  virtual Result<std::vector<ModelView>> Views(const std::vector<suites::Observation>& frames,
                                               const std::vector<suites::Action>& actions) = 0;
};

}  // namespace eh::agents
