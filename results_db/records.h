// Plain rows of the results database, as the rest of the program sees them.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <variant>
#include <vector>

#include "common/enum_names.h"

namespace eh::db {

/// Lifecycle of a run row. done and failed are final for one attempt; a rerun retries failed.
enum class RunStatus { kPending, kRunning, kDone, kFailed };

/// The text forms stored in the runs.status column.
inline constexpr auto kRunStatusNames = MakeEnumNames<RunStatus>("run status",
                                                                 {{RunStatus::kPending, "pending"},
                                                                  {RunStatus::kRunning, "running"},
                                                                  {RunStatus::kDone, "done"},
                                                                  {RunStatus::kFailed, "failed"}},
                                                                 "pending");

/// Text form stored in the runs.status column.
const char* ToString(RunStatus s);

/// Which part of a run's schedule an episode belongs to: training or evaluation.
enum class Phase { kTrain, kEval };

/// The text forms stored in the episodes.phase column (the schema's CHECK allows exactly these).
inline constexpr auto kPhaseNames =
    MakeEnumNames<Phase>("phase", {{Phase::kTrain, "train"}, {Phase::kEval, "eval"}});

/// Text form stored in the episodes.phase column.
const char* ToString(Phase p);

/// A checkpoint an agent wrote when the runner asked, between two episodes: the run resumes
/// from it after its first `train_episodes` training and `eval_episodes` evaluation episodes.
struct CheckpointRecord {
  int64_t run_id = 0;
  int64_t env_steps = 0;        ///< training env steps when it was written
  std::string path;             ///< where it was written; informative only (results_db/layout.h)
  int64_t train_episodes = -1;  ///< training episodes before it (-1: a row from before resume)
  int64_t eval_episodes = -1;   ///< evaluation episodes before it (-1 likewise)
  int64_t bytes = 0;            ///< its size on disk
  double write_s = 0;           ///< seconds the agent took to write it
  double created_at = 0;        ///< unix seconds; filled when read
};

/// A task row: the tags it was registered with, so a database is self-describing.
struct TaskRecord {
  std::string name;
  std::string suite;
  std::string action_type;
  std::string reward_density;
  std::vector<std::string> groups;
  double norm_random = 0.0;
  double norm_reference = 1.0;
  std::string norm_source;
};

/// An agent row: name and version identify it; config is its JSON settings.
struct AgentRecord {
  std::string name;
  std::string version;
  std::string family;
  std::string config_json = "{}";
};

/// What identifies a run: everything but its progress. `config_json` holds the full settings
/// (budget, eval schedule, observation and render settings, agent config) and its hash plus the
/// seed form the natural key, so planning the same run twice finds the same row.
struct RunSpec {
  std::string agent;
  std::string agent_version;
  std::string task;
  std::string distractor = "none";
  std::string centring = "centred";
  std::string augmentation = "none";
  int64_t seed = 0;
  int64_t budget_steps = 0;
  int64_t eval_every = 0;
  int64_t eval_episodes = 0;
  std::string config_json = "{}";
  std::string source = "harness";  ///< "harness" (run here) or ImportedSource(origin)
};

/// The `source` of a run imported from `origin` ("import:<origin>").
inline std::string ImportedSource(const std::string& origin) { return "import:" + origin; }

/// Where an imported run came from (the text `import --source` gave); nullopt for a run made
/// here.
inline std::optional<std::string> ImportOrigin(const RunSpec& spec) {
  constexpr std::string_view kPrefix = "import:";
  if (spec.source.rfind(kPrefix, 0) != 0) return std::nullopt;
  return spec.source.substr(kPrefix.size());
}

/// A run row as stored.
struct RunRecord {
  int64_t id = 0;
  RunSpec spec;
  std::string config_hash;
  RunStatus status = RunStatus::kPending;
  std::string error;
  std::string host;
  int64_t pid = 0;
  double heartbeat = 0.0;   ///< unix seconds of the owner's last sign of life
  double started_at = 0.0;  ///< first claim, unix seconds
  double ended_at = 0.0;
  int64_t attempts = 0;
  std::string versions_json = "{}";
  int64_t threads = 1;
  /// What went wrong without failing the run (e.g. a checkpoint that could not be restored, so
  /// the run started over), "; "-separated; kept across attempts.
  std::string warning;
};

/// How `runs.error` starts for a run stopped part way and left pending to resume (a signal, a
/// write that failed): `run` does not count such a run failed, `status` and `merge` say why.
inline constexpr std::string_view kInterruptedPrefix = "interrupted: ";

/// Whether `run` was stopped part way and left resumable (see kInterruptedPrefix).
inline bool WasInterrupted(const RunRecord& run) {
  return run.status == RunStatus::kPending && run.error.rfind(kInterruptedPrefix, 0) == 0;
}

/// One finished episode. Train episodes are indexed 0.. in order; eval episodes likewise across
/// all evaluation points, with eval_step the training env steps at which they were run.
struct EpisodeRecord {
  int64_t run_id = 0;
  Phase phase = Phase::kTrain;  ///< train or eval
  int64_t index = 0;
  int64_t eval_step = -1;  ///< eval only; -1 for train
  int64_t env_steps = 0;   ///< training env steps completed when the episode ended
  double episode_return = 0.0;
  int64_t length = 0;  ///< env steps in the episode
  double wall_s = 0.0;
};

/// One measured task property (e.g. reward density from random-policy rollouts).
struct MeasuredTag {
  std::string task;
  std::string key;  ///< "nonzero_reward_fraction", "mean_step_reward", ...
  double value = 0.0;
  int64_t episodes = 0;
  int64_t seed = 0;
  std::string settings_json = "{}";
};

/// A cell's definition as stored with the runs made or imported under it.
struct StoredCell {
  std::string id;
  std::string origin;      ///< "builtin" or the categories file it was read from
  std::string definition;  ///< the cell's JSON object, as in a categories file
};

/// One `evalharness import` of a results file: where the rows came from.
struct ImportRecord {
  int64_t id = 0;
  std::string source;  ///< the user's --source text (a paper, a table), also in runs.source
  std::string file;    ///< the file's name as given
  std::string format;  ///< "csv" or "json"
  int64_t rows = 0;
  double imported_at = 0.0;
};

/// One imported run: a done run with one evaluation point holding the published score.
struct ImportedRun {
  RunSpec spec;        ///< source "import:<text>", eval_step = spec.budget_steps
  double score = 0.0;  ///< raw (unnormalised) score, stored as the eval episode's return
  std::string family;  ///< method family for the agents table ("" = leave as is)
  int64_t line = 0;    ///< line (CSV) or row number (JSON) in the file, for errors
  /// A learning curve's (env step, raw score) points in step order, each stored as one
  /// evaluation at that step (score is the last one's); empty for a single final score.
  std::vector<std::pair<int64_t, double>> curve;
};

/// The result of trying to take ownership of a run.
enum class ClaimOutcome {
  kClaimed,  ///< this process now owns the run (fresh, failed before, or taken over)
  kDone,     ///< already finished: nothing to do
  kBusy,     ///< a live process owns it
};

/// Whose write to a run this is. A run's owner writes under its claim's lease: `attempt` is the
/// run's `attempts` count as its ClaimRun set it, and every write made under it is refused
/// (kBusy) once another process has claimed the run since. An owner that stalled past the
/// stale-heartbeat limit and was taken over therefore cannot write beside its successor. A
/// process that does not own the run (the pool marking a dead worker's run failed, planning,
/// tests) writes unfenced: no attempt.
struct RunLease {
  int64_t run_id = 0;
  std::optional<int64_t> attempt;  ///< the claim's fencing token; none: unfenced
};

/// What ClaimRun did, and on kClaimed the lease the new owner writes under.
struct Claim {
  ClaimOutcome outcome = ClaimOutcome::kBusy;
  RunLease lease;
};

/// A run read from another database (a shard), with its episodes and checkpoint rows, for
/// Database::MergeRuns.
struct MergedRun {
  RunRecord run;
  std::vector<EpisodeRecord> episodes;
  /// Copied as they are (paths stay absolute, into the shard's folder; run_id is the shard's).
  std::vector<CheckpointRecord> checkpoints;
};

/// What Database::MergeRuns did with the runs it was given.
struct MergeCounts {
  int64_t added = 0;         ///< runs new to this database
  int64_t replaced = 0;      ///< runs stored here unfinished, now the other database's done run
  int64_t already_done = 0;  ///< runs already done here: left as they are
  int64_t episodes = 0;      ///< episode rows written
  int64_t checkpoints = 0;   ///< checkpoint rows written
  int64_t imports = 0;       ///< imports rows new to this database
};

/// One cell of a query result, typed as SQLite stored it (monostate = NULL).
using Cell = std::variant<std::monostate, int64_t, double, std::string>;

/// A query result: column names and typed rows.
struct QueryResult {
  std::vector<std::string> columns;
  std::vector<std::vector<Cell>> rows;
};

/// Bounds on one query (0: none), so a runaway statement (a recursive CTE, a cross join) ends
/// with a message instead of running or growing until killed.
struct QueryLimits {
  double timeout_s = 0;   ///< wall-clock seconds the statement may run
  int64_t max_rows = 0;   ///< rows it may return
  int64_t max_bytes = 0;  ///< bytes of cell values it may return (numbers count 8)
};

}  // namespace eh::db
