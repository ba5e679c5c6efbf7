// End-to-end tests of external agents through the CLI: registration, Python protocol agents
// (random, PyTorch SAC), the C++ plugin, and every child failure mode, each of which must fail
// its own run with the reason while the other runs complete.
#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "cli_fixture.h"

namespace {

using nlohmann::json;
namespace fs = std::filesystem;

constexpr const char* kPlugin = EVALHARNESS_EXAMPLE_PLUGIN;
const std::string kSource = EVALHARNESS_SOURCE_DIR;
const std::string kPython = "/usr/bin/python3";
constexpr auto kTimeout = std::chrono::seconds(120);

bool Contains(const std::string& haystack, const std::string& needle) {
  return haystack.find(needle) != std::string::npos;
}

class ProtocolCliTest : public e2e::CliFixture {
 protected:
  ProtocolCliTest() : CliFixture("evalharness-proto", kTimeout) {}

  // Every command gets this test's registrations file, never the user's.
  std::vector<std::string> CommonArgs() const override { return {"--agents-file", AgentsFile()}; }

  std::string AgentsFile() const { return dir_ + "/agents.json"; }

  // One cartpole episode of training and one of evaluation per run.
  std::vector<std::string> RunArgs(const std::vector<std::string>& extra) {
    std::vector<std::string> a = {"run",
                                  "--category",
                                  "C8",
                                  "--tasks",
                                  "dmc/cartpole-swingup",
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
                                  "2",
                                  "--no-report",
                                  "--db",
                                  db_};
    a.insert(a.end(), extra.begin(), extra.end());
    return a;
  }

  void Register(const std::string& name, const std::string& command,
                std::vector<std::string> extra = {}) {
    std::vector<std::string> a = {"agents", "register", name, "--command", command};
    a.insert(a.end(), extra.begin(), extra.end());
    auto r = Eh(a);
    ASSERT_EQ(r.exit_code, 0) << r.err;
  }

  std::string Example(const std::string& script) {
    return kPython + " " + kSource + "/clients/python/examples/" + script;
  }

