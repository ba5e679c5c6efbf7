// End-to-end tests of external environments registered as tasks (`tasks register`): the numpy
// point-reach environment played in a C-cell, reported normalised, measured by `tags`; a crashing
// environment failing its run only; attaching commands to ale/ games; and the runner's
// checkpoint requests to a Python agent.
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "cli_fixture.h"

namespace {

using nlohmann::json;
namespace fs = std::filesystem;

const std::string kSource = EVALHARNESS_SOURCE_DIR;
const std::string kPython = "/usr/bin/python3";
constexpr auto kTimeout = std::chrono::seconds(120);

bool Contains(const std::string& haystack, const std::string& needle) {
  return haystack.find(needle) != std::string::npos;
}

class TasksCliTest : public e2e::CliFixture {
 protected:
  TasksCliTest() : CliFixture("evalharness-tasks", kTimeout) {}

  // Every command gets this test's registration files, never the user's.
  std::vector<std::string> CommonArgs() const override {
    return {"--tasks-file", dir_ + "/tasks.json", "--agents-file", dir_ + "/agents.json"};
  }

  std::string Env(const std::string& extra = "") {
    return kPython + " " + kSource + "/tests/e2e/envs/point_reach_env.py --discrete" + extra;
  }

  // The point-reach game as a C1 task: discrete, dense, normalised by 100 (0) and 200 (1).
  void RegisterGame(const std::string& name, const std::string& extra = "") {
    auto r = Eh({"tasks", "register", name, "--command", Env(extra), "--actions", "discrete",
                 "--reward-density", "dense", "--group", "dense", "--random-score", "100",
                 "--reference-score", "200", "--normalisation-source", "test numbers", "--timeout",
                 "20"});
    ASSERT_EQ(r.exit_code, 0) << r.err;
  }

