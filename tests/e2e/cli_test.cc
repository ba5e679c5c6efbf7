// End-to-end tests of the evalharness command line: each case runs the real binary in its own
// temporary directory with its own database and checks the values it stores and prints.
#include <gtest/gtest.h>
#include <signal.h>
#include <sqlite3.h>
#include <stdlib.h>
#include <sys/stat.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <set>
#include <sstream>
#include <string>
#include <thread>
#include <tuple>
#include <utility>
#include <variant>
#include <vector>

#include "cli_fixture.h"
#include "cli_runner.h"
#include "db_reader.h"
#include "results_db/database.h"

namespace {

using nlohmann::json;
namespace fs = std::filesystem;

constexpr const char* kBinary = EVALHARNESS_BIN;
constexpr auto kTimeout = std::chrono::seconds(60);
constexpr const char* kTask = "dmc/cartpole-swingup";
constexpr int64_t kEpisodeSteps = 1000;  // DMC: 1000 env steps per episode

// Every stored episode with its run's seed, in a stable order (eval sorts before train).
constexpr const char* kEpisodesSql =
    "SELECT r.seed AS seed, e.phase AS phase, e.idx AS idx, e.eval_step AS eval_step, "
    "e.env_steps AS env_steps, e.return AS ret, e.length AS length, e.wall_s AS wall_s "
    "FROM episodes e JOIN runs r ON r.id = e.run_id ORDER BY r.seed, e.phase, e.idx";

/// The budget flags of a `run` command.
struct Budget {
  int seeds = 1;
  int64_t steps = 1000;
  int64_t eval_every = 0;
  int64_t eval_episodes = 1;
  int workers = 2;
};

/// One episode row the schedule calls for (eval_step -1 stands for SQL NULL).
struct ExpectedEpisode {
  std::string phase;
  int64_t idx;
  int64_t eval_step;
  int64_t env_steps;
};

/// Whether `haystack` contains `needle`.
bool Contains(const std::string& haystack, const std::string& needle) {
  return haystack.find(needle) != std::string::npos;
}

/// How many times `needle` occurs in `haystack`.
size_t Occurrences(const std::string& haystack, const std::string& needle) {
  size_t n = 0;
  for (auto at = haystack.find(needle); at != std::string::npos;
       at = haystack.find(needle, at + needle.size())) {
    ++n;
  }
  return n;
}

/// The bit pattern of a double, so returns are compared bit for bit.
uint64_t Bits(double d) {
  uint64_t u = 0;
  std::memcpy(&u, &d, sizeof(u));
  return u;
}

/// Whether a file exists at `path`.
bool FileExists(const std::string& path) {
  struct stat st {};
  return stat(path.c_str(), &st) == 0;
}

/// (train episodes stored, runs done) read through the library's read-only connection, which is
/// far cheaper than a `query` process per poll; nullopt while the database is not ready yet.
std::optional<std::pair<int64_t, int64_t>> Progress(const std::string& db) {
  if (!FileExists(db)) return std::nullopt;
  auto conn = eh::db::Database::Open(db, eh::db::OpenMode::kReadOnly, 1000);
  if (!conn) return std::nullopt;
  auto r = conn->Query(
      "SELECT (SELECT COUNT(*) FROM episodes WHERE phase = 'train'), "
      "(SELECT COUNT(*) FROM runs WHERE status = 'done')");
  if (!r || r->rows.size() != 1 || r->rows[0].size() != 2) return std::nullopt;
  const std::vector<eh::db::Cell> row = r->rows[0];
  if (!std::holds_alternative<int64_t>(row[0]) || !std::holds_alternative<int64_t>(row[1])) {
    return std::nullopt;
  }
  return std::make_pair(std::get<int64_t>(row[0]), std::get<int64_t>(row[1]));
}

/// Polls `db` until `ready(train, done)` holds; false if `child` exits or 60 s pass first.
template <class Ready>
bool WaitForProgress(e2e::Child& child, const std::string& db, Ready ready) {
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(60);
  while (std::chrono::steady_clock::now() < deadline) {
    if (child.Exited()) return false;
    if (auto p = Progress(db); p && ready(p->first, p->second)) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  return false;
}

/// Writes `text` to `path`.
void WriteFile(const std::string& path, const std::string& text) {
  std::ofstream f(path, std::ios::binary | std::ios::trunc);
  f << text;
  ASSERT_TRUE(f.good()) << "cannot write " << path;
}

/// The schedule NextEpisode (harness/run/runner.cc) documents, for 1000-step episodes: train until
/// the budget; an eval block after each train episode that crosses a multiple of eval_every
/// (unless it ends training) and one after the last; ordered like kEpisodesSql.
std::vector<ExpectedEpisode> ExpectedSchedule(const Budget& b) {
  std::vector<ExpectedEpisode> train, eval;
  int64_t steps = 0;
  int64_t next_eval = b.eval_every > 0 ? b.eval_every : INT64_MAX;
  auto block = [&](int64_t at) {
    for (int64_t k = 0; k < b.eval_episodes; ++k) {
      eval.push_back({"eval", static_cast<int64_t>(eval.size()), at, at});
    }
  };
  while (steps < b.steps) {
    steps += kEpisodeSteps;
    train.push_back({"train", static_cast<int64_t>(train.size()), -1, steps});
    if (steps >= next_eval && steps < b.steps) {
      block(steps);
      next_eval = (steps / b.eval_every + 1) * b.eval_every;
    }
  }
  block(steps);
  eval.insert(eval.end(), train.begin(), train.end());
  return eval;
}

/// Parses the "N completed, M already done, K failed" summary line of `run`.
std::optional<std::tuple<int, int, int>> ParseSummary(const std::string& err) {
  const auto pos = err.find(" completed, ");
  if (pos == std::string::npos) return std::nullopt;
  const auto start = err.rfind(' ', pos - 1);
  int completed = 0, done = 0, failed = 0;
  if (std::sscanf(err.c_str() + start + 1, "%d completed, %d already done, %d failed", &completed,
                  &done, &failed) != 3) {
    return std::nullopt;
  }
  return std::make_tuple(completed, done, failed);
}

/// Per test: a fresh temporary directory (removed afterwards) holding the database.
class CliTest : public e2e::CliFixture {
 protected:
  CliTest() : CliFixture("evalharness-e2e", kTimeout) {}

  /// Runs `query --format json` and returns its rows, failing the test if it does not work.
  json CliQuery(const std::string& db, const std::string& sql) {
    auto r = Eh({"query", "--db", db, "--format", "json", sql});
    EXPECT_EQ(r.exit_code, 0) << sql << "\n" << r.err;
    auto j = json::parse(r.out, nullptr, false);
    EXPECT_TRUE(j.is_array()) << r.out;
    return j.is_array() ? j : json::array();
  }

  /// The `run` command line for this budget on `db` (cartpole in C8 unless told otherwise).
  static std::vector<std::string> RunArgs(const std::string& db, const Budget& b,
                                          const std::string& category = "C8") {
    // The random agent alone: learning agents (when built with libtorch) have their own test.
    std::vector<std::string> args = {"run", "--category", category, "--agents", "random"};
    // C8's other tasks run too, but cartpole alone keeps these tests fast.
    if (category == "C8") args.insert(args.end(), {"--tasks", kTask});
    std::vector<std::string> rest = {"--seeds",
                                     std::to_string(b.seeds),
                                     "--steps",
                                     std::to_string(b.steps),
                                     "--eval-every",
                                     std::to_string(b.eval_every),
                                     "--eval-episodes",
                                     std::to_string(b.eval_episodes),
                                     "--render",
                                     "fast",
                                     "--workers",
                                     std::to_string(b.workers),
                                     "--db",
                                     db};
    args.insert(args.end(), rest.begin(), rest.end());
    return args;
  }

  /// Checks that `db` holds exactly `b.seeds` done runs of cartpole, each with exactly the
  /// scheduled episodes (full-length, returns in [0, 1000]), and nothing else.
  void ExpectCompleteRuns(const std::string& db, const Budget& b) {
    const auto runs = Query(db, "SELECT seed, status, agent, task FROM runs ORDER BY seed");
    ASSERT_EQ(runs.size(), static_cast<size_t>(b.seeds)) << runs.dump();
    for (int s = 0; s < b.seeds; ++s) {
      const auto& r = runs[static_cast<size_t>(s)];
      EXPECT_EQ(r["seed"], s);
      EXPECT_EQ(r["status"], "done") << r.dump();
      EXPECT_EQ(r["agent"], "random");
      EXPECT_EQ(r["task"], kTask);
    }
    const auto schedule = ExpectedSchedule(b);
    const auto episodes = Query(db, kEpisodesSql);
    ASSERT_EQ(episodes.size(), schedule.size() * static_cast<size_t>(b.seeds));
    EXPECT_EQ(Count(db,
                    "SELECT COUNT(*) AS n FROM (SELECT DISTINCT run_id, phase, idx FROM "
                    "episodes)"),
              static_cast<int64_t>(episodes.size()))
        << "duplicate episodes";
    for (size_t i = 0; i < episodes.size(); ++i) {
      const auto& e = episodes[i];
      const auto& want = schedule[i % schedule.size()];
      SCOPED_TRACE(e.dump());
      EXPECT_EQ(e["seed"], static_cast<int64_t>(i / schedule.size()));
      EXPECT_EQ(e["phase"], want.phase);
      EXPECT_EQ(e["idx"], want.idx);
      if (want.eval_step < 0) {
        EXPECT_TRUE(e["eval_step"].is_null());
      } else {
        EXPECT_EQ(e["eval_step"], want.eval_step);
      }
      EXPECT_EQ(e["env_steps"], want.env_steps);
      EXPECT_EQ(e["length"], kEpisodeSteps);
      const double ret = e["ret"].get<double>();
      EXPECT_GE(ret, 0.0);
      EXPECT_LE(ret, 1000.0);
    }
  }

  /// (seed, phase, idx) -> bit pattern of the return, for bit-exact comparisons between DBs.
  std::map<std::tuple<int64_t, std::string, int64_t>, uint64_t> Returns(const std::string& db) {
    std::map<std::tuple<int64_t, std::string, int64_t>, uint64_t> out;
    for (const auto& e : Query(db, kEpisodesSql)) {
      out[{e["seed"].get<int64_t>(), e["phase"].get<std::string>(), e["idx"].get<int64_t>()}] =
          Bits(e["ret"].get<double>());
    }
    return out;
  }
};

// ---------------------------------------------------------------------------------------------
// 0. The harness itself: a command past its timeout is killed with its workers, not waited on.

TEST_F(CliTest, CommandPastItsTimeoutIsKilledWithItsWorkers) {
  e2e::Child child(kBinary, RunArgs(db_, Budget{2, 100000, 0, 1, 2}), dir_);
  const auto r = child.Wait(std::chrono::milliseconds(1500));
  EXPECT_TRUE(r.timed_out);
  EXPECT_EQ(r.exit_code, -1);
  errno = 0;
  EXPECT_EQ(kill(-child.pid(), 0), -1) << "processes of the killed command are still alive";
  EXPECT_EQ(errno, ESRCH);
}

TEST_F(CliTest, WithoutATerminalRunPrintsAProgressLineAtItsInterval) {
  // The e2e runner's stderr is a pipe: no bar. A line every 0.2 s over a run of about two
  // seconds; at the default 30 s, none in so short a run.
  auto args = RunArgs(db_, Budget{2, 4000, 0, 1, 1});
  args.insert(args.end(), {"--progress-every", "0.2"});
  auto r = Eh(args);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_TRUE(Contains(r.err, "% of the training steps, runs ")) << r.err;
  EXPECT_TRUE(Contains(r.err, "steps/s, ETA ")) << r.err;
  auto quiet = Eh(RunArgs(dir_ + "/quiet.db", Budget{1, 1000, 0, 1, 1}));
  ASSERT_EQ(quiet.exit_code, 0) << quiet.err;
  EXPECT_FALSE(Contains(quiet.err, "% of the training steps")) << quiet.err;
}

TEST_F(CliTest, AMisspeltMallocChoiceIsWarnedAboutAndTheCommandStillWorks) {
  // /usr/bin/env puts the variable in front of the binary, as a user's shell would.
  auto r = e2e::RunCommand("/usr/bin/env", {"EVALHARNESS_MALLOC=glib", kBinary, "--version"}, dir_,
                           kTimeout);
  EXPECT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.err.find("EVALHARNESS_MALLOC=glib is not 'tuned' or 'glibc'"), std::string::npos)
      << r.err;
  r = e2e::RunCommand("/usr/bin/env", {"EVALHARNESS_MALLOC=glibc", kBinary, "--version"}, dir_,
                      kTimeout);
  EXPECT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(r.err, "");
}

TEST_F(CliTest, AnSqliteUriAsDatabaseAndAbsurdThreadCountsAreRefused) {
  // "file:...?mode=memory" would be a database nobody can read back; --db names a file.
  auto uri = e2e::RunCommand(kBinary, {"--db", "file:x.db?mode=memory", "status"}, dir_, kTimeout);
  EXPECT_EQ(uri.exit_code, 2) << uri.err;
  EXPECT_NE(uri.err.find("not an SQLite URI"), std::string::npos) << uri.err;
  EXPECT_FALSE(fs::exists(dir_ + "/x.db"));
  auto threads = e2e::RunCommand(kBinary,
                                 {"--db", db_, "run", "--category", "C8", "--agents", "random",
                                  "--threads", "100000", "--dry-run"},
                                 dir_, kTimeout);
  EXPECT_EQ(threads.exit_code, 2) << threads.err;
  EXPECT_NE(threads.err.find("--threads"), std::string::npos) << threads.err;
}

// ---------------------------------------------------------------------------------------------
// 1. Listings.

TEST_F(CliTest, ListTasksAgentsCategories) {
  auto all = Eh({"list", "tasks", "--format", "json"});
  ASSERT_EQ(all.exit_code, 0) << all.err;
  const auto tasks = json::parse(all.out);
  ASSERT_EQ(tasks.size(), 38u);
  std::set<std::string> names;
  int dmc = 0, ale = 0, arcade = 0;
  for (const auto& t : tasks) {
    names.insert(t["name"].get<std::string>());
    dmc += t["suite"] == "dmc";
    ale += t["suite"] == "ale";
    arcade += t["suite"] == "arcade";
  }
  EXPECT_EQ(names.size(), 38u) << "task names must be unique";
  EXPECT_EQ(dmc, 7);
  EXPECT_EQ(ale, 26);
  EXPECT_EQ(arcade, 5);

  auto suite = Eh({"list", "tasks", "--format", "json", "--where", "suite=dmc"});
  ASSERT_EQ(suite.exit_code, 0) << suite.err;
  const auto dmc_rows = json::parse(suite.out);
  EXPECT_EQ(dmc_rows.size(), 7u);
  for (const auto& t : dmc_rows) {
    EXPECT_EQ(t["suite"], "dmc");
    EXPECT_EQ(t["name"].get<std::string>().rfind("dmc/", 0), 0u) << t.dump();
  }

  auto runnable = Eh({"list", "tasks", "--format", "json", "--where", "runnable=yes"});
  ASSERT_EQ(runnable.exit_code, 0) << runnable.err;
  const auto runnable_rows = json::parse(runnable.out);
  // Every control-suite task and arcade game runs natively; no Atari game does (no emulator in
  // Debian).
  ASSERT_EQ(runnable_rows.size(), 7u + 5u) << runnable_rows.dump(2);
  EXPECT_EQ(runnable_rows[0]["name"], kTask);
  for (const auto& r : runnable_rows) {
    EXPECT_NE(r["suite"], "ale");
    EXPECT_EQ(r["runnable"], "yes");
  }

  // The table's runnable column keeps the first clause of a reason; the whole reason is said
  // once on stderr for all 26 games, and JSON keeps it per task.
  auto table = Eh({"list", "tasks", "--where", "suite=ale"});
  ASSERT_EQ(table.exit_code, 0) << table.err;
  EXPECT_EQ(Occurrences(table.out, "  no: Atari: no emulator in this build\n"), 26u) << table.out;
  EXPECT_FALSE(Contains(table.out, "results can be imported")) << table.out;
  EXPECT_EQ(Occurrences(table.err, "results can be imported"), 1u) << table.err;
  EXPECT_TRUE(Contains(table.err, "26 tasks not runnable here: Atari: no emulator in this build"))
      << table.err;
  EXPECT_TRUE(Contains(table.err, "tasks register ale/NAME")) << table.err;
  auto not_runnable = Eh({"list", "tasks", "--where", "runnable=no", "--format", "json"});
  ASSERT_EQ(not_runnable.exit_code, 0) << not_runnable.err;
  const auto not_runnable_rows = json::parse(not_runnable.out);
  ASSERT_EQ(not_runnable_rows.size(), 26u);
  for (const auto& r : not_runnable_rows) {
    const auto reason = r["runnable"].get<std::string>();
    EXPECT_TRUE(Contains(reason, "results can be imported")) << reason;
    EXPECT_TRUE(Contains(reason, "tasks register " + r["name"].get<std::string>())) << reason;
  }

  auto bogus = Eh({"list", "tasks", "--where", "bogus=1"});
  EXPECT_EQ(bogus.exit_code, 2);
  EXPECT_TRUE(Contains(bogus.err, "bogus")) << bogus.err;
  EXPECT_TRUE(Contains(bogus.err, "did you mean") ||
              (Contains(bogus.err, "known:") && Contains(bogus.err, "suite")))
      << bogus.err;
  EXPECT_TRUE(bogus.out.empty()) << bogus.out;

  auto agents = Eh({"list", "agents", "--format", "json"});
  ASSERT_EQ(agents.exit_code, 0) << agents.err;
  const auto agent_rows = json::parse(agents.out);
  ASSERT_FALSE(agent_rows.empty());
  EXPECT_TRUE(std::any_of(agent_rows.begin(), agent_rows.end(), [](const json& a) {
    return a["name"] == "random";
  })) << agent_rows.dump(2);

  auto cats = Eh({"list", "categories", "--format", "json"});
  ASSERT_EQ(cats.exit_code, 0) << cats.err;
  std::map<std::string, json> by_id;
  for (const auto& c : json::parse(cats.out)) by_id[c["id"].get<std::string>()] = c;
  EXPECT_EQ(by_id.size(), 8u);
  for (int i = 1; i <= 8; ++i) {
    EXPECT_EQ(by_id.count("C" + std::to_string(i)), 1u) << "C" << i << " missing";
  }
  ASSERT_EQ(by_id.count("C8"), 1u);
  EXPECT_EQ(by_id["C8"]["tasks"], "5");
  EXPECT_EQ(by_id["C8"]["runnable_tasks"], "5");
  EXPECT_EQ(by_id["C8"]["origin"], "builtin");
  // C4's six tasks run with natural-video backgrounds; of C1's tasks only the arcade
  // instance's four grid games run here (its Atari games need an emulator).
  ASSERT_EQ(by_id.count("C4"), 1u);
  EXPECT_EQ(by_id["C4"]["runnable_tasks"], "6");
  EXPECT_EQ(by_id["C1"]["runnable_tasks"], "4");
  EXPECT_EQ(by_id["C1"]["suite"], "arcade,ale");
}

// ---------------------------------------------------------------------------------------------
// 2. Validation and name suggestions.

TEST_F(CliTest, ModelWritesTheCompiledModelAndItsFacts) {
  // The MJCF as MuJoCo saves the compiled model: names as dm_control's, and the centring camera
  // move written into it (camera 0 of an off-centre run sits further back than a centred one's).
  auto centred = Eh({"model", "--task", "dmc/walker-walk"});
  ASSERT_EQ(centred.exit_code, 0) << centred.err;
  EXPECT_EQ(centred.out.rfind("<mujoco model=", 0), 0u);
  EXPECT_NE(centred.out.find("name=\"right_hip\""), std::string::npos);
  const std::string file = dir_ + "/walker.xml";
  auto off = Eh({"model", "--task", "dmc/walker-walk", "--centring", "off-centre", "--out", file});
  ASSERT_EQ(off.exit_code, 0) << off.err;
  std::ifstream in(file);
  std::ostringstream text;
  text << in.rdbuf();  // (istreambuf_iterator here trips GCC 12's -Wnull-dereference at -O2)
  const std::string saved = text.str();
  EXPECT_NE(saved, centred.out);

  // Facts of a task and of a file on disk (the saved one) agree on what was simulated.
  auto facts = Eh({"model", "--task", "dmc/walker-walk", "--centring", "off-centre", "--facts"});
  ASSERT_EQ(facts.exit_code, 0) << facts.err;
  auto file_facts = Eh({"model", "--file", file, "--facts"});
  ASSERT_EQ(file_facts.exit_code, 0) << file_facts.err;
  const auto a = json::parse(facts.out), b = json::parse(file_facts.out);
  EXPECT_EQ(a["sizes"], b["sizes"]);
  EXPECT_NEAR(a["cameras"]["side"]["pos"][1].get<double>(),
              b["cameras"]["side"]["pos"][1].get<double>(), 1e-5);
  EXPECT_NEAR(a["bodies"]["torso"]["mass"].get<double>(),
              b["bodies"]["torso"]["mass"].get<double>(), 1e-5);

  // No MuJoCo model, unknown names, nothing to compile: exit 2 with the reason.
  for (const auto& args : std::vector<std::vector<std::string>>{
           {"model", "--task", "arcade/breakout"},
           {"model", "--task", "ale/Pong"},
           {"model", "--task", "dmc/walkr-walk"},
           {"model"},
           {"model", "--file", dir_ + "/missing.xml"},
           {"model", "--task", "dmc/walker-walk", "--centring", "sideways"}}) {
    auto r = Eh(args);
    EXPECT_EQ(r.exit_code, 2) << e2e::JoinArgs(args) << "\n" << r.err;
    EXPECT_FALSE(r.err.empty());
  }
  EXPECT_NE(Eh({"model", "--task", "dmc/walkr-walk"}).err.find("did you mean 'dmc/walker-walk'"),
            std::string::npos);
}

TEST_F(CliTest, ValidateAndSuggestions) {
  auto ok = Eh({"validate"});
  EXPECT_EQ(ok.exit_code, 0) << ok.out << ok.err;
  EXPECT_TRUE(Contains(ok.out, "C8: ok")) << ok.out;
  // One line per Atari cell (C1, C2, C3) says why its games cannot run.
  EXPECT_EQ(Occurrences(ok.out, "results can be imported"), 3u) << ok.out;

  auto c9 = Eh({"validate", "--category", "C9"});
  EXPECT_EQ(c9.exit_code, 2);
  EXPECT_TRUE(Contains(c9.err, "did you mean 'C")) << c9.err;
  EXPECT_EQ(Eh({"validate", "--format", "yaml"}).exit_code, 2);

  // An Atari cell's reason is said once, after the instance that runs; per task with --verbose
  // and in JSON.
  const std::string atari = "Atari: no emulator in this build; results can be imported";
  auto c1_text = Eh({"validate", "--category", "C1"});
  EXPECT_EQ(c1_text.exit_code, 0) << c1_text.err;
  EXPECT_EQ(Occurrences(c1_text.out, atari), 1u) << c1_text.out;
  // Five lines: the cell, its default agents, every fitting agent, its runnable instance and its
  // Atari instance; plus one per agent of its table left out (all learners without libtorch).
  EXPECT_EQ(Occurrences(c1_text.out, "\n"), 5u + Occurrences(c1_text.out, "\n  C1 left out: "))
      << c1_text.out;
  const auto arcade_line = c1_text.out.find("\n  C1 (arcade): 4 tasks runnable\n");
  const auto ale_line = c1_text.out.find("\n  C1 (ale): 7 tasks not runnable here — " + atari);
  EXPECT_NE(arcade_line, std::string::npos) << c1_text.out;
  EXPECT_NE(ale_line, std::string::npos) << c1_text.out;
  EXPECT_LT(arcade_line, ale_line) << c1_text.out;
  EXPECT_TRUE(Contains(c1_text.out, "tasks register ale/NAME")) << c1_text.out;
  auto verbose = Eh({"validate", "--category", "C1", "--verbose"});
  EXPECT_EQ(verbose.exit_code, 0) << verbose.err;
  EXPECT_EQ(Occurrences(verbose.out, atari), 1u + 7u) << verbose.out;
  EXPECT_TRUE(Contains(verbose.out, "\n    arcade/breakout\n")) << verbose.out;
  EXPECT_TRUE(Contains(verbose.out, "\n    ale/Alien: " + atari)) << verbose.out;
  EXPECT_TRUE(Contains(verbose.out, "tasks register ale/Alien ")) << verbose.out;
  auto c1_json = Eh({"validate", "--category", "C1", "--format", "json"});
  EXPECT_EQ(c1_json.exit_code, 0) << c1_json.err;
  const auto doc = json::parse(c1_json.out);
  ASSERT_EQ(doc["categories"].size(), 1u);
  const auto& cell = doc["categories"][0];
  EXPECT_EQ(cell["id"], "C1");
  EXPECT_EQ(cell["ok"], true);
  EXPECT_EQ(cell["runnable"], 4);
  // Each fitting agent under its registered family, once (`list agents` says which that is);
  // the text line groups them the same way.
  auto listed = Eh({"list", "agents", "--format", "json"});
  ASSERT_EQ(listed.exit_code, 0) << listed.err;
  std::map<std::string, std::string> family_of;
  for (const auto& a : json::parse(listed.out)) family_of[a["name"]] = a["family"];
  size_t grouped = 0;
  for (const auto& f : cell["families"]) {
    std::string joined;
    for (const auto& a : f["agents"]) {
      const auto name = a.get<std::string>();
      EXPECT_EQ(family_of[name], f["family"]) << name;
      joined += (joined.empty() ? "" : ", ") + name;
      ++grouped;
    }
    EXPECT_TRUE(Contains(c1_text.out, f["family"].get<std::string>() + ": " + joined))
        << c1_text.out;
  }
  EXPECT_EQ(grouped, cell["agents"].size()) << cell.dump(2);
  EXPECT_TRUE(Contains(c1_text.out, "C1 default agents (paper): random (none)")) << c1_text.out;
  EXPECT_TRUE(Contains(c1_text.out, "C1 every fitting agent (--agents all): none: random"))
      << c1_text.out;
  // The default set names each family's agent of the paper's table (or why it is left out).
  ASSERT_EQ(cell["paper_agents"].size(), 6u) << cell.dump(2);
  EXPECT_EQ(cell["paper_agents"][0]["role"], "floor");
  EXPECT_EQ(cell["paper_agents"][2]["family"], "Baseline-v0");
  EXPECT_EQ(cell["paper_agents"][2]["agent"], "der");
  ASSERT_EQ(cell["suites"].size(), 2u) << cell.dump(2);
  EXPECT_EQ(cell["suites"][0]["suite"], "arcade");
  EXPECT_EQ(cell["suites"][0]["runnable"].size(), 4u);
  EXPECT_TRUE(cell["suites"][0]["not_runnable"].empty());
  const auto& ale = cell["suites"][1];
  EXPECT_EQ(ale["suite"], "ale");
  EXPECT_TRUE(ale["runnable"].empty());
  ASSERT_EQ(ale["not_runnable"].size(), 1u) << ale.dump(2);
  EXPECT_TRUE(Contains(ale["not_runnable"][0]["reason"].get<std::string>(), atari));
  ASSERT_EQ(ale["not_runnable"][0]["tasks"].size(), 7u);
  for (const auto& t : ale["not_runnable"][0]["tasks"]) {
    const auto reason = t["reason"].get<std::string>();
    EXPECT_TRUE(Contains(reason, atari)) << reason;
    EXPECT_TRUE(Contains(reason, "tasks register " + t["task"].get<std::string>())) << reason;
  }

  const Budget b{1, 1000, 0, 1, 1};
  auto agent_args = RunArgs(db_, b);
  agent_args.insert(agent_args.end(), {"--agents", "randm"});
  auto agent = Eh(agent_args);
  EXPECT_EQ(agent.exit_code, 2);
  EXPECT_TRUE(Contains(agent.err, "did you mean 'random'")) << agent.err;

  auto task_args = RunArgs(db_, b);
  task_args.insert(task_args.end(), {"--tasks", "cartpole-swingup"});
  auto task = Eh(task_args);
  EXPECT_EQ(task.exit_code, 2);
  EXPECT_TRUE(Contains(task.err, "did you mean 'dmc/cartpole-swingup'")) << task.err;

  auto c1_args = RunArgs(db_, b, "C1");
  c1_args.insert(c1_args.end(), {"--suite", "ale"});
  auto c1 = Eh(c1_args);
  EXPECT_EQ(c1.exit_code, 3);
  EXPECT_TRUE(Contains(c1.err, "nothing to run in category C1")) << c1.err;
  EXPECT_TRUE(Contains(c1.err, "no emulator")) << c1.err;
  EXPECT_EQ(Occurrences(c1.err, "no emulator"), 1u) << c1.err;  // one cause, one line

  auto videos_args = RunArgs(db_, b, "C4");
  videos_args.insert(videos_args.end(), {"--distractor-videos", db_ + ".no-such-folder"});
  auto videos = Eh(videos_args);
  EXPECT_EQ(videos.exit_code, 2);
  EXPECT_TRUE(Contains(videos.err, "no-such-folder")) << videos.err;

  // A command refused at planning time must not leave a database behind.
  EXPECT_FALSE(FileExists(db_));
}

// ---------------------------------------------------------------------------------------------
// 3. A full run: stored schedule, report, resume of a finished run.

TEST_F(CliTest, FullRunStoresScheduleAndReports) {
  const Budget b{2, 2000, 1000, 2, 2};
  auto run = Eh(RunArgs(db_, b));
  ASSERT_EQ(run.exit_code, 0) << run.err;
  EXPECT_TRUE(Contains(run.err, "2 completed, 0 already done, 0 failed")) << run.err;
  EXPECT_TRUE(Contains(run.out, "## C8")) << run.out;

  const auto runs =
      Query(db_, "SELECT seed, status, attempts, versions_json FROM runs ORDER BY seed");
  ASSERT_EQ(runs.size(), 2u);
  for (const auto& r : runs) {
    EXPECT_EQ(r["status"], "done");
    EXPECT_EQ(r["attempts"], 1);
    const auto versions = json::parse(r["versions_json"].get<std::string>(), nullptr, false);
    ASSERT_TRUE(versions.is_object()) << r.dump();
    ASSERT_TRUE(versions.contains("mujoco")) << r.dump();
    EXPECT_FALSE(versions["mujoco"].get<std::string>().empty());
  }

  // The schedule for 2000 steps, eval every 1000, 2 eval episodes, written out by hand: train
  // 0 (1000 steps) -> eval 0,1 at 1000; train 1 (2000 steps, the budget) -> eval 2,3 at 2000.
  const std::vector<ExpectedEpisode> want = {{"eval", 0, 1000, 1000}, {"eval", 1, 1000, 1000},
                                             {"eval", 2, 2000, 2000}, {"eval", 3, 2000, 2000},
                                             {"train", 0, -1, 1000},  {"train", 1, -1, 2000}};
  ASSERT_EQ(ExpectedSchedule(b).size(), want.size());
  const auto episodes = Query(db_, kEpisodesSql);
  ASSERT_EQ(episodes.size(), 12u);
  std::map<int64_t, std::vector<double>> last_eval;  // seed -> returns at eval_step 2000
  for (size_t i = 0; i < episodes.size(); ++i) {
    const auto& e = episodes[i];
    const auto& w = want[i % want.size()];
    SCOPED_TRACE(e.dump());
    EXPECT_EQ(e["seed"], static_cast<int64_t>(i / want.size()));
    EXPECT_EQ(e["phase"], w.phase);
    EXPECT_EQ(e["idx"], w.idx);
    if (w.eval_step < 0) {
      EXPECT_TRUE(e["eval_step"].is_null());
    } else {
      EXPECT_EQ(e["eval_step"], w.eval_step);
    }
    EXPECT_EQ(e["env_steps"], w.env_steps);
    EXPECT_EQ(e["length"], 1000);
    const double ret = e["ret"].get<double>();
    EXPECT_GE(ret, 0.0);
    EXPECT_LE(ret, 1000.0);
    if (e["phase"] == "eval" && e["eval_step"] == 2000) {
      last_eval[e["seed"].get<int64_t>()].push_back(ret);
    }
  }
  ExpectCompleteRuns(db_, b);

  // The report's mean is the mean over runs of (mean of the last evaluation's returns) / 1000.
  ASSERT_EQ(last_eval.size(), 2u);
  double expected_mean = 0.0;
  std::vector<double> expected_scores;
  for (const auto& [seed, rets] : last_eval) {
    ASSERT_EQ(rets.size(), 2u);
    const double score = (rets[0] + rets[1]) / 2.0 / 1000.0;
    expected_scores.push_back(score);
    expected_mean += score / 2.0;
  }
  auto rep = Eh({"--db", db_, "report", "--format", "json"});
  ASSERT_EQ(rep.exit_code, 0) << rep.err;
  const auto report = json::parse(rep.out);
  ASSERT_EQ(report["categories"].size(), 1u) << report.dump(2);
  const auto& cat = report["categories"][0];
  EXPECT_EQ(cat["id"], "C8");
  ASSERT_EQ(cat["agents"].size(), 1u);
  const auto& agent = cat["agents"][0];
  EXPECT_EQ(agent["agent"], "random");
  EXPECT_EQ(agent["n_runs"], 2);
  EXPECT_EQ(agent["n_tasks"], 1);
  EXPECT_EQ(agent["n_failed"], 0);
  EXPECT_EQ(agent["n_unfinished"], 0);
  const double point = agent["metrics"]["mean"]["point"].get<double>();
  const double lo = agent["metrics"]["mean"]["ci"][0].get<double>();
  const double hi = agent["metrics"]["mean"]["ci"][1].get<double>();
  EXPECT_GE(point, 0.0);
  EXPECT_LE(point, 1.0);
  EXPECT_LE(lo, point);
  EXPECT_LE(point, hi);
  EXPECT_NEAR(point, expected_mean, 1e-9);
  ASSERT_EQ(agent["tasks"].size(), 1u);
  EXPECT_EQ(agent["tasks"][0]["task"], kTask);
  auto scores = agent["tasks"][0]["scores"].get<std::vector<double>>();
  std::sort(scores.begin(), scores.end());
  std::sort(expected_scores.begin(), expected_scores.end());
  ASSERT_EQ(scores.size(), 2u);
  EXPECT_NEAR(scores[0], expected_scores[0], 1e-12);
  EXPECT_NEAR(scores[1], expected_scores[1], 1e-12);

  auto csv = Eh({"report", "--format", "csv", "--db", db_});
  EXPECT_EQ(csv.exit_code, 0) << csv.err;
  EXPECT_TRUE(Contains(csv.out, "\nC8,random,dmc,1,2,0,0,mean,")) << csv.out;
  auto md = Eh({"report", "--format", "md", "--db", db_});
  EXPECT_EQ(md.exit_code, 0) << md.err;
  EXPECT_TRUE(Contains(md.out, "## C8")) << md.out;
  EXPECT_TRUE(Contains(md.out, "| random |")) << md.out;
  // Unfinished runs can be scored only at a step they have passed: the flag needs --at.
  auto no_at = Eh({"report", "--db", db_, "--include-unfinished"});
  EXPECT_EQ(no_at.exit_code, 2) << no_at.err;
  EXPECT_TRUE(Contains(no_at.err, "--at")) << no_at.err;
  auto at = Eh({"report", "--db", db_, "--at", "1000", "--include-unfinished"});
  EXPECT_EQ(at.exit_code, 0) << at.err;

  // Rerunning the same command finds everything done and plays nothing.
  const auto before = Returns(db_);
  auto again = Eh(RunArgs(db_, b));
  ASSERT_EQ(again.exit_code, 0) << again.err;
  EXPECT_TRUE(Contains(again.err, "0 completed, 2 already done, 0 failed")) << again.err;
  EXPECT_EQ(Count(db_, "SELECT COUNT(*) AS n FROM episodes"), 12);
  EXPECT_EQ(Count(db_, "SELECT COUNT(*) AS n FROM runs"), 2);
  EXPECT_EQ(Returns(db_), before);
}

// ---------------------------------------------------------------------------------------------
// 4. Determinism.

TEST_F(CliTest, SameCommandInFreshDatabasesGivesIdenticalReturns) {
  const Budget b{2, 2000, 1000, 2, 2};
  const std::string a = dir_ + "/a.db", c = dir_ + "/b.db";
  auto ra = Eh(RunArgs(a, b));
  ASSERT_EQ(ra.exit_code, 0) << ra.err;
  auto rc = Eh(RunArgs(c, b));
  ASSERT_EQ(rc.exit_code, 0) << rc.err;
  const auto returns_a = Returns(a);
  ASSERT_EQ(returns_a.size(), 12u);
  EXPECT_EQ(returns_a, Returns(c));
  // The seed matters: the two runs' first training episodes differ.
  EXPECT_NE(returns_a.at({0, "train", 0}), returns_a.at({1, "train", 0}));
  // Stored step counts and lengths agree row for row too.
  const std::string steps_sql =
      "SELECT r.seed AS seed, e.phase AS phase, e.idx AS idx, e.eval_step AS eval_step, "
      "e.env_steps AS env_steps, e.length AS length FROM episodes e JOIN runs r ON r.id = "
      "e.run_id ORDER BY r.seed, e.phase, e.idx";
  EXPECT_EQ(Query(a, steps_sql), Query(c, steps_sql));
}

// ---------------------------------------------------------------------------------------------
// 5. Kill -9 in the middle, then resume.

TEST_F(CliTest, KilledRunResumesToIdenticalResults) {
  const Budget b{2, 8000, 4000, 2, 2};
  const auto schedule = ExpectedSchedule(b);
  ASSERT_EQ(schedule.size(), 12u);  // 8 train + eval 0,1 at 4000 + eval 2,3 at 8000

  {
    e2e::Child bg(kBinary, RunArgs(db_, b), dir_);
    ASSERT_GT(bg.pid(), 0);
    const bool mid_run = WaitForProgress(
        bg, db_, [&](int64_t train, int64_t done) { return train >= 3 && done < b.seeds; });
    ASSERT_TRUE(mid_run) << "the run finished or stalled before it could be killed";
    bg.KillGroup();  // SIGKILL to the command and its workers, all reaped here
  }
  // What the killed command left: some training, not everything, no run finished.
  const int64_t stored = Count(db_, "SELECT COUNT(*) AS n FROM episodes");
  EXPECT_GE(Count(db_, "SELECT COUNT(*) AS n FROM episodes WHERE phase = 'train'"), 3);
  ASSERT_LT(stored, static_cast<int64_t>(schedule.size()) * b.seeds);
  const auto before_kill = Query(db_, kEpisodesSql);
  const auto unfinished =
      Query(db_, "SELECT seed, attempts FROM runs WHERE status != 'done' ORDER BY seed");
  ASSERT_FALSE(unfinished.empty());
  // The report counts the killed runs as unfinished, not as failed or scored.
  auto partial = Eh({"report", "--db", db_, "--format", "json"});
  ASSERT_EQ(partial.exit_code, 0) << partial.err;
  const auto partial_agent = json::parse(partial.out)["categories"][0]["agents"][0];
  EXPECT_EQ(partial_agent["n_unfinished"], unfinished.size()) << partial_agent.dump(2);
  EXPECT_EQ(partial_agent["n_failed"], 0);
  EXPECT_EQ(partial_agent["n_runs"], b.seeds - static_cast<int>(unfinished.size()));

  auto resumed = Eh(RunArgs(db_, b), std::chrono::seconds(60));
  ASSERT_EQ(resumed.exit_code, 0) << resumed.err;
  const auto summary = ParseSummary(resumed.err);
  ASSERT_TRUE(summary.has_value()) << resumed.err;
  EXPECT_EQ(std::get<0>(*summary), static_cast<int>(unfinished.size())) << resumed.err;
  EXPECT_EQ(std::get<0>(*summary) + std::get<1>(*summary), b.seeds) << resumed.err;
  EXPECT_EQ(std::get<2>(*summary), 0) << resumed.err;
  ExpectCompleteRuns(db_, b);
  // Each interrupted run was claimed once more and continued, not started from scratch: the
  // episodes stored before the kill are still there, wall-clock times and all.
  for (const auto& u : unfinished) {
    EXPECT_EQ(Count(db_, "SELECT attempts AS n FROM runs WHERE seed = " + u["seed"].dump()),
              u["attempts"].get<int64_t>() + 1)
        << u.dump();
  }
  const auto after = Query(db_, kEpisodesSql);
  for (const auto& e : before_kill) {
    const auto it = std::find_if(after.begin(), after.end(), [&](const json& x) {
      return x["seed"] == e["seed"] && x["phase"] == e["phase"] && x["idx"] == e["idx"];
    });
    ASSERT_NE(it, after.end()) << e.dump();
    EXPECT_EQ(*it, e) << "an episode stored before the kill was discarded or rewritten";
  }

  // Identical to an uninterrupted run of the same command.
  const std::string ref = dir_ + "/ref.db";
  auto clean = Eh(RunArgs(ref, b));
  ASSERT_EQ(clean.exit_code, 0) << clean.err;
  const auto want = Returns(ref);
  ASSERT_EQ(want.size(), schedule.size() * 2);
  EXPECT_EQ(Returns(db_), want);
}

TEST_F(CliTest, SigtermStopsWithExit130AndResumes) {
  const Budget b{2, 4000, 2000, 1, 2};
  {
    e2e::Child bg(kBinary, RunArgs(db_, b), dir_);
    ASSERT_TRUE(WaitForProgress(bg, db_, [](int64_t train, int64_t) { return train >= 1; }))
        << "no training episode was stored";
    ASSERT_EQ(kill(bg.pid(), SIGTERM), 0);  // the command only, as `kill PID` would
    const auto r = bg.Wait(kTimeout);
    EXPECT_EQ(r.exit_code, 130) << r.err;
    EXPECT_TRUE(Contains(r.err, "interrupted; rerun the same command to resume")) << r.err;
    EXPECT_FALSE(Contains(r.err, "FAILED")) << r.err;
  }
  EXPECT_EQ(Count(db_, "SELECT COUNT(*) AS n FROM runs WHERE status = 'failed'"), 0);
  EXPECT_LT(Count(db_, "SELECT COUNT(*) AS n FROM runs WHERE status = 'done'"), b.seeds);
  auto resumed = Eh(RunArgs(db_, b));
  ASSERT_EQ(resumed.exit_code, 0) << resumed.err;
  ExpectCompleteRuns(db_, b);
}

// ---------------------------------------------------------------------------------------------
// 6. Two identical commands on one database at the same time.

TEST_F(CliTest, ConcurrentIdenticalRunsShareOneDatabase) {
  const Budget b{3, 2000, 1000, 1, 2};
  e2e::Child first(kBinary, RunArgs(db_, b), dir_);
  e2e::Child second(kBinary, RunArgs(db_, b), dir_);
  const auto r1 = first.Wait(kTimeout);
  const auto r2 = second.Wait(kTimeout);
  for (const auto* r : {&r1, &r2}) {
    EXPECT_FALSE(r->timed_out);
    EXPECT_EQ(r->exit_code, 0) << r->err;
    EXPECT_FALSE(Contains(r->err, "database is locked")) << r->err;
    EXPECT_FALSE(Contains(r->err, "FAILED")) << r->err;
    const auto summary = ParseSummary(r->err);
    ASSERT_TRUE(summary.has_value()) << r->err;
    EXPECT_EQ(std::get<2>(*summary), 0) << r->err;
  }
  ExpectCompleteRuns(db_, b);
  // Each run was claimed once: the second command waited instead of playing it again.
  EXPECT_EQ(Count(db_, "SELECT COUNT(*) AS n FROM runs WHERE attempts = 1"), 3);
}

/// Whether a writer could start a transaction on `db` now (no process holds its write lock).
bool WriteLockFree(const std::string& db) {
  sqlite3* raw = nullptr;
  if (sqlite3_open_v2(db.c_str(), &raw, SQLITE_OPEN_READWRITE, nullptr) != SQLITE_OK) {
    sqlite3_close(raw);
    return false;
  }
  const bool free =
      sqlite3_exec(raw, "BEGIN IMMEDIATE; ROLLBACK;", nullptr, nullptr, nullptr) == SQLITE_OK;
  sqlite3_close(raw);
  return free;
}

TEST_F(CliTest, AStalledOwnerThatWasTakenOverStopsWithoutWriting) {
  const Budget b{1, 12000, 0, 1, 1};
  const std::string plan = dir_ + "/plan.json";
  auto planning = RunArgs(db_, b);
  planning.insert(planning.end(), {"--dry-run", "--format", "json", "--out", plan});
  ASSERT_EQ(Eh(planning).exit_code, 0);
  std::vector<std::string> cell = {"run-cell", "--db", db_, "--plan", plan, "--index", "0"};
  e2e::Child owner(kBinary, cell, dir_);
  ASSERT_TRUE(WaitForProgress(owner, db_, [](int64_t train, int64_t) { return train >= 2; }))
      << "the run finished or stalled before it could be stopped";
  // Stopped between writes: one stopped inside a transaction would stall every writer, as any
  // SQLite writer would.
  bool stopped_between_writes = false;
  for (int tries = 0; tries < 100 && !stopped_between_writes; ++tries) {
    ASSERT_EQ(kill(owner.pid(), SIGSTOP), 0);
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
    stopped_between_writes = WriteLockFree(db_);
    if (!stopped_between_writes) {
      ASSERT_EQ(kill(owner.pid(), SIGCONT), 0);
    }
  }
  ASSERT_TRUE(stopped_between_writes);
  std::this_thread::sleep_for(std::chrono::milliseconds(1500));  // its heartbeat goes stale
  cell.insert(cell.end(), {"--stale-after", "1", "--quiet"});
  const auto taker = Eh(cell, std::chrono::seconds(120));
  ASSERT_EQ(kill(owner.pid(), SIGCONT), 0);
  const auto stalled = owner.Wait(kTimeout);
  EXPECT_EQ(taker.exit_code, 0) << taker.err;
  // The woken owner's first write is refused: it stops with the busy code and writes nothing.
  EXPECT_EQ(stalled.exit_code, 5) << stalled.err;
  EXPECT_TRUE(Contains(stalled.err, "claimed again")) << stalled.err;
  const auto runs = Query(db_, "SELECT status, error, attempts FROM runs");
  ASSERT_EQ(runs.size(), 1u);
  EXPECT_EQ(runs[0]["status"], "done");
  EXPECT_EQ(runs[0]["error"], "");
  EXPECT_EQ(runs[0]["attempts"], 2);
  // The episodes are those of one uninterrupted run.
  const std::string ref = dir_ + "/ref.db";
  auto clean = Eh(RunArgs(ref, b));
  ASSERT_EQ(clean.exit_code, 0) << clean.err;
  EXPECT_EQ(Returns(db_), Returns(ref));
  EXPECT_EQ(Returns(ref).size(), 13u);  // 12 training episodes and the final evaluation
}

TEST_F(CliTest, AStalledWorkerTakenOverIsNotFailedByItsRun) {
  // `run`'s worker stalls, another process takes the run over and finishes it, then the stalled
  // worker is killed: the run stays done, and `run` counts it done, not failed.
  const Budget b{1, 12000, 0, 1, 1};
  e2e::Child command(kBinary, RunArgs(db_, b), dir_);
  ASSERT_TRUE(WaitForProgress(command, db_, [](int64_t train, int64_t) { return train >= 2; }))
      << "the run finished or stalled before its worker could be stopped";
  const auto owner = Query(db_, "SELECT id, pid FROM runs");
  ASSERT_EQ(owner.size(), 1u);
  const pid_t worker = owner[0]["pid"].get<pid_t>();
  bool stopped_between_writes = false;
  for (int tries = 0; tries < 100 && !stopped_between_writes; ++tries) {
    ASSERT_EQ(kill(worker, SIGSTOP), 0);
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
    stopped_between_writes = WriteLockFree(db_);
    if (!stopped_between_writes) {
      ASSERT_EQ(kill(worker, SIGCONT), 0);
    }
  }
  ASSERT_TRUE(stopped_between_writes);
  std::this_thread::sleep_for(std::chrono::milliseconds(1500));  // its heartbeat goes stale
  const auto taker = Eh(
      {"run-cell", "--db", db_, "--run-id", owner[0]["id"].dump(), "--stale-after", "1", "--quiet"},
      std::chrono::seconds(120));
  EXPECT_EQ(taker.exit_code, 0) << taker.err;
  ASSERT_EQ(kill(worker, SIGKILL), 0);
  const auto r = command.Wait(kTimeout);
  EXPECT_EQ(r.exit_code, 0) << r.err;
  EXPECT_TRUE(Contains(r.err, "0 completed, 1 already done, 0 failed")) << r.err;
  const auto runs = Query(db_, "SELECT status, error FROM runs");
  EXPECT_EQ(runs[0]["status"], "done");
  EXPECT_EQ(runs[0]["error"], "");
  const std::string ref = dir_ + "/ref.db";
  auto clean = Eh(RunArgs(ref, b));
  ASSERT_EQ(clean.exit_code, 0) << clean.err;
  EXPECT_EQ(Returns(db_), Returns(ref));
}

// ---------------------------------------------------------------------------------------------
// 7. `query` cannot change anything.

TEST_F(CliTest, QueryIsReadOnly) {
  auto run = Eh(RunArgs(db_, Budget{1, 1000, 0, 1, 1}));
  ASSERT_EQ(run.exit_code, 0) << run.err;
  ASSERT_EQ(Count(db_, "SELECT COUNT(*) AS n FROM runs"), 1);
  ASSERT_EQ(Count(db_, "SELECT COUNT(*) AS n FROM episodes"), 2);
  // The CLI's JSON rows are the rows the database holds.
  const std::string sql =
      "SELECT phase, idx, eval_step, return, wall_s FROM episodes ORDER BY phase, idx";
  EXPECT_EQ(CliQuery(db_, sql), Query(db_, sql));

  auto del = Eh({"--db", db_, "query", "DELETE FROM runs"});
  EXPECT_EQ(del.exit_code, 4) << del.err;
  EXPECT_TRUE(Contains(del.err, "evalharness: error:")) << del.err;
  auto upd = Eh({"query", "UPDATE runs SET status = 'failed'", "--db", db_});
  EXPECT_EQ(upd.exit_code, 4) << upd.err;
  auto drop = Eh({"query", "--db", db_, "DROP TABLE episodes"});
  EXPECT_EQ(drop.exit_code, 4) << drop.err;
  EXPECT_EQ(Count(db_, "SELECT COUNT(*) AS n FROM runs"), 1);
  EXPECT_EQ(Count(db_, "SELECT COUNT(*) AS n FROM runs WHERE status = 'done'"), 1);
  EXPECT_EQ(Count(db_, "SELECT COUNT(*) AS n FROM episodes"), 2);

  const std::string evil = dir_ + "/evil.db";
  auto attach = Eh({"--db", db_, "query", "ATTACH DATABASE '" + evil + "' AS e"});
  EXPECT_NE(attach.exit_code, 0);
  EXPECT_EQ(attach.exit_code, 4) << attach.err;
  EXPECT_FALSE(FileExists(evil));

  const std::string missing = dir_ + "/missing.db";
  auto none = Eh({"--db", missing, "query", "SELECT 1"});
  EXPECT_EQ(none.exit_code, 2);
  EXPECT_TRUE(Contains(none.err, "evalharness run")) << none.err;
  EXPECT_TRUE(Contains(none.err, missing)) << none.err;
  EXPECT_FALSE(FileExists(missing));
}

// ---------------------------------------------------------------------------------------------
// 8. Exported plans and run-cell.

TEST_F(CliTest, DryRunPlanAndRunCell) {
  const Budget b{2, 1000, 0, 1, 1};
  const std::string plan_path = dir_ + "/plan.json";
  auto args = RunArgs(db_, b);
  args.insert(args.end(), {"--dry-run", "--format", "json", "--out", plan_path});
  auto dry = Eh(args);
  ASSERT_EQ(dry.exit_code, 0) << dry.err;
  EXPECT_FALSE(FileExists(db_));
  EXPECT_FALSE(FileExists(db_ + "-wal"));
  ASSERT_TRUE(FileExists(plan_path));

  std::ifstream in(plan_path);
  const auto plan = json::parse(in, nullptr, false);
  ASSERT_TRUE(plan.is_object());
  EXPECT_EQ(plan["category"], "C8");
  ASSERT_EQ(plan["runs"].size(), 2u);
  for (size_t i = 0; i < 2; ++i) {
    const auto& r = plan["runs"][i];
    SCOPED_TRACE(r.dump());
    EXPECT_EQ(r["agent"], "random");
    EXPECT_EQ(r["task"], kTask);
    EXPECT_EQ(r["seed"], i);
    EXPECT_EQ(r["budget_steps"], 1000);
    EXPECT_EQ(r["eval_every"], 0);
    EXPECT_EQ(r["eval_episodes"], 1);
    EXPECT_EQ(r["render"], "fast");
    EXPECT_EQ(r["pipeline"]["distractor"], "none");
    EXPECT_EQ(r["pipeline"]["augmentation"], "none");
    EXPECT_EQ(r["observation"]["width"], 84);
    EXPECT_EQ(r["observation"]["pixels"], true);
  }
  // --tasks picked cartpole: nothing of the selection is skipped.
  EXPECT_EQ(plan["skipped"].size(), 0u) << plan["skipped"].dump(2);

  auto cell = Eh({"run-cell", "--db", db_, "--plan", plan_path, "--index", "0"});
  ASSERT_EQ(cell.exit_code, 0) << cell.err;
  EXPECT_TRUE(Contains(cell.out, "train episode 0")) << cell.out;
  EXPECT_TRUE(Contains(cell.out, "eval episode 0")) << cell.out;
  const auto runs = Query(db_, "SELECT seed, status FROM runs");
  ASSERT_EQ(runs.size(), 1u);
  EXPECT_EQ(runs[0]["seed"], 0);
  EXPECT_EQ(runs[0]["status"], "done");
  const auto episodes = Query(db_, kEpisodesSql);
  ASSERT_EQ(episodes.size(), 2u);
  EXPECT_EQ(episodes[0]["phase"], "eval");
  EXPECT_EQ(episodes[0]["eval_step"], 1000);
  EXPECT_EQ(episodes[1]["phase"], "train");
  EXPECT_EQ(episodes[1]["env_steps"], 1000);

  auto out_of_range = Eh({"run-cell", "--db", db_, "--plan", plan_path, "--index", "99"});
  EXPECT_EQ(out_of_range.exit_code, 2);
  EXPECT_TRUE(Contains(out_of_range.err, "99")) << out_of_range.err;
  EXPECT_EQ(Count(db_, "SELECT COUNT(*) AS n FROM runs"), 1);

  // The plan entry is the same run `run` plans: running the command finds seed 0 done.
  auto full = Eh(RunArgs(db_, b));
  ASSERT_EQ(full.exit_code, 0) << full.err;
  EXPECT_TRUE(Contains(full.err, "1 completed, 1 already done, 0 failed")) << full.err;
  ExpectCompleteRuns(db_, b);
}

TEST_F(CliTest, DryRunOutIsNotSilentlyIgnoredForTablePlans) {
  // `--out` is documented as "With --dry-run: write the plan to this file". With the default
  // table format the file must be written, or the combination refused as a usage error.
  const std::string out = dir_ + "/plan.txt";
  auto args = RunArgs(db_, Budget{1, 1000, 0, 1, 1});
  args.insert(args.end(), {"--dry-run", "--out", out});
  auto dry = Eh(args);
  EXPECT_FALSE(FileExists(db_));
  if (dry.exit_code == 0) {
    EXPECT_TRUE(FileExists(out)) << "exit 0 but --out " << out << " was not written; stdout:\n"
                                 << dry.out;
  } else {
    EXPECT_EQ(dry.exit_code, 2) << dry.err;
    EXPECT_TRUE(Contains(dry.err, "--out")) << dry.err;
  }
}

TEST_F(CliTest, DryRunShowsTheRenderSettingOnlyWhereMujocoDraws) {
  // Arcade games are drawn by their own code: a render column ("dmc") would mean nothing there.
  auto arcade = Eh({"run", "--category", "C1", "--agents", "random", "--tasks", "arcade/breakout",
                    "--seeds", "1", "--steps", "1000", "--dry-run", "--db", db_});
  ASSERT_EQ(arcade.exit_code, 0) << arcade.err;
  EXPECT_TRUE(Contains(arcade.out, "eval_episodes")) << arcade.out;
  EXPECT_FALSE(Contains(arcade.out, "render")) << arcade.out;
  auto dmc = Eh({"run", "--category", "C8", "--agents", "random", "--tasks", "dmc/cartpole-swingup",
                 "--seeds", "1", "--steps", "1000", "--dry-run", "--db", db_});
  ASSERT_EQ(dmc.exit_code, 0) << dmc.err;
  EXPECT_TRUE(Contains(dmc.out, "render")) << dmc.out;
}

// ---------------------------------------------------------------------------------------------
// 9. User-defined categories.

TEST_F(CliTest, UserCategoriesFile) {
  const std::string mine = dir_ + "/mine.json";
  WriteFile(mine,
            R"({"categories":[{"id":"MINE","description":"cartpole only","where":{"suite":"dmc",)"
            R"("tasks":["dmc/cartpole-swingup"],"distractor":"none","augmentation":"none"}}]})");
  // The global option after the subcommand.
  auto args = RunArgs(db_, Budget{1, 1000, 0, 1, 1}, "MINE");
  args.insert(args.end(), {"--categories-file", mine});
  auto run = Eh(args);
  ASSERT_EQ(run.exit_code, 0) << run.err;
  EXPECT_TRUE(Contains(run.out, "## MINE")) << run.out;
  ExpectCompleteRuns(db_, Budget{1, 1000, 0, 1, 1});
  // The task × run matrix is a CSV view.
  auto per_run = Eh({"report", "--db", db_, "--category", "MINE", "--format", "csv", "--per-run"});
  ASSERT_EQ(per_run.exit_code, 0) << per_run.err;
  EXPECT_EQ(Occurrences(per_run.out, "\nMINE,dmc,random,none,dmc/cartpole-swingup,1,0,"), 1u)
      << per_run.out;
  auto not_csv = Eh({"report", "--db", db_, "--per-run"});
  EXPECT_EQ(not_csv.exit_code, 2);
  EXPECT_TRUE(Contains(not_csv.err, "--per-run is a CSV view")) << not_csv.err;
  // run's closing table is the report's, computed alike.
  auto same = Eh({"report", "--db", db_, "--category", "MINE"});
  ASSERT_EQ(same.exit_code, 0) << same.err;
  EXPECT_EQ(run.out, same.out);

  // A run belongs to every cell its properties satisfy: C8 and MINE.
  auto rep = Eh({"--categories-file", mine, "--db", db_, "report", "--format", "json"});
  ASSERT_EQ(rep.exit_code, 0) << rep.err;
  const auto report = json::parse(rep.out);
  std::vector<std::string> ids;
  for (const auto& c : report["categories"]) ids.push_back(c["id"].get<std::string>());
  EXPECT_EQ(ids, (std::vector<std::string>{"C8", "MINE"}));
  ASSERT_EQ(report["categories"].size(), 2u);
  for (const auto& c : report["categories"]) {
    ASSERT_EQ(c["agents"].size(), 1u);
    EXPECT_EQ(c["agents"][0]["n_runs"], 1);
  }
  EXPECT_EQ(report["categories"][0]["agents"][0]["metrics"]["mean"]["point"],
            report["categories"][1]["agents"][0]["metrics"]["mean"]["point"]);
  EXPECT_EQ(report["categories"][1]["description"], "cartpole only");
  // Without the file the cell is still known: the run stored its definition with the runs, so
  // report, status and validate find it in the database.
  auto remembered = Eh({"report", "--db", db_, "--format", "json", "--category", "MINE"});
  ASSERT_EQ(remembered.exit_code, 0) << remembered.err;
  const auto remembered_report = json::parse(remembered.out);
  ASSERT_EQ(remembered_report["categories"].size(), 1u);
  EXPECT_EQ(remembered_report["categories"][0]["id"], "MINE");
  EXPECT_EQ(remembered_report["categories"][0]["description"], "cartpole only");
  auto validated = Eh({"validate", "--db", db_, "--category", "MINE"});
  EXPECT_EQ(validated.exit_code, 0) << validated.err;
  // Another database, another story: only the built-in cells.
  auto elsewhere = Eh({"validate", "--db", dir_ + "/other.db", "--category", "MINE"});
  EXPECT_EQ(elsewhere.exit_code, 2);
  EXPECT_TRUE(Contains(elsewhere.err, "unknown category 'MINE'")) << elsewhere.err;

  // The example cell shipped in docs/ (docs/agents.md's pixel-learning run) stays valid.
  auto example =
      Eh({"--categories-file",
          std::string(EVALHARNESS_SOURCE_DIR) + "/docs/examples/rad_cartpole.json", "validate"});
  EXPECT_EQ(example.exit_code, 0) << example.err;
  EXPECT_TRUE(Contains(example.out, "R1: ok: 1 task(s), 1 runnable here")) << example.out;

  const std::string not_json = dir_ + "/not_json.json";
  WriteFile(not_json, "{\"categories\": [");
  auto bad = Eh({"--categories-file", not_json, "validate"});
  EXPECT_EQ(bad.exit_code, 2);
  EXPECT_TRUE(Contains(bad.err, "not valid JSON")) << bad.err;

  const std::string typo = dir_ + "/typo.json";
  WriteFile(typo, R"({"categories":[{"id":"T","where":{"sute":"dmc"}}]})");
  auto sute = Eh({"--categories-file", typo, "list", "categories"});
  EXPECT_EQ(sute.exit_code, 2);
  EXPECT_TRUE(Contains(sute.err, "did you mean 'suite'")) << sute.err;

  const std::string redefine = dir_ + "/redefine.json";
  WriteFile(redefine, R"({"categories":[{"id":"C8","where":{"suite":"dmc"}}]})");
  auto twice = Eh({"--categories-file", redefine, "--db", db_, "report"});
  EXPECT_EQ(twice.exit_code, 2);
  EXPECT_TRUE(Contains(twice.err, "'C8'")) << twice.err;
  EXPECT_TRUE(Contains(twice.err, "already defined")) << twice.err;
}

}  // namespace

