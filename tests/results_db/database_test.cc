#include "results_db/database.h"

#include <SQLiteCpp/SQLiteCpp.h>
#include <fmt/format.h>
#include <gtest/gtest.h>
#include <unistd.h>

#include <atomic>
#include <cmath>
#include <cstdlib>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include "results_db/query_json.h"
#include "results_db/schema.h"
#include "tests/support/temp_folder.h"

namespace eh::db {
namespace {

RunSpec Spec(int64_t seed, const std::string& settings = R"({"budget":2000})") {
  RunSpec s;
  s.agent = "random";
  s.agent_version = "1";
  s.task = "dmc/cartpole-swingup";
  s.seed = seed;
  s.budget_steps = 2000;
  s.eval_every = 1000;
  s.eval_episodes = 2;
  s.config_json = settings;
  return s;
}

EpisodeRecord Episode(const std::string& phase, int64_t idx, double ret) {
  EpisodeRecord e;
  e.phase = *kPhaseNames.Find(phase);
  e.index = idx;
  e.eval_step = phase == "eval" ? 1000 : -1;
  e.env_steps = 1000 * (idx + 1);
  e.episode_return = ret;
  e.length = 1000;
  e.wall_s = 0.25;
  return e;
}

const OwnerAlive kAlive = [](const std::string&, int64_t) { return true; };
const OwnerAlive kDead = [](const std::string&, int64_t) { return false; };

TEST(Database, CreatesTheCurrentSchema) {
  auto db = Database::Open(":memory:");
  ASSERT_TRUE(db) << db.error().message;
  EXPECT_EQ(*db->SchemaVersion(), CurrentSchemaVersion());
  auto tables = db->Query("SELECT name FROM sqlite_master WHERE type = 'table' ORDER BY name");
  ASSERT_TRUE(tables);
  std::vector<std::string> names;
  for (const auto& r : tables->rows) names.push_back(std::get<std::string>(r[0]));
  EXPECT_EQ(names, (std::vector<std::string>{"agents", "cells", "checkpoints", "episodes",
                                             "imports", "measured_tags", "meta", "runs", "tasks"}));
}

TEST(Database, StoresCellsAndRefusesASecondMeaningOfAUserCell) {
  auto db = Database::Open(":memory:");
  ASSERT_TRUE(db) << db.error().message;
  ASSERT_TRUE(db->StoreCells({{"C1", "builtin", R"({"id":"C1"})"},
                              {"MINE", "a.json", R"({"id":"MINE","where":{"suite":"dmc"}})"}}));
  // The same definitions again change nothing (the first origin stays); a built-in's new
  // definition (a newer binary's) replaces its row.
  ASSERT_TRUE(db->StoreCells({{"MINE", "b.json", R"({"id":"MINE","where":{"suite":"dmc"}})"},
                              {"C1", "builtin", R"({"id":"C1","description":"new"})"}}));
  auto stored = db->StoredCells();
  ASSERT_TRUE(stored);
  ASSERT_EQ(stored->size(), 2u);
  EXPECT_EQ((*stored)[0].definition, R"({"id":"C1","description":"new"})");
  EXPECT_EQ((*stored)[1].origin, "a.json");
  // A user cell stored under another definition: refused, naming both origins, nothing written.
  auto clash = db->StoreCells({{"OTHER", "c.json", R"({"id":"OTHER"})"},
                               {"MINE", "c.json", R"({"id":"MINE","where":{"suite":"ale"}})"}});
  ASSERT_FALSE(clash);
  EXPECT_EQ(clash.error().code, ErrorCode::kInvalidArgument);
  EXPECT_NE(clash.error().message.find("'MINE' is stored in this database with another "
                                       "definition (from a.json) than c.json's"),
            std::string::npos)
      << clash.error().message;
  EXPECT_EQ(db->StoredCells()->size(), 2u);
}

// A checkpoint row as the runner records it.
CheckpointRecord Checkpoint(int64_t run_id, int64_t env_steps, const std::string& path) {
  CheckpointRecord c;
  c.run_id = run_id;
  c.env_steps = env_steps;
  c.path = path;
  c.train_episodes = env_steps / 100;
  c.eval_episodes = 2;
  c.bytes = 4096 + env_steps;
  c.write_s = 0.5;
  return c;
}

TEST(Database, RecordCheckpointKeepsOnlyTheNewestAndReturnsTheOldSteps) {
  auto db = Database::Open(":memory:");
  ASSERT_TRUE(db) << db.error().message;
  const int64_t id = *db->EnsureRun(Spec(0));
  const int64_t other = *db->EnsureRun(Spec(1));
  ASSERT_TRUE(db->RecordCheckpoint(Checkpoint(other, 100, "/cp/other")));
  auto first = db->RecordCheckpoint(Checkpoint(id, 200, "/cp/step-200"));
  ASSERT_TRUE(first) << first.error().message;
  EXPECT_TRUE(first->empty());
  auto second = db->RecordCheckpoint(Checkpoint(id, 400, "/cp/step-400"));
  ASSERT_TRUE(second) << second.error().message;
  EXPECT_EQ(*second, (std::vector<int64_t>{200}));
  // Recording the same point again replaces its row and drops nothing.
  auto again = db->RecordCheckpoint(Checkpoint(id, 400, "/cp/step-400"));
  ASSERT_TRUE(again);
  EXPECT_TRUE(again->empty());
  auto cps = db->Checkpoints(id);
  ASSERT_TRUE(cps) << cps.error().message;
  ASSERT_EQ(cps->size(), 1u);
  const CheckpointRecord& c = (*cps)[0];
  EXPECT_EQ(c.run_id, id);
  EXPECT_EQ(c.env_steps, 400);
  EXPECT_EQ(c.path, "/cp/step-400");
  EXPECT_EQ(c.train_episodes, 4);
  EXPECT_EQ(c.eval_episodes, 2);
  EXPECT_EQ(c.bytes, 4496);
  EXPECT_DOUBLE_EQ(c.write_s, 0.5);
  EXPECT_GT(c.created_at, 0);
  EXPECT_EQ(db->Checkpoints(other)->size(), 1u);  // another run's checkpoint is its own
  ASSERT_TRUE(db->DiscardEpisodes(id));           // a restart from scratch forgets them
  EXPECT_TRUE(db->Checkpoints(id)->empty());
  EXPECT_EQ(db->Checkpoints(other)->size(), 1u);
  EXPECT_FALSE(db->RecordCheckpoint(Checkpoint(id + 99, 0, "no such run")));  // foreign key
}

TEST(Database, LatestCheckpointIsTheOneWithTheMostEnvSteps) {
  auto db = Database::Open(":memory:");
  ASSERT_TRUE(db);
  const int64_t id = *db->EnsureRun(Spec(0));
  auto none = db->LatestCheckpoint(id);
  ASSERT_TRUE(none) << none.error().message;
  EXPECT_FALSE(none->has_value());
  // Several rows, as a version-4 database (one per evaluation) holds them.
  ASSERT_TRUE(db->Query(fmt::format(
      "INSERT INTO checkpoints (run_id, env_steps, path, created_at) VALUES ({0}, 300, 'c', 1), "
      "({0}, 100, 'a', 3), ({0}, 200, 'b', 2)",
      id)));
  auto latest = db->LatestCheckpoint(id);
  ASSERT_TRUE(latest) << latest.error().message;
  ASSERT_TRUE(latest->has_value());
  EXPECT_EQ((*latest)->env_steps, 300);
  EXPECT_EQ((*latest)->path, "c");
  EXPECT_EQ((*latest)->train_episodes, -1);
  EXPECT_DOUBLE_EQ((*latest)->created_at, 1);
  auto all = db->Checkpoints(id);
  ASSERT_EQ(all->size(), 3u);
  EXPECT_EQ((*all)[0].path, "a");  // env_steps order
  ASSERT_TRUE(db->DropCheckpoints(id));
  EXPECT_FALSE(db->LatestCheckpoint(id)->has_value());
}

TEST(Database, TruncateEpisodesKeepsExactlyTheEpisodesBeforeTheCounts) {
  auto db = Database::Open(":memory:");
  ASSERT_TRUE(db);
  const int64_t id = *db->EnsureRun(Spec(0));
  const int64_t other = *db->EnsureRun(Spec(1));
  std::vector<EpisodeRecord> eps;
  for (int i = 0; i < 5; ++i) eps.push_back(Episode("train", i, i));
  for (int i = 0; i < 4; ++i) eps.push_back(Episode("eval", i, 10 + i));
  ASSERT_TRUE(db->AppendEpisodes(id, eps));
  ASSERT_TRUE(db->AppendEpisodes(other, eps));
  ASSERT_TRUE(db->TruncateEpisodes(id, 3, 2));
  auto kept = db->Episodes(id);
  ASSERT_TRUE(kept) << kept.error().message;
  std::vector<std::pair<Phase, int64_t>> got;
  for (const auto& e : *kept) got.emplace_back(e.phase, e.index);
  EXPECT_EQ(got, (std::vector<std::pair<Phase, int64_t>>{{Phase::kTrain, 0},
                                                         {Phase::kTrain, 1},
                                                         {Phase::kTrain, 2},
                                                         {Phase::kEval, 0},
                                                         {Phase::kEval, 1}}));
  EXPECT_EQ(db->Episodes(other)->size(), 9u);  // other runs are untouched
  // Counts at or past what is stored delete nothing; zero counts delete everything.
  ASSERT_TRUE(db->TruncateEpisodes(id, 3, 7));
  EXPECT_EQ(db->Episodes(id)->size(), 5u);
  ASSERT_TRUE(db->TruncateEpisodes(id, 0, 0));
  EXPECT_TRUE(db->Episodes(id)->empty());
}

TEST(Database, RunWarningsAreJoinedAndKeptAcrossAttempts) {
  auto db = Database::Open(":memory:");
  ASSERT_TRUE(db);
  const int64_t id = *db->EnsureRun(Spec(0));
  EXPECT_EQ(db->GetRun(id)->warning, "");
  ASSERT_TRUE(db->AddRunWarning(id, "checkpoint unreadable; started over"));
  EXPECT_EQ(db->GetRun(id)->warning, "checkpoint unreadable; started over");
  ASSERT_EQ(db->ClaimRun(id, "h", 1, 30, kAlive, "{}", 1)->outcome, ClaimOutcome::kClaimed);
  ASSERT_TRUE(db->AddRunWarning(id, "second"));
  ASSERT_TRUE(db->FinishRun(id, RunStatus::kFailed, "boom"));
  ASSERT_EQ(db->ClaimRun(id, "h", 2, 30, kAlive, "{}", 1)->outcome, ClaimOutcome::kClaimed);
  auto run = db->GetRun(id);
  ASSERT_TRUE(run) << run.error().message;
  EXPECT_EQ(run->error, "");  // the claim clears the error, not the warnings
  EXPECT_EQ(run->warning, "checkpoint unreadable; started over; second");
  EXPECT_EQ(db->ListRuns()->at(0).warning, run->warning);
  auto missing = db->AddRunWarning(id + 99, "x");
  ASSERT_FALSE(missing);
  EXPECT_EQ(missing.error().code, ErrorCode::kNotFound);
}

TEST(Database, MeasuredTagsReplaceEarlierMeasurements) {
  auto db = Database::Open(":memory:");
  ASSERT_TRUE(db);
  ASSERT_TRUE(db->StoreMeasuredTags(
      {{"dmc/cartpole-swingup", "nonzero_reward_fraction", 0.5, 2, 0, "{}"}}));
  ASSERT_TRUE(db->StoreMeasuredTags(
      {{"dmc/cartpole-swingup", "nonzero_reward_fraction", 0.9, 4, 1, "{}"}}));
  auto tags = db->MeasuredTags();
  ASSERT_TRUE(tags);
  ASSERT_EQ(tags->size(), 1u);
  EXPECT_DOUBLE_EQ((*tags)[0].value, 0.9);
  EXPECT_EQ((*tags)[0].episodes, 4);
}

TEST(Database, EnsureRunIsIdempotentOnTheNaturalKey) {
  auto db = Database::Open(":memory:");
  ASSERT_TRUE(db);
  auto a = db->EnsureRun(Spec(0));
  auto b = db->EnsureRun(Spec(0));
  auto c = db->EnsureRun(Spec(1));
  auto d = db->EnsureRun(Spec(0, R"({"budget":4000})"));
  ASSERT_TRUE(a && b && c && d);
  EXPECT_EQ(*a, *b);
  EXPECT_NE(*a, *c);
  EXPECT_NE(*a, *d);
  auto runs = db->ListRuns();
  ASSERT_TRUE(runs);
  EXPECT_EQ(runs->size(), 3u);
  EXPECT_EQ((*runs)[0].status, RunStatus::kPending);
  EXPECT_EQ((*runs)[0].config_hash, ConfigHash(R"({"budget":2000})"));
}

TEST(Database, EpisodesAreIdempotentAndOrdered) {
  auto db = Database::Open(":memory:");
  ASSERT_TRUE(db);
  const int64_t id = *db->EnsureRun(Spec(0));
  ASSERT_TRUE(db->AppendEpisodes(id, {Episode("train", 0, 10.0), Episode("eval", 0, 5.0)}));
  // A retried write of the same episode keeps the first copy: no duplicate, no overwrite.
  ASSERT_TRUE(db->AppendEpisodes(id, {Episode("train", 0, 99.0), Episode("train", 1, 11.0)}));
  auto eps = db->Episodes(id);
  ASSERT_TRUE(eps);
  ASSERT_EQ(eps->size(), 3u);
  EXPECT_EQ((*eps)[0].phase, Phase::kTrain);
  EXPECT_DOUBLE_EQ((*eps)[0].episode_return, 10.0);
  EXPECT_EQ((*eps)[0].eval_step, -1);
  EXPECT_EQ((*eps)[1].index, 1);
  EXPECT_EQ((*eps)[2].phase, Phase::kEval);
  EXPECT_EQ((*eps)[2].eval_step, 1000);
  ASSERT_TRUE(db->DiscardEpisodes(id));
  EXPECT_TRUE(db->Episodes(id)->empty());
}

TEST(Database, NonFiniteReturnsAreRefusedWholeBatch) {
  auto db = Database::Open(":memory:");
  ASSERT_TRUE(db);
  const int64_t id = *db->EnsureRun(Spec(0));
  for (const double bad : {std::nan(""), HUGE_VAL, -HUGE_VAL}) {
    const auto st = db->AppendEpisodes(id, {Episode("train", 0, 1.0), Episode("train", 1, bad)});
    ASSERT_FALSE(st);
    EXPECT_EQ(st.error().code, eh::ErrorCode::kInvalidArgument);
    EXPECT_NE(st.error().message.find("not a finite number"), std::string::npos);
  }
  EXPECT_TRUE(db->Episodes(id)->empty()) << "the finite episode of a refused batch was stored";
}

TEST(Database, ClaimingFollowsOwnershipRules) {
  auto db = Database::Open(":memory:");
  ASSERT_TRUE(db);
  const int64_t id = *db->EnsureRun(Spec(0));
  EXPECT_EQ(db->ClaimRun(id, "h", 100, 30, kAlive, "{}", 1)->outcome, ClaimOutcome::kClaimed);
  // A live owner with a fresh heartbeat keeps the run.
  EXPECT_EQ(db->ClaimRun(id, "h", 200, 30, kAlive, "{}", 1)->outcome, ClaimOutcome::kBusy);
  // The same process may reclaim its own run.
  EXPECT_EQ(db->ClaimRun(id, "h", 100, 30, kAlive, "{}", 1)->outcome, ClaimOutcome::kClaimed);
  // A dead owner (kill -9) is taken over at once.
  EXPECT_EQ(db->ClaimRun(id, "h", 200, 30, kDead, "{}", 1)->outcome, ClaimOutcome::kClaimed);
  // A stale heartbeat is taken over even if the owner looks alive (another host).
  ASSERT_TRUE(db->Query("SELECT 1"));
  EXPECT_EQ(db->ClaimRun(id, "other", 300, -1, kAlive, "{}", 1)->outcome, ClaimOutcome::kClaimed);
  auto run = db->GetRun(id);
  EXPECT_EQ(run->host, "other");
  EXPECT_EQ(run->pid, 300);
  EXPECT_EQ(run->attempts, 4);
  ASSERT_TRUE(db->FinishRun(id, RunStatus::kDone, ""));
  EXPECT_EQ(db->ClaimRun(id, "h", 400, 30, kDead, "{}", 1)->outcome, ClaimOutcome::kDone);
  // Failed runs are retried by the next claim, and the error is cleared.
  const int64_t id2 = *db->EnsureRun(Spec(1));
  ASSERT_TRUE(db->FinishRun(id2, RunStatus::kFailed, "agent: boom"));
  EXPECT_EQ(db->GetRun(id2)->error, "agent: boom");
  EXPECT_EQ(db->ClaimRun(id2, "h", 1, 30, kAlive, "{}", 1)->outcome, ClaimOutcome::kClaimed);
  EXPECT_EQ(db->GetRun(id2)->error, "");
  EXPECT_EQ(db->GetRun(id2)->status, RunStatus::kRunning);
}

TEST(Database, AnOwnersWritesAreRefusedOnceItsRunIsClaimedAgain) {
  auto db = Database::Open(":memory:");
  ASSERT_TRUE(db);
  const int64_t id = *db->EnsureRun(Spec(0));
  const auto first = *db->ClaimRun(id, "h", 100, 30, kAlive, "{}", 1);
  ASSERT_EQ(first.outcome, ClaimOutcome::kClaimed);
  EXPECT_EQ(first.lease.run_id, id);
  EXPECT_EQ(first.lease.attempt, 1);
  const EpisodeRecord e0{id, Phase::kTrain, 0, -1, 1000, 1.0, 1000, 0.1};
  ASSERT_TRUE(db->AppendEpisodes(first.lease, {e0}));
  ASSERT_TRUE(db->Heartbeat(first.lease));
  CheckpointRecord cp;
  cp.run_id = id;
  cp.env_steps = 1000;
  cp.path = "p";
  cp.train_episodes = 1;
  cp.eval_episodes = 0;
  ASSERT_TRUE(db->RecordCheckpoint(first.lease, cp));
  // Its heartbeat went stale (the owner was stopped): another process takes the run over.
  const auto second = *db->ClaimRun(id, "other", 300, -1, kAlive, "{}", 1);
  ASSERT_EQ(second.outcome, ClaimOutcome::kClaimed);
  EXPECT_EQ(second.lease.attempt, 2);
  const auto before = *db->GetRun(id);
  // Every write the first owner makes from now on is refused, and changes nothing.
  const EpisodeRecord e1{id, Phase::kTrain, 1, -1, 2000, 2.0, 1000, 0.1};
  const auto busy = [](const Status& st) {
    return !st && st.error().code == ErrorCode::kBusy &&
           st.error().message.find(
               "claimed again (attempt 2) after this process's claim "
               "(attempt 1)") != std::string::npos;
  };
  EXPECT_TRUE(busy(db->AppendEpisodes(first.lease, {e1})));
  EXPECT_TRUE(busy(db->Heartbeat(first.lease)));
  EXPECT_TRUE(busy(db->FinishRun(first.lease, RunStatus::kPending, "interrupted")));
  EXPECT_TRUE(busy(db->AddRunWarning(first.lease, "late")));
  EXPECT_TRUE(busy(db->TruncateEpisodes(first.lease, 0, 0)));
  EXPECT_TRUE(busy(db->DiscardEpisodes(first.lease)));
  EXPECT_TRUE(busy(db->DropCheckpoints(first.lease)));
  EXPECT_TRUE(busy(db->CheckLease(first.lease)));
  cp.env_steps = 2000;
  auto late_cp = db->RecordCheckpoint(first.lease, cp);
  ASSERT_FALSE(late_cp);
  EXPECT_EQ(late_cp.error().code, ErrorCode::kBusy);
  const auto after = *db->GetRun(id);
  EXPECT_EQ(after.status, RunStatus::kRunning);
  EXPECT_EQ(after.host, "other");
  EXPECT_EQ(after.error, "");
  EXPECT_EQ(after.warning, before.warning);
  EXPECT_EQ(after.heartbeat, before.heartbeat);
  ASSERT_EQ(db->Episodes(id)->size(), 1u);
  EXPECT_EQ(db->Episodes(id)->at(0).episode_return, 1.0);
  ASSERT_EQ(db->Checkpoints(id)->size(), 1u);
  EXPECT_EQ(db->Checkpoints(id)->at(0).env_steps, 1000);
  // The new owner's writes go through; unfenced writes (by run id) always do.
  EXPECT_TRUE(db->CheckLease(second.lease));
  EXPECT_TRUE(db->AppendEpisodes(second.lease, {e1}));
  EXPECT_TRUE(db->FinishRun(second.lease, RunStatus::kDone, ""));
  EXPECT_TRUE(db->AddRunWarning(id, "by id"));
  EXPECT_EQ(db->Episodes(id)->size(), 2u);
}

TEST(Database, MissingRunsAreNotFound) {
  auto db = Database::Open(":memory:");
  ASSERT_TRUE(db);
  auto r = db->GetRun(42);
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, ErrorCode::kNotFound);
  EXPECT_FALSE(db->ClaimRun(42, "h", 1, 30, kAlive, "{}", 1));
}

class FileDatabase : public ::testing::Test {
 protected:
  const eh::testing::TempFolder folder_{"eh_db_test_"};
  const std::string dir_ = folder_.path().string();
  const std::string path_ = dir_ + "/results.db";
};

TEST_F(FileDatabase, ReadOnlyConnectionsCannotWrite) {
  {
    auto rw = Database::Open(path_);
    ASSERT_TRUE(rw);
    ASSERT_TRUE(rw->EnsureRun(Spec(0)));
  }
  auto ro = Database::Open(path_, OpenMode::kReadOnly);
  ASSERT_TRUE(ro) << ro.error().message;
  EXPECT_FALSE(ro->Query("DELETE FROM runs"));
  EXPECT_FALSE(ro->Query("ATTACH DATABASE '" + dir_ + "/evil.db' AS e"));
  EXPECT_NE(access((dir_ + "/evil.db").c_str(), F_OK), 0);
  auto n = ro->Query("SELECT COUNT(*) FROM runs");
  ASSERT_TRUE(n);
  EXPECT_EQ(std::get<int64_t>(n->rows[0][0]), 1);
  auto missing = Database::Open(dir_ + "/nope.db", OpenMode::kReadOnly);
  ASSERT_FALSE(missing);
  EXPECT_EQ(missing.error().code, ErrorCode::kNotFound);
}

TEST_F(FileDatabase, ReadOnlyQueriesGetNoPointersAndStopAtTheirLimits) {
  ASSERT_TRUE(Database::Open(path_));
  auto ro = Database::Open(path_, OpenMode::kReadOnly);
  ASSERT_TRUE(ro) << ro.error().message;
  // fts3_tokenizer('simple') would hand out libsqlite3's address; load_extension runs a file.
  for (const std::string sql : {"SELECT hex(fts3_tokenizer('simple'))",
                                "SELECT fts3_tokenizer('simple', x'0000000000000000')",
                                "SELECT load_extension('/nonexistent.so')"}) {
    auto r = ro->Query(sql);
    ASSERT_FALSE(r) << sql;
    EXPECT_EQ(r.error().code, ErrorCode::kDatabase) << sql;
  }
  // A recursive CTE that would run until killed stops at the time limit, with a message.
  const std::string forever =
      "WITH RECURSIVE n(i) AS (SELECT 1 UNION ALL SELECT i + 1 FROM n) SELECT max(i) FROM n";
  auto slow = ro->Query(forever, {0.2, 0, 0});
  ASSERT_FALSE(slow);
  EXPECT_NE(slow.error().message.find("longer than 0.2 s"), std::string::npos)
      << slow.error().message;
  // Rows are handed over as they come, and the row and byte limits stop a query that goes on.
  const std::string counting =
      "WITH RECURSIVE n(i) AS (SELECT 1 UNION ALL SELECT i + 1 FROM n) SELECT i, 'xxxxxxxx' FROM n";
  int64_t seen = 0;
  auto rows = ro->QueryEach(
      counting, {10, 1000, 0}, [](const std::vector<std::string>&) {},
      [&seen](std::vector<Cell>&&) { ++seen; });
  ASSERT_FALSE(rows);
  EXPECT_NE(rows.error().message.find("more than 1000 rows"), std::string::npos);
  EXPECT_EQ(seen, 1000);
  auto bytes = ro->Query(counting, {10, 0, 1600});
  ASSERT_FALSE(bytes);
  EXPECT_NE(bytes.error().message.find("more than 1600 bytes"), std::string::npos);
  // Within its limits a query answers as ever.
  auto ok = ro->Query("SELECT 1 + 1", {1, 1, 100});
  ASSERT_TRUE(ok) << ok.error().message;
  EXPECT_EQ(std::get<int64_t>(ok->rows[0][0]), 2);
}

TEST_F(FileDatabase, MigratesAnOlderSchemaKeepingItsRows) {
  {
    // A database as the first release wrote it: migration 1 only.
    SQLite::Database raw(path_, SQLite::OPEN_READWRITE | SQLite::OPEN_CREATE);
    raw.exec(Migrations().at(0).sql);
    raw.exec("PRAGMA user_version = 1");
    raw.exec(
        "INSERT INTO runs (config_hash, seed, agent, agent_version, task, distractor, centring, "
        "augmentation, budget_steps, eval_every, eval_episodes, config_json, created_at) VALUES "
        "('abc', 0, 'random', '1', 'dmc/cartpole-swingup', 'none', 'centred', 'none', 1000, 0, 1, "
        "'{}', 0)");
  }
  auto db = Database::Open(path_);
  ASSERT_TRUE(db) << db.error().message;
  EXPECT_EQ(*db->SchemaVersion(), CurrentSchemaVersion());
  EXPECT_EQ(db->ListRuns()->size(), 1u);
  EXPECT_TRUE(db->MeasuredTags());
  // A read-only connection refuses an old file instead of migrating it.
  {
    SQLite::Database raw(path_, SQLite::OPEN_READWRITE);
    raw.exec("PRAGMA user_version = 1");
  }
  auto ro = Database::Open(path_, OpenMode::kReadOnly);
  ASSERT_FALSE(ro);
  EXPECT_NE(ro.error().message.find("schema version 1"), std::string::npos);
}

// The column names of `table`, in order.
std::vector<std::string> Columns(Database& db, const std::string& table) {
  std::vector<std::string> out;
  auto r = db.Query("SELECT name FROM pragma_table_info('" + table + "')");
  EXPECT_TRUE(r) << r.error().message;
  if (r) {
    for (const auto& row : r->rows) out.push_back(std::get<std::string>(row[0]));
  }
  return out;
}

TEST_F(FileDatabase, MigratesAVersion4CheckpointToEnvStepsWithUnknownEpisodeCounts) {
  {
    // A database as version 4 wrote it, with one run and the checkpoint after its evaluation.
    SQLite::Database raw(path_, SQLite::OPEN_READWRITE | SQLite::OPEN_CREATE);
    for (const auto& m : Migrations()) {
      if (m.version > 4) break;
      raw.exec(m.sql);
    }
    raw.exec("PRAGMA user_version = 4");
    raw.exec(
        "INSERT INTO runs (id, config_hash, seed, agent, agent_version, task, distractor, "
        "centring, augmentation, budget_steps, eval_every, eval_episodes, config_json, "
        "created_at) VALUES (1, 'abc', 0, 'py', '1', 'ext/game', 'none', 'centred', 'none', 400, "
        "200, 1, '{}', 0)");
    raw.exec(
        "INSERT INTO checkpoints (run_id, eval_step, path, created_at) VALUES "
        "(1, 200, '/x.db.checkpoints/run-1/step-200', 12.5)");
  }
  auto db = Database::Open(path_);
  ASSERT_TRUE(db) << db.error().message;
  EXPECT_EQ(*db->SchemaVersion(), CurrentSchemaVersion());
  EXPECT_EQ(Columns(*db, "checkpoints"),
            (std::vector<std::string>{"run_id", "env_steps", "path", "created_at", "train_episodes",
                                      "eval_episodes", "bytes", "write_s"}));
  // Versions 5 and 7 added runs columns: warning, then agent_files.
  const auto runs_columns = Columns(*db, "runs");
  ASSERT_GE(runs_columns.size(), 2u);
  EXPECT_EQ(runs_columns[runs_columns.size() - 2], "warning");
  EXPECT_EQ(runs_columns.back(), "agent_files");
  // A migrated file has the columns a new one has.
  auto fresh = Database::Open(":memory:");
  ASSERT_TRUE(fresh);
  EXPECT_EQ(Columns(*db, "checkpoints"), Columns(*fresh, "checkpoints"));
  EXPECT_EQ(Columns(*db, "runs"), Columns(*fresh, "runs"));
  auto old = db->LatestCheckpoint(1);
  ASSERT_TRUE(old) << old.error().message;
  ASSERT_TRUE(old->has_value());
  EXPECT_EQ((*old)->env_steps, 200);
  EXPECT_EQ((*old)->path, "/x.db.checkpoints/run-1/step-200");
  EXPECT_EQ((*old)->train_episodes, -1);
  EXPECT_EQ((*old)->eval_episodes, -1);
  EXPECT_EQ((*old)->bytes, 0);
  EXPECT_DOUBLE_EQ((*old)->write_s, 0);
  EXPECT_DOUBLE_EQ((*old)->created_at, 12.5);
  EXPECT_EQ(db->GetRun(1)->warning, "");
  // The next checkpoint replaces it, keyed by env steps.
  auto dropped = db->RecordCheckpoint(Checkpoint(1, 400, "/x.db.checkpoints/run-1/step-400"));
  ASSERT_TRUE(dropped) << dropped.error().message;
  EXPECT_EQ(*dropped, (std::vector<int64_t>{200}));
  // And a read-only connection reads the migrated file.
  auto ro = Database::Open(path_, OpenMode::kReadOnly);
  ASSERT_TRUE(ro) << ro.error().message;
  EXPECT_EQ((*ro->LatestCheckpoint(1))->env_steps, 400);
}

TEST_F(FileDatabase, RefusesASchemaFromTheFuture) {
  {
    auto rw = Database::Open(path_);
    ASSERT_TRUE(rw);
    ASSERT_TRUE(rw->Query("PRAGMA user_version = 999"));
  }
  auto again = Database::Open(path_);
  ASSERT_FALSE(again);
  EXPECT_NE(again.error().message.find("newer"), std::string::npos);
}

TEST_F(FileDatabase, ConcurrentWritersNeverSeeLockedErrors) {
  ASSERT_TRUE(Database::Open(path_));
  // Four connections hammer the same file with planning, claims and episode writes.
  std::vector<std::thread> threads;
  std::vector<std::string> errors(4);
  for (int t = 0; t < 4; ++t) {
    threads.emplace_back([&, t] {
      auto db = Database::Open(path_);
      if (!db) {
        errors[static_cast<size_t>(t)] = db.error().message;
        return;
      }
      for (int i = 0; i < 25; ++i) {
        auto id = db->EnsureRun(Spec(i));
        if (!id) {
          errors[static_cast<size_t>(t)] = id.error().message;
          return;
        }
        (void)db->ClaimRun(*id, "h", t, 30, kAlive, "{}", 1);
        auto st = db->AppendEpisodes(*id, {Episode("train", t, 1.0 * t)});
        if (!st) {
          errors[static_cast<size_t>(t)] = st.error().message;
          return;
        }
      }
    });
  }
  for (auto& th : threads) th.join();
  for (const auto& e : errors) EXPECT_EQ(e, "");
  auto db = Database::Open(path_);
  EXPECT_EQ(std::get<int64_t>(db->Query("SELECT COUNT(*) FROM runs")->rows[0][0]), 25);
  EXPECT_EQ(std::get<int64_t>(db->Query("SELECT COUNT(*) FROM episodes")->rows[0][0]), 100);
}

TEST_F(FileDatabase, ConnectionsCreatingTheSameFileAtOnceAllOpenIt) {
  // Two identical commands started together both find no file, or an empty one, and race to
  // choose its journal mode and create its schema; neither may fail for the other's lock.
  for (int round = 0; round < 40; ++round) {
    for (const char* suffix : {"", "-wal", "-shm"}) unlink((path_ + suffix).c_str());
    std::atomic<int> ready{0};
    std::vector<std::thread> threads;
    std::vector<std::string> errors(4);
    for (int t = 0; t < 4; ++t) {
      threads.emplace_back([&, t] {
        ++ready;
        while (ready.load() < 4) {
        }
        auto db = Database::Open(path_);
        if (!db)
          errors[static_cast<size_t>(t)] = db.error().message;
        else if (auto id = db->EnsureRun(Spec(t)); !id)
          errors[static_cast<size_t>(t)] = id.error().message;
      });
    }
    for (auto& th : threads) th.join();
    for (const auto& e : errors) ASSERT_EQ(e, "") << "round " << round;
    auto db = Database::Open(path_);
    ASSERT_TRUE(db);
    EXPECT_EQ(std::get<int64_t>(db->Query("SELECT COUNT(*) FROM runs")->rows[0][0]), 4);
    EXPECT_EQ(std::get<std::string>(db->Query("PRAGMA journal_mode")->rows[0][0]), "wal");
  }
}

}  // namespace
}  // namespace eh::db

