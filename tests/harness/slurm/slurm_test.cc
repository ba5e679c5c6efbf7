// The Slurm backend's pieces without a cluster: job scripts run for real under /bin/sh with
// hostile names, sbatch argument vectors, array index lists, captured squeue output, and how
// planned runs are classified from stored rows and Slurm's view.
#include "harness/slurm/slurm.h"

#include <gtest/gtest.h>
#include <sys/stat.h>

#include <filesystem>
#include <fstream>
#include <map>
#include <string>
#include <vector>

#include "harness/run/plan.h"
#include "harness/run/runner.h"
#include "harness/slurm/slurm_backend.h"
#include "results_db/merge.h"
#include "suites/builtin_tasks.h"
#include "tests/support/temp_folder.h"

namespace eh::harness::slurm {
namespace {

namespace fs = std::filesystem;

// A name with everything a shell would act on: spaces, both quotes, command substitution,
// backquotes, a variable, a glob, a semicolon and a newline.
const std::string kHostile = "we ird'\"$(touch PWNED)`touch PWNED2`$HOME*;x\nline two";

class SlurmScriptTest : public ::testing::Test {
 protected:
  void SetUp() override { fs::create_directories(dir_); }

  // A stand-in for evalharness that writes each argument it gets followed by a NUL.
  std::string ArgPrinter() {
    std::string path = dir_ + "/print args";
    std::ofstream(path) << "#!/bin/sh\nfor a in \"$@\"; do printf '%s\\0' \"$a\"; done\n";
    fs::permissions(path, fs::perms::owner_all);
    return path;
  }

