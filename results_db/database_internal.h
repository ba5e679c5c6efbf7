// Helpers shared by the files that define Database's members (database*.cc): row readers, the
// one binding of each record type into a statement, and the read-only sandbox. Not installed,
// not for use outside results_db/.
#pragma once

#include <SQLiteCpp/SQLiteCpp.h>

#include <exception>
#include <string>

#include "common/status.h"
#include "results_db/records.h"

namespace eh::db::internal {

/// A SQLite (or other) exception as a kDatabase error saying what was being done.
Error DbError(const std::string& what, const std::exception& e);

/// Lenient: a status text this build never writes reads as pending instead of failing the read.
RunStatus ParseStatus(const std::string& s);

/// The columns of a whole runs row, in the order ReadRun reads them.
inline constexpr const char* kRunColumns =
    "id, config_hash, seed, agent, agent_version, task, distractor, centring, augmentation, "
    "budget_steps, eval_every, eval_episodes, config_json, source, status, error, host, pid, "
    "heartbeat, started_at, ended_at, attempts, versions_json, threads, warning";

/// Reads a row selected with kRunColumns.
RunRecord ReadRun(SQLite::Statement& q);

/// Refuses (kBusy) a write under `lease` when its run has been claimed since the lease's claim;
/// an unfenced lease always passes. Called inside the write's transaction, so no claim can come
/// between the check and the write.
Status CheckLeaseHeld(SQLite::Database& db, const RunLease& lease);

/// The columns of a whole checkpoints row, in the order ReadCheckpoint reads them and
/// BindCheckpoint binds them.
inline constexpr const char* kCheckpointColumns =
    "run_id, env_steps, path, train_episodes, eval_episodes, bytes, write_s, created_at";

/// Reads a row selected with kCheckpointColumns.
CheckpointRecord ReadCheckpoint(SQLite::Statement& q);

/// Binds a checkpoints row (kCheckpointColumns) as parameters 1 to 8, with `run_id` for the
/// record's own (a merge stores it under the target's id) and `created_at` for its time.
void BindCheckpoint(SQLite::Statement& q, int64_t run_id, const CheckpointRecord& c,
                    double created_at);

/// The runs columns a RunSpec fills (its natural key first), in the order BindRunSpec binds
/// them; kRunSpecValues has one placeholder for each.
inline constexpr const char* kRunSpecColumns =
    "config_hash, seed, agent, agent_version, task, distractor, centring, augmentation, "
    "budget_steps, eval_every, eval_episodes, config_json, source";
inline constexpr const char* kRunSpecValues = "?,?,?,?,?,?,?,?,?,?,?,?,?";

/// Binds `config_hash` and the spec's columns (kRunSpecColumns) from parameter `first` on;
/// returns the index of the next parameter.
int BindRunSpec(SQLite::Statement& q, int first, const std::string& config_hash, const RunSpec& s);

/// Binds a task row's eight columns (name, suite, action_type, reward_density, groups_json,
/// norm_random, norm_reference, norm_source) as parameters 1 to 8.
void BindTask(SQLite::Statement& q, const TaskRecord& t);

/// Binds an episode row's eight columns (run_id, phase, idx, eval_step — NULL for train —,
/// env_steps, return, length, wall_s) as parameters 1 to 8.
void BindEpisode(SQLite::Statement& q, int64_t run_id, const EpisodeRecord& e);

/// Makes a read-only connection unable to change anything (query_only, plus an authorizer
/// that refuses ATTACH/DETACH and PRAGMAs that write); defined with Query (database_query.cc).
void InstallReadOnlySandbox(SQLite::Database& db);

}  // namespace eh::db::internal
