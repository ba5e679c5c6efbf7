#include "results_db/database.h"

#include <SQLiteCpp/SQLiteCpp.h>
#include <fmt/format.h>
#include <sqlite3.h>
#include <sys/stat.h>
#include <sys/statvfs.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cinttypes>
#include <cmath>
#include <cstdio>
#include <nlohmann/json.hpp>
#include <optional>
#include <set>
#include <thread>

#include "results_db/schema.h"

namespace eh::db {
namespace {

/// What Open needs to know about a database path before SQLite sees it.
struct FileFacts {
  bool exists = false;
  bool is_directory = false;
  bool writable = true;       ///< the file (if it exists) can be opened for writing
  bool read_only_fs = false;  ///< the file, or the folder it would be created in, is on a ro mount
};

// Authorizer of read-only connections: no ATTACH/DETACH, and PRAGMAs only from a list of those
// that read (with an argument only where the argument names what to read).
int ReadOnlyAuthorizer(void*, int action, const char* arg1, const char* arg2, const char*,
                       const char*) {
  if (action == SQLITE_ATTACH || action == SQLITE_DETACH) return SQLITE_DENY;
  if (action != SQLITE_PRAGMA) return SQLITE_OK;
  static const std::set<std::string> kReadPragmas = {
      "user_version",   "schema_version", "application_id", "page_count",    "page_size",
      "freelist_count", "journal_mode",   "encoding",       "data_version",  "compile_options",
      "database_list",  "table_list",     "pragma_list",    "function_list", "collation_list",
      "foreign_keys",   "query_only"};
  static const std::set<std::string> kReadPragmasWithArgument = {
      "table_info",       "table_xinfo",     "index_list",  "index_info",       "index_xinfo",
      "foreign_key_list", "integrity_check", "quick_check", "foreign_key_check"};
  const std::string name = arg1 ? arg1 : "";
  if (kReadPragmasWithArgument.count(name)) return SQLITE_OK;
  if (kReadPragmas.count(name) && arg2 == nullptr) return SQLITE_OK;
  return SQLITE_DENY;
}

// The start of a second statement in `sql` (after the first and any whitespace or comments),
// or nullopt if there is none.
std::optional<std::string> SecondStatement(sqlite3* db, const std::string& sql) {
  const char* tail = nullptr;
  sqlite3_stmt* first = nullptr;
  if (sqlite3_prepare_v2(db, sql.c_str(), static_cast<int>(sql.size()), &first, &tail) !=
      SQLITE_OK) {
    sqlite3_finalize(first);
    return std::nullopt;  // the real prepare reports the error
  }
  sqlite3_finalize(first);
  if (tail == nullptr || *tail == '\0') return std::nullopt;
  sqlite3_stmt* second = nullptr;
  const char* rest = tail;
  const int rc = sqlite3_prepare_v2(db, rest, -1, &second, &tail);
  const bool found = rc != SQLITE_OK || second != nullptr;
  sqlite3_finalize(second);
  if (!found) return std::nullopt;
  std::string text(rest);
  const auto start = text.find_first_not_of(" \t\r\n;");
  text = start == std::string::npos ? text : text.substr(start);
  return text.size() > 40 ? text.substr(0, 40) + "..." : text;
}

// The folder a database file lives (or would be created) in.
std::string ParentDir(const std::string& path) {
  const auto slash = path.find_last_of('/');
  if (slash == std::string::npos) return ".";
  return slash == 0 ? "/" : path.substr(0, slash);
}

// SQLite's own errors for these cases ("disk I/O error", "unable to open database file") do
// not say what is wrong, so the path is examined first.
FileFacts StatDatabasePath(const std::string& path) {
  FileFacts f;
  if (path == ":memory:") return f;
  struct stat st {};
  f.exists = stat(path.c_str(), &st) == 0;
  f.is_directory = f.exists && S_ISDIR(st.st_mode);
  f.writable = !f.exists || access(path.c_str(), W_OK) == 0;
  const std::string probe = f.exists ? path : ParentDir(path);
  struct statvfs vfs {};
  f.read_only_fs = statvfs(probe.c_str(), &vfs) == 0 && (vfs.f_flag & ST_RDONLY) != 0;
  return f;
}

// Whether the file system that holds (or would hold) `path` has no free blocks left.
bool NoSpaceLeft(const std::string& path) {
  struct statvfs vfs {};
  return statvfs(ParentDir(path).c_str(), &vfs) == 0 && vfs.f_bavail == 0;
}

// "file:" URI for `path` with immutable=1; '%', '?' and '#' are percent-encoded so any file
// name survives the URI parser.
std::string ImmutableUri(const std::string& path) {
  std::string uri = "file:";
  for (const char c : path) {
    if (c == '%' || c == '?' || c == '#') {
      uri += fmt::format("%{:02X}", static_cast<unsigned char>(c));
    } else {
      uri += c;
    }
  }
  return uri + "?immutable=1";
}

Error DbError(const std::string& what, const std::exception& e) {
  return Error{ErrorCode::kDatabase, what + ": " + e.what()};
}

// Lenient: a status text this build never writes reads as pending instead of failing the read.
RunStatus ParseStatus(const std::string& s) {
  return kRunStatusNames.Find(s).value_or(RunStatus::kPending);
}

constexpr const char* kRunColumns =
    "id, config_hash, seed, agent, agent_version, task, distractor, centring, augmentation, "
    "budget_steps, eval_every, eval_episodes, config_json, source, status, error, host, pid, "
    "heartbeat, started_at, ended_at, attempts, versions_json, threads";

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
  return r;
}

// Brings the schema to the current version inside one IMMEDIATE transaction, re-reading the
// version under the write lock so two processes opening a new file at once migrate it once.
Status Migrate(SQLite::Database& db) {
  SQLite::Transaction tx(db, SQLite::TransactionBehavior::IMMEDIATE);
  const int have = db.execAndGet("PRAGMA user_version").getInt();
  const int want = CurrentSchemaVersion();
  if (have > want) {
    return Fail(ErrorCode::kDatabase,
                fmt::format("database schema version {} is newer than this evalharness "
                            "understands ({}); use a newer evalharness",
                            have, want));
  }
  for (const auto& m : Migrations()) {
    if (m.version <= have) continue;
    db.exec(m.sql);
    db.exec(fmt::format("PRAGMA user_version = {}", m.version));
  }
  if (have == 0) {
    SQLite::Statement ins(db, "INSERT OR IGNORE INTO meta (key, value) VALUES ('created_at', ?)");
    ins.bind(1, fmt::format("{:.3f}", NowSeconds()));
    ins.exec();
  }
  tx.commit();
  return {};
}

// Chooses the journal mode of a new file and brings its schema up to date.
Status SetUpWritable(SQLite::Database& db, const std::string& path) {
  // The journal mode is chosen once, when the file is created, and kept: a shard switched
  // to a rollback journal (UseRollbackJournal) stays one whoever opens it later.
  const bool fresh = db.execAndGet("PRAGMA user_version").getInt() == 0;
  if (path != ":memory:" && fresh) db.exec("PRAGMA journal_mode = WAL");
  db.exec("PRAGMA synchronous = NORMAL");
  db.exec("PRAGMA foreign_keys = ON");
  return Migrate(db);
}

}  // namespace

