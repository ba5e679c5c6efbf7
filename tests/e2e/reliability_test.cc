// Reliability under crashes, concurrency and hostile files: each case runs the real binary
// against its own database and checks that nothing already stored is lost or duplicated and
// that every failure is a clear message with a non-zero exit code.
//
// EVALHARNESS_SOAK_TRIALS (default 3) sets the number of random kills in the soak test;
// scripts/kill_soak.sh runs it with 20 or more.
#include <gtest/gtest.h>
#include <signal.h>
#include <stdlib.h>
#include <sys/mount.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <random>
#include <sstream>
#include <string>
#include <thread>
#include <tuple>
#include <vector>

#include "cli_fixture.h"
#include "results_db/database.h"

namespace {

using nlohmann::json;
namespace fs = std::filesystem;

constexpr const char* kBinary = EVALHARNESS_BIN;
constexpr auto kTimeout = std::chrono::seconds(90);

/// Whether `haystack` contains `needle`.
bool Contains(const std::string& haystack, const std::string& needle) {
  return haystack.find(needle) != std::string::npos;
}

/// A file's bytes ("" if it cannot be read), to show that a command left it untouched.
std::string FileBytes(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  std::ostringstream s;
  s << f.rdbuf();
  return s.str();
}

/// The `run` command for the random agent on cartpole in C8 with `seeds` seeds of `steps` env
/// steps (eval every half budget, one eval episode) on `db`.
std::vector<std::string> RunArgs(const std::string& db, int seeds, int64_t steps, int workers) {
  return {"run",
          "--agents",
          "random",
          "--category",
          "C8",
          "--tasks",
          "dmc/cartpole-swingup",
          "--seeds",
          std::to_string(seeds),
          "--steps",
          std::to_string(steps),
          "--eval-every",
          std::to_string(steps / 2),
          "--eval-episodes",
          "1",
          "--render",
          "fast",
          "--workers",
          std::to_string(workers),
          "--db",
          db};
}

/// Episodes the schedule of RunArgs(…, steps, …) stores per run: one per 1000 train steps
/// plus one eval episode at half budget and one at the end.
int64_t EpisodesPerRun(int64_t steps) { return steps / 1000 + 2; }

/// Per test: a fresh temporary directory; file systems the test mounted are unmounted first.
class Reliability : public e2e::CliFixture {
 protected:
  Reliability() : CliFixture("evalharness-rel", kTimeout) {}

  /// Unmounts the test's tmpfs mounts before the directory goes.
  void TearDown() override {
    for (auto it = mounts_.rbegin(); it != mounts_.rend(); ++it) umount2(it->c_str(), MNT_DETACH);
    CliFixture::TearDown();
  }

  /// Mounts a tmpfs of `bytes` at dir_/name; false (with the reason) where that is not allowed.
  bool MountTmpfs(const std::string& name, int64_t bytes, std::string* why) {
    const std::string at = dir_ + "/" + name;
    fs::create_directories(at);
    const std::string opts = "size=" + std::to_string(bytes);
    if (mount("tmpfs", at.c_str(), "tmpfs", 0, opts.c_str()) != 0) {
      *why = std::string("cannot mount a tmpfs (needs root or CAP_SYS_ADMIN): ") +
             std::strerror(errno);
      return false;
    }
    mounts_.push_back(at);
    return true;
  }

  /// (config hash, seed, phase, idx) -> return, for comparing databases episode by episode.
  std::map<std::tuple<std::string, int64_t, std::string, int64_t>, double> Returns(
      const std::string& db) {
    std::map<std::tuple<std::string, int64_t, std::string, int64_t>, double> out;
    for (const auto& e : Query(db,
                               "SELECT r.config_hash AS cfg, r.seed AS seed, e.phase AS phase, "
                               "e.idx AS idx, e.return AS ret FROM episodes e JOIN runs r ON "
                               "r.id = e.run_id")) {
      out[{e["cfg"].get<std::string>(), e["seed"].get<int64_t>(), e["phase"].get<std::string>(),
           e["idx"].get<int64_t>()}] = e["ret"].get<double>();
    }
    return out;
  }

  /// Checks `db` holds every scheduled episode of `runs` done runs exactly once.
  void ExpectExactlyOnce(const std::string& db, int64_t runs, int64_t episodes_per_run) {
    EXPECT_EQ(Count(db, "SELECT COUNT(*) AS n FROM runs WHERE status = 'done'"), runs);
    EXPECT_EQ(Count(db, "SELECT COUNT(*) AS n FROM episodes"), runs * episodes_per_run);
    EXPECT_EQ(Count(db,
                    "SELECT COUNT(*) AS n FROM (SELECT DISTINCT run_id, phase, idx FROM "
                    "episodes)"),
              runs * episodes_per_run)
        << "an episode is stored twice";
  }