namespace {

// ---------------------------------------------------------------------------------------------
// 10. A natural-video cell end to end, the contact sheet and measured tags.

TEST_F(CliTest, NaturalVideoCellRecordsItsClipsAndRenders) {
  auto run = Eh(
      {"run",  "--category", "C4",   "--agents",     "random", "--tasks",         kTask, "--seeds",
       "1",    "--steps",    "1000", "--eval-every", "0",      "--eval-episodes", "1",   "--render",
       "fast", "--workers",  "1",    "--db",         db_});
  ASSERT_EQ(run.exit_code, 0) << run.err;
  const auto rows = Query(db_, "SELECT distractor, status, config_json FROM runs");
  ASSERT_EQ(rows.size(), 1u);
  EXPECT_EQ(rows[0]["distractor"], "natural-video");
  EXPECT_EQ(rows[0]["status"], "done");
  const auto config = json::parse(rows[0]["config_json"].get<std::string>());
  ASSERT_TRUE(config.contains("distractor")) << config.dump(2);
  EXPECT_FALSE(config["distractor"]["train"]["clips"].empty()) << config.dump(2);
  auto report = Eh({"report", "--format", "json", "--db", db_});
  ASSERT_EQ(report.exit_code, 0) << report.err;
  EXPECT_EQ(json::parse(report.out)["categories"][0]["id"], "C4");

  const std::string sheet = dir_ + "/sheet.png";
  auto render = Eh({"render", "--task", kTask, "--distractor", "natural-video", "--steps", "16",
                    "--frames", "4", "--out", sheet});
  ASSERT_EQ(render.exit_code, 0) << render.err;
  EXPECT_TRUE(FileExists(sheet));
  auto bad = Eh({"render", "--task", "dmc/cartpol-swingup", "--out", sheet + "2"});
  EXPECT_EQ(bad.exit_code, 2);
  EXPECT_TRUE(Contains(bad.err, "did you mean 'dmc/cartpole-swingup'")) << bad.err;

  auto tags = Eh({"tags", "--measure", "--task", kTask, "--episodes", "1", "--pixel-steps", "10",
                  "--db", db_});
  ASSERT_EQ(tags.exit_code, 0) << tags.err;
  EXPECT_TRUE(Contains(tags.out, "agrees")) << tags.out;
  std::map<std::string, double> measured;
  for (const auto& r : Query(db_, "SELECT key, value FROM measured_tags")) {
    measured[r["key"].get<std::string>()] = r["value"].get<double>();
  }
  // Reward density, distractor share, and robot area and centroid for each of 3 centrings.
  ASSERT_EQ(measured.size(), 2u + 1u + 6u);
  EXPECT_GT(measured["nonzero_reward_fraction"], 0.9);
  EXPECT_GT(measured["mean_step_reward"], 0.0);
  EXPECT_GT(measured["distractor_pixel_fraction"], 0.5);
  EXPECT_LT(measured["robot_area/zoomed-out"], measured["robot_area/centred"]);
  EXPECT_LT(measured["robot_centroid_dx/off-centre"], measured["robot_centroid_dx/centred"]);
}

// ---------------------------------------------------------------------------------------------
// The arcade suite: C1 runs its arcade instance, reports name the suite, tags measure the games.

TEST_F(CliTest, AtariCellRunsTheArcadeGamesAndReportsTheSuite) {
  const Budget b{1, 2000, 1000, 2, 2};
  auto run = Eh(RunArgs(db_, b, "C1"));
  ASSERT_EQ(run.exit_code, 0) << run.err;
  EXPECT_TRUE(Contains(run.err, "category C1 (suite arcade): 4 run(s)")) << run.err;
  EXPECT_TRUE(Contains(run.out, "## C1 (arcade)")) << run.out;
  const auto runs = Query(db_, "SELECT task, status, config_json FROM runs ORDER BY task");
  ASSERT_EQ(runs.size(), 4u);
  EXPECT_EQ(runs[0]["task"], "arcade/asterix");
  EXPECT_EQ(runs[3]["task"], "arcade/space-invaders");
  for (const auto& r : runs) {
    EXPECT_EQ(r["status"], "done");
    const auto config = json::parse(r["config_json"].get<std::string>());
    EXPECT_EQ(config["arcade"]["sticky_action_prob"], 0.1);
    EXPECT_EQ(config["arcade"]["difficulty_ramping"], true);
  }
  EXPECT_GT(Count(db_, "SELECT COUNT(*) AS n FROM episodes WHERE phase = 'train'"), 4);

  auto report = Eh({"report", "--category", "C1,C3", "--format", "json", "--db", db_});
  ASSERT_EQ(report.exit_code, 0) << report.err;
  const auto cats = json::parse(report.out)["categories"];
  ASSERT_EQ(cats.size(), 2u) << "C1 and C3 (the runs have no augmentation), arcade only";
  for (const auto& c : cats) {
    EXPECT_EQ(c["suite"], "arcade");
    EXPECT_EQ(c["agents"][0]["suites"], json::array({"arcade"}));
  }
  EXPECT_EQ(cats[0]["agents"][0]["n_tasks"], 4);
  EXPECT_EQ(cats[1]["agents"][0]["n_tasks"], 3);

  auto tags = Eh({"tags", "--measure", "--task", "arcade/freeway,arcade/breakout", "--episodes",
                  "20", "--planner-episodes", "1", "--db", db_});
  ASSERT_EQ(tags.exit_code, 0) << tags.err;
  EXPECT_FALSE(Contains(tags.out, "DISAGREES")) << tags.out;
  EXPECT_EQ(Count(db_, "SELECT COUNT(*) AS n FROM measured_tags WHERE key = 'random_return'"), 2);
  // The reference score: the planner's return, stored with its settings, well above random.
  EXPECT_EQ(Count(db_,
                  "SELECT COUNT(*) AS n FROM measured_tags WHERE key = 'planner_return' AND "
                  "settings_json LIKE '%rollout-planner%' AND value > 3"),
            2)
      << tags.out;
  auto bad = Eh({"tags", "--measure", "--task", "dmc/cartpole-swingup", "--episodes", "1",
                 "--planner-episodes", "1", "--planner-depth", "0", "--db", db_});
  EXPECT_NE(bad.exit_code, 0) << "a depth of 0 is refused";
}

}  // namespace

