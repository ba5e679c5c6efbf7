// Bringing runs stored elsewhere into this database: `import` (scores from a file, each stored as
// a done run with one eval episode) and `merge` (done runs of a shard with their episodes and
// checkpoint rows, folded in by natural key).
#include <SQLiteCpp/SQLiteCpp.h>
#include <fmt/format.h>

#include <cstring>
#include <string>
#include <vector>

#include "results_db/database.h"
#include "results_db/database_internal.h"

namespace eh::db {
namespace {

using internal::DbError;
using internal::ParseStatus;

// Only finished runs merge: the caller decides what to skip, so one that is not done refuses the
// whole merge before anything is written.
Status CheckAllDone(const std::vector<MergedRun>& runs) {
  for (const auto& m : runs) {
    if (m.run.status != RunStatus::kDone) {
      return Fail(
          ErrorCode::kInvalidArgument,
          fmt::format("run {} ({} / {} seed {}) is {}, not done: only done runs merge", m.run.id,
                      m.run.spec.agent, m.run.spec.task, m.run.spec.seed, ToString(m.run.status)));
    }
  }
  return {};
}

// Adds the task rows missing here. Rows this database already has win: a task's normalisation
// here may be newer.
void MergeTasks(SQLite::Database& db, const std::vector<TaskRecord>& tasks) {
  SQLite::Statement task(db,
                         "INSERT OR IGNORE INTO tasks (name, suite, action_type, reward_density, "
                         "groups_json, norm_random, norm_reference, norm_source) "
                         "VALUES (?,?,?,?,?,?,?,?)");
  for (const auto& t : tasks) {
    task.reset();
    internal::BindTask(task, t);
    task.exec();
  }
}

// Adds the agent rows missing here (keyed by name and version).
void MergeAgents(SQLite::Database& db, const std::vector<AgentRecord>& agents) {
  SQLite::Statement agent(db,
                          "INSERT OR IGNORE INTO agents (name, version, family, config_json) "
                          "VALUES (?,?,?,?)");
  for (const auto& a : agents) {
    agent.reset();
    agent.bind(1, a.name);
    agent.bind(2, a.version);
    agent.bind(3, a.family);
    agent.bind(4, a.config_json);
    agent.exec();
  }
}

// Binds an imports row's five columns (source, file, format, rows, imported_at) as 1 to 5.
void BindImport(SQLite::Statement& q, const ImportRecord& i) {
  q.bind(1, i.source);
  q.bind(2, i.file);
  q.bind(3, i.format);
  q.bind(4, static_cast<int64_t>(i.rows));
  q.bind(5, i.imported_at);
}

// Adds the imports rows not stored here and returns how many. An import has no natural key of
// its own: a row identical in every column is the same one.
int64_t MergeImports(SQLite::Database& db, const std::vector<ImportRecord>& imports) {
  SQLite::Statement same_import(db,
                                "SELECT COUNT(*) FROM imports WHERE source = ? AND file = ? AND "
                                "format = ? AND rows = ? AND imported_at = ?");
  SQLite::Statement add_import(db,
                               "INSERT INTO imports (source, file, format, rows, imported_at) "
                               "VALUES (?,?,?,?,?)");
  int64_t added = 0;
  for (const auto& i : imports) {
    same_import.reset();
    BindImport(same_import, i);
    same_import.executeStep();
    if (same_import.getColumn(0).getInt64() > 0) continue;
    add_import.reset();
    BindImport(add_import, i);
    add_import.exec();
    ++added;
  }
  return added;
}

// The statements that fold runs in, prepared once per merge.
struct RunMergeStatements {
  explicit RunMergeStatements(SQLite::Database& db)
      : find(db, "SELECT id, status, config_json FROM runs WHERE config_hash = ? AND seed = ?"),
        insert_run(db, fmt::format("INSERT INTO runs ({}, status, error, host, pid, heartbeat, "
                                   "created_at, started_at, ended_at, attempts, versions_json, "
                                   "threads, warning) VALUES ({},'done','',?,?,?,?,?,?,?,?,?,?)",
                                   internal::kRunSpecColumns, internal::kRunSpecValues)),
        update_run(db,
                   "UPDATE runs SET source = ?, status = 'done', error = '', "
                   "host = ?, pid = ?, heartbeat = ?, started_at = ?, ended_at = ?, "
                   "attempts = ?, versions_json = ?, threads = ?, warning = ? WHERE id = ?"),
        drop_episodes(db, "DELETE FROM episodes WHERE run_id = ?"),
        drop_checkpoints(db, "DELETE FROM checkpoints WHERE run_id = ?"),
        episode(db,
                "INSERT INTO episodes (run_id, phase, idx, eval_step, env_steps, "
                "return, length, wall_s) VALUES (?,?,?,?,?,?,?,?) "
                "ON CONFLICT (run_id, phase, idx) DO NOTHING"),
        checkpoint(db, fmt::format("INSERT OR REPLACE INTO checkpoints ({}) "
                                   "VALUES (?,?,?,?,?,?,?,?)",
                                   internal::kCheckpointColumns)) {}