  /// The pid of a worker of command `cmd` that is playing a run now, or 0 if there is none.
  /// Only a process in the command's process group counts: a 'running' row may name a worker
  /// killed earlier, whose pid the system may have given to an unrelated process.
  /// With `trained_first`, only a run that has stored a training episode counts. The database
  /// is read directly, not through `query`: a CLI start costs about a second (libtorch's static
  /// initialisation), long enough to miss a whole short run.
  int64_t RunningWorkerPid(const std::string& db, const e2e::Child& cmd,
                           bool trained_first = false) {
    if (!fs::exists(db)) return 0;
    auto conn = eh::db::Database::Open(db, eh::db::OpenMode::kReadOnly, 2000);
    if (!conn) return 0;  // still being created or migrated
    auto runs = conn->ListRuns();
    if (!runs) return 0;
    std::map<int64_t, int64_t> trained;
    if (trained_first) {
      auto progress = conn->TrainProgress();
      if (!progress) return 0;
      for (const auto& [run_id, steps] : *progress) trained[run_id] = steps;
    }
    for (const auto& run : *runs) {
      if (run.status != eh::db::RunStatus::kRunning || run.pid <= 0) continue;
      if (trained_first && trained[run.id] <= 0) continue;
      const auto pid = static_cast<pid_t>(run.pid);
      if (pid != cmd.pid() && getpgid(pid) == cmd.pid()) return pid;
    }
    return 0;
  }