const char* ToString(RunStatus s) { return kRunStatusNames.ToString(s); }

int CurrentSchemaVersion() { return Migrations().back().version; }

std::string ConfigHash(const std::string& canonical_json) {
  uint64_t h = 1469598103934665603ULL;
  for (unsigned char c : canonical_json) {
    h ^= c;
    h *= 1099511628211ULL;
  }
  return fmt::format("{:016x}", h);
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

Result<Database> Database::Open(const std::string& path, OpenMode mode, int busy_timeout_ms) {
  try {
    const bool ro = mode == OpenMode::kReadOnly;
    if (ro && path != ":memory:" && access(path.c_str(), F_OK) != 0) {
      return Fail(ErrorCode::kNotFound,
                  fmt::format("no results database at '{}' (`evalharness run` creates it; "
                              "--db or $EVALHARNESS_DB choose another)",
                              path));
    }
    const FileFacts facts = StatDatabasePath(path);
    if (facts.is_directory) {
      return Fail(ErrorCode::kDatabase,
                  fmt::format("'{}' is a directory, not a results database file", path));
    }
    if (!ro && facts.read_only_fs) {
      return Fail(ErrorCode::kDatabase,
                  fmt::format("'{}' is on a read-only file system: `report` and `query` can "
                              "read it, commands that store results cannot",
                              path));
    }
    if (!ro && facts.exists && !facts.writable) {
      return Fail(ErrorCode::kDatabase,
                  fmt::format("'{}' is not writable by this user: `report` and `query` can read "
                              "it, commands that store results cannot",
                              path));
    }
    int flags = ro ? SQLite::OPEN_READONLY : (SQLite::OPEN_READWRITE | SQLite::OPEN_CREATE);
    std::string target = path;
    if (ro && facts.read_only_fs) {
      // A WAL database is normally read through its -shm file, which cannot be created on a
      // read-only file system; nobody can write there either, so SQLite may treat the file as
      // immutable and read it without any locking.
      target = ImmutableUri(path);
      flags |= SQLite::OPEN_URI;
    }
    auto db = std::make_unique<SQLite::Database>(target, flags, busy_timeout_ms);
    if (ro) {
      // Belt and braces: even a writable file cannot be changed through this connection.
      db->exec("PRAGMA query_only = ON");
      // query_only does not stop ATTACH from creating a new file: refuse ATTACH outright.
      // PRAGMAs can change the file too (journal_mode rewrites the header): only those that
      // read are allowed.
      sqlite3_set_authorizer(db->getHandle(), ReadOnlyAuthorizer, nullptr);
      const int have = db->execAndGet("PRAGMA user_version").getInt();
      if (have != CurrentSchemaVersion()) {
        return Fail(ErrorCode::kDatabase,
                    fmt::format("'{}' is at schema version {}, this evalharness reads {}; open "
                                "it once read-write (e.g. with `evalharness run`) to migrate",
                                path, have, CurrentSchemaVersion()));
      }
    } else {
      // Connections creating the same file at once (two identical commands started together)
      // race for the journal-mode switch, whose lock SQLite takes without consulting the busy
      // handler: SQLITE_BUSY there means "another connection is setting the file up", so the
      // whole setup is tried again, with a short pause, until the busy timeout has passed.
      const auto deadline =
          std::chrono::steady_clock::now() + std::chrono::milliseconds(busy_timeout_ms);
      for (int attempt = 0;; ++attempt) {
        try {
          EH_TRY(SetUpWritable(*db, path));
          break;
        } catch (const SQLite::Exception& e) {
          const bool busy = (e.getErrorCode() & 0xff) == SQLITE_BUSY;
          if (!busy || std::chrono::steady_clock::now() >= deadline) throw;
          std::this_thread::sleep_for(std::chrono::milliseconds(std::min(1 + attempt, 20)));
        }
      }
    }
    return Database(std::move(db));
  } catch (const std::exception& e) {
    Error error = DbError("cannot open database '" + path + "'", e);
    // A full disk shows up as "disk I/O error" when SQLite cannot create the -shm file.
    if (NoSpaceLeft(path)) error.message += " (no space left on the file system holding it)";
    return tl::unexpected(error);
  }
}

Status Database::UseRollbackJournal() {
  try {
    const std::string mode = db_->execAndGet("PRAGMA journal_mode = DELETE").getString();
    if (mode != "delete" && mode != "memory") {
      return Fail(ErrorCode::kDatabase,
                  "cannot leave WAL mode (journal mode stays '" + mode + "'; another connection?)");
    }
    return {};
  } catch (const std::exception& e) {
    return tl::unexpected(DbError("switching to a rollback journal", e));
  }
}

Result<int> Database::SchemaVersion() {
  try {
    return db_->execAndGet("PRAGMA user_version").getInt();
  } catch (const std::exception& e) {
    return tl::unexpected(DbError("reading schema version", e));
  }
}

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
    q.bind(1, t.name);
    q.bind(2, t.suite);
    q.bind(3, t.action_type);
    q.bind(4, t.reward_density);
    q.bind(5, nlohmann::json(t.groups).dump());
    q.bind(6, t.norm_random);
    q.bind(7, t.norm_reference);
    q.bind(8, t.norm_source);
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

Result<int64_t> Database::EnsureRun(const RunSpec& s) {
  const std::string hash = ConfigHash(s.config_json);
  try {
    SQLite::Transaction tx(*db_, SQLite::TransactionBehavior::IMMEDIATE);
    SQLite::Statement ins(
        *db_,
        "INSERT OR IGNORE INTO runs (config_hash, seed, agent, agent_version, task, distractor, "
        "centring, augmentation, budget_steps, eval_every, eval_episodes, config_json, source, "
        "created_at) VALUES (?,?,?,?,?,?,?,?,?,?,?,?,?,?)");
    ins.bind(1, hash);
    ins.bind(2, static_cast<int64_t>(s.seed));
    ins.bind(3, s.agent);
    ins.bind(4, s.agent_version);
    ins.bind(5, s.task);
    ins.bind(6, s.distractor);
    ins.bind(7, s.centring);
    ins.bind(8, s.augmentation);
    ins.bind(9, static_cast<int64_t>(s.budget_steps));
    ins.bind(10, static_cast<int64_t>(s.eval_every));
    ins.bind(11, static_cast<int64_t>(s.eval_episodes));
    ins.bind(12, s.config_json);
    ins.bind(13, s.source);
    ins.bind(14, NowSeconds());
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

Result<ClaimOutcome> Database::ClaimRun(int64_t run_id, const std::string& host, int64_t pid,
                                        double stale_after_s, const OwnerAlive& alive,
                                        const std::string& versions_json, int64_t threads) {
  try {
    SQLite::Transaction tx(*db_, SQLite::TransactionBehavior::IMMEDIATE);
    SQLite::Statement sel(*db_, "SELECT status, host, pid, heartbeat FROM runs WHERE id = ?");
    sel.bind(1, static_cast<int64_t>(run_id));
    if (!sel.executeStep()) {
      return Fail(ErrorCode::kNotFound, fmt::format("no run with id {}", run_id));
    }
    const RunStatus status = ParseStatus(sel.getColumn(0).getString());
    const std::string owner_host = sel.getColumn(1).getString();
    const int64_t owner_pid = sel.getColumn(2).getInt64();
    const double heartbeat = sel.getColumn(3).getDouble();
    sel.reset();
    if (status == RunStatus::kDone) return ClaimOutcome::kDone;
    const double now = NowSeconds();
    if (status == RunStatus::kRunning) {
      const bool stale = now - heartbeat > stale_after_s;
      const bool is_me = owner_host == host && owner_pid == pid;
      if (!is_me && !stale && alive(owner_host, owner_pid)) return ClaimOutcome::kBusy;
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
    return ClaimOutcome::kClaimed;
  } catch (const std::exception& e) {
    return tl::unexpected(DbError(fmt::format("claiming run {}", run_id), e));
  }
}

Status Database::DiscardEpisodes(int64_t run_id) {
  try {
    SQLite::Transaction tx(*db_, SQLite::TransactionBehavior::IMMEDIATE);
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

bool InMemoryDatabase(const std::string& path) {
  return path.empty() || path == ":memory:" || path.rfind("file::memory:", 0) == 0;
}

Status CheckStorable(int64_t run_id, const EpisodeRecord& e) {
  if (!std::isfinite(e.episode_return) || !std::isfinite(e.wall_s)) {
    return Fail(ErrorCode::kInvalidArgument,
                fmt::format("run {} {} episode {}: return {} is not a finite number", run_id,
                            e.phase, e.index, e.episode_return));
  }
  return {};
}

Status Database::AppendEpisodes(int64_t run_id, const std::vector<EpisodeRecord>& episodes) {
  for (const auto& e : episodes) {
    if (auto st = CheckStorable(run_id, e); !st) {
      return Fail(st.error().code, st.error().message + "; nothing of this batch was stored");
    }
  }
  try {
    SQLite::Transaction tx(*db_, SQLite::TransactionBehavior::IMMEDIATE);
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
      ins.bind(1, static_cast<int64_t>(run_id));
      ins.bind(2, e.phase);
      ins.bind(3, static_cast<int64_t>(e.index));
      if (e.eval_step >= 0) {
        ins.bind(4, static_cast<int64_t>(e.eval_step));
      } else {
        ins.bind(4);
      }
      ins.bind(5, static_cast<int64_t>(e.env_steps));
      ins.bind(6, e.episode_return);
      ins.bind(7, static_cast<int64_t>(e.length));
      ins.bind(8, e.wall_s);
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

Status Database::Heartbeat(int64_t run_id) {
  try {
    SQLite::Statement hb(*db_, "UPDATE runs SET heartbeat = ? WHERE id = ?");
    hb.bind(1, NowSeconds());
    hb.bind(2, static_cast<int64_t>(run_id));
    hb.exec();
    return {};
  } catch (const std::exception& e) {
    return tl::unexpected(DbError(fmt::format("heartbeat of run {}", run_id), e));
  }
}

Status Database::FinishRun(int64_t run_id, RunStatus status, const std::string& error) {
  try {
    SQLite::Transaction tx(*db_, SQLite::TransactionBehavior::IMMEDIATE);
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
      e.phase = q.getColumn(0).getString();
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

Status Database::RecordCheckpoint(const CheckpointRecord& c) {
  try {
    SQLite::Statement q(*db_,
                        "INSERT OR REPLACE INTO checkpoints (run_id, eval_step, path, created_at) "
                        "VALUES (?,?,?,?)");
    q.bind(1, c.run_id);
    q.bind(2, c.eval_step);
    q.bind(3, c.path);
    q.bind(4, NowSeconds());
    q.exec();
    return {};
  } catch (const std::exception& e) {
    return tl::unexpected(DbError("recording a checkpoint", e));
  }
}

Result<std::vector<CheckpointRecord>> Database::Checkpoints(int64_t run_id) {
  try {
    SQLite::Statement q(*db_,
                        "SELECT run_id, eval_step, path FROM checkpoints WHERE run_id = ? "
                        "ORDER BY eval_step");
    q.bind(1, run_id);
    std::vector<CheckpointRecord> out;
    while (q.executeStep()) {
      out.push_back(
          {q.getColumn(0).getInt64(), q.getColumn(1).getInt64(), q.getColumn(2).getString()});
    }
    return out;
  } catch (const std::exception& e) {
    return tl::unexpected(DbError("reading checkpoints", e));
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
    SQLite::Statement ins(
        *db_,
        "INSERT OR IGNORE INTO runs (config_hash, seed, agent, agent_version, task, distractor, "
        "centring, augmentation, budget_steps, eval_every, eval_episodes, config_json, source, "
        "status, created_at, started_at, ended_at) "
        "VALUES (?,?,?,?,?,?,?,?,?,?,?,?,?,'done',?,?,?)");
    SQLite::Statement ep(*db_,
                         "INSERT INTO episodes (run_id, phase, idx, eval_step, env_steps, return, "
                         "length, wall_s) VALUES (?, 'eval', 0, ?, ?, ?, 0, 0)");
    SQLite::Statement agent(*db_,
                            "INSERT OR IGNORE INTO agents (name, version, family, config_json) "
                            "VALUES (?,?,?,'{}')");
    for (const auto& r : runs) {
      const auto& s = r.spec;
      ins.reset();
      ins.bind(1, ConfigHash(s.config_json));
      ins.bind(2, static_cast<int64_t>(s.seed));
      ins.bind(3, s.agent);
      ins.bind(4, s.agent_version);
      ins.bind(5, s.task);
      ins.bind(6, s.distractor);
      ins.bind(7, s.centring);
      ins.bind(8, s.augmentation);
      ins.bind(9, static_cast<int64_t>(s.budget_steps));
      ins.bind(10, static_cast<int64_t>(s.eval_every));
      ins.bind(11, static_cast<int64_t>(s.eval_episodes));
      ins.bind(12, s.config_json);
      ins.bind(13, s.source);
      ins.bind(14, now);
      ins.bind(15, now);
      ins.bind(16, now);
      if (ins.exec() == 0) {
        return Fail(ErrorCode::kInvalidArgument,
                    fmt::format("line {}: {} / {} seed {} is already stored (imported before?); "
                                "nothing was imported",
                                r.line, s.agent, s.task, s.seed));
      }
      const int64_t run_id = db_->getLastInsertRowid();
      ep.reset();
      ep.bind(1, run_id);
      ep.bind(2, static_cast<int64_t>(s.budget_steps));
      ep.bind(3, static_cast<int64_t>(s.budget_steps));
      ep.bind(4, r.score);
      ep.exec();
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
                                        const std::vector<MergedRun>& runs) {
  for (const auto& m : runs) {
    if (m.run.status != RunStatus::kDone) {
      return Fail(
          ErrorCode::kInvalidArgument,
          fmt::format("run {} ({} / {} seed {}) is {}, not done: only done runs merge", m.run.id,
                      m.run.spec.agent, m.run.spec.task, m.run.spec.seed, ToString(m.run.status)));
    }
  }
  try {
    MergeCounts counts;
    SQLite::Transaction tx(*db_, SQLite::TransactionBehavior::IMMEDIATE);
    // Rows this database already has win: a task's normalisation here may be newer.
    SQLite::Statement task(*db_,
                           "INSERT OR IGNORE INTO tasks (name, suite, action_type, reward_density, "
                           "groups_json, norm_random, norm_reference, norm_source) "
                           "VALUES (?,?,?,?,?,?,?,?)");
    for (const auto& t : tasks) {
      task.reset();
      task.bind(1, t.name);
      task.bind(2, t.suite);
      task.bind(3, t.action_type);
      task.bind(4, t.reward_density);
      task.bind(5, nlohmann::json(t.groups).dump());
      task.bind(6, t.norm_random);
      task.bind(7, t.norm_reference);
      task.bind(8, t.norm_source);
      task.exec();
    }
    SQLite::Statement agent(*db_,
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
    // An import has no natural key of its own: a row identical in every column is the same one.
    SQLite::Statement same_import(*db_,
                                  "SELECT COUNT(*) FROM imports WHERE source = ? AND file = ? AND "
                                  "format = ? AND rows = ? AND imported_at = ?");
    SQLite::Statement add_import(*db_,
                                 "INSERT INTO imports (source, file, format, rows, imported_at) "
                                 "VALUES (?,?,?,?,?)");
    for (const auto& i : imports) {
      same_import.reset();
      same_import.bind(1, i.source);
      same_import.bind(2, i.file);
      same_import.bind(3, i.format);
      same_import.bind(4, static_cast<int64_t>(i.rows));
      same_import.bind(5, i.imported_at);
      same_import.executeStep();
      if (same_import.getColumn(0).getInt64() > 0) continue;
      add_import.reset();
      add_import.bind(1, i.source);
      add_import.bind(2, i.file);
      add_import.bind(3, i.format);
      add_import.bind(4, static_cast<int64_t>(i.rows));
      add_import.bind(5, i.imported_at);
      add_import.exec();
      ++counts.imports;
    }
    SQLite::Statement find(*db_,
                           "SELECT id, status, config_json FROM runs WHERE config_hash = ? AND "
                           "seed = ?");
    SQLite::Statement insert_run(
        *db_,
        "INSERT INTO runs (config_hash, seed, agent, agent_version, task, distractor, centring, "
        "augmentation, budget_steps, eval_every, eval_episodes, config_json, source, status, "
        "error, host, pid, heartbeat, created_at, started_at, ended_at, attempts, versions_json, "
        "threads) VALUES (?,?,?,?,?,?,?,?,?,?,?,?,?,'done','',?,?,?,?,?,?,?,?,?)");
    SQLite::Statement update_run(*db_,
                                 "UPDATE runs SET source = ?, status = 'done', error = '', "
                                 "host = ?, pid = ?, heartbeat = ?, started_at = ?, ended_at = ?, "
                                 "attempts = ?, versions_json = ?, threads = ? WHERE id = ?");
    SQLite::Statement drop_episodes(*db_, "DELETE FROM episodes WHERE run_id = ?");
    SQLite::Statement episode(*db_,
                              "INSERT INTO episodes (run_id, phase, idx, eval_step, env_steps, "
                              "return, length, wall_s) VALUES (?,?,?,?,?,?,?,?) "
                              "ON CONFLICT (run_id, phase, idx) DO NOTHING");
    const double now = NowSeconds();
    for (const auto& m : runs) {
      const RunRecord& r = m.run;
      const std::string hash = ConfigHash(r.spec.config_json);
      find.reset();
      find.bind(1, hash);
      find.bind(2, static_cast<int64_t>(r.spec.seed));
      int64_t id = 0;
      if (find.executeStep()) {
        id = find.getColumn(0).getInt64();
        if (find.getColumn(2).getString() != r.spec.config_json) {
          return Fail(ErrorCode::kInternal,
                      fmt::format("config hash collision on {} (run {}): stored settings differ",
                                  hash, id));
        }
        if (ParseStatus(find.getColumn(1).getString()) == RunStatus::kDone) {
          ++counts.already_done;
          continue;
        }
        // Stored here unfinished (pending, failed, interrupted): the done run replaces it whole,
        // so no episode of the unfinished attempt mixes with the finished one.
        drop_episodes.reset();
        drop_episodes.bind(1, id);
        drop_episodes.exec();
        update_run.reset();
        update_run.bind(1, r.spec.source);
        update_run.bind(2, r.host);
        update_run.bind(3, static_cast<int64_t>(r.pid));
        update_run.bind(4, r.heartbeat);
        update_run.bind(5, r.started_at);
        update_run.bind(6, r.ended_at);
        update_run.bind(7, static_cast<int64_t>(r.attempts));
        update_run.bind(8, r.versions_json);
        update_run.bind(9, static_cast<int64_t>(r.threads));
        update_run.bind(10, id);
        update_run.exec();
        ++counts.replaced;
      } else {
        const RunSpec& s = r.spec;
        insert_run.reset();
        insert_run.bind(1, hash);
        insert_run.bind(2, static_cast<int64_t>(s.seed));
        insert_run.bind(3, s.agent);
        insert_run.bind(4, s.agent_version);
        insert_run.bind(5, s.task);
        insert_run.bind(6, s.distractor);
        insert_run.bind(7, s.centring);
        insert_run.bind(8, s.augmentation);
        insert_run.bind(9, static_cast<int64_t>(s.budget_steps));
        insert_run.bind(10, static_cast<int64_t>(s.eval_every));
        insert_run.bind(11, static_cast<int64_t>(s.eval_episodes));
        insert_run.bind(12, s.config_json);
        insert_run.bind(13, s.source);
        insert_run.bind(14, r.host);
        insert_run.bind(15, static_cast<int64_t>(r.pid));
        insert_run.bind(16, r.heartbeat);
        insert_run.bind(17, now);
        insert_run.bind(18, r.started_at);
        insert_run.bind(19, r.ended_at);
        insert_run.bind(20, static_cast<int64_t>(r.attempts));
        insert_run.bind(21, r.versions_json);
        insert_run.bind(22, static_cast<int64_t>(r.threads));
        insert_run.exec();
        id = db_->getLastInsertRowid();
        ++counts.added;
      }
      for (const auto& e : m.episodes) {
        episode.reset();
        episode.bind(1, id);
        episode.bind(2, e.phase);
        episode.bind(3, static_cast<int64_t>(e.index));
        if (e.eval_step >= 0) {
          episode.bind(4, static_cast<int64_t>(e.eval_step));
        } else {
          episode.bind(4);
        }
        episode.bind(5, static_cast<int64_t>(e.env_steps));
        episode.bind(6, e.episode_return);
        episode.bind(7, static_cast<int64_t>(e.length));
        episode.bind(8, e.wall_s);
        counts.episodes += episode.exec();
      }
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

Result<QueryResult> Database::Query(const std::string& sql) {
  // SQLite compiles only the first statement of a string and ignores the rest: refuse a second
  // one instead of silently not running it.
  if (auto extra = SecondStatement(db_->getHandle(), sql)) {
    return Fail(ErrorCode::kInvalidArgument,
                fmt::format("one SQL statement per query; this text goes on with '{}'", *extra));
  }
  try {
    SQLite::Statement q(*db_, sql);
    QueryResult out;
    for (int i = 0; i < q.getColumnCount(); ++i) out.columns.emplace_back(q.getColumnName(i));
    while (q.executeStep()) {
      std::vector<Cell> row;
      for (int i = 0; i < q.getColumnCount(); ++i) {
        const auto col = q.getColumn(i);
        if (col.isNull()) {
          row.emplace_back(std::monostate{});
        } else if (col.isInteger()) {
          row.emplace_back(col.getInt64());
        } else if (col.isFloat()) {
          row.emplace_back(col.getDouble());
        } else {
          row.emplace_back(col.getString());
        }
      }
      out.rows.push_back(std::move(row));
    }
    return out;
  } catch (const std::exception& e) {
    Error error = DbError("query failed", e);
    if (error.message.find("authoriz") != std::string::npos) {
      error.message +=
          " (this connection is read-only: ATTACH, DETACH and PRAGMAs that set a value are "
          "refused)";
    }
    return tl::unexpected(error);
  }
}

}  // namespace eh::db
