// A run's lifecycle in the database: planning it (EnsureRun), claiming it, its episodes and
// heartbeats while it runs, and its final status.
#include <SQLiteCpp/SQLiteCpp.h>
#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <string>
#include <utility>
#include <vector>

#include "results_db/database.h"
#include "results_db/database_internal.h"

namespace eh::db {
namespace {

using internal::DbError;
using internal::kRunColumns;
using internal::ParseStatus;
using internal::ReadRun;

}  // namespace

namespace internal {

Status CheckLeaseHeld(SQLite::Database& db, const RunLease& lease) {
  if (!lease.attempt) return {};
  SQLite::Statement q(db, "SELECT attempts FROM runs WHERE id = ?");
  q.bind(1, static_cast<int64_t>(lease.run_id));
  if (!q.executeStep()) {
    return Fail(ErrorCode::kNotFound, fmt::format("no run with id {}", lease.run_id));
  }
  const int64_t attempts = q.getColumn(0).getInt64();
  if (attempts == *lease.attempt) return {};
  return Fail(ErrorCode::kBusy,
              fmt::format("run {} was claimed again (attempt {}) after this process's claim "
                          "(attempt {}): another process owns it now, so this one writes nothing "
                          "more to it",
                          lease.run_id, attempts, *lease.attempt));
}

}  // namespace internal

Result<int64_t> Database::EnsureRun(const RunSpec& s) {
  const std::string hash = ConfigHash(s.config_json);
  try {
    SQLite::Transaction tx(*db_, SQLite::TransactionBehavior::IMMEDIATE);
    SQLite::Statement ins(*db_, fmt::format("INSERT OR IGNORE INTO runs ({}, created_at) "
                                            "VALUES ({},?)",
                                            internal::kRunSpecColumns, internal::kRunSpecValues));
    const int next = internal::BindRunSpec(ins, 1, hash, s);
    ins.bind(next, NowSeconds());
    ins.exec();
    SQLite::Statement sel(*db_,
                          "SELECT id, config_json FROM runs WHERE config_hash = ? AND seed = ?");
    sel.bind(1, hash);
    sel.bind(2, static_cast<int64_t>(s.seed));
    if (!sel.executeStep()) return Fail(ErrorCode::kInternal, "run row vanished after insert");
    const int64_t id = sel.getColumn(0).getInt64();
    if (sel.getColumn(1).getString() != s.config_json) {
      return Fail(
          ErrorCode::kInternal,
          fmt::format("config hash collision on {} (run {}): stored settings differ", hash, id));
    }
    tx.commit();
    return id;
  } catch (const std::exception& e) {
    return tl::unexpected(DbError("planning run", e));
  }
}

Result<RunRecord> Database::GetRun(int64_t run_id) {
  try {
    SQLite::Statement q(*db_, fmt::format("SELECT {} FROM runs WHERE id = ?", kRunColumns));
    q.bind(1, static_cast<int64_t>(run_id));
    if (!q.executeStep()) {
      return Fail(ErrorCode::kNotFound, fmt::format("no run with id {}", run_id));
    }
    return ReadRun(q);
  } catch (const std::exception& e) {
    return tl::unexpected(DbError("reading run", e));
  }
}

Result<std::vector<RunRecord>> Database::ListRuns() {
  try {
    SQLite::Statement q(*db_, fmt::format("SELECT {} FROM runs ORDER BY id", kRunColumns));
    std::vector<RunRecord> out;
    while (q.executeStep()) out.push_back(ReadRun(q));
    return out;
  } catch (const std::exception& e) {
    return tl::unexpected(DbError("listing runs", e));
  }
}

Result<Claim> Database::ClaimRun(int64_t run_id, const std::string& host, int64_t pid,
                                 double stale_after_s, const OwnerAlive& alive,
                                 const std::string& versions_json, int64_t threads) {
  try {
    SQLite::Transaction tx(*db_, SQLite::TransactionBehavior::IMMEDIATE);
    SQLite::Statement sel(*db_,
                          "SELECT status, host, pid, heartbeat, attempts FROM runs WHERE id = ?");
    sel.bind(1, static_cast<int64_t>(run_id));
    if (!sel.executeStep()) {
      return Fail(ErrorCode::kNotFound, fmt::format("no run with id {}", run_id));
    }
    const RunStatus status = ParseStatus(sel.getColumn(0).getString());
    const std::string owner_host = sel.getColumn(1).getString();
    const int64_t owner_pid = sel.getColumn(2).getInt64();
    const double heartbeat = sel.getColumn(3).getDouble();
    const int64_t attempts = sel.getColumn(4).getInt64();
    sel.reset();
    if (status == RunStatus::kDone) return Claim{ClaimOutcome::kDone, {}};
    const double now = NowSeconds();
    if (status == RunStatus::kRunning) {
      const bool stale = now - heartbeat > stale_after_s;
      const bool is_me = owner_host == host && owner_pid == pid;
      if (!is_me && !stale && alive(owner_host, owner_pid)) return Claim{ClaimOutcome::kBusy, {}};
    }
    SQLite::Statement up(*db_,
                         "UPDATE runs SET status = 'running', error = '', host = ?, pid = ?, "
                         "heartbeat = ?, started_at = CASE WHEN started_at = 0 THEN ? ELSE "
                         "started_at END, ended_at = 0, attempts = attempts + 1, "
                         "versions_json = ?, threads = ? WHERE id = ?");
    up.bind(1, host);
    up.bind(2, static_cast<int64_t>(pid));
    up.bind(3, now);
    up.bind(4, now);
    up.bind(5, versions_json);
    up.bind(6, static_cast<int64_t>(threads));
    up.bind(7, static_cast<int64_t>(run_id));
    up.exec();
    tx.commit();
    return Claim{ClaimOutcome::kClaimed, RunLease{run_id, attempts + 1}};
  } catch (const std::exception& e) {
    return tl::unexpected(DbError(fmt::format("claiming run {}", run_id), e));
  }
}

Status Database::DiscardEpisodes(const RunLease& lease) {
  const int64_t run_id = lease.run_id;
  try {
    SQLite::Transaction tx(*db_, SQLite::TransactionBehavior::IMMEDIATE);
    EH_TRY(internal::CheckLeaseHeld(*db_, lease));
    SQLite::Statement del(*db_, "DELETE FROM episodes WHERE run_id = ?");
    del.bind(1, static_cast<int64_t>(run_id));
    del.exec();
    // The checkpoints belong to the discarded attempt's learned state.
    SQLite::Statement cp(*db_, "DELETE FROM checkpoints WHERE run_id = ?");
    cp.bind(1, static_cast<int64_t>(run_id));
    cp.exec();
    tx.commit();
    return {};
  } catch (const std::exception& e) {
    return tl::unexpected(DbError(fmt::format("discarding episodes of run {}", run_id), e));
  }
}

Result<std::string> Database::RunAgentFiles(int64_t run_id) {
  try {
    SQLite::Statement q(*db_, "SELECT agent_files FROM runs WHERE id = ?");
    q.bind(1, static_cast<int64_t>(run_id));
    if (!q.executeStep()) {
      return Fail(ErrorCode::kNotFound, fmt::format("no run with id {}", run_id));
    }
    return q.getColumn(0).getString();
  } catch (const std::exception& e) {
    return tl::unexpected(DbError(fmt::format("reading the agent files of run {}", run_id), e));
  }
}

Status Database::SetRunAgentFiles(int64_t run_id, const std::string& files_json) {
  try {
    SQLite::Statement q(*db_, "UPDATE runs SET agent_files = ? WHERE id = ?");
    q.bind(1, files_json);
    q.bind(2, static_cast<int64_t>(run_id));
    q.exec();
    return {};
  } catch (const std::exception& e) {
    return tl::unexpected(DbError(fmt::format("storing the agent files of run {}", run_id), e));
  }
}

Status Database::TruncateEpisodes(const RunLease& lease, int64_t train_episodes,
                                  int64_t eval_episodes) {
  const int64_t run_id = lease.run_id;
  try {
    SQLite::Transaction tx(*db_, SQLite::TransactionBehavior::IMMEDIATE);
    EH_TRY(internal::CheckLeaseHeld(*db_, lease));
    SQLite::Statement del(*db_,
                          "DELETE FROM episodes WHERE run_id = ? AND ((phase = ? AND idx >= ?) OR "
                          "(phase = ? AND idx >= ?))");
    del.bind(1, static_cast<int64_t>(run_id));
    del.bind(2, ToString(Phase::kTrain));
    del.bind(3, static_cast<int64_t>(train_episodes));
    del.bind(4, ToString(Phase::kEval));
    del.bind(5, static_cast<int64_t>(eval_episodes));
    del.exec();
    tx.commit();
    return {};
  } catch (const std::exception& e) {
    return tl::unexpected(DbError(fmt::format("truncating episodes of run {}", run_id), e));
  }
}

Status Database::AddRunWarning(const RunLease& lease, const std::string& warning) {
  const int64_t run_id = lease.run_id;
  try {
    SQLite::Transaction tx(*db_, SQLite::TransactionBehavior::IMMEDIATE);
    EH_TRY(internal::CheckLeaseHeld(*db_, lease));
    SQLite::Statement up(*db_,
                         "UPDATE runs SET warning = CASE WHEN warning = '' THEN ?1 "
                         "ELSE warning || '; ' || ?1 END WHERE id = ?2");
    up.bind(1, warning);
    up.bind(2, static_cast<int64_t>(run_id));
    if (up.exec() == 0) return Fail(ErrorCode::kNotFound, fmt::format("no run with id {}", run_id));
    tx.commit();
    return {};
  } catch (const std::exception& e) {
    return tl::unexpected(DbError(fmt::format("adding a warning to run {}", run_id), e));
  }
}

Status CheckStorable(int64_t run_id, const EpisodeRecord& e) {
  if (!std::isfinite(e.episode_return) || !std::isfinite(e.wall_s)) {
    return Fail(ErrorCode::kInvalidArgument,
                fmt::format("run {} {} episode {}: return {} is not a finite number", run_id,
                            ToString(e.phase), e.index, e.episode_return));
  }
  return {};
}

Status Database::AppendEpisodes(const RunLease& lease, const std::vector<EpisodeRecord>& episodes) {
  const int64_t run_id = lease.run_id;
  for (const auto& e : episodes) {
    if (auto st = CheckStorable(run_id, e); !st) {
      return Fail(st.error().code, st.error().message + "; nothing of this batch was stored");
    }
  }
  try {
    SQLite::Transaction tx(*db_, SQLite::TransactionBehavior::IMMEDIATE);
    EH_TRY(internal::CheckLeaseHeld(*db_, lease));
    if (!insert_episode_) {
      insert_episode_ = std::make_unique<SQLite::Statement>(
          *db_,
          "INSERT INTO episodes (run_id, phase, idx, eval_step, env_steps, return, length, "
          "wall_s) VALUES (?,?,?,?,?,?,?,?) ON CONFLICT (run_id, phase, idx) DO NOTHING");
    }
    if (!heartbeat_) {
      heartbeat_ =
          std::make_unique<SQLite::Statement>(*db_, "UPDATE runs SET heartbeat = ? WHERE id = ?");
    }
    SQLite::Statement& ins = *insert_episode_;
    ins.reset();  // a statement left mid-step by an earlier failure starts over
    ins.clearBindings();
    for (const auto& e : episodes) {
      internal::BindEpisode(ins, run_id, e);
      ins.exec();
      ins.reset();
    }
    SQLite::Statement& hb = *heartbeat_;
    hb.reset();
    hb.bind(1, NowSeconds());
    hb.bind(2, static_cast<int64_t>(run_id));
    hb.exec();
    hb.reset();
    tx.commit();
    return {};
  } catch (const std::exception& e) {
    return tl::unexpected(DbError(fmt::format("storing episodes of run {}", run_id), e));
  }
}

Status Database::Heartbeat(const RunLease& lease) {
  const int64_t run_id = lease.run_id;
  try {
    SQLite::Transaction tx(*db_, SQLite::TransactionBehavior::IMMEDIATE);
    EH_TRY(internal::CheckLeaseHeld(*db_, lease));
    SQLite::Statement hb(*db_, "UPDATE runs SET heartbeat = ? WHERE id = ?");
    hb.bind(1, NowSeconds());
    hb.bind(2, static_cast<int64_t>(run_id));
    hb.exec();
    tx.commit();
    return {};
  } catch (const std::exception& e) {
    return tl::unexpected(DbError(fmt::format("heartbeat of run {}", run_id), e));
  }
}

Status Database::FinishRun(const RunLease& lease, RunStatus status, const std::string& error) {
  const int64_t run_id = lease.run_id;
  try {
    SQLite::Transaction tx(*db_, SQLite::TransactionBehavior::IMMEDIATE);
    EH_TRY(internal::CheckLeaseHeld(*db_, lease));
    SQLite::Statement up(*db_,
                         "UPDATE runs SET status = ?, error = ?, ended_at = ?, heartbeat = ? "
                         "WHERE id = ?");
    const double now = NowSeconds();
    up.bind(1, ToString(status));
    up.bind(2, error);
    up.bind(3, now);
    up.bind(4, now);
    up.bind(5, static_cast<int64_t>(run_id));
    up.exec();
    tx.commit();
    return {};
  } catch (const std::exception& e) {
    return tl::unexpected(DbError(fmt::format("finishing run {}", run_id), e));
  }
}

Status Database::CheckLease(const RunLease& lease) {
  try {
    return internal::CheckLeaseHeld(*db_, lease);
  } catch (const std::exception& e) {
    return tl::unexpected(DbError(fmt::format("checking the claim on run {}", lease.run_id), e));
  }
}

Result<std::vector<EpisodeRecord>> Database::Episodes(int64_t run_id) {
  try {
    SQLite::Statement q(*db_,
                        "SELECT phase, idx, eval_step, env_steps, return, length, wall_s FROM "
                        "episodes WHERE run_id = ? ORDER BY phase DESC, idx");
    q.bind(1, static_cast<int64_t>(run_id));
    std::vector<EpisodeRecord> out;
    while (q.executeStep()) {
      EpisodeRecord e;
      e.run_id = run_id;
      EH_ASSIGN_OR_RETURN(e.phase, kPhaseNames.Parse(q.getColumn(0).getString()));
      e.index = q.getColumn(1).getInt64();
      e.eval_step = q.getColumn(2).isNull() ? -1 : q.getColumn(2).getInt64();
      e.env_steps = q.getColumn(3).getInt64();
      e.episode_return = q.getColumn(4).getDouble();
      e.length = q.getColumn(5).getInt64();
      e.wall_s = q.getColumn(6).getDouble();
      out.push_back(std::move(e));
    }
    return out;
  } catch (const std::exception& e) {
    return tl::unexpected(DbError(fmt::format("reading episodes of run {}", run_id), e));
  }
}

Result<std::vector<std::pair<int64_t, int64_t>>> Database::TrainProgress() {
  try {
    SQLite::Statement q(*db_,
                        "SELECT run_id, MAX(env_steps) FROM episodes WHERE phase = 'train' "
                        "GROUP BY run_id");
    std::vector<std::pair<int64_t, int64_t>> out;
    while (q.executeStep()) out.emplace_back(q.getColumn(0).getInt64(), q.getColumn(1).getInt64());
    return out;
  } catch (const std::exception& e) {
    return tl::unexpected(DbError("reading progress", e));
  }
}

}  // namespace eh::db
