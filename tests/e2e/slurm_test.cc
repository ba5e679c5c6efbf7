// The Slurm backend against a real one-node Slurm cluster (tests/e2e/slurm/minicluster.sh:
// munged, slurmctld and slurmd in a temporary directory): a C8 plan submitted as a job array,
// followed to its end, merged, and reported exactly as the same plan run locally. Skipped, with
// the reason, where Slurm or munge is not installed or the daemons do not come up.
#include <gtest/gtest.h>
#include <stdlib.h>
#include <sys/wait.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <nlohmann/json.hpp>
#include <string>
#include <thread>
#include <vector>

#include "cli_fixture.h"
#include "results_db/database.h"

namespace {

using nlohmann::json;
namespace fs = std::filesystem;

constexpr const char* kMiniCluster = EVALHARNESS_SOURCE_DIR "/tests/e2e/slurm/minicluster.sh";

bool Contains(const std::string& haystack, const std::string& needle) {
  return haystack.find(needle) != std::string::npos;
}

/// The daemons of one minicluster directory, stopped on destruction whatever the test did.
class MiniCluster {
 public:
  explicit MiniCluster(std::string dir) : dir_(std::move(dir)) {
    auto r =
        e2e::RunCommand("/bin/bash", {kMiniCluster, "start", dir_}, dir_, std::chrono::seconds(60));
    started_ = true;
    output_ = r.out + r.err;
    const std::string prefix = "export SLURM_CONF=";
    const auto at = r.out.find(prefix);
    if (r.exit_code == 0 && at != std::string::npos) {
      std::string conf = r.out.substr(at + prefix.size());
      conf = conf.substr(0, conf.find('\n'));
      setenv("SLURM_CONF", conf.c_str(), 1);
      up_ = true;
    }
    exit_code_ = r.exit_code;
  }
  ~MiniCluster() {
    if (started_) {
      e2e::RunCommand("/bin/bash", {kMiniCluster, "stop", dir_}, dir_, std::chrono::seconds(30));
      // The test process is a subreaper (cli_runner.h), so the stopped daemons and their step
      // helpers are its children now: reap them rather than leave zombies for later tests.
      for (int i = 0; i < 50; ++i) {
        while (waitpid(-1, nullptr, WNOHANG) > 0) {
        }
        std::this_thread::sleep_for(std::chrono::milliseconds(20));
      }
    }
    unsetenv("SLURM_CONF");
  }
  MiniCluster(const MiniCluster&) = delete;
  MiniCluster& operator=(const MiniCluster&) = delete;

  /// Why a test must skip ("" when the cluster is up): Slurm or munge missing, or the daemons
  /// not coming up, with the start script's output.
  std::string SkipReason() const {
    if (exit_code_ == 3) return "Slurm or munge not installed: " + output_;
    if (!up_) {
      return "the one-node Slurm cluster did not come up (exit " + std::to_string(exit_code_) +
             "):\n" + output_;
    }
    return "";
  }

 private:
  std::string dir_;
  bool started_ = false;
  bool up_ = false;
  int exit_code_ = -1;
  std::string output_;
};

/// A report's JSON with what differs between two stores of the same results removed: nothing
/// in it should depend on time, so only the database's path is dropped where present.
json Comparable(json j) {
  if (j.is_object()) {
    for (const char* k : {"database", "db", "generated_at", "created_at"}) j.erase(k);
    for (const auto& [k, v] : j.items()) v = Comparable(v);
  } else if (j.is_array()) {
    for (auto& v : j) v = Comparable(v);
  }
  return j;
}

class SlurmTest : public e2e::CliFixture {
 protected:
  // In /tmp whatever $TMPDIR says: the cluster's daemons run the job script from there.
  SlurmTest() : CliFixture("evalharness-slurm-e2e", std::chrono::seconds(60), false) {}

  void SetUp() override {
    CliFixture::SetUp();
    // Paths a shell would act on: the job script must pass them through untouched.
    work_ = dir_ + "/my results 'quoted' $(touch PWNED) `id`";
    fs::create_directories(work_);
  }

  /// Commands run in the directory with the shell-hostile name.
  std::string WorkDir() const override { return work_; }

