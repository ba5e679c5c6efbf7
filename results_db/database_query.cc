// The read-only query sandbox: what a read-only connection may do, and `Database::Query`.
#include <SQLiteCpp/SQLiteCpp.h>
#include <fmt/format.h>
#include <sqlite3.h>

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
  // query_only does not stop ATTACH from creating a new file: refuse ATTACH outright.
  // PRAGMAs can change the file too (journal_mode rewrites the header): only those that
  // read are allowed.
  sqlite3_set_authorizer(db.getHandle(), ReadOnlyAuthorizer, nullptr);
}

}  // namespace internal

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
    Error error = internal::DbError("query failed", e);
    if (error.message.find("authoriz") != std::string::npos) {
      error.message +=
          " (this connection is read-only: ATTACH, DETACH and PRAGMAs that set a value are "
          "refused)";
    }
    return tl::unexpected(error);
  }
}

}  // namespace eh::db
