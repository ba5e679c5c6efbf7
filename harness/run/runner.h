// Executes one run: claims it in the database, trains for the budget, evaluates on schedule,
// stores every episode as it finishes, and resumes after a crash.
#pragma once

#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "agents/registry.h"
#include "categories/tasks.h"
#include "common/status.h"
#include "harness/run/execute_options.h"
#include "harness/run/fault.h"
#include "harness/run/run_config.h"
#include "results_db/database.h"
#include "results_db/layout.h"
#include "suites/builtin_tasks.h"
#include "suites/environment.h"

namespace eh::harness {

/// One finished episode's numbers, before it is stored.
struct EpisodeResult {
  double episode_return = 0.0;
  int64_t length = 0;  ///< env steps
  double wall_s = 0.0;
};

/// Plays one episode of `agent` in `env`. Explore mode feeds transitions to the agent.
/// Actions are checked against the spec (shape, finite, in range): a bad action is kAgent.
/// `on_step` (optional) runs after every environment step.
Result<EpisodeResult> PlayEpisode(suites::Environment& env, agents::Agent& agent, agents::Mode mode,
                                  uint64_t env_seed, uint64_t agent_seed,
                                  const std::function<void()>& on_step = {});

/// One planned episode in a run's fixed schedule.
struct ScheduledEpisode {
  db::Phase phase = db::Phase::kTrain;  ///< train or eval
  int64_t index = 0;                    ///< within its phase
  int64_t eval_step = -1;               ///< eval only: train env steps at that evaluation
};

/// A run's fixed schedule, positioned after the episodes already stored: train episodes until
/// the budget is reached; after each train episode that crosses a multiple of eval_every, and
/// after the last one, `eval_episodes` eval episodes. Built once from the stored episodes when
/// a run starts or resumes (O(n log n)), then advanced per played episode (O(log n)), so a run
/// of n episodes schedules in O(n log n), not O(n²).
class Schedule {
 public:
  /// Walks the schedule of `config` over `stored` to the first episode not stored. Stored
  /// episodes must fit the schedule (an eval episode at another step, eval episodes ahead of
  /// training, or more episodes than the schedule has are kInternal).
  static Result<Schedule> Resume(const RunConfig& config,
                                 const std::vector<db::EpisodeRecord>& stored);

  /// The next episode to play, or nullopt when the run is complete.
  const std::optional<ScheduledEpisode>& next() const { return next_; }

  /// Train env steps of the episodes walked so far.
  int64_t train_steps() const { return steps_; }

  /// Training episodes walked so far (stored or played): the index of the next one.
  int64_t train_episodes() const { return ti_; }

  /// Evaluation episodes walked so far (stored or played): the index of the next one.
  int64_t eval_episodes() const { return ei_; }

  /// Records that next() was played (`length` env steps, train episodes only) and walks on to
  /// the following episode not stored.
  Status Advance(int64_t length);

  /// Stored-episode lookups made so far: what the schedule costs (tests pin it linear).
  int64_t lookups() const { return lookups_; }

 private:
  Schedule(const RunConfig& config, const std::vector<db::EpisodeRecord>& stored);
  // Walks forward over stored episodes until one is missing or the run is complete.
  Status Walk();
  // Moves past train episode ti_ of `length` steps: opens an eval block if one is due.
  void FinishTrain(int64_t length);