namespace {

// ---------------------------------------------------------------------------------------------
// 11. A libtorch learning agent end to end (skipped in builds without libtorch).

TEST_F(CliTest, SacTrainsEvaluatesAndRecordsDeviceAndThreads) {
  auto agents = Eh({"list", "agents", "--format", "json"});
  ASSERT_EQ(agents.exit_code, 0) << agents.err;
  if (!Contains(agents.out, "\"sac\"")) GTEST_SKIP() << "built without libtorch";
  // 2 000 env steps of cartpole = 250 agent steps: 100 updates of a small network on batches of 8,
  // seconds on an idle machine; the per-command timeout leaves room for a loaded one.
  const std::vector<std::string> args = {"run",
                                         "--category",
                                         "C8",
                                         "--agents",
                                         "sac",
                                         "--tasks",
                                         kTask,
                                         "--seeds",
                                         "1",
                                         "--steps",
                                         "2000",
                                         "--eval-every",
                                         "0",
                                         "--eval-episodes",
                                         "1",
                                         "--render",
                                         "fast",
                                         "--workers",
                                         "1",
                                         "--threads",
                                         "1",
                                         "--agent-config",
                                         R"({"batch_size": 8, "init_steps": 150, "hidden": 64})",
                                         "--checkpoint-every",
                                         "1000",
                                         "--keep-checkpoints",
                                         "--db",
                                         db_};
  constexpr auto kLearnerTimeout = std::chrono::seconds(150);
  auto run = Eh(args, kLearnerTimeout);
  ASSERT_EQ(run.exit_code, 0) << run.err;
  const auto rows = Query(db_, "SELECT agent, status, config_json FROM runs");
  ASSERT_EQ(rows.size(), 1u);
  EXPECT_EQ(rows[0]["agent"], "sac");
  EXPECT_EQ(rows[0]["status"], "done");
  const auto config = json::parse(rows[0]["config_json"].get<std::string>());
  EXPECT_EQ(config["device"], "cpu") << config.dump(2);
  EXPECT_EQ(config["threads"], 1) << config.dump(2);
  EXPECT_EQ(config["agent_config"]["batch_size"], 8) << config.dump(2);
  EXPECT_EQ(Count(db_, "SELECT COUNT(*) AS n FROM episodes WHERE phase = 'train'"), 2);
  EXPECT_EQ(Count(db_, "SELECT COUNT(*) AS n FROM episodes WHERE phase = 'eval'"), 1);
  // Same seed, same threads, same returns: pinned by SacLearnerTest.SameSeedSameResults and
  // StateAgentIsSeeded... (one training here keeps this test's cost to one run).

  // The kept checkpoint shows what the trained policy does: one evaluation episode, played from
  // it, as a row of frames (a learner without a world model has no other rows), with its return.
  auto sheet =
      Eh({"render", "--run", "1", "--db", db_, "--frames", "4", "--out", dir_ + "/sac.png"});
  ASSERT_EQ(sheet.exit_code, 0) << sheet.err;
  EXPECT_TRUE(Contains(sheet.out, "run 1 at 2000 training steps")) << sheet.out;
  EXPECT_TRUE(Contains(sheet.out, "over 125 agent steps; rows: observation\n")) << sheet.out;
  EXPECT_TRUE(std::filesystem::exists(dir_ + "/sac.png"));

  // A CUDA device on a CPU-only libtorch fails the run with the reason stored.
  auto cuda = Eh({"run",       "--category", "C8",
                  "--agents",  "sac",        "--tasks",
                  kTask,       "--seeds",    "1",
                  "--steps",   "1000",       "--eval-episodes",
                  "1",         "--render",   "fast",
                  "--workers", "1",          "--device",
                  "cuda",      "--db",       dir_ + "/cuda.db"});
  EXPECT_EQ(cuda.exit_code, 1) << cuda.err;
  EXPECT_TRUE(Contains(cuda.err, "CUDA")) << cuda.err;
}

// The representation-learning families' continuous learners beyond the Baseline, in one
// command (one start-up for all): each trains on pixels, is stored under its family, and ends
// done with its episodes.
TEST_F(CliTest, FamilyLearnersTrainOnPixelsAndAreStoredWithTheirFamilies) {
  const std::vector<std::pair<std::string, std::string>> kLearners = {
      {"curl", "Contrastive"},
      {"sac-ae", "Reconstruction"},
      {"baseline-reconstruction", "Reconstruction"},
      {"dbc", "State metric"},
      {"spr", "Non-contrastive"},
      {"spr-no-aug", "Non-contrastive"},
      {"baseline-contrastive", "Contrastive"},
      {"baseline-multistep", "Baseline"},
      {"baseline-value-aware", "Baseline"},
      {"baseline-value-aware-no-reward", "Baseline"},
      {"baseline-relevant-reconstruction", "Reconstruction"}};
  auto agents = Eh({"list", "agents", "--format", "json"});
  ASSERT_EQ(agents.exit_code, 0) << agents.err;
  if (!Contains(agents.out, "\"sac\"")) GTEST_SKIP() << "built without libtorch";
  const auto listed = json::parse(agents.out);
  std::string names;
  for (const auto& learner : kLearners) {
    // A structured binding cannot be captured in C++17 (clang refuses it): name the pair's parts.
    const std::string& name = learner.first;
    const auto it = std::find_if(listed.begin(), listed.end(),
                                 [&](const json& a) { return a["name"] == name; });
    ASSERT_NE(it, listed.end()) << name;
    EXPECT_EQ((*it)["family"], learner.second) << name;
    names += (names.empty() ? "" : ",") + name;
  }
  // 1 000 env steps of cartpole = 125 agent steps: 25 updates of narrow networks per learner.
  auto run = Eh({"run",
                 "--category",
                 "C8",
                 "--agents",
                 names,
                 "--tasks",
                 kTask,
                 "--seeds",
                 "1",
                 "--steps",
                 "1000",
                 "--eval-every",
                 "0",
                 "--eval-episodes",
                 "1",
                 "--render",
                 "fast",
                 "--workers",
                 "1",
                 "--threads",
                 "1",
                 "--agent-config",
                 R"({"batch_size": 8, "init_steps": 100, "hidden": 32, "conv_filters": 8})",
                 "--db",
                 db_},
                std::chrono::seconds(200));
  ASSERT_EQ(run.exit_code, 0) << run.err;
  const auto rows = Query(db_, "SELECT agent, status FROM runs ORDER BY agent");
  ASSERT_EQ(rows.size(), kLearners.size());
  for (const auto& r : rows) EXPECT_EQ(r["status"], "done") << r.dump();
  EXPECT_EQ(Count(db_, "SELECT COUNT(*) AS n FROM episodes WHERE phase = 'eval'"),
            static_cast<int64_t>(kLearners.size()));
  // Each learner's loss log has a line per training episode after its warm-up, with its own
  // method's term beside the critic's.
  const std::map<std::string, std::string> kOwnTerm = {
      {"curl", "contrastive"},
      {"sac-ae", "reconstruction"},
      {"baseline-reconstruction", "next_frame"},
      {"dbc", "bisimulation"},
      {"spr", "spr"},
      {"spr-no-aug", "spr"},
      {"baseline-contrastive", "contrastive"},
      {"baseline-multistep", "transition"},
      {"baseline-value-aware", "value"},
      {"baseline-value-aware-no-reward", "value"},
      {"baseline-relevant-reconstruction", "next_frame"}};
  for (const auto& r : Query(db_, "SELECT id, agent FROM runs")) {
    const std::string agent = r["agent"].get<std::string>();
    std::ifstream log(db_ + ".losses/run-" + std::to_string(r["id"].get<int64_t>()) + ".jsonl");
    ASSERT_TRUE(log) << agent;
    int lines = 0;
    for (std::string line; std::getline(log, line); ++lines) {
      const auto j = json::parse(line);
      EXPECT_GT(j["losses"]["updates"].get<int64_t>(), 0) << agent;
      EXPECT_TRUE(j["losses"].contains("critic")) << agent << ": " << line;
      EXPECT_TRUE(j["losses"].contains(kOwnTerm.at(agent))) << agent << ": " << line;
    }
    EXPECT_GE(lines, 1) << agent;
  }
  // Only the agent that asks for the relevance mask has its environment render one, and its
  // settings say so.
  const auto masked = Query(
      db_, "SELECT agent FROM runs WHERE json_extract(config_json, '$.observation.mask') = 1");
  ASSERT_EQ(masked.size(), 1u);
  EXPECT_EQ(masked[0]["agent"], "baseline-relevant-reconstruction");
}

// The world models on both suites in small versions: each trains on the 64x64 single frames it
// asks for (its run's settings record them), logs its world-model losses, ends done, and is
// stored under its family.
TEST_F(CliTest, WorldModelsTrainOnBothSuitesWithTheFramesTheyAskFor) {
  auto agents = Eh({"list", "agents", "--format", "json"});
  ASSERT_EQ(agents.exit_code, 0) << agents.err;
  if (!Contains(agents.out, "\"dreamer\"")) GTEST_SKIP() << "built without libtorch";
  const std::string small =
      R"({"cnn_depth": 4, "deter": 16, "stoch": 4, "hidden": 16, "units": 32, "batch_size": 4,
          "batch_length": 8, "prefill": 300, "train_every": 200, "train_steps": 2, "pretrain": 2,
          "horizon": 4, "disen_cnn_depth": 4, "disen_deter": 16, "disen_stoch": 4,
          "num_reward_opt_iters": 2})";
  auto run = Eh({"run",         "--category",
                 "C8",          "--agents",
                 "dreamer,tia", "--tasks",
                 kTask,         "--seeds",
                 "1",           "--steps",
                 "1000",        "--eval-every",
                 "0",           "--eval-episodes",
                 "1",           "--render",
                 "fast",        "--workers",
                 "1",           "--threads",
                 "1",           "--agent-config",
                 small,         "--keep-checkpoints",
                 "--db",        db_},
                std::chrono::seconds(200));
  ASSERT_EQ(run.exit_code, 0) << run.err;
  // A kept checkpoint shows what the model makes of an evaluation episode: for tia, the joint
  // image, its task and distractor halves, the mask and the distractor alone.
  const auto tia_id = Query(db_, "SELECT id FROM runs WHERE agent = 'tia'").at(0)["id"];
  auto sheet = Eh({"render", "--run", std::to_string(tia_id.get<int64_t>()), "--db", db_,
                   "--frames", "4", "--out", dir_ + "/tia.png"});
  ASSERT_EQ(sheet.exit_code, 0) << sheet.err;
  EXPECT_TRUE(Contains(sheet.out, "rows: observation, joint, task, distractor, mask")) << sheet.out;
  EXPECT_TRUE(std::filesystem::exists(dir_ + "/tia.png"));
  auto both = Eh({"render", "--run", "1", "--task", kTask, "--db", db_, "--out", dir_ + "/x.png"});
  EXPECT_EQ(both.exit_code, 2) << both.err;
  auto arcade = Eh({"run",
                    "--category",
                    "C1",
                    "--agents",
                    "dreamer",
                    "--tasks",
                    "arcade/breakout",
                    "--seeds",
                    "1",
                    "--steps",
                    "1000",
                    "--eval-every",
                    "0",
                    "--eval-episodes",
                    "1",
                    "--workers",
                    "1",
                    "--threads",
                    "1",
                    "--agent-config",
                    small,
                    "--db",
                    db_},
                   std::chrono::seconds(200));
  ASSERT_EQ(arcade.exit_code, 0) << arcade.err;
  // Its checkpoints were not kept: nothing to show, and the message says why.
  const auto breakout_id =
      Query(db_, "SELECT id FROM runs WHERE task = 'arcade/breakout'").at(0)["id"];
  auto none = Eh({"render", "--run", std::to_string(breakout_id.get<int64_t>()), "--db", db_,
                  "--out", dir_ + "/none.png"});
  EXPECT_NE(none.exit_code, 0);
  EXPECT_TRUE(Contains(none.err, "--keep-checkpoints")) << none.err;
  const auto rows = Query(
      db_,
      "SELECT id, agent, task, status, json_extract(config_json, '$.observation.width') AS w, "
      "json_extract(config_json, '$.observation.frame_stack') AS k FROM runs ORDER BY id");
  ASSERT_EQ(rows.size(), 3u);
  for (const auto& r : rows) {
    EXPECT_EQ(r["status"], "done") << r.dump();
    EXPECT_EQ(r["w"], 64) << r.dump();
    EXPECT_EQ(r["k"], 1) << r.dump();
    const std::string agent = r["agent"].get<std::string>();
    std::ifstream log(db_ + ".losses/run-" + std::to_string(r["id"].get<int64_t>()) + ".jsonl");
    ASSERT_TRUE(log) << agent;
    int with_updates = 0;
    for (std::string line; std::getline(log, line);) {
      const auto j = json::parse(line);
      if (!j["losses"].contains("updates") || j["losses"]["updates"].get<int64_t>() == 0) {
        continue;
      }
      ++with_updates;
      EXPECT_TRUE(j["losses"].contains("image") && j["losses"].contains("kl")) << line;
      if (agent == "tia") {
        EXPECT_TRUE(j["losses"].contains("disen_image")) << line;
      }
    }
    EXPECT_GE(with_updates, 1) << agent << " on " << r["task"];
  }
  auto listed = json::parse(agents.out);
  for (const auto& a : listed) {
    if (a["name"] == "dreamer" || a["name"] == "tia") {
      EXPECT_EQ(a["family"], "Reconstruction");
    }
  }
}

}  // namespace

