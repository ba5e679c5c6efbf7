#include "results_db/merge.h"

#include <fmt/format.h>
#include <sys/stat.h>

#include <algorithm>
#include <cstring>
#include <filesystem>
#include <fstream>

namespace eh::db {
namespace {

namespace fs = std::filesystem;

// How strongly a copy of a run says where it stands: a done copy anywhere settles it.
int Rank(RunStatus s) {
  switch (s) {
    case RunStatus::kDone:
      return 3;
    case RunStatus::kRunning:
      return 2;
    case RunStatus::kFailed:
      return 1;
    case RunStatus::kPending:
      return 0;
  }
  return 0;
}

// Refuses files that are obviously not a whole database before SQLite sees them, because
// SQLite's words for them ("file is not a database", or an empty new database) do not say that a
// task was killed while creating its shard.
Status CheckHeader(const std::string& path) {
  struct stat st {};
  if (stat(path.c_str(), &st) != 0) return Fail(ErrorCode::kNotFound, "no such file");
  if (!S_ISREG(st.st_mode)) return Fail(ErrorCode::kDatabase, "not a regular file");
  if (st.st_size == 0) {
    return Fail(ErrorCode::kDatabase, "empty file (its task was stopped before storing anything)");
  }
  static constexpr char kMagic[] = "SQLite format 3";  // 16 bytes with the terminating NUL
  char head[sizeof(kMagic)] = {};
  std::ifstream in(path, std::ios::binary);
  in.read(head, sizeof(head));
  if (in.gcount() != static_cast<std::streamsize>(sizeof(head)) ||
      std::memcmp(head, kMagic, sizeof(kMagic)) != 0) {
    return Fail(ErrorCode::kDatabase, "not an SQLite database (truncated or overwritten)");
  }
  return {};
}

}  // namespace

RunKey KeyOf(const RunRecord& run) { return RunKey{run.config_hash, run.spec.seed}; }

Result<Database> OpenShard(const std::string& path) {
  auto fail = [&](const std::string& why) {
    std::error_code ec;
    // A rollback journal left beside the file is a commit its task never finished; only a
    // writing connection can roll it back, and a reader must not write a shard.
    const std::string hint =
        fs::exists(path + "-journal", ec)
            ? " (an unfinished commit is left in its -journal: its task was killed while "
              "writing; `run --backend slurm` of the same plan recovers or replaces it)"
            : "";
    return Fail(ErrorCode::kDatabase, fmt::format("shard '{}': {}{}", path, why, hint));
  };
  if (auto st = CheckHeader(path); !st) return fail(st.error().message);
  auto db = Database::Open(path, OpenMode::kReadOnly, 5000, Links::kRefuse);
  if (!db) return fail(db.error().message);
  auto check = db->Query("PRAGMA quick_check");
  if (!check) return fail(check.error().message);
  std::string first = "no result";
  if (!check->rows.empty() && !check->rows[0].empty() &&
      std::holds_alternative<std::string>(check->rows[0][0])) {
    first = std::get<std::string>(check->rows[0][0]);
  }
  if (first != "ok") return fail("failed PRAGMA quick_check (" + first + ")");
  return db;
}

Result<ShardContents> ReadShard(const std::string& path) {
  auto fail = [&](const std::string& why) {
    return Fail(ErrorCode::kDatabase, fmt::format("shard '{}': {}", path, why));
  };
  auto db = OpenShard(path);
  EH_TRY(db);
  ShardContents out;
  auto tasks = db->Tasks();
  if (!tasks) return fail(tasks.error().message);
  out.tasks = std::move(*tasks);
  auto agents = db->Agents();
  if (!agents) return fail(agents.error().message);
  out.agents = std::move(*agents);
  auto imports = db->Imports();
  if (!imports) return fail(imports.error().message);
  out.imports = std::move(*imports);
  auto runs = db->ListRuns();
  if (!runs) return fail(runs.error().message);
  for (auto& r : *runs) {
    if (r.status != RunStatus::kDone) {
      out.unfinished.push_back(std::move(r));
      continue;
    }
    auto episodes = db->Episodes(r.id);
    if (!episodes) return fail(episodes.error().message);
    auto checkpoints = db->Checkpoints(r.id);
    if (!checkpoints) return fail(checkpoints.error().message);
    out.done.push_back(MergedRun{std::move(r), std::move(*episodes), std::move(*checkpoints)});
  }
  return out;
}

Result<std::vector<std::string>> ListShards(const std::string& dir) {
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) {
    return Fail(ErrorCode::kNotFound, fmt::format("'{}' is not a folder of shards", dir));
  }
  std::vector<std::string> out;
  for (const auto& entry : fs::directory_iterator(dir, ec)) {
    if (entry.path().extension() == ".db" && entry.is_regular_file(ec)) {
      out.push_back(entry.path().string());
    }
  }
  if (ec) return Fail(ErrorCode::kDatabase, fmt::format("listing '{}': {}", dir, ec.message()));
  std::sort(out.begin(), out.end());
  return out;
}