  const eh::testing::TempFolder folder_{"evalharness-slurm-test-"};
  const std::string root_ = folder_.path().string();
  const std::string dir_ = root_ + "/" + kHostile;
};

std::vector<std::string> SplitNul(const std::string& s) {
  std::vector<std::string> out;
  std::string cur;
  for (const char c : s) {
    if (c == '\0') {
      out.push_back(cur);
      cur.clear();
    } else {
      cur += c;
    }
  }
  return out;
}

TEST_F(SlurmScriptTest, EveryUserStringReachesTheProgramAsOneUnexpandedArgument) {
  JobScriptSpec spec{ArgPrinter(), dir_ + "/plan " + kHostile + ".json", dir_ + "/shards", {}};
  spec.execute.checkpoint_every = 2500;
  spec.execute.keep_checkpoints = true;
  const std::string script_path = dir_ + "/job.sh";
  std::ofstream(script_path) << JobScript(spec);
  auto r = RunProgram({"env", "SLURM_ARRAY_TASK_ID=7", "/bin/sh", script_path}, 30);
  ASSERT_TRUE(r) << r.error().message;
  ASSERT_EQ(r->exit_code, 0) << r->err;
  const std::vector<std::string> expected = {
      "run-cell",           "--plan",       spec.plan_path,      "--index", "7",
      "--shard-dir",        spec.shard_dir, "--stale-after",     "0",       "--quiet",
      "--checkpoint-every", "2500",         "--keep-checkpoints"};
  EXPECT_EQ(SplitNul(r->out), expected);
  // Nothing in the names ran: no file was touched anywhere near the script.
  for (const auto& e : fs::recursive_directory_iterator(root_)) {
    const std::string name = e.path().filename().string();
    EXPECT_TRUE(name != "PWNED" && name != "PWNED2") << e.path();
  }
  EXPECT_FALSE(fs::exists("PWNED"));  // the script ran in this process's directory
  EXPECT_FALSE(fs::exists("PWNED2"));
  // User strings never appear outside quotes: not in the comments, not in #SBATCH lines.
  const std::string text = JobScript(spec);
  EXPECT_EQ(text.find("#SBATCH"), std::string::npos);
  EXPECT_EQ(text.find("\n#", text.find("exec ")), std::string::npos);
}

TEST_F(SlurmScriptTest, ScriptRefusesToRunOutsideAnArray) {
  const std::string script_path = dir_ + "/job.sh";
  std::ofstream(script_path) << JobScript({ArgPrinter(), "/p.json", "/s", {}});
  auto r = RunProgram({"env", "-u", "SLURM_ARRAY_TASK_ID", "/bin/sh", script_path}, 30);
  ASSERT_TRUE(r) << r.error().message;
  EXPECT_EQ(r->exit_code, 2);
  EXPECT_NE(r->err.find("SLURM_ARRAY_TASK_ID"), std::string::npos) << r->err;
  EXPECT_TRUE(r->out.empty());
}

TEST(Slurm, ShellQuoteSurvivesSingleQuotes) {
  EXPECT_EQ(ShellQuote("plain"), "'plain'");
  EXPECT_EQ(ShellQuote("it's"), "'it'\\''s'");
  EXPECT_EQ(ShellQuote(""), "''");
}

TEST(Slurm, SlurmArgsSplitLikeAShellWithoutExpansion) {
  auto w = SplitArgs(
      "  --partition=gpu --gres=gpu:1\t--comment='two words' \"--x=$(y) \\\"q\\\"\" a\\ b $HOME ");
  ASSERT_TRUE(w) << w.error().message;
  EXPECT_EQ(*w, (std::vector<std::string>{"--partition=gpu", "--gres=gpu:1", "--comment=two words",
                                          "--x=$(y) \"q\"", "a b", "$HOME"}));
  EXPECT_TRUE(SplitArgs("")->empty());
  EXPECT_EQ(*SplitArgs("''"), (std::vector<std::string>{""}));
  auto open = SplitArgs("--comment='unclosed");
  ASSERT_FALSE(open);
  EXPECT_EQ(open.error().code, ErrorCode::kInvalidArgument);
  EXPECT_NE(open.error().message.find("single"), std::string::npos);
  EXPECT_FALSE(SplitArgs("--x=\"a"));
  EXPECT_FALSE(SplitArgs("trailing\\"));
}

TEST(Slurm, ArraySpecsCompressAndParseBack) {
  EXPECT_EQ(ArraySpec({9, 3, 5, 7, 8, 0, 1, 2, 3}, 0), "0-3,5,7-9");
  EXPECT_EQ(ArraySpec({4}, 2), "4%2");
  EXPECT_EQ(ArraySpec({}, 0), "");
  EXPECT_EQ(*ParseArraySpec("0-3,5,7-9%4"), (std::vector<int64_t>{0, 1, 2, 3, 5, 7, 8, 9}));
  EXPECT_EQ(*ParseArraySpec("[5-9%2]"), (std::vector<int64_t>{5, 6, 7, 8, 9}));
  EXPECT_EQ(*ParseArraySpec("1-7:3"), (std::vector<int64_t>{1, 4, 7}));
  EXPECT_EQ(*ParseArraySpec("12"), (std::vector<int64_t>{12}));
  for (const char* bad : {"", "a", "3-1", "-2", "1,,2", "1-x", "1:0"}) {
    EXPECT_FALSE(ParseArraySpec(bad)) << bad;
  }
}

TEST(Slurm, SbatchArgvPutsTheUsersArgumentsAfterOursAndTheScriptLast) {
  SubmitRequest r;
  r.script_path = "/s/job one.sh";
  r.array = "0-3%2";
  r.job_name = "evalharness-C8";
  r.output_pattern = LogPattern("/s/100%/logs");
  r.cpus_per_task = 4;
  r.user_args = {"--partition=gpu", "--cpus-per-task=8"};
  EXPECT_EQ(SbatchArgv(r),
            (std::vector<std::string>{
                "sbatch", "--parsable", "--array=0-3%2", "--job-name=evalharness-C8",
                "--output=/s/100%%/logs/task-%A_%a.out", "--cpus-per-task=4", "--signal=TERM@120",
                "--partition=gpu", "--cpus-per-task=8", "/s/job one.sh"}));
  EXPECT_EQ(TaskLogPath("/s/100%/logs", "77", 3), "/s/100%/logs/task-77_3.out");
}

TEST(Slurm, SbatchOutputGivesTheJobId) {
  EXPECT_EQ(*ParseSbatchOutput("1234\n"), "1234");
  EXPECT_EQ(*ParseSbatchOutput("1234;cluster\n"), "1234");
  EXPECT_EQ(*ParseSbatchOutput("sbatch: warning: something\n99\n"), "99");
  auto bad = ParseSbatchOutput("Submitted batch job\n");
  ASSERT_FALSE(bad);
  EXPECT_EQ(bad.error().code, ErrorCode::kScheduler);
}

TEST(Slurm, SqueueOutputOfAnArray) {
  // Captured from `squeue --noheader --array --states=all --format=%F|%K|%T` on the one-node
  // test cluster, plus a grouped pending range and another job's line.
  const std::string out =
      "41|4|COMPLETED\n"
      "41|3|RUNNING\n"
      "41|[5-7%2]|PENDING\n"
      "41|1|CANCELLED by 0\n"
      "41|2|TIMEOUT\n"
      "42|0|RUNNING\n"
      "\n";
  auto tasks = ParseSqueue(out, "41");
  ASSERT_TRUE(tasks) << tasks.error().message;
  ASSERT_EQ(tasks->size(), 7u);
  EXPECT_EQ(tasks->at(4).phase, TaskPhase::kEnded);
  EXPECT_EQ(tasks->at(3).phase, TaskPhase::kRunning);
  EXPECT_EQ(tasks->at(6).phase, TaskPhase::kPending);
  EXPECT_EQ(tasks->at(6).state, "PENDING");
  EXPECT_EQ(tasks->at(1).phase, TaskPhase::kEnded);
  EXPECT_EQ(tasks->at(2).phase, TaskPhase::kEnded);
  EXPECT_EQ(tasks->count(0), 0u);
  EXPECT_FALSE(ParseSqueue("41 RUNNING\n", "41"));
  EXPECT_FALSE(ParseSqueue("41|x|RUNNING\n", "41"));
  EXPECT_EQ(PhaseOf("REQUEUED"), TaskPhase::kPending);
  EXPECT_EQ(PhaseOf("COMPLETING"), TaskPhase::kRunning);
  EXPECT_EQ(PhaseOf("OUT_OF_MEMORY"), TaskPhase::kEnded);
  EXPECT_EQ(PhaseOf("SOMETHING_NEW"), TaskPhase::kRunning);
}

TEST(Slurm, MissingProgramIsASchedulerError) {
  auto r = RunProgram({"evalharness-no-such-program-sbatch"}, 5);
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, ErrorCode::kScheduler);
  EXPECT_NE(r.error().message.find("evalharness-no-such-program-sbatch"), std::string::npos);
}

// Two planned runs (seeds 0 and 1) of the quick C8 preset's random agent.
std::vector<RunConfig> TwoRuns() {
  PlanRequest req;
  req.category = "C8";
  req.preset = "quick";
  req.agents = {"random"};
  req.tasks = {"dmc/cartpole-swingup"};
  req.seeds = 2;
  auto plan = MakePlan(*categories::CategorySet::Builtin(suites::BuiltinTaskTable()), req);
  EXPECT_TRUE(plan) << plan.error().message;
  return plan ? plan->runs : std::vector<RunConfig>{};
}

db::SightedRun Stored(const RunConfig& c, db::RunStatus status, double heartbeat,
                      const std::string& where) {
  db::SightedRun s;
  s.run.spec = ToRunSpec(c);
  s.run.config_hash = db::ConfigHash(s.run.spec.config_json);
  s.run.status = status;
  s.run.heartbeat = heartbeat;
  s.run.error = "agent exploded";
  s.where = where;
  return s;
}

TEST(Slurm, RunStatesFromStoredRunsAndSlurmsView) {
  const auto runs = TwoRuns();
  ASSERT_EQ(runs.size(), 2u);
  const double now = 1000;
  std::map<db::RunKey, db::SightedRun> states;
  states[KeyOfConfig(runs[0])] = Stored(runs[0], db::RunStatus::kDone, 10, "a.db");
  // Without Slurm: seed 1 not stored is pending; running with a fresh heartbeat is running, with
  // an old one interrupted (pending); failed is failed.
  auto classified = ClassifyRuns(runs, {0, 1}, states, nullptr, now, 30);
  ASSERT_EQ(classified.size(), 2u);
  EXPECT_EQ(classified[0].state, RunStanding::kDone);
  EXPECT_EQ(classified[0].detail, "a.db");
  EXPECT_EQ(classified[1].state, RunStanding::kPending);
  states[KeyOfConfig(runs[1])] = Stored(runs[1], db::RunStatus::kRunning, 990, "b.db");
  EXPECT_EQ(ClassifyRuns(runs, {1}, states, nullptr, now, 30)[0].state, RunStanding::kRunning);
  states[KeyOfConfig(runs[1])] = Stored(runs[1], db::RunStatus::kRunning, 900, "b.db");
  EXPECT_EQ(ClassifyRuns(runs, {1}, states, nullptr, now, 30)[0].state, RunStanding::kPending);
  states[KeyOfConfig(runs[1])] = Stored(runs[1], db::RunStatus::kFailed, 900, "b.db");
  EXPECT_EQ(ClassifyRuns(runs, {1}, states, nullptr, now, 30)[0].state, RunStanding::kFailed);
  // With Slurm: the task's phase decides until it ends; an ended task whose run is not done
  // failed, with the run's error; a done run is done whatever Slurm says.
  std::map<int64_t, TaskState> tasks;
  tasks[0] = {0, "RUNNING", TaskPhase::kRunning};
  tasks[1] = {1, "PENDING", TaskPhase::kPending};
  classified = ClassifyRuns(runs, {0, 1}, states, &tasks, now, 30);
  EXPECT_EQ(classified[0].state, RunStanding::kDone);
  EXPECT_EQ(classified[1].state, RunStanding::kPending);
  tasks[1] = {1, "TIMEOUT", TaskPhase::kEnded};
  classified = ClassifyRuns(runs, {1}, states, &tasks, now, 30);
  EXPECT_EQ(classified[0].state, RunStanding::kFailed);
  EXPECT_NE(classified[0].detail.find("TIMEOUT"), std::string::npos) << classified[0].detail;
  EXPECT_NE(classified[0].detail.find("agent exploded"), std::string::npos) << classified[0].detail;
  tasks.erase(1);
  states.erase(KeyOfConfig(runs[1]));
  classified = ClassifyRuns(runs, {1, 5}, states, &tasks, now, 30);
  EXPECT_EQ(classified[0].state, RunStanding::kFailed);
  EXPECT_NE(classified[0].detail.find("no longer listed"), std::string::npos)
      << classified[0].detail;
  EXPECT_EQ(classified[1].state, RunStanding::kFailed);  // index 5 is not in the plan
  // The shard of a run is named by its natural key, whatever its index.
  EXPECT_EQ(ShardPath("/s", runs[1]), "/s/run-" + KeyOfConfig(runs[1]).config_hash + "-s1.db");
  EXPECT_NE(ShardPath("/s", runs[0]), ShardPath("/s", runs[1]));
}

// Stores `config` as a done run (one eval episode) in the database at `path`.
void StoreDone(const std::string& path, const RunConfig& config) {
  auto db = db::Database::Open(path);
  ASSERT_TRUE(db) << db.error().message;
  auto id = RegisterRun(*db, config);
  ASSERT_TRUE(id) << id.error().message;
  const auto alive = [](const std::string&, int64_t) { return true; };
  ASSERT_TRUE(db->ClaimRun(*id, "node1", 1, 30, alive, "{}", 1));
  db::EpisodeRecord e;
  e.phase = db::Phase::kEval;
  e.eval_step = config.budget_steps;
  e.env_steps = config.budget_steps;
  ASSERT_TRUE(db->AppendEpisodes(*id, {e}));
  ASSERT_TRUE(db->FinishRun(*id, db::RunStatus::kDone, ""));
}

TEST_F(SlurmScriptTest, ResubmissionSkipsRunsDoneInTheDatabaseOrAShardAndMovesCorruptShardsAside) {
  const auto runs = TwoRuns();
  ASSERT_EQ(runs.size(), 2u);
  SlurmSubmission s;
  s.db_path = dir_ + "/main.db";
  s.shard_dir = dir_ + "/main.db.shards";
  fs::create_directories(s.shard_dir);
  StoreDone(s.db_path, runs[0]);                        // merged already
  StoreDone(ShardPath(s.shard_dir, runs[1]), runs[1]);  // done in its shard, not merged
  const std::string junk = s.shard_dir + "/run-0000000000000000-s9.db";
  std::ofstream(junk) << "half a file";
  std::vector<std::string> notes;
  auto out =
      SubmitPlan(runs, "{\"runs\": []}\n", s, [&](const std::string& n) { notes.push_back(n); });
  ASSERT_TRUE(out) << out.error().message;
  // Nothing left to run, so sbatch was never asked.
  EXPECT_TRUE(out->record.job_id.empty());
  EXPECT_TRUE(out->record.indices.empty());
  EXPECT_EQ(out->already_done, 2);
  EXPECT_FALSE(fs::exists(junk));
  ASSERT_EQ(notes.size(), 1u);
  EXPECT_NE(notes[0].find("moved aside"), std::string::npos) << notes[0];
  EXPECT_TRUE(fs::exists(out->record.plan_path));
  EXPECT_TRUE(fs::is_directory(s.shard_dir + "/logs"));
  // The shard-only run counts as done for status too; the merged one from the database.
  auto states = db::CollectSightedRuns(s.db_path, *db::ListShards(s.shard_dir), [](auto&) {});
  ASSERT_TRUE(states);
  const auto classified = ClassifyRuns(runs, {0, 1}, *states, nullptr, db::NowSeconds(), 30);
  EXPECT_EQ(classified[0].state, RunStanding::kDone);
  EXPECT_EQ(classified[0].detail, s.db_path);
  EXPECT_EQ(classified[1].state, RunStanding::kDone);
  EXPECT_EQ(classified[1].detail, ShardPath(s.shard_dir, runs[1]));
}

}  // namespace
}  // namespace eh::harness::slurm