  SQLite::Statement find, insert_run, update_run, drop_episodes, drop_checkpoints, episode,
      checkpoint;
};

// Replaces run `id`, stored here unfinished (pending, failed, interrupted), with the done run
// `r` whole, so no episode or checkpoint of the unfinished attempt mixes with the finished one.
void ReplaceUnfinished(RunMergeStatements& st, int64_t id, const RunRecord& r) {
  st.drop_episodes.reset();
  st.drop_episodes.bind(1, id);
  st.drop_episodes.exec();
  st.drop_checkpoints.reset();
  st.drop_checkpoints.bind(1, id);
  st.drop_checkpoints.exec();
  st.update_run.reset();
  st.update_run.bind(1, r.spec.source);
  st.update_run.bind(2, r.host);
  st.update_run.bind(3, static_cast<int64_t>(r.pid));
  st.update_run.bind(4, r.heartbeat);
  st.update_run.bind(5, r.started_at);
  st.update_run.bind(6, r.ended_at);
  st.update_run.bind(7, static_cast<int64_t>(r.attempts));
  st.update_run.bind(8, r.versions_json);
  st.update_run.bind(9, static_cast<int64_t>(r.threads));
  st.update_run.bind(10, r.warning);
  st.update_run.bind(11, id);
  st.update_run.exec();
}

// Inserts the done run `r`, new here, created `now`; returns its id here.
int64_t InsertDoneRun(SQLite::Database& db, RunMergeStatements& st, const std::string& hash,
                      const RunRecord& r, double now) {
  SQLite::Statement& q = st.insert_run;
  q.reset();
  int next = internal::BindRunSpec(q, 1, hash, r.spec);
  q.bind(next++, r.host);
  q.bind(next++, static_cast<int64_t>(r.pid));
  q.bind(next++, r.heartbeat);
  q.bind(next++, now);
  q.bind(next++, r.started_at);
  q.bind(next++, r.ended_at);
  q.bind(next++, static_cast<int64_t>(r.attempts));
  q.bind(next++, r.versions_json);
  q.bind(next++, static_cast<int64_t>(r.threads));
  q.bind(next, r.warning);
  q.exec();
  return db.getLastInsertRowid();
}

// Folds one done run in by natural key (added, replacing an unfinished one, or left as it is
// when done here) with its episodes and checkpoint rows, counting what it did in `counts`.
Status MergeRun(SQLite::Database& db, RunMergeStatements& st, const MergedRun& m, double now,
                MergeCounts& counts) {
  const RunRecord& r = m.run;
  const std::string hash = ConfigHash(r.spec.config_json);
  st.find.reset();
  st.find.bind(1, hash);
  st.find.bind(2, static_cast<int64_t>(r.spec.seed));
  int64_t id = 0;
  if (st.find.executeStep()) {
    id = st.find.getColumn(0).getInt64();
    if (st.find.getColumn(2).getString() != r.spec.config_json) {
      return Fail(
          ErrorCode::kInternal,
          fmt::format("config hash collision on {} (run {}): stored settings differ", hash, id));
    }
    if (ParseStatus(st.find.getColumn(1).getString()) == RunStatus::kDone) {
      ++counts.already_done;
      return {};
    }
    ReplaceUnfinished(st, id, r);
    ++counts.replaced;
  } else {
    id = InsertDoneRun(db, st, hash, r, now);
    ++counts.added;
  }
  for (const auto& e : m.episodes) {
    st.episode.reset();
    internal::BindEpisode(st.episode, id, e);
    counts.episodes += st.episode.exec();
  }
  // The rows keep their paths (absolute, into the shard's folder) and times; only the run id is
  // this database's.
  for (const auto& c : m.checkpoints) {
    st.checkpoint.reset();
    internal::BindCheckpoint(st.checkpoint, id, c, c.created_at);
    counts.checkpoints += st.checkpoint.exec();
  }
  return {};
}

}  // namespace

Result<int64_t> Database::ImportRuns(const ImportRecord& import,
                                     const std::vector<ImportedRun>& runs) {
  try {
    SQLite::Transaction tx(*db_, SQLite::TransactionBehavior::IMMEDIATE);
    SQLite::Statement imp(*db_,
                          "INSERT INTO imports (source, file, format, rows, imported_at) "
                          "VALUES (?,?,?,?,?)");
    imp.bind(1, import.source);
    imp.bind(2, import.file);
    imp.bind(3, import.format);
    imp.bind(4, static_cast<int64_t>(runs.size()));
    imp.bind(5, NowSeconds());
    imp.exec();
    const int64_t import_id = db_->getLastInsertRowid();
    const double now = NowSeconds();
    SQLite::Statement ins(*db_, fmt::format("INSERT OR IGNORE INTO runs ({}, status, created_at, "
                                            "started_at, ended_at) VALUES ({},'done',?,?,?)",
                                            internal::kRunSpecColumns, internal::kRunSpecValues));
    SQLite::Statement ep(*db_,
                         "INSERT INTO episodes (run_id, phase, idx, eval_step, env_steps, return, "
                         "length, wall_s) VALUES (?, 'eval', ?, ?, ?, ?, 0, 0)");
    SQLite::Statement agent(*db_,
                            "INSERT OR IGNORE INTO agents (name, version, family, config_json) "
                            "VALUES (?,?,?,'{}')");
    for (const auto& r : runs) {
      const auto& s = r.spec;
      ins.reset();
      const int next = internal::BindRunSpec(ins, 1, ConfigHash(s.config_json), s);
      ins.bind(next, now);
      ins.bind(next + 1, now);
      ins.bind(next + 2, now);
      if (ins.exec() == 0) {
        return Fail(ErrorCode::kInvalidArgument,
                    fmt::format("line {}: {} / {} seed {} is already stored (imported before?); "
                                "nothing was imported",
                                r.line, s.agent, s.task, s.seed));
      }
      const int64_t run_id = db_->getLastInsertRowid();
      // One evaluation per curve point, or the final score at the budget.
      std::vector<std::pair<int64_t, double>> points = r.curve;
      if (points.empty()) points.push_back({s.budget_steps, r.score});
      for (size_t i = 0; i < points.size(); ++i) {
        ep.reset();
        ep.bind(1, run_id);
        ep.bind(2, static_cast<int64_t>(i));
        ep.bind(3, static_cast<int64_t>(points[i].first));
        ep.bind(4, static_cast<int64_t>(points[i].first));
        ep.bind(5, points[i].second);
        ep.exec();
      }
      if (!r.family.empty()) {
        agent.reset();
        agent.bind(1, s.agent);
        agent.bind(2, s.agent_version);
        agent.bind(3, r.family);
        agent.exec();
      }
    }
    tx.commit();
    return import_id;
  } catch (const std::exception& e) {
    return tl::unexpected(DbError("importing runs", e));
  }
}

Result<MergeCounts> Database::MergeRuns(const std::vector<TaskRecord>& tasks,
                                        const std::vector<AgentRecord>& agents,
                                        const std::vector<ImportRecord>& imports,
                                        const std::vector<MergedRun>& runs, int fail_with) {
  EH_TRY(CheckAllDone(runs));
  try {
    MergeCounts counts;
    SQLite::Transaction tx(*db_, SQLite::TransactionBehavior::IMMEDIATE);
    MergeTasks(*db_, tasks);
    MergeAgents(*db_, agents);
    counts.imports += MergeImports(*db_, imports);
    RunMergeStatements statements(*db_);
    const double now = NowSeconds();
    // An injected failure comes before run size/2 (before the commit when there are none).
    for (size_t i = 0; i <= runs.size(); ++i) {
      if (fail_with != 0 && i == runs.size() / 2) {
        return Fail(ErrorCode::kDatabase,
                    fmt::format("merging runs: {} (injected by EVALHARNESS_FAULT)",
                                std::strerror(fail_with)));
      }
      if (i < runs.size()) EH_TRY(MergeRun(*db_, statements, runs[i], now, counts));
    }
    tx.commit();
    return counts;
  } catch (const std::exception& e) {
    return tl::unexpected(DbError("merging runs", e));
  }
}

Result<std::vector<ImportRecord>> Database::Imports() {
  try {
    SQLite::Statement q(
        *db_, "SELECT id, source, file, format, rows, imported_at FROM imports ORDER BY id");
    std::vector<ImportRecord> out;
    while (q.executeStep()) {
      out.push_back({q.getColumn(0).getInt64(), q.getColumn(1).getString(),
                     q.getColumn(2).getString(), q.getColumn(3).getString(),
                     q.getColumn(4).getInt64(), q.getColumn(5).getDouble()});
    }
    return out;
  } catch (const std::exception& e) {
    return tl::unexpected(DbError("reading imports", e));
  }
}

}  // namespace eh::db