  // `run` of C1 with one evaluation episode per evaluation; by default one seed and one
  // training episode (200 env steps), evaluated at the end only.
  std::vector<std::string> RunArgs(const std::string& tasks, const std::string& agents,
                                   const std::string& seeds = "1", const std::string& steps = "200",
                                   const std::string& eval_every = "0") {
    return {"run",      "--category",      "C1",   "--tasks",
            tasks,      "--agents",        agents, "--seeds",
            seeds,      "--steps",         steps,  "--eval-every",
            eval_every, "--eval-episodes", "1",    "--workers",
            "2",        "--no-report",     "--db", db_};
  }
};

TEST_F(TasksCliTest, RegisterValidateListRemove) {
  RegisterGame("ext/point-reach");
  auto dup = Eh({"tasks", "register", "ext/point-reach", "--command", "x", "--actions", "discrete",
                 "--reward-density", "dense"});
  EXPECT_EQ(dup.exit_code, 2);
  EXPECT_TRUE(Contains(dup.err, "already registered")) << dup.err;
  // A registered environment has no MuJoCo model in this process for `model` to write.
  auto model = Eh({"model", "--task", "ext/point-reach"});
  EXPECT_EQ(model.exit_code, 2);
  EXPECT_TRUE(Contains(model.err, "has no MuJoCo model here")) << model.err;
  auto builtin = Eh({"tasks", "register", "dmc/cartpole-swingup", "--command", "x", "--actions",
                     "continuous", "--reward-density", "dense"});
  EXPECT_EQ(builtin.exit_code, 2);
  EXPECT_TRUE(Contains(builtin.err, "e.g. 'ext/cartpole-swingup'")) << builtin.err;
  auto untagged = Eh({"tasks", "register", "ext/other", "--command", "x"});
  EXPECT_EQ(untagged.exit_code, 2);
  EXPECT_TRUE(Contains(untagged.err, "--actions")) << untagged.err;
  auto bad_density = Eh({"tasks", "register", "ext/other", "--command", "x", "--actions",
                         "discrete", "--reward-density", "sprase"});
  EXPECT_EQ(bad_density.exit_code, 2);
  EXPECT_TRUE(Contains(bad_density.err, "did you mean 'sparse'")) << bad_density.err;

  // ale/ games: a command attaches, tags are refused, typos get the game's name.
  auto attach = Eh({"tasks", "register", "ale/Pong", "--command", "python3 ale_adapter.py Pong"});
  EXPECT_EQ(attach.exit_code, 0) << attach.err;
  auto typo = Eh({"tasks", "register", "ale/pong", "--command", "x"});
  EXPECT_EQ(typo.exit_code, 2);
  EXPECT_TRUE(Contains(typo.err, "did you mean 'ale/Pong'")) << typo.err;
  auto retag =
      Eh({"tasks", "register", "ale/Alien", "--command", "x", "--reward-density", "sparse"});
  EXPECT_EQ(retag.exit_code, 2);
  EXPECT_TRUE(Contains(retag.err, "tags and random/human normalisation")) << retag.err;

  auto list = Eh({"tasks", "list", "--format", "json"});
  ASSERT_EQ(list.exit_code, 0) << list.err;
  auto rows = json::parse(list.out);
  ASSERT_EQ(rows.size(), 2u);
  EXPECT_EQ(rows[0]["name"], "ext/point-reach");
  EXPECT_EQ(rows[0]["kind"], "registered");
  EXPECT_EQ(rows[1]["kind"], "attached");
  EXPECT_EQ(rows[1]["reward_density"], "dense+");  // Pong's tags are the table's

  // The task table: the registered game is in C1 and runnable; the attached Pong now runs.
  auto tasks = Eh({"list", "tasks", "--format", "json", "--where", "suite=ext"});
  ASSERT_EQ(tasks.exit_code, 0) << tasks.err;
  auto t = json::parse(tasks.out);
  ASSERT_EQ(t.size(), 1u);
  EXPECT_EQ(t[0]["categories"], "C1,C2");  // by tags: C2 differs from C1 in its pipeline only
  EXPECT_EQ(t[0]["runnable"], "yes");
  auto pong =
      json::parse(Eh({"list", "tasks", "--format", "json", "--where", "name=ale/Pong"}).out);
  ASSERT_EQ(pong.size(), 1u);
  EXPECT_EQ(pong[0]["runnable"], "yes");
  auto validate = Eh({"validate", "--category", "C1"});
  EXPECT_EQ(validate.exit_code, 0) << validate.err;
  EXPECT_TRUE(Contains(validate.out, "C1: ok: 12 task(s), 5 runnable here")) << validate.out;
  // The registered task's suite gets a line of its own, before the lines of what cannot run.
  const auto ext = validate.out.find("\n  C1 (ext): 1 task runnable\n");
  EXPECT_NE(ext, std::string::npos) << validate.out;
  EXPECT_LT(ext, validate.out.find("\n  C1 (ale): 7 tasks not runnable here")) << validate.out;

  auto remove_typo = Eh({"tasks", "remove", "ext/point-rech"});
  EXPECT_EQ(remove_typo.exit_code, 2);
  EXPECT_TRUE(Contains(remove_typo.err, "did you mean 'ext/point-reach'")) << remove_typo.err;
  EXPECT_EQ(Eh({"tasks", "remove", "ext/point-reach"}).exit_code, 0);
  EXPECT_EQ(json::parse(Eh({"tasks", "list", "--format", "json"}).out).size(), 1u);

  // A hand-broken file is an error naming it, for every command that reads it.
  std::ofstream(dir_ + "/tasks.json") << "{\"format\": \"evalharness-tasks\", \"tasks\": 3}";
  auto broken = Eh({"list", "tasks"});
  EXPECT_EQ(broken.exit_code, 2);
  EXPECT_TRUE(Contains(broken.err, dir_ + "/tasks.json")) << broken.err;
}

TEST_F(TasksCliTest, RegisteredGameRunsInItsCellAndReportsNormalised) {
  RegisterGame("ext/point-reach");
  auto run = Eh(RunArgs("ext/point-reach", "random", "2"));
  ASSERT_EQ(run.exit_code, 0) << run.err;
  EXPECT_TRUE(Contains(run.err, "category C1 (suite ext): 2 run(s)")) << run.err;
  auto runs = Query("SELECT id, status, config_json FROM runs ORDER BY id");
  ASSERT_EQ(runs.size(), 2u);
  for (const auto& r : runs) {
    EXPECT_EQ(r["status"], "done");
    auto cfg = json::parse(r["config_json"].get<std::string>());
    EXPECT_TRUE(Contains(cfg["external_env"]["command"].get<std::string>(), "point_reach_env.py"));
  }
  auto task_row = Query(
      "SELECT suite, action_type, reward_density, norm_random, norm_reference "
      "FROM tasks WHERE name = 'ext/point-reach'");
  ASSERT_EQ(task_row.size(), 1u);
  EXPECT_EQ(task_row[0]["suite"], "ext");
  EXPECT_EQ(task_row[0]["norm_reference"], 200.0);

  // The report normalises by the registration: (return - 100) / (200 - 100).
  auto evals =
      Query("SELECT run_id, \"return\" AS ret FROM episodes WHERE phase = 'eval' ORDER BY run_id");
  ASSERT_EQ(evals.size(), 2u);
  const double expected =
      ((evals[0]["ret"].get<double>() - 100) / 100 + (evals[1]["ret"].get<double>() - 100) / 100) /
      2;
  auto report =
      Eh({"report", "--db", db_, "--format", "json", "--category", "C1", "--reps", "200"});
  ASSERT_EQ(report.exit_code, 0) << report.err;
  auto doc = json::parse(report.out);
  bool found = false;
  for (const auto& cell : doc["categories"]) {
    if (cell["id"] != "C1" || cell["suite"] != "ext") continue;
    found = true;
    ASSERT_EQ(cell["agents"].size(), 1u);
    EXPECT_NEAR(cell["agents"][0]["metrics"]["mean"]["point"].get<double>(), expected, 1e-9);
  }
  EXPECT_TRUE(found) << report.out;
  auto md = Eh({"report", "--db", db_, "--category", "C1"});
  EXPECT_TRUE(Contains(md.out, "## C1 (ext)")) << md.out;

  // A normalisation override and an imported published row may name the registered task.
  std::ofstream(dir_ + "/norm.csv") << "task,random,reference,source\next/point-reach,0,400,mine\n";
  auto overridden = Eh({"report", "--db", db_, "--format", "json", "--category", "C1", "--reps",
                        "200", "--normalisation", dir_ + "/norm.csv"});
  ASSERT_EQ(overridden.exit_code, 0) << overridden.err;
  const double expected_override =
      (evals[0]["ret"].get<double>() / 400 + evals[1]["ret"].get<double>() / 400) / 2;
  bool found_override = false;
  const auto overridden_doc = json::parse(overridden.out);
  for (const auto& cell : overridden_doc["categories"]) {
    if (cell["id"] != "C1" || cell["suite"] != "ext") continue;
    found_override = true;
    EXPECT_NEAR(cell["agents"][0]["metrics"]["mean"]["point"].get<double>(), expected_override,
                1e-9);
  }
  EXPECT_TRUE(found_override) << overridden.out;
  std::ofstream(dir_ + "/published.csv") << "agent,task,seed,score\nTheirs,ext/point-reach,0,150\n";
  auto imported = Eh({"import", "--db", db_, dir_ + "/published.csv", "--source", "their paper"});
  ASSERT_EQ(imported.exit_code, 0) << imported.err;
  EXPECT_TRUE(Contains(imported.out, "C1 (1)")) << imported.out;

  // Same seed, same returns: rerunning in a second database reproduces them exactly.
  auto again = Eh({"run",
                   "--category",
                   "C1",
                   "--tasks",
                   "ext/point-reach",
                   "--seeds",
                   "2",
                   "--steps",
                   "200",
                   "--eval-every",
                   "0",
                   "--eval-episodes",
                   "1",
                   "--workers",
                   "1",
                   "--no-report",
                   "--agents",
                   "random",
                   "--db",
                   dir_ + "/y.db"});
  ASSERT_EQ(again.exit_code, 0) << again.err;
  auto evals2 = Eh({"query", "--db", dir_ + "/y.db", "--format", "json",
                    "SELECT run_id, \"return\" AS ret FROM episodes WHERE phase = 'eval' "
                    "ORDER BY run_id"});
  EXPECT_EQ(json::parse(evals2.out), evals);

  // Removing the registration keeps the stored runs reportable (the database's task row).
  ASSERT_EQ(Eh({"tasks", "remove", "ext/point-reach"}).exit_code, 0);
  auto orphan =
      Eh({"report", "--db", db_, "--format", "json", "--category", "C1", "--reps", "200"});
  ASSERT_EQ(orphan.exit_code, 0) << orphan.err;
  EXPECT_TRUE(Contains(orphan.out, "\"ext\"")) << orphan.out;
}

TEST_F(TasksCliTest, TagsMeasureTheRegisteredEnvironment) {
  RegisterGame("ext/point-reach");
  auto tags =
      Eh({"tags", "--measure", "--task", "ext/point-reach", "--episodes", "2", "--db", db_});
  ASSERT_EQ(tags.exit_code, 0) << tags.err;
  EXPECT_TRUE(Contains(tags.out, "ext/point-reach")) << tags.out;
  EXPECT_TRUE(Contains(tags.out, "agrees")) << tags.out;  // declared dense, rewarded every step
  // `render` shows what the agent sees of it, like any task.
  auto sheet = Eh({"render", "--task", "ext/point-reach", "--steps", "20", "--frames", "4", "--out",
                   dir_ + "/sheet.png"});
  ASSERT_EQ(sheet.exit_code, 0) << sheet.err;
  EXPECT_GT(fs::file_size(dir_ + "/sheet.png"), 100u);
}

TEST_F(TasksCliTest, CrashingEnvironmentFailsItsRunOnly) {
  RegisterGame("ext/point-reach");
  RegisterGame("ext/point-reach-crash", " --fail-at-step 150");
  auto run = Eh(RunArgs("ext/point-reach,ext/point-reach-crash", "random"));
  EXPECT_EQ(run.exit_code, 1) << run.err;  // runs failed, the command itself worked
  EXPECT_TRUE(Contains(run.err, "1 completed, 0 already done, 1 failed")) << run.err;
  auto runs = Query("SELECT task, status, error FROM runs ORDER BY task");
  ASSERT_EQ(runs.size(), 2u);
  EXPECT_EQ(runs[0]["task"], "ext/point-reach");
  EXPECT_EQ(runs[0]["status"], "done");
  EXPECT_EQ(runs[1]["status"], "failed");
  const std::string error = runs[1]["error"];
  EXPECT_TRUE(Contains(error, "environment 'ext/point-reach-crash'")) << error;
  EXPECT_TRUE(Contains(error, "exited with status 4")) << error;
  EXPECT_TRUE(Contains(error, "failing on purpose")) << error;  // the child's output tail
}

TEST_F(TasksCliTest, PythonAgentWritesACheckpointAfterEachEvaluationBlockAndOnlyTheLastIsKept) {
  RegisterGame("ext/point-reach");
  const std::string agent = kPython + " " + kSource + "/tests/e2e/agents/checkpointing_agent.py";
  ASSERT_EQ(
      Eh({"agents", "register", "ckpt", "--command", agent + " save", "--actions", "discrete"})
          .exit_code,
      0);
  ASSERT_EQ(Eh({"agents", "register", "ckpt-decline", "--command", agent + " decline", "--actions",
                "discrete"})
                .exit_code,
            0);
  // Two training episodes of 200 env steps with an evaluation after the first: two blocks, a
  // checkpoint after each (kept once the run is done, as --keep-checkpoints asks).
  auto args = RunArgs("ext/point-reach", "ckpt,ckpt-decline", "1", "400", "200");
  args.push_back("--keep-checkpoints");
  auto run = Eh(args);
  ASSERT_EQ(run.exit_code, 0) << run.err;
  auto runs = Query("SELECT id, agent, status FROM runs ORDER BY agent");
  ASSERT_EQ(runs.size(), 2u);
  EXPECT_EQ(runs[0]["status"], "done");
  EXPECT_EQ(runs[1]["status"], "done");  // declining is fine
  const int64_t id = runs[0]["id"];
  // Only the newest checkpoint is kept: the one after the last block; none for the decliner.
  auto cps = Query(
      "SELECT run_id, env_steps, path, train_episodes, eval_episodes, bytes FROM checkpoints");
  ASSERT_EQ(cps.size(), 1u) << cps.dump();
  EXPECT_EQ(cps[0]["run_id"], id);
  EXPECT_EQ(cps[0]["env_steps"], 400);
  EXPECT_EQ(cps[0]["train_episodes"], 2);
  EXPECT_EQ(cps[0]["eval_episodes"], 2);
  const std::string path = cps[0]["path"];
  const std::string folder =
      fs::absolute(db_).lexically_normal().string() + ".checkpoints/run-" + std::to_string(id);
  EXPECT_EQ(path, folder + "/step-400");
  EXPECT_FALSE(fs::exists(folder + "/step-200"));
  EXPECT_FALSE(fs::exists(path + ".partial"));
  EXPECT_EQ(cps[0]["bytes"], static_cast<int64_t>(fs::file_size(path)));
  std::ifstream in(path);
  ASSERT_TRUE(in) << path;
  json saved = json::parse(in);
  EXPECT_EQ(saved["run_id"], id);
  EXPECT_EQ(saved["episodes"], 4);    // 2 training + 2 eval episodes begun
  EXPECT_EQ(saved["observed"], 200);  // 100 agent steps per training episode
}

}  // namespace
