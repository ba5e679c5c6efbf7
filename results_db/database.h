// The results database: one SQLite file (WAL) shared by every worker and command.
#pragma once

#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "common/status.h"
#include "results_db/records.h"

namespace SQLite {
class Database;
class Statement;
}  // namespace SQLite

namespace eh::db {

/// Whether a connection may write.
enum class OpenMode { kReadWrite, kReadOnly };

/// Whether a database path may be a symbolic link: kRefuse for files the harness names itself
/// (a cluster shard), where a planted link would make SQLite create or write its target.
enum class Links { kFollow, kRefuse };

/// Decides whether the process that last claimed a run is still alive (host, pid).
using OwnerAlive = std::function<bool(const std::string& host, int64_t pid)>;

/// Whether `path` names a database that lives in memory (":memory:", "file::memory:...", or no
/// path): nothing may be put beside it, and nothing of it outlives its process.
bool InMemoryDatabase(const std::string& path);

/// Whether `e` can be stored: SQLite keeps NaN as NULL and inf as a real, and either would
/// poison every aggregate, so a non-finite return or wall time is kInvalidArgument.
Status CheckStorable(int64_t run_id, const EpisodeRecord& e);

/// A connection to the results database. Not shared between threads or processes: each worker
/// opens its own. Every write is a short IMMEDIATE transaction under a busy timeout, so
/// concurrent commands wait for each other instead of failing with "database is locked".
/// The writes a run's owner makes take its RunLease and are refused (kBusy) once the run has been
/// claimed again; each has an overload by run id, which writes unfenced, for everyone else.
class Database {
 public:
  /// Opens (creating if needed) and migrates to the current schema; ":memory:" for tests.
  /// kReadOnly opens with SQLITE_OPEN_READONLY and never migrates; an old schema is an error.
  /// Links::kRefuse opens with SQLITE_OPEN_NOFOLLOW: a link at `path` is an error.
  static Result<Database> Open(const std::string& path, OpenMode mode = OpenMode::kReadWrite,
                               int busy_timeout_ms = 60000, Links links = Links::kFollow);

  Database(Database&&) noexcept;
  Database& operator=(Database&&) noexcept;
  ~Database();

  /// Switches this file from WAL to a rollback journal (persistent). WAL's index lives in shared
  /// memory, which hosts on a network file system do not share, so a file read from one host
  /// while another writes it (a cluster shard) must use a rollback journal and file locks.
  Status UseRollbackJournal();

  /// The schema version this file is at.
  Result<int> SchemaVersion();

  /// Inserts or updates a task row (keyed by name).
  Status UpsertTask(const TaskRecord& task);

  /// Inserts an agent row unless (name, version) is there already.
  Status UpsertAgent(const AgentRecord& agent);

  /// The run with this natural key (config hash + seed), inserting it as pending if new.
  /// A hash match with different stored settings is reported as kInternal (hash collision).
  Result<int64_t> EnsureRun(const RunSpec& spec);

  /// Reads one run.
  Result<RunRecord> GetRun(int64_t run_id);

  /// All runs, in id order.
  Result<std::vector<RunRecord>> ListRuns();

  /// Tries to take ownership of a run. A running run is taken over when its owner is dead
  /// (`alive` says no) or its heartbeat is older than `stale_after_s`; a failed or pending
  /// run is simply taken. Stored episodes are kept, so the caller may continue after them.
  /// A claim counts one more attempt; the new count is the lease the owner writes under.
  Result<Claim> ClaimRun(int64_t run_id, const std::string& host, int64_t pid, double stale_after_s,
                         const OwnerAlive& alive, const std::string& versions_json,
                         int64_t threads);

  /// Deletes a run's stored episodes, for a restart from scratch (agents that cannot resume).
  Status DiscardEpisodes(const RunLease& lease);
  Status DiscardEpisodes(int64_t run_id) { return DiscardEpisodes(RunLease{run_id, {}}); }

  /// The run's external-agent files as stored (a JSON object of path -> hash; "{}" for none).
  Result<std::string> RunAgentFiles(int64_t run_id);

  /// Stores the run's external-agent files (see RunAgentFiles).
  Status SetRunAgentFiles(int64_t run_id, const std::string& files_json);

  /// Stores finished episodes and refreshes the owner's heartbeat, in one transaction; the
  /// batch is refused whole if CheckStorable refuses one of them.
  /// Idempotent: an episode already stored under (run, phase, index) is left as it is.
  Status AppendEpisodes(const RunLease& lease, const std::vector<EpisodeRecord>& episodes);
  Status AppendEpisodes(int64_t run_id, const std::vector<EpisodeRecord>& episodes) {
    return AppendEpisodes(RunLease{run_id, {}}, episodes);
  }

  /// Refreshes the heartbeat of a run this process owns.
  Status Heartbeat(const RunLease& lease);

  /// Marks a run done or failed (error text kept for failed runs).
  Status FinishRun(const RunLease& lease, RunStatus status, const std::string& error);
  Status FinishRun(int64_t run_id, RunStatus status, const std::string& error) {
    return FinishRun(RunLease{run_id, {}}, status, error);
  }

  /// Whether `lease` still holds: kBusy once another process has claimed its run since (for
  /// an owner about to write files beside the database, such as a checkpoint).
  Status CheckLease(const RunLease& lease);

  /// Episodes of one run ordered by phase and index.
  Result<std::vector<EpisodeRecord>> Episodes(int64_t run_id);

  /// All stored tasks.
  Result<std::vector<TaskRecord>> Tasks();

  /// Per-run count of stored train env steps (max env_steps of train episodes), for progress.
  Result<std::vector<std::pair<int64_t, int64_t>>> TrainProgress();

