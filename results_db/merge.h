// Shard databases and their merge: on a cluster every task writes its own SQLite file (SQLite's
// locking is not safe on network file systems), and `merge` folds those files into one database.
#pragma once

#include <cstdint>
#include <functional>
#include <map>
#include <string>
#include <tuple>
#include <vector>

#include "common/status.h"
#include "results_db/database.h"
#include "results_db/records.h"

namespace eh::db {

/// A run's natural key: the hash of its settings plus its seed.
struct RunKey {
  std::string config_hash;
  int64_t seed = 0;
  /// Orders keys for use in maps.
  bool operator<(const RunKey& o) const {
    return std::tie(config_hash, seed) < std::tie(o.config_hash, o.seed);
  }
  /// Whether two keys name the same run.
  bool operator==(const RunKey& o) const { return config_hash == o.config_hash && seed == o.seed; }
};

/// The natural key of a stored run.
RunKey KeyOf(const RunRecord& run);

/// Everything read from one shard file that passed its checks.
struct ShardContents {
  std::vector<TaskRecord> tasks;
  std::vector<AgentRecord> agents;
  std::vector<ImportRecord> imports;
  std::vector<MergedRun> done;        ///< done runs with their episodes and checkpoint rows
  std::vector<RunRecord> unfinished;  ///< pending, running (a killed or live task) or failed
};

/// Opens a shard read-only after checking it: refuses (kDatabase, saying why) a file that is
/// not an SQLite database, is empty or truncated, fails `PRAGMA quick_check`, or is at another
/// schema version.
Result<Database> OpenShard(const std::string& path);

/// Reads every row of a shard that OpenShard accepts (errors as OpenShard's).
Result<ShardContents> ReadShard(const std::string& path);

/// The shard files (`*.db`) directly in `dir`, sorted by name; kNotFound if `dir` is no folder.
Result<std::vector<std::string>> ListShards(const std::string& dir);

/// What merging a set of shards did.
struct MergeSummary {
  MergeCounts counts;
  int64_t shards_merged = 0;
  int64_t shards_skipped = 0;   ///< unreadable or corrupt files
  int64_t runs_unfinished = 0;  ///< runs in shards that are not done: not merged
};

/// Folds every shard's done runs, with their episodes and checkpoint rows, into `target` (one
/// transaction per shard, see Database::MergeRuns). A shard that cannot be read is skipped; runs
/// not done (a task killed mid-run, a failed run) are skipped; `warn` gets one line for each.
/// Errors writing `target` are returned: shards merged before stay merged, and a rerun merges
/// the rest. `fault`, if given, is asked once per shard for an errno to fail its merge with (the
/// fault-injection tests' hook; 0 = none).
Result<MergeSummary> MergeShards(Database& target, const std::vector<std::string>& shard_paths,
                                 const std::function<void(const std::string&)>& warn,
                                 const std::function<int()>& fault = nullptr);

/// A `:memory:` database holding every shard's done runs (MergeShards into it), for reading a
/// folder of shards as if it were merged. `warn` as in MergeShards.
Result<Database> MergeIntoMemory(const std::vector<std::string>& shard_paths,
                                 const std::function<void(const std::string&)>& warn);

/// One run as seen across a database and its shards: the copy that decides where it stands.
struct SightedRun {
  RunRecord run;      ///< the row that decided the state (done beats running beats the rest)
  std::string where;  ///< the file it was read from
};

/// Every run in `db_path` (if the file exists; "" for none) and in the shard files, one entry
/// per natural key: a done copy anywhere wins, then a running one, then failed, then pending.
/// Unreadable shards are reported through `warn` and ignored.
Result<std::map<RunKey, SightedRun>> CollectSightedRuns(
    const std::string& db_path, const std::vector<std::string>& shard_paths,
    const std::function<void(const std::string&)>& warn);

}  // namespace eh::db
