// Shards and merge: done runs fold in by natural key, twice changes nothing, half-written or
// corrupt shards are skipped with a warning, and no episode is ever stored twice.
#include "results_db/merge.h"

#include <gtest/gtest.h>
#include <stdlib.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "results_db/database.h"
#include "tests/support/temp_folder.h"

namespace eh::db {
namespace {

namespace fs = std::filesystem;

const OwnerAlive kAlive = [](const std::string&, int64_t) { return true; };

RunSpec Spec(int64_t seed) {
  RunSpec s;
  s.agent = "random";
  s.agent_version = "1";
  s.task = "dmc/cartpole-swingup";
  s.seed = seed;
  s.budget_steps = 2000;
  s.eval_every = 0;
  s.eval_episodes = 1;
  s.config_json = R"({"budget":2000})";
  return s;
}

EpisodeRecord Episode(const std::string& phase, int64_t idx, double ret) {
  EpisodeRecord e;
  e.phase = *kPhaseNames.Find(phase);
  e.index = idx;
  e.eval_step = phase == "eval" ? 2000 : -1;
  e.env_steps = phase == "eval" ? 2000 : 1000 * (idx + 1);
  e.episode_return = ret;
  e.length = 1000;
  e.wall_s = 0.5;
  return e;
}

// Stores run `seed` in `db` with the given episodes, finished with `status` (running: left as a
// killed task leaves it).
void StoreRun(Database& db, int64_t seed, const std::vector<EpisodeRecord>& episodes,
              RunStatus status) {
  ASSERT_TRUE(db.UpsertTask({"dmc/cartpole-swingup", "dmc", "continuous", "dense", {}, 0, 1, ""}));
  ASSERT_TRUE(db.UpsertAgent({"random", "1", "none", "{}"}));
  auto id = db.EnsureRun(Spec(seed));
  ASSERT_TRUE(id) << id.error().message;
  ASSERT_EQ(db.ClaimRun(*id, "node7", 1234, 30, kAlive, "{}", 1)->outcome, ClaimOutcome::kClaimed);
  ASSERT_TRUE(db.AppendEpisodes(*id, episodes));
  if (status != RunStatus::kRunning) {
    ASSERT_TRUE(db.FinishRun(*id, status, "boom"));
  }
}

// The three episodes of a complete run (two train, one eval), returns offset by `base`.
std::vector<EpisodeRecord> Complete(double base) {
  return {Episode("train", 0, base), Episode("train", 1, base + 1), Episode("eval", 0, base + 2)};
}

int64_t Count(Database& db, const std::string& sql) {
  auto r = db.Query(sql);
  EXPECT_TRUE(r) << r.error().message;
  return r ? std::get<int64_t>(r->rows.at(0).at(0)) : -1;
}

class MergeTest : public ::testing::Test {
 protected:
  // Writes a shard file holding one run and closes it (as a finished task does).
  std::string Shard(const std::string& name, int64_t seed,
                    const std::vector<EpisodeRecord>& episodes, RunStatus status) {
    std::string path = dir_ + "/" + name;
    auto db = Database::Open(path);
    EXPECT_TRUE(db) << db.error().message;
    if (db) StoreRun(*db, seed, episodes, status);
    return path;
  }

  std::function<void(const std::string&)> Collect() {
    return [this](const std::string& w) { warnings_.push_back(w); };
  }