  /// Stores measured tags, replacing earlier measurements of the same (task, key).
  Status StoreMeasuredTags(const std::vector<MeasuredTag>& tags);

  /// Records `checkpoint` as its run's newest and drops the run's other checkpoint rows in the
  /// same transaction (only the newest complete checkpoint of a run is kept). Returns the
  /// dropped rows' env-steps counts: the caller deletes their files, named from the layout
  /// (results_db/layout.h), never from the rows' paths.
  Result<std::vector<int64_t>> RecordCheckpoint(const RunLease& lease,
                                                const CheckpointRecord& checkpoint);
  Result<std::vector<int64_t>> RecordCheckpoint(const CheckpointRecord& checkpoint) {
    return RecordCheckpoint(RunLease{checkpoint.run_id, {}}, checkpoint);
  }

  /// The run's recorded checkpoints, in env_steps order (at most one once RecordCheckpoint has
  /// run; older databases may hold several).
  Result<std::vector<CheckpointRecord>> Checkpoints(int64_t run_id);

  /// The run's newest checkpoint (largest env_steps, then newest), if any.
  Result<std::optional<CheckpointRecord>> LatestCheckpoint(int64_t run_id);

  /// Resuming from a checkpoint: deletes the run's training episodes with index >=
  /// `train_episodes` and its evaluation episodes with index >= `eval_episodes`, in one
  /// transaction (episodes played after the checkpoint are played again, never stored twice).
  Status TruncateEpisodes(const RunLease& lease, int64_t train_episodes, int64_t eval_episodes);
  Status TruncateEpisodes(int64_t run_id, int64_t train_episodes, int64_t eval_episodes) {
    return TruncateEpisodes(RunLease{run_id, {}}, train_episodes, eval_episodes);
  }

  /// Drops the run's checkpoint rows (e.g. one that could not be restored); the files stay.
  Status DropCheckpoints(const RunLease& lease);
  Status DropCheckpoints(int64_t run_id) { return DropCheckpoints(RunLease{run_id, {}}); }

  /// Adds `warning` to the run's warnings ("; "-joined with earlier ones).
  Status AddRunWarning(const RunLease& lease, const std::string& warning);
  Status AddRunWarning(int64_t run_id, const std::string& warning) {
    return AddRunWarning(RunLease{run_id, {}}, warning);
  }

  /// Stores cell definitions. A built-in cell's row is replaced by this binary's definition; a
  /// user cell already stored with another definition is kInvalidArgument naming both origins
  /// (one id, two meanings, would mix their runs), and nothing is written.
  Status StoreCells(const std::vector<StoredCell>& cells);

  /// Every stored cell, by id.
  Result<std::vector<StoredCell>> StoredCells();

  /// All measured tags, ordered by task and key.
  Result<std::vector<MeasuredTag>> MeasuredTags();

  /// Stores a whole import in one transaction: the imports row, every run (done, with one eval
  /// episode) and agent families. All or nothing: a run whose natural key is already stored is
  /// kInvalidArgument naming its line, and nothing is written. Returns the import's id.
  Result<int64_t> ImportRuns(const ImportRecord& import, const std::vector<ImportedRun>& runs);

  /// Folds done runs read from another database into this one, all in one transaction, keyed by
  /// natural key (config hash + seed): a run new here is added with its episodes and checkpoint
  /// rows; a run stored here but not done is replaced by the given one (its episodes and
  /// checkpoint rows too); a run done here is left as it is, so merging the same runs twice
  /// changes nothing. Task and agent rows are added where missing, imports rows unless an
  /// identical one is stored. Runs that are not done are kInvalidArgument (the caller decides
  /// what to skip). `fail_with` (an errno, 0 = none) fails the merge after half of the runs
  /// are written, inside the transaction, as a disk filling up would: the fault-injection
  /// tests' hook (harness/run/fault.h); nothing of it is committed.
  Result<MergeCounts> MergeRuns(const std::vector<TaskRecord>& tasks,
                                const std::vector<AgentRecord>& agents,
                                const std::vector<ImportRecord>& imports,
                                const std::vector<MergedRun>& runs, int fail_with = 0);

  /// Every import, in id order.
  Result<std::vector<ImportRecord>> Imports();

  /// Every agent row (name, version, family), ordered by name and version.
  Result<std::vector<AgentRecord>> Agents();

  /// Runs arbitrary SQL and returns its rows. On a read-only connection nothing can change.
  Result<QueryResult> Query(const std::string& sql, const QueryLimits& limits = {});

  /// Runs one SQL statement, handing its column names to `on_columns` once and then each row
  /// to `on_row` as SQLite produces it (nothing is held). A limit reached stops the statement
  /// with kInvalidArgument saying which one and how to raise it; the rows handed over before
  /// stay handed over.
  Status QueryEach(const std::string& sql, const QueryLimits& limits,
                   const std::function<void(const std::vector<std::string>&)>& on_columns,
                   const std::function<void(std::vector<Cell>&&)>& on_row);

 private:
  explicit Database(std::unique_ptr<SQLite::Database> db);
  std::unique_ptr<SQLite::Database> db_;
  // The per-episode statements, prepared on first use and kept for the connection's life;
  // declared after db_, so they are finalised before it closes.
  std::unique_ptr<SQLite::Statement> insert_episode_;
  std::unique_ptr<SQLite::Statement> heartbeat_;
};

/// The schema version this build writes.
int CurrentSchemaVersion();

/// Stable 16-hex-digit hash (FNV-1a 64) of a settings string, used as a natural key.
std::string ConfigHash(const std::string& canonical_json);

/// Unix time in seconds with sub-second precision.
double NowSeconds();

}  // namespace eh::db
