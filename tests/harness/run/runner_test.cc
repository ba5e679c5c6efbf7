#include "harness/run/runner.h"

#include <gtest/gtest.h>
#include <sqlite3.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <optional>
#include <random>

#include "agents/module_loader.h"
#include "agents/registry.h"
#include "harness/run/plan.h"
#include "results_db/episode_journal.h"
#include "suites/builtin_tasks.h"
#include "suites/registry.h"
#include "tests/support/temp_folder.h"

namespace eh::harness {
namespace {

suites::EnvOptions PixelOptions() {
  suites::EnvOptions o;
  o.state = false;
  o.render.name = "fast";
  return o;
}

std::unique_ptr<agents::Agent> RandomAgent(const suites::EnvSpec& spec) {
  agents::AgentContext ctx;
  ctx.env = spec;
  return std::move(*(*agents::LookupAgent("random"))->make(ctx));
}

TEST(PlayEpisode, SameSeedsGiveIdenticalReturnsOnRealCartpole) {
  auto env = suites::MakeEnvironment("dmc/cartpole-swingup", PixelOptions());
  ASSERT_TRUE(env) << env.error().message;
  auto agent = RandomAgent((*env)->spec());
  auto a = PlayEpisode(**env, *agent, agents::Mode::kExplore, 11, 12);
  auto b = PlayEpisode(**env, *agent, agents::Mode::kExplore, 11, 12);
  auto c = PlayEpisode(**env, *agent, agents::Mode::kExplore, 11, 13);
  ASSERT_TRUE(a && b && c);
  EXPECT_EQ(a->length, 1000);  // DMC episodes: 1000 env steps (125 agent steps × repeat 8)
  EXPECT_EQ(a->episode_return, b->episode_return);
  EXPECT_NE(a->episode_return, c->episode_return);
  EXPECT_GE(a->episode_return, 0.0);
  EXPECT_LE(a->episode_return, 1000.0);
}

// An agent that emits a fixed, possibly invalid, action: checks the runner's action guard.
class FixedActionAgent final : public agents::Agent {
 public:
  explicit FixedActionAgent(std::vector<double> a) : action_(std::move(a)) {}
  Status BeginEpisode(uint64_t, agents::Mode) override { return {}; }
  Status Act(const suites::Observation&, agents::Mode, suites::Action* out) override {
    out->continuous = action_;
    return {};
  }
  Status Observe(const agents::Transition&) override { return {}; }
  Status EndEpisode() override { return {}; }
  bool ResumableAtEpisodeBoundary() const override { return true; }

 private:
  std::vector<double> action_;
};

TEST(PlayEpisode, RejectsMalformedActions) {
  auto env = suites::MakeEnvironment("dmc/cartpole-swingup", PixelOptions());
  ASSERT_TRUE(env);
  for (const auto& bad : std::vector<std::vector<double>>{{NAN}, {2.0}, {0.1, 0.2}, {}}) {
    FixedActionAgent agent(bad);
    auto r = PlayEpisode(**env, agent, agents::Mode::kEval, 1, 1);
    ASSERT_FALSE(r);
    EXPECT_EQ(r.error().code, ErrorCode::kAgent);
  }
  FixedActionAgent ok({0.5});
  EXPECT_TRUE(PlayEpisode(**env, ok, agents::Mode::kEval, 1, 1));
}

class RunnerOnFile : public ::testing::Test {
 protected:
  RunConfig Config() {
    PlanRequest r;
    r.category = "C8";
    r.preset = "quick";
    r.seeds = 1;
    r.steps = 3000;
    r.eval_every = 1000;
    r.eval_episodes = 2;
    return (*MakePlan(*categories::CategorySet::Builtin(suites::BuiltinTaskTable()), r)).runs.at(0);
  }