namespace {

// ---------------------------------------------------------------------------------------------
// 12. The discrete libtorch agents on the arcade cells (skipped in builds without libtorch).

TEST_F(CliTest, DerTrainsOnArcadeBreakoutAndRefusesContinuousTasks) {
  auto agents = Eh({"list", "agents", "--format", "json"});
  ASSERT_EQ(agents.exit_code, 0) << agents.err;
  if (!Contains(agents.out, "\"der\"")) GTEST_SKIP() << "built without libtorch";
  // 300 pixel steps: 200 updates of a narrow DER on batches of 8 (seconds on an idle machine).
  const std::string kNarrow =
      R"({"batch_size": 8, "init_steps": 100, "hidden": 32, "conv1_filters": 8, "conv2_filters": 16,
              "target_update_period": 50})";
  auto args = [&](const std::string& category, const std::string& agent, const std::string& db,
                  const std::string& config = "", const std::string& workers = "1") {
    return std::vector<std::string>{"run",
                                    "--category",
                                    category,
                                    "--agents",
                                    agent,
                                    "--tasks",
                                    "arcade/breakout",
                                    "--seeds",
                                    "1",
                                    "--steps",
                                    "300",
                                    "--eval-every",
                                    "0",
                                    "--eval-episodes",
                                    "1",
                                    "--workers",
                                    workers,
                                    "--threads",
                                    "1",
                                    "--agent-config",
                                    config.empty() ? kNarrow : config,
                                    "--db",
                                    db};
  };
  constexpr auto kLearnerTimeout = std::chrono::seconds(240);
  auto run = Eh(args("C1", "der", db_), kLearnerTimeout);
  ASSERT_EQ(run.exit_code, 0) << run.err;
  const auto rows = Query(db_, "SELECT agent, status, config_json FROM runs");
  ASSERT_EQ(rows.size(), 1u);
  EXPECT_EQ(rows[0]["agent"], "der");
  EXPECT_EQ(rows[0]["status"], "done");
  const auto config = json::parse(rows[0]["config_json"].get<std::string>());
  EXPECT_EQ(config["agent_config"]["batch_size"], 8) << config.dump(2);
  EXPECT_EQ(config["agent_config"]["target_update_period"], 50) << config.dump(2);
  EXPECT_EQ(config["threads"], 1) << config.dump(2);
  EXPECT_GE(Count(db_, "SELECT COUNT(*) AS n FROM episodes WHERE phase = 'train'"), 1);
  EXPECT_EQ(Count(db_, "SELECT COUNT(*) AS n FROM episodes WHERE phase = 'eval'"), 1);
  // Same seed and threads, same returns: pinned by DerLearnerTest.SameSeedSameResults.

  // OTR and DrQ(ε) on the Nature network, CURL-Rainbow on DER's, SPR and SPR** on their own, each
  // with its own settings under the shared overrides, in C2 (DrQ's shift + intensity; CURL's two
  // views; SPR's augmented sequences). One update a step here: OTR's eight would make this test
  // eight times dearer.
  const std::string db2 = dir_ + "/dqn.db";
  auto dqn = Eh(args("C2", "otr,drq-discrete,curl-discrete,spr-discrete,spr-no-aug-discrete", db2,
                     R"({"batch_size": 8, "init_steps": 100, "hidden": 32,
                         "updates_per_step": 1, "epsilon_decay_steps": 100, "jumps": 2})",
                     "2"),
                kLearnerTimeout);
  ASSERT_EQ(dqn.exit_code, 0) << dqn.err;
  const auto dqn_rows =
      Query(db2, "SELECT id, agent, status, config_json FROM runs ORDER BY agent");
  ASSERT_EQ(dqn_rows.size(), 5u);
  for (const auto& r : dqn_rows) {
    const std::string agent = r["agent"].get<std::string>();
    SCOPED_TRACE(agent);
    EXPECT_EQ(r["status"], "done");
    const auto c = json::parse(r["config_json"].get<std::string>());
    EXPECT_EQ(c["agent_config"]["updates_per_step"], 1) << c.dump(2);
    EXPECT_EQ(Count(db2, "SELECT COUNT(*) AS n FROM episodes WHERE phase = 'eval' AND run_id = " +
                             std::to_string(r["id"].get<int64_t>())),
              1);
    // Each learned: its loss log has the RL loss of its updates (and CURL's its InfoNCE loss).
    std::ifstream log(db2 + ".losses/run-" + std::to_string(r["id"].get<int64_t>()) + ".jsonl");
    std::string line, last;
    while (std::getline(log, line)) last = line;
    ASSERT_FALSE(last.empty()) << "no loss log";
    EXPECT_TRUE(Contains(last, "\"distributional\"")) << last;
    EXPECT_EQ(Contains(last, "\"contrastive\""), agent == "curl-discrete") << last;
    EXPECT_EQ(Contains(last, "\"spr\""), agent.rfind("spr-", 0) == 0) << last;
  }
  EXPECT_EQ(dqn_rows[0]["agent"], "curl-discrete");
  EXPECT_EQ(dqn_rows[1]["agent"], "drq-discrete");
  EXPECT_EQ(dqn_rows[2]["agent"], "otr");
  EXPECT_EQ(dqn_rows[3]["agent"], "spr-discrete");
  EXPECT_EQ(dqn_rows[4]["agent"], "spr-no-aug-discrete");

  // C2's shift+intensity, applied by baseline-discrete to its sampled batches.
  const std::string db3 = dir_ + "/c2.db";
  auto c2 = Eh(args("C2", "baseline-discrete", db3), kLearnerTimeout);
  ASSERT_EQ(c2.exit_code, 0) << c2.err;
  const auto c2_rows = Query(db3, "SELECT agent, status, config_json FROM runs");
  ASSERT_EQ(c2_rows.size(), 1u);
  EXPECT_EQ(c2_rows[0]["status"], "done");
  const auto c2_config = json::parse(c2_rows[0]["config_json"].get<std::string>());
  EXPECT_EQ(c2_config["pipeline"]["augmentation"], "shift+intensity") << c2_config.dump(2);

  // A continuous-control task is refused with the reason, before anything runs.
  auto refused = Eh({"run", "--category", "C8", "--agents", "der", "--tasks", kTask, "--steps",
                     "1000", "--db", dir_ + "/refused.db"});
  EXPECT_EQ(refused.exit_code, 2) << refused.err;
  EXPECT_TRUE(Contains(refused.err, "cannot act")) << refused.err;
}

