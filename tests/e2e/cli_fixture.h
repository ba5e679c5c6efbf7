// The base of every end-to-end test fixture: each test gets a fresh directory of its own with a
// database path in it, runs the real binary there under a hard timeout, and reads back what the
// binary stored. Fixtures add only what their commands have in common beyond that.
#pragma once

#include <gtest/gtest.h>
#include <stdlib.h>

#include <cerrno>
#include <chrono>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "cli_runner.h"
#include "db_reader.h"
#include "tests/support/temp_folder.h"

namespace e2e {

/// Joins arguments with spaces, for failure messages.
inline std::string JoinArgs(const std::vector<std::string>& v) {
  std::string s;
  for (const auto& a : v) s += (s.empty() ? "" : " ") + a;
  return s;
}

/// A test that runs evalharness in its own temporary directory, removed afterwards.
class CliFixture : public ::testing::Test {
 protected:
  /// A directory named `prefix`-XXXXXX (under $TMPDIR when set and `under_tmpdir`; /tmp for tests
  /// whose paths other programs, a Slurm daemon or a browser, must also reach), the database
  /// `db_name` in it, and `timeout` as the limit of one command unless a call gives its own.
  CliFixture(std::string prefix, std::chrono::milliseconds timeout, bool under_tmpdir = true,
             std::string db_name = "x.db")
      : prefix_(std::move(prefix)),
        timeout_(timeout),
        under_tmpdir_(under_tmpdir),
        db_name_(std::move(db_name)) {}

  /// Creates the test's directory (a TempFolder) and names the database in it.
  void SetUp() override {
    const char* base = under_tmpdir_ ? std::getenv("TMPDIR") : nullptr;
    folder_.emplace(prefix_ + "-", std::string(base && *base ? base : "/tmp"));
    dir_ = folder_->path().string();
    db_ = dir_ + "/" + db_name_;
  }

  /// Removes the test's directory and everything in it.
  void TearDown() override { folder_.reset(); }

  /// Arguments appended to every command (a test's own registration files, say); none here.
  virtual std::vector<std::string> CommonArgs() const { return {}; }

  /// The directory commands run in: the test's directory unless a fixture says otherwise.
  virtual std::string WorkDir() const { return dir_; }

  /// Runs evalharness with `args` and CommonArgs() (and "NAME=value" variables `env`) in
  /// WorkDir(); running past `timeout` (zero: the fixture's) fails the test.
  CommandResult Eh(std::vector<std::string> args,
                   std::chrono::milliseconds timeout = std::chrono::milliseconds::zero(),
                   const std::vector<std::string>& env = {}) {
    const auto common = CommonArgs();
    args.insert(args.end(), common.begin(), common.end());
    if (timeout == std::chrono::milliseconds::zero()) timeout = timeout_;
    auto r = RunCommand(EVALHARNESS_BIN, args, WorkDir(), timeout, env);
    EXPECT_FALSE(r.timed_out) << "timed out: evalharness " << JoinArgs(args) << "\nstderr:\n"
                              << r.err;
    return r;
  }

  /// The rows of `sql` on `db`, read from the database directly (read-only).
  nlohmann::json Query(const std::string& db, const std::string& sql) { return ReadRows(db, sql); }

  /// The rows of `sql` on the test's database.
  nlohmann::json Query(const std::string& sql) { return ReadRows(db_, sql); }

  /// The single integer a `SELECT COUNT(*) AS n ...` query returns; -1 (and a failure) otherwise.
  int64_t Count(const std::string& db, const std::string& sql) {
    const auto rows = Query(db, sql);
    if (rows.size() != 1 || !rows[0].contains("n")) {
      ADD_FAILURE() << "not a count: " << sql << " -> " << rows.dump();
      return -1;
    }
    return rows[0]["n"].get<int64_t>();
  }

  std::string dir_;  ///< the test's own directory
  std::string db_;   ///< the database path in it

 private:
  std::optional<eh::testing::TempFolder> folder_;
  std::string prefix_;
  std::chrono::milliseconds timeout_;
  bool under_tmpdir_;
  std::string db_name_;
};

}  // namespace e2e