  // The plan every run here uses: random agent, cartpole, 2 seeds, one 1000-step episode each.
  static std::vector<std::string> RunArgs(const std::string& db) {
    return {"run",
            "--category",
            "C8",
            "--agents",
            "random",
            "--tasks",
            "dmc/cartpole-swingup",
            "--seeds",
            "2",
            "--steps",
            "1000",
            "--eval-every",
            "0",
            "--eval-episodes",
            "1",
            "--render",
            "fast",
            "--threads",
            "1",
            "--db",
            db,
            "--no-report"};
  }

  json Report(const std::string& db) {
    auto r = Eh({"report", "--db", db, "--format", "json", "--reps", "1000"});
    EXPECT_EQ(r.exit_code, 0) << r.err;
    auto j = json::parse(r.out, nullptr, false);
    EXPECT_FALSE(j.is_discarded()) << r.out;
    return Comparable(j);
  }

  /// Episodes stored in `db`, read directly (a `query` start costs a second or more); 0 while
  /// the database is still being created.
  static int64_t StoredEpisodes(const std::string& db) {
    auto conn = eh::db::Database::Open(db, eh::db::OpenMode::kReadOnly, 2000);
    if (!conn) return 0;
    auto runs = conn->ListRuns();
    if (!runs) return 0;
    int64_t n = 0;
    for (const auto& run : *runs) {
      auto episodes = conn->Episodes(run.id);
      if (episodes) n += static_cast<int64_t>(episodes->size());
    }
    return n;
  }

  /// The count a `query` command prints for `sql` (the CLI's own read path, as a user would).
  int64_t CliCount(const std::string& db, const std::string& sql) {
    auto r = Eh({"query", "--db", db, "--format", "json", sql});
    EXPECT_EQ(r.exit_code, 0) << r.err;
    auto j = json::parse(r.out, nullptr, false);
    if (!j.is_array() || j.size() != 1) return -1;
    return j[0]["n"].get<int64_t>();
  }

  /// Submits the one-run plan `args` (with --backend slurm) and cancels its task, as a
  /// preemption would, once `ready(shard)` holds; returns when Slurm and the shard agree that
  /// nothing is running any more.
  void CancelMidRun(const std::vector<std::string>& args, const std::string& db,
                    const std::function<bool(const std::string&)>& ready) {
    // Each phase's time goes to stderr, so a run past ctest's timeout shows where it spent it.
    const auto t0 = std::chrono::steady_clock::now();
    auto phase = [&t0](const char* what) {
      const std::chrono::duration<double> s = std::chrono::steady_clock::now() - t0;
      std::fprintf(stderr, "[cancel test %6.1f s] %s\n", s.count(), what);
    };
    auto first = Eh(args);
    ASSERT_EQ(first.exit_code, 0) << first.err;
    const std::string job = first.out.substr(0, first.out.find('\n'));
    phase("submitted");
    std::string shard;
    bool is_ready = false;
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(90);
    while (std::chrono::steady_clock::now() < deadline && !is_ready) {
      std::this_thread::sleep_for(std::chrono::milliseconds(200));
      if (!fs::exists(db + ".shards")) continue;
      for (const auto& e : fs::directory_iterator(db + ".shards")) {
        if (e.path().extension() == ".db") shard = e.path().string();
      }
      if (!shard.empty()) is_ready = ready(shard);
    }
    ASSERT_TRUE(is_ready) << "the task did not get far enough in time (shard \"" << shard << "\")";
    phase("the shard is ready to be cancelled");
    auto cancel = e2e::RunCommand("/usr/bin/scancel", {job}, work_, std::chrono::seconds(30));
    ASSERT_EQ(cancel.exit_code, 0) << cancel.err;
    // Waits below are bounded in wall-clock time, not in tries: each try is a CLI start, which
    // costs a second or more (libtorch's start-up), and several under load.
    json st;
    for (const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(90);
         std::chrono::steady_clock::now() < until;) {
      auto s = Eh({"status", "--db", db, "--slurm", job, "--format", "json"});
      st = json::parse(s.out, nullptr, false);
      if (st.is_object() && st["failed"] == 1) break;
      std::this_thread::sleep_for(std::chrono::milliseconds(200));
    }
    phase("status says failed");
    ASSERT_TRUE(st.is_object());
    ASSERT_EQ(st["failed"], 1) << st.dump(2);
    EXPECT_TRUE(Contains(st["runs"][0]["detail"].get<std::string>(), "CANCELLED")) << st.dump(2);
    // Slurm may list the task as cancelled a moment before its process is gone: wait for that,
    // as a resubmission leaves alone a run whose writer is alive.
    for (const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(90);
         std::chrono::steady_clock::now() < until;) {
      auto s = Eh({"status", "--db", db, "--format", "json"});
      const auto j = json::parse(s.out, nullptr, false);
      if (j.is_object() && j["running"] == 0) break;
      std::this_thread::sleep_for(std::chrono::milliseconds(200));
    }
    phase("no run is running");
  }