// ---------------------------------------------------------------------------------------------
// 13. The libtorch module: found beside the binary, and its absence fails only the learners.

TEST_F(CliTest, WithoutItsModuleTheLearnersAreUnavailableAndTheOtherAgentsRun) {
  auto agents = Eh({"list", "agents", "--format", "json"});
  ASSERT_EQ(agents.exit_code, 0) << agents.err;
  if (!Contains(agents.out, "\"sac\"")) GTEST_SKIP() << "built without libtorch";
  for (const auto& a : json::parse(agents.out)) EXPECT_EQ(a["available"], "yes") << a.dump();
  // The same binary, copied to a folder without the module beside it.
  fs::create_directories(dir_ + "/bin");
  const std::string copy = dir_ + "/bin/evalharness";
  fs::copy_file(kBinary, copy);
  fs::permissions(copy, fs::perms::owner_all);
  auto list = e2e::RunCommand(copy, {"list", "agents", "--format", "json"}, dir_, kTimeout);
  ASSERT_EQ(list.exit_code, 0) << list.err;
  for (const auto& a : json::parse(list.out)) {
    const std::string available = a["available"];
    if (a["name"] == "random") {
      EXPECT_EQ(available, "yes");
    } else {
      EXPECT_EQ(available.rfind("no: libeh_torch_agents.so not found", 0), 0u) << available;
    }
  }
  auto table = e2e::RunCommand(copy, {"list", "agents"}, dir_, kTimeout);
  EXPECT_TRUE(Contains(table.err, "the libtorch learners are unavailable")) << table.err;
  // Whether bf16 runs natively here is said under the table, without loading the module.
  EXPECT_TRUE(Contains(table.out, "learners' precision: fp32 (default); bf16 ")) << table.out;
  // A typo in the learners' settings is still caught at planning, without the module.
  auto typo = e2e::RunCommand(copy,
                              {"run", "--category", "C8", "--agents", "sac", "--tasks", kTask,
                               "--agent-config", R"({"bach_size": 8})", "--dry-run"},
                              dir_, kTimeout);
  EXPECT_EQ(typo.exit_code, 2) << typo.err;
  EXPECT_TRUE(Contains(typo.err, "did you mean 'batch_size'")) << typo.err;
  // sac's run fails with the reason; random's, in the same command, completes.
  auto run = e2e::RunCommand(copy,
                             {"run", "--category", "C8", "--agents", "sac,random", "--tasks", kTask,
                              "--seeds", "1", "--steps", "1000", "--eval-episodes", "1", "--render",
                              "fast", "--workers", "1", "--db", db_},
                             dir_, kTimeout);
  EXPECT_EQ(run.exit_code, 1) << run.err;
  const auto rows = Query(db_, "SELECT agent, status, error FROM runs ORDER BY agent");
  ASSERT_EQ(rows.size(), 2u) << rows.dump();
  EXPECT_EQ(rows[0]["agent"], "random");
  EXPECT_EQ(rows[0]["status"], "done");
  EXPECT_EQ(rows[1]["agent"], "sac");
  EXPECT_EQ(rows[1]["status"], "failed");
  EXPECT_TRUE(
      Contains(rows[1]["error"].get<std::string>(), "agent sac needs libeh_torch_agents.so"))
      << rows[1].dump();
}

}  // namespace
