// Opening a connection: the checks of the path before SQLite sees it, the journal setup (WAL for
// a new file, retried while another connection sets the same file up) and the migrations.
#include <SQLiteCpp/SQLiteCpp.h>
#include <fmt/format.h>
#include <sqlite3.h>
#include <sys/stat.h>
#include <sys/statvfs.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <string>
#include <thread>

#include "results_db/database.h"
#include "results_db/database_internal.h"
#include "results_db/schema.h"

namespace eh::db {
namespace {

using internal::DbError;

/// What Open needs to know about a database path before SQLite sees it.
struct FileFacts {
  bool exists = false;
  bool is_directory = false;
  bool writable = true;       ///< the file (if it exists) can be opened for writing
  bool read_only_fs = false;  ///< the file, or the folder it would be created in, is on a ro mount
};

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

// Refuses, with a message that says what is wrong, a path SQLite would open badly or not at all.
Status CheckPath(const std::string& path, bool ro, const FileFacts& facts) {
  if (ro && path != ":memory:" && access(path.c_str(), F_OK) != 0) {
    return Fail(ErrorCode::kNotFound,
                fmt::format("no results database at '{}' (`evalharness run` creates it; "
                            "--db or $EVALHARNESS_DB choose another)",
                            path));
  }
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
  return {};
}

// A read-only connection never migrates, so it reads only files at this build's schema.
Status CheckReadableSchema(SQLite::Database& db, const std::string& path) {
  const int have = db.execAndGet("PRAGMA user_version").getInt();
  if (have != CurrentSchemaVersion()) {
    return Fail(ErrorCode::kDatabase,
                fmt::format("'{}' is at schema version {}, this evalharness reads {}; open "
                            "it once read-write (e.g. with `evalharness run`) to migrate",
                            path, have, CurrentSchemaVersion()));
  }
  return {};
}

// Connections creating the same file at once (two identical commands started together) race
// for the journal-mode switch, whose lock SQLite takes without consulting the busy handler:
// SQLITE_BUSY there means "another connection is setting the file up", so the whole setup is
// tried again, with a short pause, until the busy timeout has passed (then it throws).
Status SetUpWritableRetrying(SQLite::Database& db, const std::string& path, int busy_timeout_ms) {
  const auto deadline =
      std::chrono::steady_clock::now() + std::chrono::milliseconds(busy_timeout_ms);
  for (int attempt = 0;; ++attempt) {
    try {
      return SetUpWritable(db, path);
    } catch (const SQLite::Exception& e) {
      const bool busy = (e.getErrorCode() & 0xff) == SQLITE_BUSY;
      if (!busy || std::chrono::steady_clock::now() >= deadline) throw;
      std::this_thread::sleep_for(std::chrono::milliseconds(std::min(1 + attempt, 20)));
    }
  }
}

}  // namespace

bool InMemoryDatabase(const std::string& path) {
  return path.empty() || path == ":memory:" || path.rfind("file::memory:", 0) == 0;
}

Result<Database> Database::Open(const std::string& path, OpenMode mode, int busy_timeout_ms,
                                Links links) {
  try {
    const bool ro = mode == OpenMode::kReadOnly;
    const FileFacts facts = StatDatabasePath(path);
    EH_TRY(CheckPath(path, ro, facts));
    int flags = ro ? SQLite::OPEN_READONLY : (SQLite::OPEN_READWRITE | SQLite::OPEN_CREATE);
    if (links == Links::kRefuse) {
      struct stat st {};
      if (lstat(path.c_str(), &st) == 0 && S_ISLNK(st.st_mode)) {
        return Fail(ErrorCode::kDatabase,
                    fmt::format("'{}' is a symbolic link; the harness opens the databases it "
                                "names itself only as real files (remove the link)",
                                path));
      }
      flags |= SQLITE_OPEN_NOFOLLOW;  // and SQLite checks again as it opens
    }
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
      internal::InstallReadOnlySandbox(*db);
      EH_TRY(CheckReadableSchema(*db, path));
    } else {
      EH_TRY(SetUpWritableRetrying(*db, path, busy_timeout_ms));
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

}  // namespace eh::db