  std::string Misbehaving(const std::string& mode) {
    // The test's directory as a tag, so the leftover-process check sees this test's children only.
    return kPython + " " + kSource + "/tests/e2e/agents/misbehaving_agent.py " + mode + " " + dir_;
  }
};

TEST_F(ProtocolCliTest, RegisterListRemove) {
  Register("py-random", Example("random_agent.py"),
           {"--family", "none", "--actions", "continuous"});
  auto dup = Eh({"agents", "register", "py-random", "--command", "x"});
  EXPECT_EQ(dup.exit_code, 2);
  EXPECT_TRUE(Contains(dup.err, "already registered")) << dup.err;
  auto builtin = Eh({"agents", "register", "random", "--command", "x"});
  EXPECT_EQ(builtin.exit_code, 2);
  EXPECT_TRUE(Contains(builtin.err, "built-in")) << builtin.err;
  auto list = Eh({"agents", "list", "--format", "json"});
  ASSERT_EQ(list.exit_code, 0) << list.err;
  auto rows = json::parse(list.out);
  // The built-ins first (random; sac, baseline and its ablations where libtorch is built in),
  // then the registered one: the same agents as `list agents` shows.
  const auto listed = json::parse(Eh({"list", "agents", "--format", "json"}).out);
  ASSERT_EQ(rows.size(), listed.size()) << list.out;
  EXPECT_EQ(listed.back()["name"], "py-random");
  EXPECT_EQ(rows[0]["name"], "random");
  const auto& py = rows.back();
  EXPECT_EQ(py["name"], "py-random");
  EXPECT_EQ(py["actions"], "continuous");
  EXPECT_TRUE(Contains(py["how"].get<std::string>(), "random_agent.py"));
  auto typo = Eh({"agents", "remove", "py-randmo"});
  EXPECT_EQ(typo.exit_code, 2);
  EXPECT_TRUE(Contains(typo.err, "py-random")) << typo.err;  // did you mean
  ASSERT_EQ(Eh({"agents", "remove", "py-random"}).exit_code, 0);
  EXPECT_EQ(json::parse(Eh({"agents", "list", "--format", "json"}).out).size(), listed.size() - 1);
}

TEST_F(ProtocolCliTest, RegisteredPythonAgentRunsAndReportsLikeABuiltIn) {
  Register("py-random", Example("random_agent.py"), {"--family", "none"});
  auto r = Eh(RunArgs({"--agents", "py-random,random"}));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto runs = Query("SELECT agent, status, error, config_json FROM runs ORDER BY agent");
  ASSERT_EQ(runs.size(), 2u);
  EXPECT_EQ(runs[0]["agent"], "py-random");
  EXPECT_EQ(runs[0]["status"], "done") << runs[0]["error"];
  // The command that produced the result is recorded with the run.
  const auto cfg = json::parse(runs[0]["config_json"].get<std::string>());
  EXPECT_TRUE(Contains(cfg["external_agent"]["command"].get<std::string>(), "random_agent.py"));
  EXPECT_EQ(runs[1]["agent"], "random");
  EXPECT_EQ(Query("SELECT COUNT(*) AS n FROM episodes e JOIN runs r ON r.id = e.run_id "
                  "WHERE r.agent = 'py-random'")[0]["n"],
            2);
  auto report = Eh({"report", "--category", "C8", "--db", db_, "--format", "json"});
  ASSERT_EQ(report.exit_code, 0) << report.err;
  EXPECT_TRUE(Contains(report.out, "py-random"));
  // Rerunning finds the same run: registered agents have stable run keys.
  auto again = Eh(RunArgs({"--agents", "py-random"}));
  EXPECT_EQ(again.exit_code, 0) << again.err;
  EXPECT_EQ(Query("SELECT COUNT(*) AS n FROM runs")[0]["n"], 2);
  // `list agents` and `validate` know it as `run` does: after the built-ins, under its family.
  auto listed = Eh({"list", "agents", "--format", "json"});
  ASSERT_EQ(listed.exit_code, 0) << listed.err;
  bool found = false;
  for (const auto& row : json::parse(listed.out)) {
    if (row["name"] != "py-random") continue;
    found = true;
    EXPECT_EQ(row["family"], "none");
    EXPECT_EQ(row["available"], "yes");
    EXPECT_TRUE(Contains(row["description"].get<std::string>(), "random_agent.py")) << row.dump();
  }
  EXPECT_TRUE(found) << listed.out;
  auto validated = Eh({"validate", "--category", "C8"});
  ASSERT_EQ(validated.exit_code, 0) << validated.err;
  EXPECT_TRUE(Contains(validated.out, "none: random, py-random")) << validated.out;
}

TEST_F(ProtocolCliTest, AnAgentThatCannotResumeStartsOverAndSaysWhatItReplaced) {
  // An agent that keeps no checkpoint and does not say it is resumable at an episode boundary
  // (the misbehaving agent in a mode that acts well: zeros): a worker killed at its third
  // journal append leaves two stored episodes, which the rerun replaces from the first episode,
  // saying so with the run.
  Register("stateful", Misbehaving("zeros"));
  std::vector<std::string> args = RunArgs({"--agents", "stateful"});
  const auto steps = std::find(args.begin(), args.end(), "--steps");
  ASSERT_NE(steps, args.end());
  *(steps + 1) = "4000";
  auto killed = Eh(args, kTimeout, {"EVALHARNESS_FAULT=journal-append:3"});
  EXPECT_NE(killed.exit_code, 0) << killed.err;
  const auto stored = Query("SELECT COUNT(*) AS n FROM episodes")[0]["n"].get<int64_t>();
  ASSERT_EQ(stored, 2);
  auto again = Eh(args);
  ASSERT_EQ(again.exit_code, 0) << again.err;
  const auto runs = Query("SELECT status, warning FROM runs");
  ASSERT_EQ(runs.size(), 1u);
  EXPECT_EQ(runs[0]["status"], "done");
  EXPECT_TRUE(Contains(runs[0]["warning"],
                       "restarted from its first episode, replacing 2 stored "
                       "episode(s) (2000 training steps)"))
      << runs[0]["warning"];
  EXPECT_EQ(Query("SELECT COUNT(*) AS n FROM episodes WHERE phase = 'train'")[0]["n"], 4);
}

TEST_F(ProtocolCliTest, APreemptedExternalAgentLeavesItsRunResumable) {
  // Slurm's SIGTERM reaches every process of a preempted step: the pool, its worker and the
  // agent, which dies of it mid-episode. The run is interrupted (exit 130, pending, the
  // episode in flight lost), not failed, and the same command finishes it; the agent keeps no
  // checkpoint, so it starts over, saying what it replaced.
  Register("preempted", Misbehaving("preempted"));
  std::vector<std::string> args = RunArgs({"--agents", "preempted"});
  const auto steps = std::find(args.begin(), args.end(), "--steps");
  ASSERT_NE(steps, args.end());
  *(steps + 1) = "3000";
  auto stopped = Eh(args);
  EXPECT_EQ(stopped.exit_code, 130) << stopped.err;
  EXPECT_FALSE(Contains(stopped.err, "FAILED")) << stopped.err;
  auto runs = Query("SELECT status, error FROM runs");
  ASSERT_EQ(runs.size(), 1u);
  EXPECT_EQ(runs[0]["status"], "pending");
  EXPECT_TRUE(Contains(runs[0]["error"], "stopped by signal 15 mid-episode")) << runs[0]["error"];
  // Its first episode (125 acts at cartpole's action repeat 8) was stored; the second was in
  // flight.
  EXPECT_EQ(Query("SELECT COUNT(*) AS n FROM episodes")[0]["n"], 1);
  // The agent is preempted once (it leaves a file saying so in the test's folder).
  auto again = Eh(args);
  ASSERT_EQ(again.exit_code, 0) << again.err;
  runs = Query("SELECT status, warning FROM runs");
  EXPECT_EQ(runs[0]["status"], "done");
  EXPECT_TRUE(Contains(runs[0]["warning"],
                       "restarted from its first episode, replacing 1 "
                       "stored episode(s)"))
      << runs[0]["warning"];
  EXPECT_EQ(Query("SELECT COUNT(*) AS n FROM episodes WHERE phase = 'train'")[0]["n"], 3);
}

TEST_F(ProtocolCliTest, AChangedAgentScriptIsNotAnsweredWithItsOldResults) {
  // The runs remember the files the agent's command names (here its script, copied into the
  // test's folder). After the script changes, the same command refuses to reuse the stored
  // runs, naming the file; --rerun runs them again; a new --version keeps both apart.
  const std::string script = dir_ + "/mine.py";
  fs::copy_file(kSource + "/clients/python/examples/random_agent.py", script);
  Register("mine", kPython + " " + script);
  const auto args = RunArgs({"--agents", "mine"});
  ASSERT_EQ(Eh(args).exit_code, 0);
  auto same = Eh(args);
  ASSERT_EQ(same.exit_code, 0) << same.err;
  EXPECT_TRUE(Contains(same.err, "1 already done")) << same.err;
  auto listed = Eh({"agents", "list", "--format", "json"});
  ASSERT_EQ(listed.exit_code, 0) << listed.err;
  // The script and the interpreter (/usr/bin/python3 is a file the command names too).
  EXPECT_EQ(json::parse(listed.out).back()["files"], "2 unchanged") << listed.out;
  std::ofstream(script, std::ios::app) << "\n# tuned\n";
  // `agents list` says so too, against what registration fingerprinted.
  listed = Eh({"agents", "list", "--format", "json"});
  EXPECT_EQ(json::parse(listed.out).back()["files"], "changed since registration: " + script)
      << listed.out;
  auto stale = Eh(args);
  EXPECT_EQ(stale.exit_code, 2) << stale.err;
  EXPECT_TRUE(Contains(stale.err,
                       "agent files changed since their runs were stored: 'mine' (1 "
                       "stored run(s); changed: " +
                           script + ")"))
      << stale.err;
  EXPECT_EQ(Query("SELECT COUNT(*) AS n FROM runs")[0]["n"], 1);
  auto args_rerun = args;
  args_rerun.push_back("--rerun");
  auto rerun = Eh(args_rerun);
  ASSERT_EQ(rerun.exit_code, 0) << rerun.err;
  EXPECT_TRUE(Contains(rerun.err, "--rerun: 1 stored run(s) of changed agents run again"))
      << rerun.err;
  EXPECT_TRUE(Contains(rerun.err, "1 completed")) << rerun.err;
  EXPECT_EQ(Query("SELECT COUNT(*) AS n FROM runs WHERE status = 'done'")[0]["n"], 1);
  // Now the stored run is the new script's: the same command reuses it.
  auto after = Eh(args);
  ASSERT_EQ(after.exit_code, 0) << after.err;
  EXPECT_TRUE(Contains(after.err, "1 already done")) << after.err;
}

TEST_F(ProtocolCliTest, WhatAnAgentWritesIsKeptInItsRunsLog) {
  // An agent that greets on stderr, then acts as the random example: what it wrote is kept in
  // its run's log beside the database, after a line naming the command it was started with.
  const std::string script = dir_ + "/chatty.py";
  std::ofstream(script) << "import sys\n"
                           "print('chatty agent: hello on stderr', file=sys.stderr, flush=True)\n"
                           "sys.argv = [sys.argv[0]]\n"
                           "exec(open("
                        << json(kSource + "/clients/python/examples/random_agent.py").dump()
                        << ").read())\n";
  Register("chatty", kPython + " " + script);
  auto r = Eh(RunArgs({"--agents", "chatty"}));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto id = Query("SELECT id FROM runs")[0]["id"].get<int64_t>();
  const std::string log = db_ + ".logs/run-" + std::to_string(id) + ".log";
  std::ifstream in(log);
  std::stringstream text;
  text << in.rdbuf();
  EXPECT_TRUE(Contains(text.str(), "== evalharness ")) << text.str();
  EXPECT_TRUE(Contains(text.str(), ": started " + kPython + " " + script + " ==")) << text.str();
  EXPECT_TRUE(Contains(text.str(), "chatty agent: hello on stderr")) << text.str();
}

TEST_F(ProtocolCliTest, AnAgentsLoggedScalarsReachTheRunsLossLog) {
  // Protocol 1.3: an agent logs a scalar at each act of its training episodes; the run's loss
  // log gets each training episode's mean and the count, as built-in learners' losses.
  const std::string script = dir_ + "/logger.py";
  std::ofstream(script) << "import numpy as np\n"
                           "from evalharness_client import log_scalars, serve_agent\n"
                           "class A:\n"
                           "    def __init__(self, hello):\n"
                           "        self.dim = hello['action_spec']['shape'][0]\n"
                           "        self.n = 0\n"
                           "    def act(self, obs, mode):\n"
                           "        if mode == 'explore':\n"
                           "            self.n += 1\n"
                           "            log_scalars({'acts': self.n, 'one': 1})\n"
                           "        return np.zeros(self.dim)\n"
                           "serve_agent(A)\n";
  auto r = Eh({"run",
               "--category",
               "C8",
               "--tasks",
               "dmc/cartpole-swingup",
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
               "--no-report",
               "--db",
               db_,
               "--agent-command",
               kPython + " " + script,
               "--agent-name",
               "logger"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto id = Query("SELECT id FROM runs")[0]["id"].get<int64_t>();
  std::ifstream in(db_ + ".losses/run-" + std::to_string(id) + ".jsonl");
  std::vector<json> lines;
  for (std::string line; std::getline(in, line);) lines.push_back(json::parse(line));
  // Two training episodes of 125 acts (cartpole's action repeat 8): means 63 and 188.
  ASSERT_EQ(lines.size(), 2u);
  EXPECT_EQ(lines[0]["losses"]["logs"], 125);
  EXPECT_DOUBLE_EQ(lines[0]["losses"]["acts"].get<double>(), 63.0);
  EXPECT_DOUBLE_EQ(lines[1]["losses"]["acts"].get<double>(), 188.0);
  EXPECT_DOUBLE_EQ(lines[1]["losses"]["one"].get<double>(), 1.0);
  EXPECT_EQ(lines[1]["env_steps"], 2000);
}

TEST_F(ProtocolCliTest, OneOffTorchSacAgent) {
  auto r = Eh(RunArgs({"--agent-command", Example("torch_sac.py") + " --warmup 40 --batch 8",
                       "--agent-name", "torch-sac"}));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto runs = Query("SELECT agent, status, error FROM runs");
  ASSERT_EQ(runs.size(), 1u);
  EXPECT_EQ(runs[0]["agent"], "torch-sac");
  EXPECT_EQ(runs[0]["status"], "done") << runs[0]["error"];
}

TEST_F(ProtocolCliTest, OneOffAgentTimeoutAndPlanRecordTheCommand) {
  auto plan = Eh(RunArgs({"--agent-command", Misbehaving("hang"), "--agent-name", "sleepy",
                          "--agent-timeout", "1", "--dry-run", "--format", "json"}));
  ASSERT_EQ(plan.exit_code, 0) << plan.err;
  const auto doc = json::parse(plan.out);
  ASSERT_EQ(doc["runs"].size(), 1u);  // the one-off agent alone
  EXPECT_EQ(doc["runs"][0]["agent"], "sleepy");
  EXPECT_EQ(doc["runs"][0]["external_agent"]["timeout_s"], 1.0);
  EXPECT_TRUE(Contains(doc["runs"][0]["external_agent"]["command"], "misbehaving_agent.py hang"));
  auto r = Eh(RunArgs(
      {"--agent-command", Misbehaving("hang"), "--agent-name", "sleepy", "--agent-timeout", "1"}));
  EXPECT_EQ(r.exit_code, 1) << r.err;
  const auto runs = Query("SELECT status, error FROM runs");
  ASSERT_EQ(runs.size(), 1u);
  EXPECT_EQ(runs[0]["status"], "failed");
  EXPECT_TRUE(Contains(runs[0]["error"], "no reply within 1 s")) << runs[0]["error"];
  EXPECT_TRUE(Contains(runs[0]["error"], "misbehaving agent: hanging")) << runs[0]["error"];
}

TEST_F(ProtocolCliTest, PluginAgent) {
  auto r = Eh(RunArgs({"--plugin", kPlugin, "--agents", "sticky-random"}));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto runs = Query("SELECT agent, status, error, config_json FROM runs");
  ASSERT_EQ(runs.size(), 1u);
  EXPECT_EQ(runs[0]["agent"], "sticky-random");
  EXPECT_EQ(runs[0]["status"], "done") << runs[0]["error"];
  EXPECT_TRUE(Contains(runs[0]["config_json"].get<std::string>(), "libeh_sticky_random"));
  // Registered plugins work too.
  auto reg = Eh({"agents", "register", "sticky-random", "--plugin", kPlugin});
  ASSERT_EQ(reg.exit_code, 0) << reg.err;
  auto bad = Eh({"run", "--category", "C8", "--plugin", "/nonexistent/libx.so", "--dry-run"});
  EXPECT_EQ(bad.exit_code, 2);
  EXPECT_TRUE(Contains(bad.err, "cannot load plugin")) << bad.err;
}

TEST_F(ProtocolCliTest, EveryFailureModeFailsItsRunAndTheOthersComplete) {
  struct Case {
    std::string mode, reason;
  };
  const std::vector<Case> cases = {{"crash", "exited with status 3"},
                                   {"hang", "no reply within 1 s"},
                                   {"garbage", "not a protocol frame"},
                                   {"wrong_shape", "wrong shape"},
                                   {"nan", "not finite"},
                                   {"out_of_range", "outside"},
                                   {"bad_log", "logged scalar 'q' is not a finite number"}};
  std::string names = "py-random";
  Register("py-random", Example("random_agent.py"));
  for (const auto& c : cases) {
    Register("bad-" + c.mode, Misbehaving(c.mode), {"--timeout", "1"});
    names += ",bad-" + c.mode;
  }
  const auto start = std::chrono::steady_clock::now();
  auto r = Eh(RunArgs({"--agents", names}));
  EXPECT_EQ(r.exit_code, 1) << r.err;  // runs failed, the command itself worked
  EXPECT_LT(std::chrono::steady_clock::now() - start, std::chrono::seconds(60));
  const auto runs = Query("SELECT agent, status, error FROM runs ORDER BY agent");
  ASSERT_EQ(runs.size(), cases.size() + 1);
  for (const auto& row : runs) {
    const std::string agent = row["agent"];
    if (agent == "py-random") {
      EXPECT_EQ(row["status"], "done") << row["error"];
      continue;
    }
    EXPECT_EQ(row["status"], "failed") << agent;
    const std::string mode = agent.substr(4);
    for (const auto& c : cases) {
      if (c.mode == mode) {
        EXPECT_TRUE(Contains(row["error"], c.reason)) << agent << ": " << row["error"];
      }
    }
  }
  EXPECT_TRUE(Contains(r.err, "failed")) << r.err;
  // No agent child outlives the command (each was killed and reaped by its worker).
  auto ps = e2e::RunCommand(
      "/bin/sh", {"-c", "pgrep -f '[m]isbehaving_agent.py [a-z_]* " + dir_ + "' || true"}, dir_,
      std::chrono::seconds(10));
  EXPECT_EQ(ps.out, "") << ps.out;
}

}  // namespace