Result<MergeSummary> MergeShards(Database& target, const std::vector<std::string>& shard_paths,
                                 const std::function<void(const std::string&)>& warn,
                                 const std::function<int()>& fault) {
  MergeSummary summary;
  for (const auto& path : shard_paths) {
    auto shard = ReadShard(path);
    if (!shard) {
      ++summary.shards_skipped;
      warn(shard.error().message + "; skipped");
      continue;
    }
    for (const auto& r : shard->unfinished) {
      ++summary.runs_unfinished;
      // A pending run with an error was stopped part way (a preempted or cancelled task, a
      // failed write) and resumes when its task runs again.
      std::string why = "never started";
      if (r.status == RunStatus::kRunning) {
        why = "still running, or its task was killed";
      } else if (r.status == RunStatus::kFailed) {
        why = "failed: " + r.error;
      } else if (!r.error.empty()) {
        why = r.error;
      }
      warn(fmt::format("shard '{}': run {} / {} seed {} is {} ({}); not merged", path, r.spec.agent,
                       r.spec.task, r.spec.seed, ToString(r.status), why));
    }
    auto counts = target.MergeRuns(shard->tasks, shard->agents, shard->imports, shard->done,
                                   fault ? fault() : 0);
    if (!counts) return tl::unexpected(WithContext(counts.error(), "merging '" + path + "'"));
    summary.counts.added += counts->added;
    summary.counts.replaced += counts->replaced;
    summary.counts.already_done += counts->already_done;
    summary.counts.episodes += counts->episodes;
    summary.counts.checkpoints += counts->checkpoints;
    summary.counts.imports += counts->imports;
    ++summary.shards_merged;
  }
  return summary;
}

Result<Database> MergeIntoMemory(const std::vector<std::string>& shard_paths,
                                 const std::function<void(const std::string&)>& warn) {
  auto db = Database::Open(":memory:");
  EH_TRY(db);
  auto merged = MergeShards(*db, shard_paths, warn);
  EH_TRY(merged);
  return db;
}

Result<std::map<RunKey, SightedRun>> CollectSightedRuns(
    const std::string& db_path, const std::vector<std::string>& shard_paths,
    const std::function<void(const std::string&)>& warn) {
  std::map<RunKey, SightedRun> states;
  auto consider = [&](RunRecord run, const std::string& where) {
    const RunKey key = KeyOf(run);
    auto it = states.find(key);
    if (it == states.end()) {
      states.emplace(key, SightedRun{std::move(run), where});
    } else if (Rank(run.status) > Rank(it->second.run.status)) {
      it->second = SightedRun{std::move(run), where};
    }
  };
  std::error_code ec;
  if (!db_path.empty() && fs::exists(db_path, ec)) {
    auto db = Database::Open(db_path, OpenMode::kReadOnly);
    EH_TRY(db);
    auto runs = db->ListRuns();
    EH_TRY(runs);
    for (auto& r : *runs) consider(std::move(r), db_path);
  }
  for (const auto& path : shard_paths) {
    auto db = OpenShard(path);
    if (!db) {
      warn(db.error().message + "; ignored");
      continue;
    }
    auto runs = db->ListRuns();
    if (!runs) {
      warn(fmt::format("shard '{}': {}; ignored", path, runs.error().message));
      continue;
    }
    for (auto& r : *runs) consider(std::move(r), path);
  }
  return states;
}

}  // namespace eh::db