  std::vector<std::string> mounts_;
};

// ---------------------------------------------------------------------------------------------
// Crashes.

TEST_F(Reliability, AKilledWorkerFailsOnlyItsRunAndTheRerunCompletesIt) {
  const int seeds = 2;
  // Long enough (20 episodes a run) that a worker is still playing when the test looks for one,
  // even on an idle machine.
  const int64_t steps = 20000;
  e2e::Child cmd(kBinary, RunArgs(db_, seeds, steps, 2), dir_);
  int64_t pid = 0;
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(60);
  while (pid == 0 && !cmd.Exited() && std::chrono::steady_clock::now() < deadline) {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
    pid = RunningWorkerPid(db_, cmd, /*trained_first=*/true);
  }
  ASSERT_GT(pid, 0) << "no worker was playing a run";
  ASSERT_EQ(kill(static_cast<pid_t>(pid), SIGKILL), 0) << std::strerror(errno);
  const auto r = cmd.Wait(kTimeout);
  EXPECT_EQ(r.exit_code, 1) << r.err;  // some runs failed
  EXPECT_TRUE(Contains(r.err, "worker killed by signal 9")) << r.err;
  EXPECT_EQ(Count(db_,
                  "SELECT COUNT(*) AS n FROM runs WHERE status = 'failed' AND error LIKE "
                  "'%signal 9%'"),
            1);
  const int64_t kept = Count(db_, "SELECT COUNT(*) AS n FROM episodes");

  auto rerun = Eh(RunArgs(db_, seeds, steps, 2));
  ASSERT_EQ(rerun.exit_code, 0) << rerun.err;
  ExpectExactlyOnce(db_, seeds, EpisodesPerRun(steps));
  EXPECT_GE(Count(db_, "SELECT COUNT(*) AS n FROM episodes"), kept);

  const std::string ref = dir_ + "/ref.db";
  ASSERT_EQ(Eh(RunArgs(ref, seeds, steps, 2)).exit_code, 0);
  EXPECT_EQ(Returns(db_), Returns(ref));
}

TEST_F(Reliability, RandomKillsOfTheCommandOrAWorkerLoseNothing) {
  const char* env_trials = std::getenv("EVALHARNESS_SOAK_TRIALS");
  const int trials = env_trials ? std::atoi(env_trials) : 3;
  const char* env_seed = std::getenv("EVALHARNESS_SOAK_SEED");
  const uint64_t seed = env_seed ? std::strtoull(env_seed, nullptr, 10) : 1;
  std::mt19937_64 rng(seed);
  const int seeds = 3;
  const int64_t steps = 4000;
  const auto args = RunArgs(db_, seeds, steps, 2);
  int killed_commands = 0, killed_workers = 0, finished_early = 0;
  for (int t = 0; t < trials; ++t) {
    // Each trial resumes what the previous ones left, so later kills land in later phases.
    e2e::Child cmd(kBinary, args, dir_);
    std::uniform_int_distribution<int> delay_ms(200, 2500);
    std::this_thread::sleep_for(std::chrono::milliseconds(delay_ms(rng)));
    const bool kill_worker = rng() % 2 == 0;
    if (cmd.Exited()) {
      ++finished_early;
    } else if (const int64_t pid = kill_worker ? RunningWorkerPid(db_, cmd) : 0; pid > 0) {
      kill(static_cast<pid_t>(pid), SIGKILL);
      ++killed_workers;
      cmd.Wait(kTimeout);
    } else {
      cmd.KillGroup();
      ++killed_commands;
    }
    if (!fs::exists(db_)) continue;
    EXPECT_EQ(Count(db_,
                    "SELECT COUNT(*) AS n FROM (SELECT run_id, phase, idx FROM episodes "
                    "GROUP BY run_id, phase, idx HAVING COUNT(*) > 1)"),
              0)
        << "trial " << t << " left a duplicated episode";
  }
  std::printf("soak (seed %llu): %d trials, %d commands and %d workers killed, %d finished\n",
              static_cast<unsigned long long>(seed), trials, killed_commands, killed_workers,
              finished_early);
  auto last = Eh(args);
  ASSERT_EQ(last.exit_code, 0) << last.err;
  ExpectExactlyOnce(db_, seeds, EpisodesPerRun(steps));

  // Same returns and the same report as a run nobody interrupted.
  const std::string ref = dir_ + "/ref.db";
  ASSERT_EQ(Eh(RunArgs(ref, seeds, steps, 2)).exit_code, 0);
  EXPECT_EQ(Returns(db_), Returns(ref));
  auto a = Eh({"report", "--db", db_, "--format", "json"});
  auto b = Eh({"report", "--db", ref, "--format", "json"});
  ASSERT_EQ(a.exit_code, 0) << a.err;
  ASSERT_EQ(b.exit_code, 0) << b.err;
  EXPECT_EQ(json::parse(a.out)["categories"], json::parse(b.out)["categories"]);
}

// ---------------------------------------------------------------------------------------------
// Learners: checkpoints and exact resume.

/// A small `sac` run on cartpole's state (tiny networks): six training episodes of 1 000 env
/// steps, an evaluation after the third and at the end, and a checkpoint after every training
/// episode but the last (the one after the third follows its evaluation), so a kill early in
/// the run leaves checkpoints and an evaluation ahead.
std::vector<std::string> LearnerArgs(const std::string& db) {
  return {"run",
          "--agents",
          "sac",
          "--category",
          "C8",
          "--tasks",
          "dmc/cartpole-swingup",
          "--observation",
          "state",
          "--seeds",
          "1",
          "--steps",
          "6000",
          "--eval-every",
          "3000",
          "--eval-episodes",
          "2",
          "--checkpoint-every",
          "1000",
          "--workers",
          "1",
          "--threads",
          "1",
          "--agent-config",
          R"({"batch_size": 8, "init_steps": 100, "hidden": 32, "latent": 16, "state_hidden": 32})",
          "--db",
          db};
}

/// Episodes LearnerArgs stores: six training and 2 × 2 evaluation episodes.
constexpr int64_t kLearnerEpisodes = 10;

TEST_F(Reliability, AReportOrAMergeThatCannotBeWrittenLeavesWhatWasThere) {
  // Two runs of an exported plan, each into its own shard, as a cluster's array tasks do.
  const std::string plan = dir_ + "/plan.json", shards = dir_ + "/shards";
  auto args = RunArgs(db_, 2, 1000, 1);
  args.insert(args.end(), {"--dry-run", "--format", "json", "--out", plan});
  ASSERT_EQ(Eh(args).exit_code, 0);
  for (const char* i : {"0", "1"}) {
    auto r = Eh({"run-cell", "--plan", plan, "--index", i, "--shard-dir", shards});
    ASSERT_EQ(r.exit_code, 0) << r.err;
  }
  // The second shard's merge fails half way, inside its transaction: the first stays merged,
  // nothing of the second is stored, and the same merge later adds exactly it.
  const std::string merged = dir_ + "/merged.db";
  auto failed =
      Eh({"merge", shards, "--into", merged}, {}, {"EVALHARNESS_FAULT=merge-store:2:EIO"});
  EXPECT_EQ(failed.exit_code, 4) << failed.err;
  EXPECT_TRUE(Contains(failed.err, "Input/output error")) << failed.err;
  EXPECT_TRUE(Contains(failed.err, "merging '")) << failed.err;
  EXPECT_EQ(Count(merged, "SELECT COUNT(*) AS n FROM runs"), 1);
  const int64_t first = Count(merged, "SELECT COUNT(*) AS n FROM episodes");
  EXPECT_GT(first, 0);
  auto again = Eh({"merge", shards, "--into", merged});
  ASSERT_EQ(again.exit_code, 0) << again.err;
  EXPECT_TRUE(Contains(again.err, "1 run(s) added, 0 replaced an unfinished copy, 1 already"))
      << again.err;
  EXPECT_EQ(Count(merged, "SELECT COUNT(*) AS n FROM episodes"), 2 * first);

  // A report whose file cannot be written: the error names it and why, the previous report
  // stays as it was, and no temporary file is left beside it.
  const std::string out = dir_ + "/report.md";
  ASSERT_EQ(Eh({"report", "--db", merged, "--out", out}).exit_code, 0);
  const std::string before = FileBytes(out);
  auto full = Eh({"report", "--db", merged, "--out", out, "--format", "json"}, {},
                 {"EVALHARNESS_FAULT=report-write:1:ENOSPC"});
  EXPECT_EQ(full.exit_code, 7) << full.err;
  EXPECT_TRUE(Contains(full.err, "cannot write " + out)) << full.err;
  EXPECT_TRUE(Contains(full.err, "No space left on device")) << full.err;
  EXPECT_EQ(FileBytes(out), before);
  for (const auto& e : fs::directory_iterator(dir_)) {
    EXPECT_FALSE(Contains(e.path().string(), ".tmp.")) << e.path();
  }
}

class LearnerResume : public Reliability {
 protected:
  void SetUp() override {
    Reliability::SetUp();
    auto agents = Eh({"list", "agents", "--format", "json"});
    if (!Contains(agents.out, "\"sac\"")) GTEST_SKIP() << "built without libtorch";
  }