  /// Resubmits `args` with --wait until its one task is done, then merges the shards into `db`.
  void ResubmitAndMerge(std::vector<std::string> args, const std::string& db) {
    args.push_back("--wait");
    auto again = Eh(args, std::chrono::seconds(120));
    ASSERT_EQ(again.exit_code, 0) << again.err;
    EXPECT_TRUE(Contains(again.err, "1/1 done")) << again.err;
    auto merge = Eh({"merge", db + ".shards", "--into", db});
    ASSERT_EQ(merge.exit_code, 0) << merge.err;
    EXPECT_TRUE(Contains(merge.err, "1 run(s) added")) << merge.err;
  }

  std::string work_;  ///< where commands run: a folder in dir_ with a shell-hostile name
};

TEST_F(SlurmTest, JobArrayMergesToTheLocalReportAndResumesOnlyWhatIsMissing) {
  MiniCluster cluster(dir_);
  if (const std::string why = cluster.SkipReason(); !why.empty()) GTEST_SKIP() << why;
  const std::string local = work_ + "/local.db";
  const std::string merged = work_ + "/merged.db";
  const std::string shards = merged + ".shards";

  auto run_local = Eh(RunArgs(local));
  ASSERT_EQ(run_local.exit_code, 0) << run_local.err;

  auto args = RunArgs(merged);
  args.insert(args.end(), {"--backend", "slurm", "--wait", "--array-max", "2", "--slurm-args",
                           "--time=10 --comment='evalharness e2e $(not expanded)'"});
  auto submitted = Eh(args, std::chrono::seconds(120));
  ASSERT_EQ(submitted.exit_code, 0) << submitted.out << submitted.err;
  const std::string job = submitted.out.substr(0, submitted.out.find('\n'));
  ASSERT_FALSE(job.empty());
  ASSERT_EQ(job.find_first_not_of("0123456789"), std::string::npos) << submitted.out;
  EXPECT_TRUE(Contains(submitted.err, "2/2 done")) << submitted.err;
  EXPECT_FALSE(fs::exists(dir_ + "/PWNED"));
  EXPECT_FALSE(fs::exists(work_ + "/PWNED"));
  EXPECT_TRUE(fs::exists(shards + "/job-" + job + ".json"));
  EXPECT_TRUE(fs::exists(shards + "/logs/task-" + job + "_0.out"));

  auto status = Eh({"status", "--db", merged, "--slurm", job, "--format", "json"});
  ASSERT_EQ(status.exit_code, 0) << status.err;
  const auto st = json::parse(status.out, nullptr, false);
  ASSERT_TRUE(st.is_object()) << status.out;
  EXPECT_EQ(st["done"], 2);
  EXPECT_EQ(st["failed"], 0);

  // The shards alone already report like the local run; merged, twice, too.
  EXPECT_EQ(Report(shards), Report(local));
  auto merge = Eh({"merge", shards, "--into", merged});
  ASSERT_EQ(merge.exit_code, 0) << merge.err;
  EXPECT_TRUE(Contains(merge.err, "2 run(s) added")) << merge.err;
  auto again = Eh({"merge", shards, "--into", merged});
  ASSERT_EQ(again.exit_code, 0) << again.err;
  EXPECT_TRUE(Contains(again.err, "0 run(s) added, 0 replaced an unfinished copy, 2 already"))
      << again.err;
  EXPECT_EQ(Report(merged), Report(local));
  const int64_t episodes = CliCount(local, "SELECT COUNT(*) AS n FROM episodes");
  EXPECT_EQ(CliCount(merged, "SELECT COUNT(*) AS n FROM episodes"), episodes);

  // Resubmitting the same plan finds everything done and submits nothing.
  auto same = RunArgs(merged);
  same.insert(same.end(), {"--backend", "slurm"});
  auto nothing = Eh(same);
  ASSERT_EQ(nothing.exit_code, 0) << nothing.err;
  EXPECT_TRUE(nothing.out.empty()) << nothing.out;
  EXPECT_TRUE(Contains(nothing.err, "nothing to submit")) << nothing.err;

  // A task killed mid-write leaves a truncated shard, and the run is not in the merged database
  // of a second user: resubmitting moves the broken shard aside and submits that run alone.
  const std::string other = work_ + "/other.db";
  fs::create_directories(other + ".shards");
  std::vector<fs::path> files;
  for (const auto& e : fs::directory_iterator(shards)) {
    if (e.path().extension() == ".db") files.push_back(e.path());
  }
  ASSERT_EQ(files.size(), 2u);
  std::sort(files.begin(), files.end());
  fs::copy_file(files[0], other + ".shards/" + files[0].filename().string());
  fs::copy_file(files[1], other + ".shards/" + files[1].filename().string());
  const std::string broken = other + ".shards/" + files[1].filename().string();
  fs::resize_file(broken, 2000);
  auto resume = RunArgs(other);
  resume.insert(resume.end(), {"--backend", "slurm", "--wait"});
  auto resumed = Eh(resume, std::chrono::seconds(120));
  ASSERT_EQ(resumed.exit_code, 0) << resumed.err;
  EXPECT_TRUE(Contains(resumed.err, "moved aside")) << resumed.err;
  EXPECT_TRUE(Contains(resumed.err, "1 task(s) (1 run(s) already done")) << resumed.err;
  EXPECT_TRUE(Contains(resumed.err, "1/1 done")) << resumed.err;
  auto merged_other = Eh({"merge", other + ".shards", "--into", other});
  ASSERT_EQ(merged_other.exit_code, 0) << merged_other.err;
  EXPECT_EQ(CliCount(other, "SELECT COUNT(*) AS n FROM episodes"), episodes);
  EXPECT_EQ(Report(other), Report(local));
}

TEST_F(SlurmTest, CancelledTaskIsResubmittedAndContinuesWithoutDuplicates) {
  MiniCluster cluster(dir_);
  if (const std::string why = cluster.SkipReason(); !why.empty()) GTEST_SKIP() << why;
  const std::string db = work_ + "/c.db";
  auto args = RunArgs(db);
  // One seed of 20 train episodes, so the task is still playing when it is cancelled.
  args[std::find(args.begin(), args.end(), "--seeds") - args.begin() + 1] = "1";
  args[std::find(args.begin(), args.end(), "--steps") - args.begin() + 1] = "20000";
  args.insert(args.end(), {"--backend", "slurm"});
  CancelMidRun(args, db, [](const std::string& shard) { return StoredEpisodes(shard) >= 3; });
  if (HasFatalFailure()) return;
  // The half-done run is not merged; the resubmission runs it again in the same shard.
  auto early = Eh({"merge", db + ".shards", "--into", db});
  ASSERT_EQ(early.exit_code, 0) << early.err;
  // scancel's SIGTERM stops the task at an episode boundary (the run pending, "interrupted");
  // a task killed harder leaves it marked running, or dies inside a commit (hot journal).
  EXPECT_TRUE(Contains(early.err, "interrupted: stopped by signal") ||
              Contains(early.err, "its task was killed"))
      << early.err;
  EXPECT_TRUE(Contains(early.err, "0 run(s) added")) << early.err;
  ResubmitAndMerge(args, db);
  // 20 train episodes and one eval episode, each once; the run was claimed twice.
  EXPECT_EQ(CliCount(db, "SELECT COUNT(*) AS n FROM episodes WHERE phase = 'train'"), 20);
  EXPECT_EQ(CliCount(db, "SELECT COUNT(*) AS n FROM episodes WHERE phase = 'eval'"), 1);
  EXPECT_EQ(CliCount(db, "SELECT attempts AS n FROM runs"), 2);
  EXPECT_EQ(CliCount(db, "SELECT COUNT(*) AS n FROM runs WHERE status = 'done'"), 1);
}

TEST_F(SlurmTest, CancelledLearnerTaskContinuesFromItsCheckpoint) {
  auto agents = Eh({"list", "agents", "--format", "json"});
  if (!Contains(agents.out, "\"sac\"")) GTEST_SKIP() << "built without libtorch";
  MiniCluster cluster(dir_);
  if (const std::string why = cluster.SkipReason(); !why.empty()) GTEST_SKIP() << why;
  const std::string db = work_ + "/l.db";
  // A small sac run on cartpole's state: six 1 000-step training episodes, a checkpoint after
  // each (the shard's folder holds them), one evaluation at the end.
  const std::vector<std::string> args = {
      "run",
      "--category",
      "C8",
      "--agents",
      "sac",
      "--tasks",
      "dmc/cartpole-swingup",
      "--observation",
      "state",
      "--seeds",
      "1",
      "--steps",
      "6000",
      "--eval-every",
      "0",
      "--eval-episodes",
      "1",
      "--checkpoint-every",
      "1000",
      "--threads",
      "1",
      "--agent-config",
      R"({"batch_size": 8, "init_steps": 100, "hidden": 32, "latent": 16, "state_hidden": 32})",
      "--db",
      db,
      "--backend",
      "slurm"};
  double first_wall = -1;
  CancelMidRun(args, db, [&first_wall](const std::string& shard) {
    auto conn = eh::db::Database::Open(shard, eh::db::OpenMode::kReadOnly, 2000);
    if (!conn) return false;
    auto runs = conn->ListRuns();
    if (!runs || runs->empty()) return false;
    auto cp = conn->LatestCheckpoint(runs->front().id);
    if (!cp || !*cp || (**cp).train_episodes < 2) return false;
    auto episodes = conn->Episodes(runs->front().id);
    if (!episodes || episodes->empty()) return false;
    first_wall = episodes->front().wall_s;
    return true;
  });
  if (HasFatalFailure()) return;
  ResubmitAndMerge(args, db);
  EXPECT_EQ(CliCount(db, "SELECT COUNT(*) AS n FROM episodes WHERE phase = 'train'"), 6);
  EXPECT_EQ(CliCount(db, "SELECT COUNT(*) AS n FROM episodes WHERE phase = 'eval'"), 1);
  EXPECT_EQ(CliCount(db, "SELECT attempts AS n FROM runs"), 2);
  // The resubmitted task restored the checkpoint: the first episode was not played again.
  auto rows = e2e::ReadRows(db,
                            "SELECT e.wall_s AS w, r.warning AS warning FROM episodes e "
                            "JOIN runs r ON r.id = e.run_id WHERE e.phase = 'train' AND "
                            "e.idx = 0");
  ASSERT_EQ(rows.size(), 1u);
  EXPECT_EQ(rows[0]["w"].get<double>(), first_wall);
  EXPECT_EQ(rows[0]["warning"], "");
}

TEST_F(SlurmTest, MissingSbatchAndBadSlurmInputAreClearErrors) {
  // With no Slurm on $PATH the submission fails with exit 6 and says what is missing.
  const char* old_path = std::getenv("PATH");
  const std::string saved = old_path ? old_path : "";
  setenv("PATH", "/nonexistent", 1);
  auto args = RunArgs(work_ + "/x.db");
  args.insert(args.end(), {"--backend", "slurm"});
  auto r = Eh(args);
  setenv("PATH", saved.c_str(), 1);
  EXPECT_EQ(r.exit_code, 6) << r.err;
  EXPECT_TRUE(Contains(r.err, "sbatch")) << r.err;
  // Slurm-only options without the Slurm backend are a usage error.
  auto local = RunArgs(work_ + "/x.db");
  local.insert(local.end(), {"--wait"});
  EXPECT_EQ(Eh(local).exit_code, 2);
  // status --slurm names a job id, which becomes part of a file name: digits only.
  auto bad_id = Eh({"status", "--db", work_ + "/x.db", "--slurm", "../../etc/x"});
  EXPECT_EQ(bad_id.exit_code, 2);
  EXPECT_TRUE(Contains(bad_id.err, "digits only")) << bad_id.err;
  // A malformed --slurm-args is refused before anything is submitted.
  auto quote = RunArgs(work_ + "/x.db");
  quote.insert(quote.end(), {"--backend", "slurm", "--slurm-args", "--comment='unclosed"});
  auto unclosed = Eh(quote);
  EXPECT_EQ(unclosed.exit_code, 2);
  EXPECT_TRUE(Contains(unclosed.err, "unclosed single quote")) << unclosed.err;
}

}  // namespace
