// Reads a results database directly (read-only), for end-to-end tests that check what a command
// stored: one open instead of a CLI start per check. Tests of `query` itself use the CLI.
#pragma once

#include <gtest/gtest.h>

#include <nlohmann/json.hpp>
#include <string>

#include "results_db/database.h"
#include "results_db/query_json.h"

namespace e2e {

/// The rows of `sql` on `db` as `query --format json` prints them; a failure fails the test.
inline nlohmann::json ReadRows(const std::string& db, const std::string& sql) {
  auto conn = eh::db::Database::Open(db, eh::db::OpenMode::kReadOnly);
  if (!conn) {
    ADD_FAILURE() << "cannot open " << db << ": " << conn.error().message;
    return nlohmann::json::array();
  }
  auto r = conn->Query(sql);
  if (!r) {
    ADD_FAILURE() << sql << "\n" << r.error().message;
    return nlohmann::json::array();
  }
  return eh::db::RowsJson(*r);
}

}  // namespace e2e