  /// Starts the learner run and kills its process group once the database holds a checkpoint
  /// taken after `min_train` training episodes, written after `newer_than` (unix seconds), and a
  /// further training episode has begun (so the kill lands in an update: they take most of a
  /// learner's time). Returns the newest checkpoint's time once the run is dead.
  double KillAfterCheckpoint(int64_t min_train, double newer_than = 0) {
    double created = 0;
    e2e::Child cmd(kBinary, LearnerArgs(db_), dir_);
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(120);
    bool seen = false;
    while (!seen && !cmd.Exited() && std::chrono::steady_clock::now() < deadline) {
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
      if (!fs::exists(db_)) continue;
      auto conn = eh::db::Database::Open(db_, eh::db::OpenMode::kReadOnly, 2000);
      if (!conn) continue;
      auto runs = conn->ListRuns();
      if (!runs || runs->empty()) continue;
      auto cp = conn->LatestCheckpoint(runs->front().id);
      seen = cp && *cp && (**cp).train_episodes >= min_train && (**cp).created_at > newer_than;
      if (seen) created = (**cp).created_at;
    }
    EXPECT_TRUE(seen) << "no checkpoint after " << min_train << " training episodes";
    std::this_thread::sleep_for(std::chrono::milliseconds(150));
    EXPECT_FALSE(cmd.Exited()) << "the run ended before it could be killed";
    cmd.KillGroup();
    // A later checkpoint may have been written during the pause: the newest one counts.
    auto rows = Query(db_, "SELECT MAX(created_at) AS t FROM checkpoints");
    return rows.size() == 1 && rows[0]["t"].is_number() ? rows[0]["t"].get<double>() : created;
  }

  /// wall_s of the run's first training episode: a resumed run keeps the row, a restarted
  /// one plays the episode again and stores a new time.
  double FirstEpisodeWall() {
    auto rows = Query(db_, "SELECT wall_s AS w FROM episodes WHERE phase = 'train' AND idx = 0");
    return rows.size() == 1 ? rows[0]["w"].get<double>() : -1;
  }