namespace eh::db {
namespace {

ImportedRun Imported(int64_t seed, double score, int64_t line) {
  ImportedRun r;
  r.spec = Spec(seed, R"({"imported":true,"source":"paper"})");
  r.spec.agent = "der";
  r.spec.task = "ale/Pong";
  r.spec.source = "import:paper";
  r.spec.eval_episodes = 1;
  r.score = score;
  r.family = "Baseline-v0";
  r.line = line;
  return r;
}

TEST(DatabaseImport, StoresDoneRunsWithOneEvalEpisodeAndTheFamily) {
  auto db = Database::Open(":memory:");
  ASSERT_TRUE(db);
  auto id = db->ImportRuns({0, "paper", "t.csv", "csv", 0, 0},
                           {Imported(0, 3.5, 2), Imported(1, 4.0, 3)});
  ASSERT_TRUE(id) << id.error().message;
  auto runs = db->ListRuns();
  ASSERT_EQ(runs->size(), 2u);
  EXPECT_EQ((*runs)[0].status, RunStatus::kDone);
  EXPECT_EQ((*runs)[0].spec.source, "import:paper");
  auto eps = db->Episodes((*runs)[1].id);
  ASSERT_EQ(eps->size(), 1u);
  EXPECT_EQ((*eps)[0].phase, Phase::kEval);
  EXPECT_DOUBLE_EQ((*eps)[0].episode_return, 4.0);
  auto agents = db->Agents();
  ASSERT_EQ(agents->size(), 1u);
  EXPECT_EQ((*agents)[0].family, "Baseline-v0");
  auto imports = db->Imports();
  ASSERT_EQ(imports->size(), 1u);
  EXPECT_EQ((*imports)[0].rows, 2);
  EXPECT_EQ((*imports)[0].source, "paper");
}

TEST(DatabaseImport, ADuplicateRunAbortsTheWholeImport) {
  auto db = Database::Open(":memory:");
  ASSERT_TRUE(db);
  ASSERT_TRUE(db->ImportRuns({0, "paper", "a.csv", "csv", 0, 0}, {Imported(0, 1.0, 2)}));
  auto again = db->ImportRuns({0, "paper", "b.csv", "csv", 0, 0},
                              {Imported(5, 1.0, 2), Imported(0, 2.0, 3)});
  ASSERT_FALSE(again);
  EXPECT_EQ(again.error().code, ErrorCode::kInvalidArgument);
  EXPECT_NE(again.error().message.find("line 3"), std::string::npos) << again.error().message;
  EXPECT_EQ(db->ListRuns()->size(), 1u);  // seed 5 was rolled back with the rest
  EXPECT_EQ(db->Imports()->size(), 1u);
}

TEST(DatabaseImport, AVersion2FileMigratesAdditively) {
  const eh::testing::TempFolder dir("eh_db_v2_");
  const std::string path = (dir.path() / "v2.db").string();
  {
    // A file as a v2 build left it: migrations 1 and 2 only, with one run.
    SQLite::Database raw(path, SQLite::OPEN_READWRITE | SQLite::OPEN_CREATE);
    for (const auto& m : Migrations()) {
      if (m.version > 2) break;
      raw.exec(m.sql);
    }
    raw.exec("PRAGMA user_version = 2");
    raw.exec(
        "INSERT INTO runs (config_hash, seed, agent, agent_version, task, distractor, centring, "
        "augmentation, budget_steps, eval_every, eval_episodes, config_json, created_at) VALUES "
        "('abc', 0, 'random', '1', 'dmc/cartpole-swingup', 'none', 'centred', 'none', 1, 1, 1, "
        "'{}', 0)");
  }
  {
    auto ro = Database::Open(path, OpenMode::kReadOnly);
    EXPECT_FALSE(ro);  // a read-only open never migrates
  }
  auto db = Database::Open(path);
  ASSERT_TRUE(db) << db.error().message;
  EXPECT_EQ(*db->SchemaVersion(), CurrentSchemaVersion());
  EXPECT_EQ(db->ListRuns()->size(), 1u);
  EXPECT_TRUE(db->Imports()->empty());
  ASSERT_TRUE(db->ImportRuns({0, "paper", "a.csv", "csv", 0, 0}, {Imported(0, 1.0, 2)}));
}

TEST(QueryJson, TextThatIsNotUtf8IsPrintedWithReplacementCharacters) {
  // SQL can make such text from a blob; `query --format json` once died on it (nlohmann::json
  // throws on dump). The bad byte becomes U+FFFD and the rest of the row is kept.
  auto db = Database::Open(":memory:");
  ASSERT_TRUE(db);
  auto r = db->Query("SELECT CAST(x'64e472' AS TEXT) AS name, 7 AS n");
  ASSERT_TRUE(r) << r.error().message;
  const std::string out = RowsJson(*r).dump();
  EXPECT_EQ(out, "[{\"n\":7,\"name\":\"d\xef\xbf\xbdr\"}]");
}

}  // namespace
}  // namespace eh::db
