// The files a results database owns beside itself, and the one place their paths are decided.
//
// A database is a file people share, copy and edit by hand, so nothing read from it names a
// file the harness writes or deletes: the journal, checkpoint, loss-log and shard paths are
// derived here from the database's path and a run id (the checkpoint paths stored in it are
// informative only). Each folder on the way is checked to be a real folder of this user, so a
// planted symbolic link cannot turn a write or a delete onto files the harness did not make.
#pragma once

#include <cstdint>
#include <string>

#include "common/status.h"

namespace eh::db {

/// The journal of run `run_id`: `<db>.journal/run-<id>`; "" for an in-memory database (nothing
/// outlives its process, so episodes go straight to the database).
std::string JournalPath(const std::string& db_path, int64_t run_id);

/// The folder of run `run_id`'s checkpoints, `<db>.checkpoints/run-<id>` (absolute); "" in memory.
std::string RunCheckpointFolder(const std::string& db_path, int64_t run_id);

/// Run `run_id`'s checkpoint at `env_steps` training env steps:
/// `<db>.checkpoints/run-<id>/step-<env_steps>` (absolute); "" for an in-memory database. The
/// agent writes it under the same name plus ".partial" first.
std::string CheckpointPath(const std::string& db_path, int64_t run_id, int64_t env_steps);

/// Run `run_id`'s loss log: `<db>.losses/run-<id>.jsonl` (absolute); "" in memory. One JSON
/// line per training episode of a learner that reports losses: {"episode", "env_steps",
/// "losses"}. Episodes replayed after a resume append their line again; readers keep the last
/// line per episode.
std::string LossLogPath(const std::string& db_path, int64_t run_id);

/// Run `run_id`'s external-agent log: `<db>.logs/run-<id>.log` (absolute); "" in memory. What
/// the agent's process wrote to stdout and stderr, each start headed by a line.
std::string AgentLogPath(const std::string& db_path, int64_t run_id);

/// The default folder of a database's Slurm shards: `<db>.shards`.
std::string DefaultShardDir(const std::string& db_path);

/// Makes `folder`, one of the database's own folders or a folder inside one, with any missing
/// folder on the way; each one beside the database must be a real folder (not a symbolic
/// link) owned by this user. kWrite names the folder and the reason otherwise.
Status MakeOwnedFolder(const std::string& db_path, const std::string& folder);

/// Deletes `path` (a file, or a folder and everything in it) when it lies inside one of the
/// database's own folders and no folder on the way there is a symbolic link; refuses anything
/// else with kInvalidArgument and leaves it alone. Links inside are removed, never followed.
/// A path that does not exist is not an error.
Status RemoveOwned(const std::string& db_path, const std::string& path);

/// Opens `path` for appending (creating it 0644) without following a symbolic link at it;
/// the file descriptor, or -1 with errno set.
int OpenForAppendNoFollow(const std::string& path);

}  // namespace eh::db