  /// The run's returns against an uninterrupted run's, and every episode stored exactly once.
  void ExpectAsIfNeverInterrupted() {
    ExpectExactlyOnce(db_, 1, kLearnerEpisodes);
    const std::string ref = dir_ + "/ref.db";
    auto r = Eh(LearnerArgs(ref), std::chrono::seconds(300));
    ASSERT_EQ(r.exit_code, 0) << r.err;
    EXPECT_EQ(Returns(db_), Returns(ref));
  }
};

TEST_F(LearnerResume, KilledInAnUpdateInACheckpointAndInAnEvaluationItResumesExactly) {
  // 1. SIGKILL of the command and its worker in the middle of training, after a checkpoint.
  KillAfterCheckpoint(1);
  const double first_wall = FirstEpisodeWall();
  ASSERT_GT(first_wall, 0);
  // 2. The worker dies halfway through writing its next checkpoint: the half-written file is
  // never renamed into place, and the run resumes from the one before.
  auto r2 =
      Eh(LearnerArgs(db_), std::chrono::seconds(300), {"EVALHARNESS_FAULT=checkpoint-write:1"});
  EXPECT_EQ(r2.exit_code, 1) << r2.err;
  EXPECT_TRUE(Contains(r2.err, "worker killed by signal 9")) << r2.err;
  // 3. The worker dies in the middle of an evaluation episode.
  auto r3 = Eh(LearnerArgs(db_), std::chrono::seconds(300), {"EVALHARNESS_FAULT=eval-step:60"});
  EXPECT_EQ(r3.exit_code, 1) << r3.err;
  // 4. The last command finishes the run.
  auto last = Eh(LearnerArgs(db_), std::chrono::seconds(300));
  ASSERT_EQ(last.exit_code, 0) << last.err;
  // Every resume continued from a checkpoint: the first episode was never played again.
  EXPECT_EQ(FirstEpisodeWall(), first_wall);
  auto runs = Query(db_, "SELECT warning, attempts FROM runs");
  ASSERT_EQ(runs.size(), 1u);
  EXPECT_EQ(runs[0]["warning"], "");
  EXPECT_EQ(runs[0]["attempts"], 4);
  // A done run's checkpoints are gone (rows and files), as nothing resumes it.
  EXPECT_EQ(Count(db_, "SELECT COUNT(*) AS n FROM checkpoints"), 0);
  EXPECT_FALSE(fs::exists(db_ + ".checkpoints/run-1"));
  ExpectAsIfNeverInterrupted();
}

TEST_F(LearnerResume, ATruncatedOrDamagedCheckpointRestartsTheRunWithAWarning) {
  const double written = KillAfterCheckpoint(1);
  const double first_wall = FirstEpisodeWall();
  auto cps = Query(db_, "SELECT path, bytes FROM checkpoints");
  ASSERT_EQ(cps.size(), 1u);
  std::string path = cps[0]["path"];
  EXPECT_EQ(static_cast<uintmax_t>(cps[0]["bytes"].get<int64_t>()), fs::file_size(path));
  fs::resize_file(path, fs::file_size(path) - 100);  // truncated
  // The run starts over (warned), and is killed again after its new first checkpoint.
  KillAfterCheckpoint(1, written);
  EXPECT_NE(FirstEpisodeWall(), first_wall) << "a truncated checkpoint was restored";
  cps = Query(db_, "SELECT path FROM checkpoints");
  ASSERT_EQ(cps.size(), 1u);
  path = cps[0]["path"];
  {
    std::fstream f(path, std::ios::in | std::ios::out | std::ios::binary);
    f.seekp(static_cast<std::streamoff>(fs::file_size(path) / 2));
    f.write("\x5a\xa5\x5a\xa5", 4);  // bytes flipped in the middle
  }
  auto last = Eh(LearnerArgs(db_), std::chrono::seconds(300));
  ASSERT_EQ(last.exit_code, 0) << last.err;
  auto runs = Query(db_, "SELECT warning FROM runs");
  ASSERT_EQ(runs.size(), 1u);
  const std::string warning = runs[0]["warning"];
  EXPECT_TRUE(Contains(warning, "truncated")) << warning;
  EXPECT_TRUE(Contains(warning, "checksum mismatch")) << warning;
  EXPECT_TRUE(Contains(warning, "the run started over")) << warning;
  ExpectAsIfNeverInterrupted();
}

TEST_F(LearnerResume, SigtermCheckpointsAtTheNextEpisodeAndTheRerunContinuesFromIt) {
  // What a preempted Slurm job gets (and `kill PID` of `run`): SIGTERM. The worker ends its
  // episode, writes a checkpoint there, leaves the run pending and exits 130; nothing learned
  // is lost, and the rerun continues from that checkpoint to the returns of an uninterrupted run.
  double first_wall = 0;
  {
    e2e::Child cmd(kBinary, LearnerArgs(db_), dir_);
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(120);
    int64_t train = 0;
    while (train < 2 && !cmd.Exited() && std::chrono::steady_clock::now() < deadline) {
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
      if (!fs::exists(db_)) continue;
      auto conn = eh::db::Database::Open(db_, eh::db::OpenMode::kReadOnly, 2000);
      if (!conn) continue;  // not set up yet
      auto n = conn->Query("SELECT COUNT(*) FROM episodes WHERE phase = 'train'");
      if (n && !n->rows.empty()) train = std::get<int64_t>(n->rows[0][0]);
    }
    ASSERT_GE(train, 2) << "no training episodes before the deadline";
    ASSERT_EQ(kill(cmd.pid(), SIGTERM), 0);  // the command only, as `kill PID` would
    const auto r = cmd.Wait(std::chrono::seconds(120));
    EXPECT_EQ(r.exit_code, 130) << r.err;
    EXPECT_FALSE(Contains(r.err, "FAILED")) << r.err;
    first_wall = FirstEpisodeWall();
  }
  auto runs = Query(db_, "SELECT status, error FROM runs");
  ASSERT_EQ(runs.size(), 1u);
  EXPECT_EQ(runs[0]["status"], "pending");
  EXPECT_TRUE(Contains(runs[0]["error"], "stopped by signal 15")) << runs[0]["error"];
  // The checkpoint was taken where the worker stopped: it covers every stored training episode.
  auto cp = Query(db_, "SELECT train_episodes AS t FROM checkpoints");
  ASSERT_EQ(cp.size(), 1u);
  EXPECT_EQ(cp[0]["t"].get<int64_t>(),
            Count(db_, "SELECT COUNT(*) AS n FROM episodes WHERE phase = 'train'"));
  auto last = Eh(LearnerArgs(db_), std::chrono::seconds(300));
  ASSERT_EQ(last.exit_code, 0) << last.err;
  EXPECT_EQ(FirstEpisodeWall(), first_wall);  // resumed, not started over
  ExpectAsIfNeverInterrupted();
}

TEST_F(LearnerResume, ACheckpointThatCannotBeWrittenCostsAWarningNotTheRun) {
  // The second checkpoint's write fails as a full disk makes it fail: the partial file goes,
  // the run goes on (its first checkpoint still protects it) and finishes as if nothing happened.
  auto r = Eh(LearnerArgs(db_), std::chrono::seconds(300),
              {"EVALHARNESS_FAULT=checkpoint-write:2:ENOSPC"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_TRUE(Contains(r.err, "checkpoint at 2000 env steps not written")) << r.err;
  auto runs = Query(db_, "SELECT status, warning FROM runs");
  ASSERT_EQ(runs.size(), 1u);
  EXPECT_EQ(runs[0]["status"], "done");
  const std::string warning = runs[0]["warning"];
  EXPECT_TRUE(Contains(warning, "No space left on device")) << warning;
  for (const auto& e : fs::recursive_directory_iterator(dir_)) {
    EXPECT_FALSE(Contains(e.path().string(), ".partial")) << e.path();
  }
  ExpectAsIfNeverInterrupted();
}

TEST_F(LearnerResume, ALossLogThatCannotBeWrittenCostsAWarningNotTheRun) {
  // The loss log's third append fails as a full disk makes it fail: the run finishes with the
  // returns of an uninterrupted run, and its warning says which file and why, once.
  auto r = Eh(LearnerArgs(db_), std::chrono::seconds(300),
              {"EVALHARNESS_FAULT=loss-log-append:3:ENOSPC"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  auto runs = Query(db_, "SELECT id, status, warning FROM runs");
  ASSERT_EQ(runs.size(), 1u);
  EXPECT_EQ(runs[0]["status"], "done");
  const std::string warning = runs[0]["warning"];
  EXPECT_TRUE(Contains(warning, "the loss log ")) << warning;
  EXPECT_TRUE(Contains(warning, "No space left on device (injected by EVALHARNESS_FAULT)"))
      << warning;
  // The other appends went through: the log has its lines but the one that failed.
  std::ifstream log(db_ + ".losses/run-" + std::to_string(runs[0]["id"].get<int64_t>()) + ".jsonl");
  ASSERT_TRUE(log);
  int lines = 0;
  for (std::string line; std::getline(log, line);) ++lines;
  EXPECT_GE(lines, 2);
  ExpectAsIfNeverInterrupted();
}

// ---------------------------------------------------------------------------------------------
// Concurrency.

TEST_F(Reliability, FourWritersAndReadersShareOneDatabase) {
  // Two plans (different budgets are different runs), each started by two commands at once.
  const int seeds = 3;
  std::vector<std::unique_ptr<e2e::Child>> writers;
  for (const int64_t steps : {2000, 3000, 2000, 3000}) {
    writers.push_back(std::make_unique<e2e::Child>(kBinary, RunArgs(db_, seeds, steps, 1), dir_));
  }
  auto all_exited = [&] {
    for (auto& w : writers) {
      if (!w->Exited()) return false;
    }
    return true;
  };
  int reads = 0;
  const auto deadline = std::chrono::steady_clock::now() + kTimeout;
  while (!all_exited() && std::chrono::steady_clock::now() < deadline) {
    if (!fs::exists(db_)) {
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
      continue;
    }
    auto rep = e2e::RunCommand(kBinary, {"report", "--db", db_, "--format", "json"}, dir_,
                               std::chrono::seconds(30));
    auto q = e2e::RunCommand(kBinary, {"query", "--db", db_, "SELECT COUNT(*) FROM episodes"}, dir_,
                             std::chrono::seconds(30));
    for (const auto* r : {&rep, &q}) {
      EXPECT_FALSE(Contains(r->err, "locked")) << r->err;
      // The schema is created by the first writer; a reader may arrive just before that.
      if (!Contains(r->err, "schema version 0")) {
        EXPECT_EQ(r->exit_code, 0) << r->err;
      }
    }
    ++reads;
  }
  EXPECT_GT(reads, 0);
  for (auto& w : writers) {
    const auto r = w->Wait(kTimeout);
    EXPECT_EQ(r.exit_code, 0) << r.err;
    EXPECT_FALSE(Contains(r.err, "locked")) << r.err;
    EXPECT_FALSE(Contains(r.err, "FAILED")) << r.err;
  }
  EXPECT_EQ(Count(db_, "SELECT COUNT(*) AS n FROM runs"), 2 * seeds);
  EXPECT_EQ(Count(db_, "SELECT COUNT(*) AS n FROM runs WHERE status = 'done' AND attempts = 1"),
            2 * seeds)
      << "a run was played twice";
  EXPECT_EQ(Count(db_, "SELECT COUNT(*) AS n FROM episodes"),
            seeds * (EpisodesPerRun(2000) + EpisodesPerRun(3000)));
  EXPECT_EQ(Count(db_,
                  "SELECT COUNT(*) AS n FROM (SELECT DISTINCT run_id, phase, idx FROM "
                  "episodes)"),
            seeds * (EpisodesPerRun(2000) + EpisodesPerRun(3000)));
}

// ---------------------------------------------------------------------------------------------
// Corrupt and unexpected files.

TEST_F(Reliability, CorruptForeignAndMisplacedDatabasesAreRefusedUntouched) {
  ASSERT_EQ(Eh(RunArgs(db_, 1, 2000, 1)).exit_code, 0);
  const std::string good = FileBytes(db_);
  ASSERT_GT(good.size(), 8192u);

  struct Case {
    std::string name;
    std::string bytes;
    std::string message;
  };
  std::string garbage(16384, '\0');
  std::mt19937 rng(7);
  for (char& c : garbage) c = static_cast<char>(rng());
  std::vector<Case> cases = {
      {"truncated.db", good.substr(0, good.size() / 3), "malformed"},
      {"garbage.db", garbage, "not a database"},
      {"future.db", good, "schema version 999"},
  };
  for (const auto& c : cases) {
    const std::string path = dir_ + "/" + c.name;
    std::ofstream(path, std::ios::binary) << c.bytes;
  }
  // A database written by a newer evalharness: only its schema version differs.
  const std::string future = dir_ + "/future.db";
  auto bump = e2e::RunCommand("/usr/bin/sqlite3", {future, "PRAGMA user_version = 999"}, dir_,
                              std::chrono::seconds(20));
  ASSERT_EQ(bump.exit_code, 0) << bump.err;
  cases[2].bytes = FileBytes(future);

  for (const auto& c : cases) {
    SCOPED_TRACE(c.name);
    const std::string path = dir_ + "/" + c.name;
    for (const auto& args :
         std::vector<std::vector<std::string>>{RunArgs(path, 1, 1000, 1),
                                               {"report", "--db", path},
                                               {"query", "--db", path, "SELECT * FROM runs"}}) {
      auto r = Eh(args);
      EXPECT_EQ(r.exit_code, 4) << args[0] << ": " << r.err;
      EXPECT_TRUE(Contains(r.err, "evalharness: error:")) << r.err;
      EXPECT_TRUE(Contains(r.err, c.message)) << args[0] << ": " << r.err;
      EXPECT_EQ(FileBytes(path), c.bytes) << args[0] << " changed the file";
    }
  }

  // A directory where the database file should be.
  const std::string dir_db = dir_ + "/folder.db";
  fs::create_directories(dir_db);
  for (const auto& args : std::vector<std::vector<std::string>>{
           RunArgs(dir_db, 1, 1000, 1), {"query", "--db", dir_db, "SELECT 1"}}) {
    auto r = Eh(args);
    EXPECT_EQ(r.exit_code, 4) << r.err;
    EXPECT_TRUE(Contains(r.err, "is a directory")) << r.err;
  }
  EXPECT_TRUE(fs::is_empty(dir_db));
  EXPECT_EQ(FileBytes(db_), good);
}

TEST_F(Reliability, ReadOnlyFileSystemRefusesWritersAndServesReaders) {
  std::string why;
  if (!MountTmpfs("ro", 8 << 20, &why)) GTEST_SKIP() << why;
  const std::string db = dir_ + "/ro/x.db";
  ASSERT_EQ(Eh(RunArgs(db, 1, 2000, 1)).exit_code, 0);
  const int64_t episodes = Count(db, "SELECT COUNT(*) AS n FROM episodes");
  ASSERT_EQ(mount(nullptr, (dir_ + "/ro").c_str(), nullptr, MS_REMOUNT | MS_RDONLY, nullptr), 0)
      << std::strerror(errno);

  auto run = Eh(RunArgs(db, 2, 2000, 1));
  EXPECT_EQ(run.exit_code, 4) << run.err;
  EXPECT_TRUE(Contains(run.err, "read-only file system")) << run.err;
  EXPECT_EQ(Count(db, "SELECT COUNT(*) AS n FROM episodes"), episodes);
  auto rep = Eh({"report", "--db", db, "--format", "csv"});
  EXPECT_EQ(rep.exit_code, 0) << rep.err;
  EXPECT_TRUE(Contains(rep.out, "C8,random")) << rep.out;
  // A report written into the read-only folder: a write failure (exit 7), not bad input.
  auto out = Eh({"report", "--db", db, "--out", dir_ + "/ro/report.md"});
  EXPECT_EQ(out.exit_code, 7) << out.err;
  EXPECT_TRUE(Contains(out.err, "cannot write")) << out.err;
  EXPECT_TRUE(Contains(out.err, "Read-only file system")) << out.err;
  auto fresh = Eh(RunArgs(dir_ + "/ro/new.db", 1, 1000, 1));
  EXPECT_EQ(fresh.exit_code, 4) << fresh.err;
  EXPECT_FALSE(fs::exists(dir_ + "/ro/new.db"));
}

TEST_F(Reliability, AFullDiskIsAClearErrorAndKeepsWhatWasStored) {
  std::string why;
  if (!MountTmpfs("small", 2 << 20, &why)) GTEST_SKIP() << why;
  const std::string db = dir_ + "/small/x.db";
  ASSERT_EQ(Eh(RunArgs(db, 1, 2000, 1)).exit_code, 0);
  const auto before = Returns(db);
  // Fill what is left of the file system.
  const std::string filler = dir_ + "/small/filler";
  {
    std::ofstream f(filler, std::ios::binary);
    const std::string block(4096, 'x');
    while (f.write(block.data(), block.size())) {
    }
  }
  auto full = Eh(RunArgs(db, 3, 2000, 1));
  EXPECT_NE(full.exit_code, 0);
  EXPECT_TRUE(Contains(full.err, "evalharness: error:") || Contains(full.err, "FAILED"))
      << full.err;
  EXPECT_TRUE(Contains(full.err, "full") || Contains(full.err, "no space")) << full.err;
  fs::remove(filler);
  auto check = Query(db, "PRAGMA integrity_check");
  ASSERT_EQ(check.size(), 1u);
  EXPECT_EQ(check[0].begin().value(), "ok");
  auto after = Returns(db);
  for (const auto& [key, ret] : before) {
    ASSERT_TRUE(after.count(key)) << "an episode stored before the disk filled is gone";
    EXPECT_EQ(after[key], ret);
  }
  // With space again, the same command finishes the job.
  auto again = Eh(RunArgs(db, 3, 2000, 1));
  EXPECT_EQ(again.exit_code, 0) << again.err;
  ExpectExactlyOnce(db, 3, EpisodesPerRun(2000));
}

TEST_F(Reliability, AJournalOrDatabaseWriteThatFailsLeavesTheRunResumable) {
  // ENOSPC at the journal's 4th append, then EIO at the database's first store: each stops the
  // run with the I/O exit code, its row back to pending saying why; the same command then
  // finishes it with every episode stored once and the returns of an uninterrupted run.
  const std::string ref = dir_ + "/ref.db";
  ASSERT_EQ(Eh(RunArgs(ref, 1, 4000, 1)).exit_code, 0);
  for (const std::string fault : {"journal-append:4:ENOSPC", "db-store:1:EIO"}) {
    auto r = Eh(RunArgs(db_, 1, 4000, 1), kTimeout, {"EVALHARNESS_FAULT=" + fault});
    EXPECT_NE(r.exit_code, 0) << fault;
    EXPECT_TRUE(Contains(r.err, "injected by EVALHARNESS_FAULT")) << r.err;
    auto runs = Query(db_, "SELECT status, error FROM runs");
    ASSERT_EQ(runs.size(), 1u);
    EXPECT_EQ(runs[0]["status"], "pending") << fault;
    EXPECT_TRUE(Contains(runs[0]["error"], "interrupted: ")) << runs[0]["error"];
    // `status` says why the run waits, not "running".
    auto status = Eh({"status", "--db", db_});
    EXPECT_TRUE(Contains(status.out, "pending 1")) << status.out;
    EXPECT_TRUE(Contains(status.out, "interrupted: ")) << status.out;
    // With the training steps its stored episodes reached, of its budget.
    auto as_json = Eh({"status", "--db", db_, "--format", "json"});
    ASSERT_EQ(as_json.exit_code, 0) << as_json.err;
    const auto progress = json::parse(as_json.out)["runs"][0]["progress"];
    const auto stored = Query(db_,
                              "SELECT COALESCE(MAX(env_steps), 0) AS s FROM episodes "
                              "WHERE phase = 'train'")[0]["s"];
    if (stored.get<int64_t>() == 0) {
      EXPECT_TRUE(progress.is_null()) << progress.dump();
    } else {
      EXPECT_EQ(progress["env_steps"], stored) << progress.dump();
      EXPECT_EQ(progress["budget_steps"], 4000) << progress.dump();
      EXPECT_TRUE(
          Contains(status.out, std::to_string(stored.get<int64_t>()) + "/4000 steps stored"))
          << status.out;
    }
  }
  auto last = Eh(RunArgs(db_, 1, 4000, 1));
  ASSERT_EQ(last.exit_code, 0) << last.err;
  ExpectExactlyOnce(db_, 1, EpisodesPerRun(4000));
  EXPECT_EQ(Returns(db_), Returns(ref));
}

// ---------------------------------------------------------------------------------------------
// `query` cannot write by any route, and absurd budgets are refused before anything is written.

TEST_F(Reliability, QueryCannotWriteByAnyRoute) {
  ASSERT_EQ(Eh(RunArgs(db_, 1, 1000, 1)).exit_code, 0);
  const std::string before = FileBytes(db_);
  const std::string evil = dir_ + "/evil.db";
  // Database errors exit 4; a second statement is refused as bad input (2) before any runs.
  const std::vector<std::pair<std::string, int>> attempts = {
      {"INSERT INTO runs (id) VALUES (99)", 4},
      {"DROP TABLE episodes", 4},
      {"DELETE FROM episodes", 4},
      {"CREATE TABLE t (x)", 4},
      {"PRAGMA user_version = 7", 4},
      {"PRAGMA journal_mode = DELETE", 4},
      {"PRAGMA writable_schema = ON", 4},
      {"UPDATE sqlite_master SET sql = '' WHERE name = 'runs'", 4},
      {"ATTACH DATABASE '" + evil + "' AS e", 4},
      {"VACUUM INTO '" + evil + "'", 4},
      {"SELECT 1; DELETE FROM runs", 2},
  };
  for (const auto& [sql, code] : attempts) {
    SCOPED_TRACE(sql);
    auto r = Eh({"query", "--db", db_, sql});
    EXPECT_EQ(r.exit_code, code) << r.out << r.err;
    EXPECT_TRUE(Contains(r.err, "evalharness: error:")) << r.err;
  }
  // Reading pragmas still work.
  EXPECT_EQ(Query(db_, "PRAGMA integrity_check").size(), 1u);
  EXPECT_FALSE(Query(db_, "PRAGMA table_info(runs)").empty());
  EXPECT_FALSE(fs::exists(evil));
  EXPECT_EQ(FileBytes(db_), before);
  // 1000 steps: one train episode and the final evaluation.
  EXPECT_EQ(Count(db_, "SELECT COUNT(*) AS n FROM episodes"), 2);
}

TEST_F(Reliability, AbsurdBudgetsAreRefusedBeforeAnythingIsWritten) {
  const std::vector<std::pair<std::vector<std::string>, std::string>> cases = {
      {{"--steps", "-5"}, "--steps"},
      {{"--steps", "0"}, "--steps"},
      {{"--steps", "99999999999999999999"}, "--steps"},
      {{"--steps", "1e3"}, "--steps"},
      {{"--seeds", "0"}, "--seeds"},
      {{"--seeds", "5000"}, "--seeds"},
      {{"--eval-episodes", "0"}, "--eval-episodes"},
      {{"--eval-every", "-1"}, "--eval-every"},
      {{"--workers", "0"}, "--workers"},
  };
  for (const auto& [flags, name] : cases) {
    std::vector<std::string> args = {"run", "--category", "C8", "--db", db_};
    args.insert(args.end(), flags.begin(), flags.end());
    auto r = Eh(args);
    EXPECT_EQ(r.exit_code, 2) << flags[0] << " " << flags[1] << ": " << r.err;
    EXPECT_TRUE(Contains(r.err, name)) << r.err;
  }
  EXPECT_FALSE(fs::exists(db_));
}

}  // namespace
