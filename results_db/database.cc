// The connection object and the rows that are not runs (tasks, agents, measured tags,
// checkpoints), plus the helpers every database*.cc shares. Opening is in database_open.cc, the
// query sandbox in database_query.cc, a run's lifecycle in database_runs.cc, import and merge
// in database_import.cc.
#include "results_db/database.h"

#include <SQLiteCpp/SQLiteCpp.h>
#include <fmt/format.h>

#include <chrono>
#include <cinttypes>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "common/fnv.h"
#include "common/names.h"
#include "results_db/database_internal.h"
#include "results_db/schema.h"

namespace eh::db {
namespace internal {

Error DbError(const std::string& what, const std::exception& e) {
  return Error{ErrorCode::kDatabase, what + ": " + e.what()};
}

RunStatus ParseStatus(const std::string& s) {
  return kRunStatusNames.Find(s).value_or(RunStatus::kPending);
}

RunRecord ReadRun(SQLite::Statement& q) {
  RunRecord r;
  r.id = q.getColumn(0).getInt64();
  r.config_hash = q.getColumn(1).getString();
  r.spec.seed = q.getColumn(2).getInt64();
  r.spec.agent = q.getColumn(3).getString();
  r.spec.agent_version = q.getColumn(4).getString();
  r.spec.task = q.getColumn(5).getString();
  r.spec.distractor = q.getColumn(6).getString();
  r.spec.centring = q.getColumn(7).getString();
  r.spec.augmentation = q.getColumn(8).getString();
  r.spec.budget_steps = q.getColumn(9).getInt64();
  r.spec.eval_every = q.getColumn(10).getInt64();
  r.spec.eval_episodes = q.getColumn(11).getInt64();
  r.spec.config_json = q.getColumn(12).getString();
  r.spec.source = q.getColumn(13).getString();
  r.status = ParseStatus(q.getColumn(14).getString());
  r.error = q.getColumn(15).getString();
  r.host = q.getColumn(16).getString();
  r.pid = q.getColumn(17).getInt64();
  r.heartbeat = q.getColumn(18).getDouble();
  r.started_at = q.getColumn(19).getDouble();
  r.ended_at = q.getColumn(20).getDouble();
  r.attempts = q.getColumn(21).getInt64();
  r.versions_json = q.getColumn(22).getString();
  r.threads = q.getColumn(23).getInt64();
  r.warning = q.getColumn(24).getString();
  return r;
}

CheckpointRecord ReadCheckpoint(SQLite::Statement& q) {
  CheckpointRecord c;
  c.run_id = q.getColumn(0).getInt64();
  c.env_steps = q.getColumn(1).getInt64();
  c.path = q.getColumn(2).getString();
  c.train_episodes = q.getColumn(3).getInt64();
  c.eval_episodes = q.getColumn(4).getInt64();
  c.bytes = q.getColumn(5).getInt64();
  c.write_s = q.getColumn(6).getDouble();
  c.created_at = q.getColumn(7).getDouble();
  return c;
}

void BindCheckpoint(SQLite::Statement& q, int64_t run_id, const CheckpointRecord& c,
                    double created_at) {
  q.bind(1, static_cast<int64_t>(run_id));
  q.bind(2, static_cast<int64_t>(c.env_steps));
  q.bind(3, c.path);
  q.bind(4, static_cast<int64_t>(c.train_episodes));
  q.bind(5, static_cast<int64_t>(c.eval_episodes));
  q.bind(6, static_cast<int64_t>(c.bytes));
  q.bind(7, c.write_s);
  q.bind(8, created_at);
}

int BindRunSpec(SQLite::Statement& q, int first, const std::string& config_hash, const RunSpec& s) {
  int i = first;
  q.bind(i++, config_hash);
  q.bind(i++, static_cast<int64_t>(s.seed));
  q.bind(i++, s.agent);
  q.bind(i++, s.agent_version);
  q.bind(i++, s.task);
  q.bind(i++, s.distractor);
  q.bind(i++, s.centring);
  q.bind(i++, s.augmentation);
  q.bind(i++, static_cast<int64_t>(s.budget_steps));
  q.bind(i++, static_cast<int64_t>(s.eval_every));
  q.bind(i++, static_cast<int64_t>(s.eval_episodes));
  q.bind(i++, s.config_json);
  q.bind(i++, s.source);
  return i;
}

void BindTask(SQLite::Statement& q, const TaskRecord& t) {
  q.bind(1, t.name);
  q.bind(2, t.suite);
  q.bind(3, t.action_type);
  q.bind(4, t.reward_density);
  q.bind(5, nlohmann::json(t.groups).dump());
  q.bind(6, t.norm_random);
  q.bind(7, t.norm_reference);
  q.bind(8, t.norm_source);
}

void BindEpisode(SQLite::Statement& q, int64_t run_id, const EpisodeRecord& e) {
  q.bind(1, static_cast<int64_t>(run_id));
  q.bind(2, ToString(e.phase));
  q.bind(3, static_cast<int64_t>(e.index));
  if (e.eval_step >= 0) {
    q.bind(4, static_cast<int64_t>(e.eval_step));
  } else {
    q.bind(4);
  }
  q.bind(5, static_cast<int64_t>(e.env_steps));
  q.bind(6, e.episode_return);
  q.bind(7, static_cast<int64_t>(e.length));
  q.bind(8, e.wall_s);
}

}  // namespace internal

namespace {
using internal::DbError;
}  // namespace

const char* ToString(RunStatus s) { return kRunStatusNames.ToString(s); }

const char* ToString(Phase p) { return kPhaseNames.ToString(p); }

int CurrentSchemaVersion() { return Migrations().back().version; }

std::string ConfigHash(const std::string& canonical_json) {
  return fmt::format("{:016x}", Fnv1a(canonical_json));
}

double NowSeconds() {
  using namespace std::chrono;
  return duration<double>(system_clock::now().time_since_epoch()).count();
}

Database::Database(std::unique_ptr<SQLite::Database> db) : db_(std::move(db)) {}
Database::Database(Database&&) noexcept = default;
Database& Database::operator=(Database&& other) noexcept {
  // Statements first: a connection closes only after its statements are finalised.
  insert_episode_.reset();
  heartbeat_.reset();
  db_ = std::move(other.db_);
  insert_episode_ = std::move(other.insert_episode_);
  heartbeat_ = std::move(other.heartbeat_);
  return *this;
}
Database::~Database() = default;

Status Database::UpsertTask(const TaskRecord& t) {
  try {
    SQLite::Transaction tx(*db_, SQLite::TransactionBehavior::IMMEDIATE);
    SQLite::Statement q(*db_,
                        "INSERT INTO tasks (name, suite, action_type, reward_density, groups_json, "
                        "norm_random, norm_reference, norm_source) VALUES (?,?,?,?,?,?,?,?) "
                        "ON CONFLICT (name) DO UPDATE SET suite = excluded.suite, action_type = "
                        "excluded.action_type, reward_density = excluded.reward_density, "
                        "groups_json = excluded.groups_json, norm_random = excluded.norm_random, "
                        "norm_reference = excluded.norm_reference, "
                        "norm_source = excluded.norm_source");
    internal::BindTask(q, t);
    q.exec();
    tx.commit();
    return {};
  } catch (const std::exception& e) {
    return tl::unexpected(DbError("storing task " + t.name, e));
  }
}

Status Database::UpsertAgent(const AgentRecord& a) {
  try {
    SQLite::Transaction tx(*db_, SQLite::TransactionBehavior::IMMEDIATE);
    SQLite::Statement q(*db_,
                        "INSERT OR IGNORE INTO agents (name, version, family, config_json) "
                        "VALUES (?,?,?,?)");
    q.bind(1, a.name);
    q.bind(2, a.version);
    q.bind(3, a.family);
    q.bind(4, a.config_json);
    q.exec();
    tx.commit();
    return {};
  } catch (const std::exception& e) {
    return tl::unexpected(DbError("storing agent " + a.name, e));
  }
}

Result<std::vector<TaskRecord>> Database::Tasks() {
  try {
    SQLite::Statement q(*db_,
                        "SELECT name, suite, action_type, reward_density, groups_json, "
                        "norm_random, norm_reference, norm_source FROM tasks ORDER BY name");
    std::vector<TaskRecord> out;
    while (q.executeStep()) {
      TaskRecord t;
      t.name = q.getColumn(0).getString();
      t.suite = q.getColumn(1).getString();
      t.action_type = q.getColumn(2).getString();
      t.reward_density = q.getColumn(3).getString();
      t.groups = nlohmann::json::parse(q.getColumn(4).getString(), nullptr, false)
                     .get<std::vector<std::string>>();
      t.norm_random = q.getColumn(5).getDouble();
      t.norm_reference = q.getColumn(6).getDouble();
      t.norm_source = q.getColumn(7).getString();
      out.push_back(std::move(t));
    }
    return out;
  } catch (const std::exception& e) {
    return tl::unexpected(DbError("reading tasks", e));
  }
}

Status Database::StoreMeasuredTags(const std::vector<MeasuredTag>& tags) {
  try {
    SQLite::Transaction tx(*db_, SQLite::TransactionBehavior::IMMEDIATE);
    SQLite::Statement q(*db_,
                        "INSERT OR REPLACE INTO measured_tags (task, key, value, episodes, seed, "
                        "settings_json, measured_at) VALUES (?,?,?,?,?,?,?)");
    for (const auto& t : tags) {
      q.bind(1, t.task);
      q.bind(2, t.key);
      q.bind(3, t.value);
      q.bind(4, static_cast<int64_t>(t.episodes));
      q.bind(5, static_cast<int64_t>(t.seed));
      q.bind(6, t.settings_json);
      q.bind(7, NowSeconds());
      q.exec();
      q.reset();
    }
    tx.commit();
    return {};
  } catch (const std::exception& e) {
    return tl::unexpected(DbError("storing measured tags", e));
  }
}

Result<std::vector<int64_t>> Database::RecordCheckpoint(const RunLease& lease,
                                                        const CheckpointRecord& c) {
  if (lease.run_id != c.run_id) {
    return Fail(ErrorCode::kInternal,
                fmt::format("a checkpoint of run {} under run {}'s lease", c.run_id, lease.run_id));
  }
  try {
    // One transaction: a reader (or a crash) sees the old newest checkpoint or the new one,
    // never none.
    SQLite::Transaction tx(*db_, SQLite::TransactionBehavior::IMMEDIATE);
    EH_TRY(internal::CheckLeaseHeld(*db_, lease));
    SQLite::Statement ins(*db_, fmt::format("INSERT OR REPLACE INTO checkpoints ({}) "
                                            "VALUES (?,?,?,?,?,?,?,?)",
                                            internal::kCheckpointColumns));
    internal::BindCheckpoint(ins, c.run_id, c, NowSeconds());
    ins.exec();
    SQLite::Statement old(*db_,
                          "SELECT env_steps FROM checkpoints WHERE run_id = ? AND env_steps != ?");
    old.bind(1, static_cast<int64_t>(c.run_id));
    old.bind(2, static_cast<int64_t>(c.env_steps));
    std::vector<int64_t> dropped;
    while (old.executeStep()) dropped.push_back(old.getColumn(0).getInt64());
    SQLite::Statement del(*db_, "DELETE FROM checkpoints WHERE run_id = ? AND env_steps != ?");
    del.bind(1, static_cast<int64_t>(c.run_id));
    del.bind(2, static_cast<int64_t>(c.env_steps));
    del.exec();
    tx.commit();
    return dropped;
  } catch (const std::exception& e) {
    return tl::unexpected(DbError(fmt::format("recording a checkpoint of run {}", c.run_id), e));
  }
}

Result<std::vector<CheckpointRecord>> Database::Checkpoints(int64_t run_id) {
  try {
    SQLite::Statement q(*db_, fmt::format("SELECT {} FROM checkpoints WHERE run_id = ? "
                                          "ORDER BY env_steps",
                                          internal::kCheckpointColumns));
    q.bind(1, static_cast<int64_t>(run_id));
    std::vector<CheckpointRecord> out;
    while (q.executeStep()) out.push_back(internal::ReadCheckpoint(q));
    return out;
  } catch (const std::exception& e) {
    return tl::unexpected(DbError(fmt::format("reading checkpoints of run {}", run_id), e));
  }
}

Result<std::optional<CheckpointRecord>> Database::LatestCheckpoint(int64_t run_id) {
  try {
    SQLite::Statement q(*db_, fmt::format("SELECT {} FROM checkpoints WHERE run_id = ? "
                                          "ORDER BY env_steps DESC, created_at DESC LIMIT 1",
                                          internal::kCheckpointColumns));
    q.bind(1, static_cast<int64_t>(run_id));
    if (!q.executeStep()) return std::optional<CheckpointRecord>();
    return std::optional<CheckpointRecord>(internal::ReadCheckpoint(q));
  } catch (const std::exception& e) {
    return tl::unexpected(DbError(fmt::format("reading the checkpoint of run {}", run_id), e));
  }
}

Status Database::DropCheckpoints(const RunLease& lease) {
  const int64_t run_id = lease.run_id;
  try {
    SQLite::Transaction tx(*db_, SQLite::TransactionBehavior::IMMEDIATE);
    EH_TRY(internal::CheckLeaseHeld(*db_, lease));
    SQLite::Statement q(*db_, "DELETE FROM checkpoints WHERE run_id = ?");
    q.bind(1, static_cast<int64_t>(run_id));
    q.exec();
    tx.commit();
    return {};
  } catch (const std::exception& e) {
    return tl::unexpected(DbError(fmt::format("dropping the checkpoints of run {}", run_id), e));
  }
}

Status Database::StoreCells(const std::vector<StoredCell>& cells) {
  try {
    SQLite::Transaction tx(*db_, SQLite::TransactionBehavior::IMMEDIATE);
    SQLite::Statement find(*db_, "SELECT origin, definition FROM cells WHERE id = ?");
    SQLite::Statement put(*db_,
                          "INSERT OR REPLACE INTO cells (id, origin, definition, stored_at) "
                          "VALUES (?,?,?,?)");
    for (const auto& c : cells) {
      find.bind(1, c.id);
      if (find.executeStep()) {
        const std::string origin = find.getColumn(0).getString();
        const std::string definition = find.getColumn(1).getString();
        find.reset();
        if (definition == c.definition) continue;
        if (c.origin != "builtin" || origin != "builtin") {
          return Fail(ErrorCode::kInvalidArgument,
                      fmt::format("category '{}' is stored in this database with another "
                                  "definition (from {}) than {}'s; give the cell another id, or "
                                  "use another database",
                                  Printable(c.id), Printable(origin), Printable(c.origin)));
        }
      } else {
        find.reset();
      }
      put.bind(1, c.id);
      put.bind(2, c.origin);
      put.bind(3, c.definition);
      put.bind(4, NowSeconds());
      put.exec();
      put.reset();
    }
    tx.commit();
    return {};
  } catch (const std::exception& e) {
    return tl::unexpected(DbError("storing cell definitions", e));
  }
}

Result<std::vector<StoredCell>> Database::StoredCells() {
  try {
    SQLite::Statement q(*db_, "SELECT id, origin, definition FROM cells ORDER BY id");
    std::vector<StoredCell> out;
    while (q.executeStep()) {
      out.push_back(
          {q.getColumn(0).getString(), q.getColumn(1).getString(), q.getColumn(2).getString()});
    }
    return out;
  } catch (const std::exception& e) {
    return tl::unexpected(DbError("reading cell definitions", e));
  }
}

Result<std::vector<MeasuredTag>> Database::MeasuredTags() {
  try {
    SQLite::Statement q(*db_,
                        "SELECT task, key, value, episodes, seed, settings_json FROM measured_tags "
                        "ORDER BY task, key");
    std::vector<MeasuredTag> out;
    while (q.executeStep()) {
      MeasuredTag t;
      t.task = q.getColumn(0).getString();
      t.key = q.getColumn(1).getString();
      t.value = q.getColumn(2).getDouble();
      t.episodes = q.getColumn(3).getInt64();
      t.seed = q.getColumn(4).getInt64();
      t.settings_json = q.getColumn(5).getString();
      out.push_back(std::move(t));
    }
    return out;
  } catch (const std::exception& e) {
    return tl::unexpected(DbError("reading measured tags", e));
  }
}

Result<std::vector<AgentRecord>> Database::Agents() {
  try {
    SQLite::Statement q(
        *db_, "SELECT name, version, family, config_json FROM agents ORDER BY name, version");
    std::vector<AgentRecord> out;
    while (q.executeStep()) {
      out.push_back({q.getColumn(0).getString(), q.getColumn(1).getString(),
                     q.getColumn(2).getString(), q.getColumn(3).getString()});
    }
    return out;
  } catch (const std::exception& e) {
    return tl::unexpected(DbError("reading agents", e));
  }
}

}  // namespace eh::db