  std::vector<db::EpisodeRecord> RunToEnd(const std::string& path, int64_t* id_out) {
    auto db = db::Database::Open(path);
    EXPECT_TRUE(db);
    auto id = RegisterRun(*db, Config());
    EXPECT_TRUE(id);
    *id_out = *id;
    std::string failure;
    WorkerIdentity me{HostName(), getpid(), "{}"};
    auto out = ExecuteRun(path, *id, me, ExecuteOptions{}, &failure);
    EXPECT_TRUE(out) << (out ? "" : out.error().message);
    EXPECT_EQ(*out, RunOutcome::kCompleted) << failure;
    return *db->Episodes(*id);
  }

  const eh::testing::TempFolder folder_{"eh_runner_test_"};
  const std::string dir_ = folder_.path().string();
};

TEST_F(RunnerOnFile, StoresTheWholeScheduleAndFinishes) {
  int64_t id = 0;
  const auto eps = RunToEnd(dir_ + "/a.db", &id);
  // 3 train episodes, evaluations after each (2 episodes each): 3 + 6 episodes.
  ASSERT_EQ(eps.size(), 9u);
  auto db = db::Database::Open(dir_ + "/a.db");
  auto run = db->GetRun(id);
  EXPECT_EQ(run->status, db::RunStatus::kDone);
  EXPECT_EQ(run->attempts, 1);
  // A second execution finds it done and changes nothing.
  std::string failure;
  auto again =
      ExecuteRun(dir_ + "/a.db", id, {HostName(), getpid(), "{}"}, ExecuteOptions{}, &failure);
  ASSERT_TRUE(again);
  EXPECT_EQ(*again, RunOutcome::kAlreadyDone);
  EXPECT_EQ(db->Episodes(id)->size(), 9u);
}

TEST_F(RunnerOnFile, ARandomRunAndPlanningLearnersNeverMapLibtorch) {
  // What `run-cell` of the random agent does, in this process: libtorch stays unmapped, as it
  // does while the learners' metadata, presets and settings checks are used.
  int64_t id = 0;
  EXPECT_EQ(RunToEnd(dir_ + "/r.db", &id).size(), 9u);
  for (const auto& a : agents::AllAgents()) {
    (void)agents::Availability(a);
    if (a.preset_config && a.check_config) {
      EXPECT_TRUE(a.check_config(a.preset_config("quick"))) << a.name;
    }
  }
  EXPECT_FALSE(agents::LibtorchMapped());
}

TEST_F(RunnerOnFile, AnInterruptedRunContinuesToTheSameEpisodes) {
  int64_t id = 0;
  const auto full = RunToEnd(dir_ + "/full.db", &id);
  // Simulate a crash after the first 4 stored episodes: a run left 'running' by a dead pid.
  const std::string path = dir_ + "/crashed.db";
  auto db = db::Database::Open(path);
  ASSERT_TRUE(db);
  const int64_t crashed = *RegisterRun(*db, Config());
  const auto dead = [](const std::string&, int64_t) { return true; };
  ASSERT_EQ(db->ClaimRun(crashed, HostName(), 999999, 30, dead, "{}", 1)->outcome,
            db::ClaimOutcome::kClaimed);
  std::vector<db::EpisodeRecord> prefix;
  for (const auto& e : full) {
    if (prefix.size() < 4 && e.index < 2) prefix.push_back(e);
  }
  ASSERT_EQ(prefix.size(), 4u);  // train 0, 1 and eval 0, 1 (the evaluation at 1000)
  ASSERT_TRUE(db->AppendEpisodes(crashed, prefix));
  std::string failure;
  auto out = ExecuteRun(path, crashed, {HostName(), getpid(), "{}"}, ExecuteOptions{}, &failure);
  ASSERT_TRUE(out) << out.error().message;
  EXPECT_EQ(*out, RunOutcome::kCompleted) << failure;
  const auto resumed = *db->Episodes(crashed);
  ASSERT_EQ(resumed.size(), full.size());
  for (size_t i = 0; i < full.size(); ++i) {
    EXPECT_EQ(resumed[i].phase, full[i].phase);
    EXPECT_EQ(resumed[i].index, full[i].index);
    EXPECT_EQ(resumed[i].eval_step, full[i].eval_step);
    EXPECT_EQ(resumed[i].env_steps, full[i].env_steps);
    EXPECT_EQ(resumed[i].episode_return, full[i].episode_return) << i;
  }
}

// A learner's checkpoint as the runner sees it: writes one small file where it is asked to.
class FileCheckpointer final : public agents::Checkpointing {
 public:
  bool WantsCheckpoints() const override { return true; }
  Result<bool> Checkpoint(const std::string& path) override {
    std::ofstream(path) << "state";
    return true;
  }
  Status Restore(const std::string&) override { return {}; }
};

// A folder that is not the harness's, with one file in it.
std::string MakeVictim(const std::string& dir) {
  std::string victim = dir + "/victim";
  std::filesystem::create_directory(victim);
  std::ofstream(victim + "/keep") << "theirs";
  return victim;
}

TEST_F(RunnerOnFile, ACheckpointRowNamingAnotherFolderNeverGetsItDeleted) {
  const std::string path = dir_ + "/hostile.db";
  const std::string victim = MakeVictim(dir_);
  auto db = db::Database::Open(path);
  ASSERT_TRUE(db);
  const int64_t id = *RegisterRun(*db, Config());
  // A hand-edited database: the run's checkpoint row points at someone else's folder.
  ASSERT_TRUE(db->RecordCheckpoint({id, 1000, victim, 1, 2}));
  // A newer checkpoint drops the old row: its file is named from the layout, not the row.
  FileCheckpointer agent;
  ASSERT_TRUE(SaveCheckpoint(*db, path, db::RunLease{id, {}}, {2000, 2, 4}, agent));
  EXPECT_TRUE(std::filesystem::exists(victim + "/keep"));
  EXPECT_TRUE(std::filesystem::exists(db::CheckpointPath(path, id, 2000)));
  ASSERT_TRUE(db->RecordCheckpoint({id, 2500, victim, 2, 4}));
  // The run finishing tidies its checkpoints: the run's own folder goes, the victim stays.
  std::string failure;
  auto out = ExecuteRun(path, id, {HostName(), getpid(), "{}"}, ExecuteOptions{}, &failure);
  ASSERT_TRUE(out) << out.error().message;
  EXPECT_EQ(*out, RunOutcome::kCompleted) << failure;
  EXPECT_TRUE(std::filesystem::exists(victim + "/keep"));
  EXPECT_FALSE(std::filesystem::exists(db::RunCheckpointFolder(path, id)));
}

TEST_F(RunnerOnFile, ACheckpointFolderPlantedAsALinkIsRefusedNotWrittenThrough) {
  const std::string path = dir_ + "/linked.db";
  const std::string victim = MakeVictim(dir_);
  std::filesystem::create_directory_symlink(victim, path + ".checkpoints");
  auto db = db::Database::Open(path);
  ASSERT_TRUE(db);
  const int64_t id = *RegisterRun(*db, Config());
  FileCheckpointer agent;
  auto saved = SaveCheckpoint(*db, path, db::RunLease{id, {}}, {1000, 1, 2}, agent);
  ASSERT_FALSE(saved);
  EXPECT_EQ(saved.error().code, ErrorCode::kWrite);
  EXPECT_NE(saved.error().message.find("symbolic link"), std::string::npos)
      << saved.error().message;
  EXPECT_EQ(std::distance(std::filesystem::directory_iterator(victim),
                          std::filesystem::directory_iterator{}),
            1);
  EXPECT_TRUE(db->Checkpoints(id)->empty());
}

TEST_F(RunnerOnFile, ARunWhoseStoredSettingsWereEditedIsNotRun) {
  const std::string path = dir_ + "/edited.db";
  int64_t id = 0;
  {
    auto db = db::Database::Open(path);
    ASSERT_TRUE(db);
    id = *RegisterRun(*db, Config());
  }
  // What `run-cell --run-id` would otherwise run: settings changed behind the planner's back
  // (for an external agent, the command it starts).
  sqlite3* raw = nullptr;
  ASSERT_EQ(sqlite3_open(path.c_str(), &raw), SQLITE_OK);
  ASSERT_EQ(
      sqlite3_exec(raw,
                   "UPDATE runs SET config_json = replace(config_json, '\"eval_episodes\":2', "
                   "'\"eval_episodes\":3')",
                   nullptr, nullptr, nullptr),
      SQLITE_OK);
  EXPECT_EQ(sqlite3_changes(raw), 1);
  sqlite3_close(raw);
  std::string failure;
  auto out = ExecuteRun(path, id, {HostName(), getpid(), "{}"}, ExecuteOptions{}, &failure);
  ASSERT_FALSE(out);
  EXPECT_EQ(out.error().code, ErrorCode::kDatabase);
  EXPECT_NE(out.error().message.find("do not match their hash"), std::string::npos)
      << out.error().message;
  auto db = db::Database::Open(path);
  EXPECT_TRUE(db->Episodes(id)->empty());
  EXPECT_EQ(db->GetRun(id)->status, db::RunStatus::kPending);
}

TEST_F(RunnerOnFile, AKilledOwnersJournaledEpisodesAreStoredNotReplayed) {
  int64_t id = 0;
  const auto full = RunToEnd(dir_ + "/full.db", &id);
  EXPECT_FALSE(std::filesystem::exists(db::JournalPath(dir_ + "/full.db", id)));  // removed
  // A killed owner: two episodes reached the database, two more only its journal, and the
  // write of a fifth was cut.
  const std::string path = dir_ + "/killed.db";
  auto db = db::Database::Open(path);
  ASSERT_TRUE(db);
  const int64_t killed = *RegisterRun(*db, Config());
  const auto dead = [](const std::string&, int64_t) { return true; };
  ASSERT_EQ(db->ClaimRun(killed, HostName(), 999999, 30, dead, "{}", 1)->outcome,
            db::ClaimOutcome::kClaimed);
  // In the order they were played: train 0, its evaluation (eval 0, 1), train 1, eval 2.
  auto played_as = [&](db::Phase phase, int64_t index) {
    for (const auto& e : full) {
      if (e.phase == phase && e.index == index) return e;
    }
    ADD_FAILURE() << db::ToString(phase) << " " << index << " not in the full run";
    return db::EpisodeRecord{};
  };
  const std::vector<db::EpisodeRecord> order = {
      played_as(db::Phase::kTrain, 0), played_as(db::Phase::kEval, 0),
      played_as(db::Phase::kEval, 1), played_as(db::Phase::kTrain, 1),
      played_as(db::Phase::kEval, 2)};
  ASSERT_TRUE(db->AppendEpisodes(killed, {order[0], order[1]}));
  const std::string journal = db::JournalPath(path, killed);
  {
    auto j = db::EpisodeJournal::Open(path, killed);
    ASSERT_TRUE(j);
    for (const auto& e : order) ASSERT_TRUE(j->Append(e));
  }
  std::filesystem::resize_file(journal, std::filesystem::file_size(journal) - 20);
  std::string failure;
  int64_t played = 0;
  auto out = ExecuteRun(path, killed, {HostName(), getpid(), "{}"}, ExecuteOptions{}, &failure,
                        [&](const db::EpisodeRecord&) { ++played; });
  ASSERT_TRUE(out) << out.error().message;
  EXPECT_EQ(*out, RunOutcome::kCompleted) << failure;
  EXPECT_EQ(played, static_cast<int64_t>(full.size()) - 4);  // the cut fifth is played again
  const auto resumed = *db->Episodes(killed);
  ASSERT_EQ(resumed.size(), full.size());
  for (size_t i = 0; i < full.size(); ++i) {
    EXPECT_EQ(resumed[i].phase, full[i].phase);
    EXPECT_EQ(resumed[i].index, full[i].index);
    EXPECT_EQ(resumed[i].env_steps, full[i].env_steps);
    EXPECT_EQ(resumed[i].episode_return, full[i].episode_return) << i;
  }
  EXPECT_FALSE(std::filesystem::exists(journal));
}

TEST_F(RunnerOnFile, ADamagedJournalFailsTheRunAndIsKept) {
  const std::string path = dir_ + "/damaged.db";
  auto db = db::Database::Open(path);
  ASSERT_TRUE(db);
  const int64_t id = *RegisterRun(*db, Config());
  const std::string journal = db::JournalPath(path, id);
  std::filesystem::create_directories(std::filesystem::path(journal).parent_path());
  std::ofstream(journal, std::ios::binary) << std::string(72, 'x');
  std::string failure;
  auto out = ExecuteRun(path, id, {HostName(), getpid(), "{}"}, ExecuteOptions{}, &failure);
  ASSERT_TRUE(out) << out.error().message;
  EXPECT_EQ(*out, RunOutcome::kFailed);
  EXPECT_NE(failure.find("damaged at byte 0"), std::string::npos) << failure;
  EXPECT_EQ(db->GetRun(id)->status, db::RunStatus::kFailed);
  EXPECT_TRUE(db->Episodes(id)->empty());
  EXPECT_TRUE(std::filesystem::exists(journal));
}

TEST_F(RunnerOnFile, ALiveOwnerKeepsItsRun) {
  const std::string path = dir_ + "/busy.db";
  auto db = db::Database::Open(path);
  const int64_t id = *RegisterRun(*db, Config());
  // This test process is alive: as another "owner" pid it must not be taken over.
  ASSERT_EQ(db->ClaimRun(id, HostName(), getppid(), 30, OwnerAlive, "{}", 1)->outcome,
            db::ClaimOutcome::kClaimed);
  std::string failure;
  auto out = ExecuteRun(path, id, {HostName(), getpid(), "{}"}, ExecuteOptions{}, &failure);
  ASSERT_TRUE(out);
  EXPECT_EQ(*out, RunOutcome::kBusy);
}

TEST_F(RunnerOnFile, AnOwnerTakenOverMidRunWritesNothingMore) {
  // An owner that stalled past the heartbeat limit (SIGSTOP, a swapped-out node) is taken over;
  // when it goes on, its next write is refused and it stops, leaving the run to the new owner.
  const std::string path = dir_ + "/taken.db";
  auto db = db::Database::Open(path);
  ASSERT_TRUE(db);
  const int64_t id = *RegisterRun(*db, Config());
  auto other = db::Database::Open(path);
  ASSERT_TRUE(other);
  const auto alive = [](const std::string&, int64_t) { return true; };
  std::optional<db::Claim> taken;
  size_t stored_at_takeover = 0;
  std::string failure;
  auto out = ExecuteRun(path, id, {HostName(), getpid(), "{}"}, ExecuteOptions{}, &failure,
                        [&](const db::EpisodeRecord&) {
                          if (taken) return;
                          stored_at_takeover = other->Episodes(id)->size();
                          // A stale limit below zero takes over a live owner, as a stalled
                          // heartbeat would let it.
                          taken = *other->ClaimRun(id, "other-host", 4242, -1, alive, "{}", 1);
                        });
  ASSERT_TRUE(taken);
  ASSERT_EQ(taken->outcome, db::ClaimOutcome::kClaimed);
  ASSERT_FALSE(out);
  EXPECT_EQ(out.error().code, ErrorCode::kBusy);
  EXPECT_NE(out.error().message.find("claimed again"), std::string::npos) << out.error().message;
  // The new owner's row is as its claim left it: not put back to pending, not failed.
  const auto run = *db->GetRun(id);
  EXPECT_EQ(run.status, db::RunStatus::kRunning);
  EXPECT_EQ(run.host, "other-host");
  EXPECT_EQ(run.pid, 4242);
  EXPECT_EQ(run.error, "");
  EXPECT_EQ(run.attempts, *taken->lease.attempt);
  EXPECT_EQ(db->Episodes(id)->size(), stored_at_takeover);
  // Its journal is kept for the new owner to fold; the new owner's own writes go through.
  EXPECT_TRUE(std::filesystem::exists(db::JournalPath(path, id)));
  EXPECT_TRUE(other->Heartbeat(taken->lease));
  EXPECT_TRUE(other->FinishRun(taken->lease, db::RunStatus::kPending, ""));
}

}  // namespace
}  // namespace eh::harness