  int64_t budget_steps_, eval_every_, eval_episodes_;
  std::map<int64_t, int64_t> train_;  ///< stored train index → length
  std::map<int64_t, int64_t> eval_;   ///< stored eval index → eval_step
  int64_t steps_ = 0, ti_ = 0, ei_ = 0, next_eval_ = 0;
  int64_t block_at_ = -1, block_left_ = 0;  ///< the eval block in progress (-1: none)
  bool final_block_done_ = false;
  int64_t played_train_ = 0, played_eval_ = 0;
  int64_t lookups_ = 0;
  std::optional<ScheduledEpisode> next_;
};

/// The next episode to play given the episodes stored so far (Schedule::Resume(...).next()).
Result<std::optional<ScheduledEpisode>> NextEpisode(const RunConfig& config,
                                                    const std::vector<db::EpisodeRecord>& done);

/// Where in a run a checkpoint is taken (always between episodes).
struct CheckpointPoint {
  int64_t env_steps = 0;       ///< training env steps so far
  int64_t train_episodes = 0;  ///< training episodes played before it
  int64_t eval_episodes = 0;   ///< evaluation episodes played before it
};

/// Asks `agent` for a checkpoint at db::CheckpointPath + ".partial", then renames it into place,
/// syncs the folder, records it as the run's newest and deletes the run's older checkpoints
/// (only the newest complete one is kept). An agent that declines ("unsupported") records
/// nothing. `faults` (optional) may stop the process halfway through the write. Under a lease
/// that no longer holds it writes nothing into place and returns kBusy.
Status SaveCheckpoint(db::Database& db, const std::string& db_path, const db::RunLease& lease,
                      const CheckpointPoint& at, agents::Checkpointing& agent,
                      FaultPlan* faults = nullptr);

/// Process facts recorded with a claimed run.
struct WorkerIdentity {
  std::string host;
  int64_t pid = 0;
  std::string versions_json = "{}";
};

/// How ExecuteRun ended.
enum class RunOutcome {
  kCompleted,    ///< every episode played and stored; the run is done
  kAlreadyDone,  ///< another process had finished it
  kBusy,         ///< another live process owns it
  kFailed,       ///< the run failed (its reason stored with it)
  kInterrupted,  ///< stopped on request (ExecuteOptions::stop_signal) and left resumable
};

/// Claims run `run_id` and plays its remaining episodes. A learner that checkpoints resumes
/// from its newest checkpoint (the episodes stored after it are deleted and played again); one
/// whose checkpoint cannot be restored starts over, with a warning stored in the run. Failures
/// inside the run (environment, agent) mark it failed and return kFailed with the reason in
/// `*failure`; database failures are returned as errors. `on_episode` (optional) sees every
/// stored episode.
Result<RunOutcome> ExecuteRun(const std::string& db_path, int64_t run_id, const WorkerIdentity& me,
                              const ExecuteOptions& options, std::string* failure,
                              const std::function<void(const db::EpisodeRecord&)>& on_episode = {});

/// The run's agent: the built-in of that name, or the external agent its settings describe
/// (plugins are loaded here).
Result<agents::AgentInfo> ResolveAgent(const RunConfig& config);

/// Stores the run's task and agent rows and the run itself (idempotent); returns the run id.
/// The task's tags and normalisation come from `tasks` (built-ins plus registered tasks).
Result<int64_t> RegisterRun(db::Database& db, const RunConfig& config,
                            const categories::TaskTable& tasks = suites::BuiltinTaskTable());

/// A run's agent restored from the run's newest checkpoint, beside an environment made with the
/// run's settings: what `render --run` plays an evaluation episode (and shows a world model's
/// views) with.
struct RestoredRun {
  RunConfig config;
  std::unique_ptr<suites::Environment> env;
  std::unique_ptr<agents::Agent> agent;
  int64_t env_steps = 0;  ///< the checkpoint's training steps
};

/// Restores run `run_id` of the database at `db_path` (opened read-only; nothing is written)
/// from its newest checkpoint: kNotFound when it has none (a done run's are deleted unless it ran
/// with --keep-checkpoints), kInvalidArgument when the agent cannot restore one.
Result<RestoredRun> RestoreRunFromCheckpoint(const std::string& db_path, int64_t run_id);

/// Training env steps the stored episodes reached: the last stored training episode's count.
int64_t TrainStepsOf(const std::vector<db::EpisodeRecord>& stored);

/// The run's key for its agent and checkpoints (AgentContext::run_key): "<settings hash>:<seed>".
std::string RunKeyOf(const db::RunRecord& run);

/// Rebuilds a run's config from its database row (settings JSON + seed).
Result<RunConfig> ConfigOfRun(const db::RunRecord& run);

/// Whether process `pid` on `host` is alive, seen from this machine (other hosts: assumed
/// alive, so only their heartbeat can make them stale).
bool OwnerAlive(const std::string& host, int64_t pid);

/// This machine's host name.
std::string HostName();

}  // namespace eh::harness
