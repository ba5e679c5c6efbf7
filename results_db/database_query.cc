// The read-only query sandbox: what a read-only connection may do, and `Database::Query`.
#include <SQLiteCpp/SQLiteCpp.h>
#include <fmt/format.h>
#include <sqlite3.h>

#include <chrono>
#include <functional>
#include <optional>
#include <set>
#include <string>
#include <variant>
#include <vector>

#include "results_db/database.h"
#include "results_db/database_internal.h"

namespace eh::db {
namespace {

// Authorizer of read-only connections: no ATTACH/DETACH, and PRAGMAs only from a list of those
// that read (with an argument only where the argument names what to read).
int ReadOnlyAuthorizer(void*, int action, const char* arg1, const char* arg2, const char*,
                       const char*) {
  if (action == SQLITE_ATTACH || action == SQLITE_DETACH) return SQLITE_DENY;
  if (action == SQLITE_FUNCTION) {
    // fts3_tokenizer hands out (and, with two arguments, sets) a pointer into libsqlite3;
    // load_extension runs code from a file. Neither belongs in a read-only query.
    const std::string fn = arg2 ? arg2 : "";
    return fn == "fts3_tokenizer" || fn == "load_extension" ? SQLITE_DENY : SQLITE_OK;
  }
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

}  // namespace

namespace internal {

void InstallReadOnlySandbox(SQLite::Database& db) {
  // Belt and braces: even a writable file cannot be changed through this connection.
  db.exec("PRAGMA query_only = ON");
  // Defensive mode refuses what could corrupt a file even when writes are allowed (writable
  // schema, journal_mode=OFF, ...); the FTS3 tokenizer's pointer interface and extensions go.
  sqlite3* h = db.getHandle();
  sqlite3_db_config(h, SQLITE_DBCONFIG_DEFENSIVE, 1, nullptr);
  sqlite3_db_config(h, SQLITE_DBCONFIG_ENABLE_FTS3_TOKENIZER, 0, nullptr);
  sqlite3_db_config(h, SQLITE_DBCONFIG_ENABLE_LOAD_EXTENSION, 0, nullptr);
  // query_only does not stop ATTACH from creating a new file: refuse ATTACH outright.
  // PRAGMAs can change the file too (journal_mode rewrites the header): only those that
  // read are allowed.
  sqlite3_set_authorizer(db.getHandle(), ReadOnlyAuthorizer, nullptr);
}

}  // namespace internal

namespace {

// The deadline a statement's progress handler checks (every kProgressOps virtual-machine steps).
struct Deadline {
  std::chrono::steady_clock::time_point at;
  bool hit = false;
};
constexpr int kProgressOps = 10000;

int PastDeadline(void* p) {
  auto* d = static_cast<Deadline*>(p);
  d->hit = std::chrono::steady_clock::now() >= d->at;
  return d->hit ? 1 : 0;  // non-zero interrupts the statement
}

// Removes the progress handler when the query ends, however it ends.
struct ProgressGuard {
  sqlite3* db;
  ~ProgressGuard() { sqlite3_progress_handler(db, 0, nullptr, nullptr); }
};

int64_t CellBytes(const Cell& c) {
  if (const auto* text = std::get_if<std::string>(&c)) return static_cast<int64_t>(text->size());
  return 8;
}

}  // namespace

Status Database::QueryEach(const std::string& sql, const QueryLimits& limits,
                           const std::function<void(const std::vector<std::string>&)>& on_columns,
                           const std::function<void(std::vector<Cell>&&)>& on_row) {
  // SQLite compiles only the first statement of a string and ignores the rest: refuse a second
  // one instead of silently not running it.
  if (auto extra = SecondStatement(db_->getHandle(), sql)) {
    return Fail(ErrorCode::kInvalidArgument,
                fmt::format("one SQL statement per query; this text goes on with '{}'", *extra));
  }
  Deadline deadline;
  ProgressGuard guard{db_->getHandle()};
  if (limits.timeout_s > 0) {
    deadline.at = std::chrono::steady_clock::now() +
                  std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                      std::chrono::duration<double>(limits.timeout_s));
    sqlite3_progress_handler(db_->getHandle(), kProgressOps, PastDeadline, &deadline);
  }
  try {
    SQLite::Statement q(*db_, sql);
    std::vector<std::string> columns;
    for (int i = 0; i < q.getColumnCount(); ++i) columns.emplace_back(q.getColumnName(i));
    on_columns(columns);
    int64_t rows = 0, bytes = 0;
    while (q.executeStep()) {
      std::vector<Cell> row;
      row.reserve(columns.size());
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
        bytes += CellBytes(row.back());
      }
      if (limits.max_rows > 0 && ++rows > limits.max_rows) {
        return Fail(ErrorCode::kInvalidArgument,
                    fmt::format("the query returns more than {} rows (--max-rows); narrow it "
                                "(WHERE, LIMIT) or raise the limit",
                                limits.max_rows));
      }
      if (limits.max_bytes > 0 && bytes > limits.max_bytes) {
        return Fail(ErrorCode::kInvalidArgument,
                    fmt::format("the query returns more than {} bytes (--max-bytes); narrow it "
                                "or raise the limit",
                                limits.max_bytes));
      }
      on_row(std::move(row));
    }
    return {};
  } catch (const std::exception& e) {
    if (deadline.hit) {
      return Fail(ErrorCode::kInvalidArgument,
                  fmt::format("the query ran longer than {:g} s and was stopped (--timeout)",
                              limits.timeout_s));
    }
    Error error = internal::DbError("query failed", e);
    if (error.message.find("authoriz") != std::string::npos) {
      error.message +=
          " (this connection is read-only: ATTACH, DETACH, PRAGMAs that set a value, "
          "fts3_tokenizer and load_extension are refused)";
    }
    return tl::unexpected(error);
  }
}

Result<QueryResult> Database::Query(const std::string& sql, const QueryLimits& limits) {
  QueryResult out;
  EH_TRY(QueryEach(
      sql, limits, [&out](const std::vector<std::string>& columns) { out.columns = columns; },
      [&out](std::vector<Cell>&& row) { out.rows.push_back(std::move(row)); }));
  return out;
}

}  // namespace eh::db