  const eh::testing::TempFolder folder_{"evalharness-merge-"};
  const std::string dir_ = folder_.path().string();
  std::vector<std::string> warnings_;
};

TEST_F(MergeTest, MergingTwiceChangesNothing) {
  const auto a = Shard("a.db", 0, Complete(10), RunStatus::kDone);
  const auto b = Shard("b.db", 1, Complete(20), RunStatus::kDone);
  auto target = Database::Open(":memory:");
  ASSERT_TRUE(target);
  auto first = MergeShards(*target, {a, b}, Collect());
  ASSERT_TRUE(first) << first.error().message;
  EXPECT_EQ(first->counts.added, 2);
  EXPECT_EQ(first->counts.episodes, 6);
  EXPECT_EQ(first->shards_merged, 2);
  EXPECT_TRUE(warnings_.empty());
  auto second = MergeShards(*target, {a, b}, Collect());
  ASSERT_TRUE(second);
  EXPECT_EQ(second->counts.added, 0);
  EXPECT_EQ(second->counts.already_done, 2);
  EXPECT_EQ(second->counts.episodes, 0);
  EXPECT_EQ(Count(*target, "SELECT COUNT(*) FROM runs WHERE status = 'done'"), 2);
  EXPECT_EQ(Count(*target, "SELECT COUNT(*) FROM episodes"), 6);
  EXPECT_EQ(Count(*target, "SELECT COUNT(*) FROM tasks"), 1);
  EXPECT_EQ(Count(*target, "SELECT COUNT(*) FROM agents"), 1);
  // The merged rows keep what the task recorded, and the returns are the shard's.
  auto runs = target->ListRuns();
  ASSERT_TRUE(runs);
  ASSERT_EQ(runs->size(), 2u);
  EXPECT_EQ((*runs)[0].host, "node7");
  EXPECT_EQ((*runs)[0].attempts, 1);
  EXPECT_EQ((*runs)[0].config_hash, ConfigHash(Spec(0).config_json));
  auto episodes = target->Episodes((*runs)[1].id);
  ASSERT_TRUE(episodes);
  ASSERT_EQ(episodes->size(), 3u);
  EXPECT_EQ((*episodes)[0].phase, Phase::kTrain);
  EXPECT_DOUBLE_EQ((*episodes)[0].episode_return, 20);
}

TEST_F(MergeTest, KilledTasksShardIsSkippedWithAWarning) {
  const auto killed = Shard("killed.db", 0, {Episode("train", 0, 1)}, RunStatus::kRunning);
  const auto failed = Shard("failed.db", 1, {}, RunStatus::kFailed);
  const auto good = Shard("good.db", 2, Complete(5), RunStatus::kDone);
  auto target = Database::Open(":memory:");
  ASSERT_TRUE(target);
  auto s = MergeShards(*target, {killed, failed, good}, Collect());
  ASSERT_TRUE(s) << s.error().message;
  EXPECT_EQ(s->counts.added, 1);
  EXPECT_EQ(s->runs_unfinished, 2);
  ASSERT_EQ(warnings_.size(), 2u);
  EXPECT_NE(warnings_[0].find("killed.db"), std::string::npos) << warnings_[0];
  EXPECT_NE(warnings_[0].find("running"), std::string::npos) << warnings_[0];
  EXPECT_NE(warnings_[1].find("failed: boom"), std::string::npos) << warnings_[1];
  EXPECT_EQ(Count(*target, "SELECT COUNT(*) FROM runs"), 1);
  EXPECT_EQ(Count(*target, "SELECT COUNT(*) FROM episodes"), 3);
}

TEST_F(MergeTest, CorruptTruncatedAndEmptyShardsAreSkipped) {
  const auto good = Shard("good.db", 0, Complete(1), RunStatus::kDone);
  // A copy of a bigger shard cut in half: the header promises pages that are not there.
  std::vector<EpisodeRecord> many;
  for (int i = 0; i < 400; ++i) many.push_back(Episode("train", i, i));
  const auto big = Shard("big.db", 1, many, RunStatus::kDone);
  const std::string truncated = dir_ + "/truncated.db";
  fs::copy_file(big, truncated);
  fs::resize_file(truncated, fs::file_size(big) / 2);
  fs::remove(big);
  const std::string empty = dir_ + "/empty.db";
  std::ofstream(empty).close();
  const std::string garbage = dir_ + "/garbage.db";
  std::ofstream(garbage) << "this is not a database\n";
  auto target = Database::Open(":memory:");
  ASSERT_TRUE(target);
  auto s = MergeShards(*target, {empty, garbage, good, truncated}, Collect());
  ASSERT_TRUE(s) << s.error().message;
  EXPECT_EQ(s->shards_skipped, 3);
  EXPECT_EQ(s->shards_merged, 1);
  ASSERT_EQ(warnings_.size(), 3u);
  EXPECT_NE(warnings_[0].find("empty"), std::string::npos) << warnings_[0];
  EXPECT_NE(warnings_[1].find("not an SQLite database"), std::string::npos) << warnings_[1];
  EXPECT_NE(warnings_[2].find("truncated.db"), std::string::npos) << warnings_[2];
  for (const auto& w : warnings_) EXPECT_NE(w.find("skipped"), std::string::npos) << w;
  EXPECT_EQ(Count(*target, "SELECT COUNT(*) FROM runs"), 1);
}

TEST_F(MergeTest, DoneShardReplacesAnUnfinishedRunWithoutDuplicates) {
  const auto shard = Shard("s.db", 0, Complete(100), RunStatus::kDone);
  auto target = Database::Open(dir_ + "/target.db");
  ASSERT_TRUE(target);
  // The target holds the same run interrupted after one train episode with another return.
  StoreRun(*target, 0, {Episode("train", 0, -7)}, RunStatus::kRunning);
  auto s = MergeShards(*target, {shard}, Collect());
  ASSERT_TRUE(s) << s.error().message;
  EXPECT_EQ(s->counts.replaced, 1);
  EXPECT_EQ(Count(*target, "SELECT COUNT(*) FROM runs"), 1);
  EXPECT_EQ(Count(*target, "SELECT COUNT(*) FROM episodes"), 3);
  EXPECT_EQ(Count(*target, "SELECT COUNT(*) FROM episodes WHERE return = -7"), 0);
  EXPECT_EQ(Count(*target, "SELECT COUNT(*) FROM runs WHERE status = 'done'"), 1);
  // Merging again, or merging the target's own done run back, changes nothing.
  ASSERT_TRUE(MergeShards(*target, {shard}, Collect()));
  EXPECT_EQ(Count(*target, "SELECT COUNT(*) FROM episodes"), 3);
}

TEST_F(MergeTest, CheckpointRowsAndWarningsComeWithTheirRuns) {
  const std::string path = dir_ + "/shard.db";
  const std::string cp = dir_ + "/shard.db.checkpoints/run-1/step-2000";
  {
    auto db = Database::Open(path);
    ASSERT_TRUE(db);
    StoreRun(*db, 0, Complete(1), RunStatus::kDone);
    CheckpointRecord c;
    c.run_id = 1;
    c.env_steps = 2000;
    c.path = cp;
    c.train_episodes = 2;
    c.eval_episodes = 1;
    c.bytes = 12345;
    c.write_s = 0.25;
    ASSERT_TRUE(db->RecordCheckpoint(c));
    ASSERT_TRUE(db->AddRunWarning(1, "restore failed; started over"));
  }
  auto read = ReadShard(path);
  ASSERT_TRUE(read) << read.error().message;
  ASSERT_EQ(read->done.size(), 1u);
  ASSERT_EQ(read->done[0].checkpoints.size(), 1u);
  const double created_at = read->done[0].checkpoints[0].created_at;
  auto target = Database::Open(dir_ + "/target.db");
  ASSERT_TRUE(target);
  // The target holds the run unfinished, with a checkpoint of that attempt (another id first, so
  // the ids differ).
  ASSERT_TRUE(target->EnsureRun(Spec(7)));
  StoreRun(*target, 0, {Episode("train", 0, -7)}, RunStatus::kRunning);
  const int64_t id = 2;
  ASSERT_EQ(target->GetRun(id)->spec.seed, 0);
  ASSERT_TRUE(target->RecordCheckpoint({id, 1000, dir_ + "/target.db.checkpoints/old"}));
  auto s = MergeShards(*target, {path}, Collect());
  ASSERT_TRUE(s) << s.error().message;
  EXPECT_EQ(s->counts.replaced, 1);
  EXPECT_EQ(s->counts.checkpoints, 1);
  auto cps = target->Checkpoints(id);
  ASSERT_TRUE(cps) << cps.error().message;
  ASSERT_EQ(cps->size(), 1u);  // the unfinished attempt's row is gone
  const CheckpointRecord& c = (*cps)[0];
  EXPECT_EQ(c.run_id, id);  // the target's id, not the shard's
  EXPECT_EQ(c.env_steps, 2000);
  EXPECT_EQ(c.path, cp);  // still the shard's file
  EXPECT_EQ(c.train_episodes, 2);
  EXPECT_EQ(c.eval_episodes, 1);
  EXPECT_EQ(c.bytes, 12345);
  EXPECT_DOUBLE_EQ(c.write_s, 0.25);
  EXPECT_DOUBLE_EQ(c.created_at, created_at);  // the time it was written
  EXPECT_EQ(target->GetRun(id)->warning, "restore failed; started over");
  // A second merge finds the run done and writes nothing.
  auto again = MergeShards(*target, {path}, Collect());
  ASSERT_TRUE(again);
  EXPECT_EQ(again->counts.checkpoints, 0);
  EXPECT_EQ(Count(*target, "SELECT COUNT(*) FROM checkpoints"), 1);
  // A run new to the target brings its checkpoint too.
  auto fresh = Database::Open(":memory:");
  ASSERT_TRUE(fresh);
  auto added = MergeShards(*fresh, {path}, Collect());
  ASSERT_TRUE(added);
  EXPECT_EQ(added->counts.added, 1);
  EXPECT_EQ(added->counts.checkpoints, 1);
  EXPECT_EQ((*fresh->LatestCheckpoint(fresh->ListRuns()->at(0).id))->path, cp);
  EXPECT_TRUE(warnings_.empty());
}

TEST_F(MergeTest, OnlyDoneRunsAreAcceptedByMergeRuns) {
  auto target = Database::Open(":memory:");
  ASSERT_TRUE(target);
  MergedRun m;
  m.run.spec = Spec(0);
  m.run.status = RunStatus::kRunning;
  auto r = target->MergeRuns({}, {}, {}, {m});
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, ErrorCode::kInvalidArgument);
  EXPECT_EQ(Count(*target, "SELECT COUNT(*) FROM runs"), 0);
}

TEST_F(MergeTest, ImportsAreCopiedOnce) {
  const std::string path = dir_ + "/imported.db";
  {
    auto db = Database::Open(path);
    ASSERT_TRUE(db);
    ImportRecord rec{0, "paper 2021", "t.csv", "csv", 1, 0};
    ImportedRun run;
    run.spec = Spec(3);
    run.spec.source = "import:paper 2021";
    run.score = 42;
    ASSERT_TRUE(db->ImportRuns(rec, {run}));
  }
  auto target = Database::Open(":memory:");
  ASSERT_TRUE(target);
  ASSERT_TRUE(MergeShards(*target, {path}, Collect()));
  ASSERT_TRUE(MergeShards(*target, {path}, Collect()));
  EXPECT_EQ(Count(*target, "SELECT COUNT(*) FROM imports"), 1);
  EXPECT_EQ(Count(*target, "SELECT COUNT(*) FROM runs WHERE source = 'import:paper 2021'"), 1);
  EXPECT_EQ(Count(*target, "SELECT COUNT(*) FROM episodes WHERE return = 42"), 1);
}

TEST_F(MergeTest, ShardKeepsItsRollbackJournalWhenReopened) {
  const std::string path = dir_ + "/shard.db";
  auto mode = [](Database& db) {
    auto r = db.Query("PRAGMA journal_mode");
    return r ? std::get<std::string>(r->rows.at(0).at(0)) : std::string("?");
  };
  {
    auto db = Database::Open(path);
    ASSERT_TRUE(db);
    EXPECT_EQ(mode(*db), "wal");  // a new database file gets WAL
    ASSERT_TRUE(db->UseRollbackJournal());
  }
  // Reopening (as every worker connection does) keeps the rollback journal; nothing of WAL is
  // left beside the file.
  auto again = Database::Open(path);
  ASSERT_TRUE(again);
  EXPECT_EQ(mode(*again), "delete");
  StoreRun(*again, 0, Complete(1), RunStatus::kDone);
  EXPECT_FALSE(fs::exists(path + "-wal"));
  auto read = ReadShard(path);
  ASSERT_TRUE(read) << read.error().message;
  EXPECT_EQ(read->done.size(), 1u);
}

TEST_F(MergeTest, RunStatesPreferADoneCopyAnywhere) {
  const auto running = Shard("a.db", 0, {Episode("train", 0, 1)}, RunStatus::kRunning);
  const auto done = Shard("b.db", 0, Complete(1), RunStatus::kDone);
  const auto failed = Shard("c.db", 1, {}, RunStatus::kFailed);
  const std::string garbage = dir_ + "/garbage.db";
  std::ofstream(garbage) << "junk";
  auto listed = ListShards(dir_);
  ASSERT_TRUE(listed);
  EXPECT_EQ(*listed, (std::vector<std::string>{running, done, failed, garbage}));
  auto states = CollectSightedRuns("", *listed, Collect());
  ASSERT_TRUE(states) << states.error().message;
  ASSERT_EQ(states->size(), 2u);
  const RunKey k0{ConfigHash(Spec(0).config_json), 0};
  const RunKey k1{ConfigHash(Spec(1).config_json), 1};
  EXPECT_EQ(states->at(k0).run.status, RunStatus::kDone);
  EXPECT_EQ(states->at(k0).where, done);
  EXPECT_EQ(states->at(k1).run.status, RunStatus::kFailed);
  ASSERT_EQ(warnings_.size(), 1u);
  EXPECT_NE(warnings_[0].find("garbage.db"), std::string::npos);
  EXPECT_FALSE(ListShards(dir_ + "/nope"));
}

}  // namespace
}  // namespace eh::db
