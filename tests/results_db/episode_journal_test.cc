#include "results_db/episode_journal.h"

#include <gtest/gtest.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>

#include "results_db/database.h"
#include "tests/support/temp_folder.h"

namespace eh::db {
namespace {

namespace fs = std::filesystem;

class Journal : public ::testing::Test {
 protected:
  static EpisodeRecord Episode(const std::string& phase, int64_t idx, double ret) {
    EpisodeRecord e;
    e.phase = *kPhaseNames.Find(phase);
    e.index = idx;
    e.eval_step = phase == "eval" ? 1000 : -1;
    e.env_steps = 500 * (idx + 1);
    e.episode_return = ret;
    e.length = 500;
    e.wall_s = 0.125 + static_cast<double>(idx);
    return e;
  }

  int64_t NewRun(Database& db) {
    RunSpec spec;
    spec.agent = "random";
    spec.agent_version = "1";
    spec.task = "dmc/cartpole-swingup";
    spec.budget_steps = 2000;
    return *db.EnsureRun(spec);
  }

  const eh::testing::TempFolder folder_{"eh_journal_"};
  const std::string dir_ = folder_.path().string();
  const std::string db_path_ = dir_ + "/x.db";
};

TEST_F(Journal, RecordsComeBackBitForBitInOrder) {
  const std::string path = JournalPath(db_path_, 7);
  EXPECT_EQ(path, db_path_ + ".journal/run-7");
  const std::vector<EpisodeRecord> written = {Episode("train", 0, -0.0),
                                              Episode("eval", 0, 1.0 / 3.0),
                                              Episode("train", 1, -123456.789e-300)};
  {
    auto j = EpisodeJournal::Open(db_path_, 7);
    ASSERT_TRUE(j) << j.error().message;
    for (const auto& e : written) ASSERT_TRUE(j->Append(e));
  }
  EXPECT_EQ(fs::file_size(path), 3u * 72u);  // one fixed-size record per episode
  auto read = ReadJournal(path, 7);
  ASSERT_TRUE(read) << read.error().message;
  ASSERT_EQ(read->size(), written.size());
  for (size_t i = 0; i < written.size(); ++i) {
    const auto& a = (*read)[i];
    const auto& b = written[i];
    EXPECT_EQ(a.run_id, 7);
    EXPECT_EQ(a.phase, b.phase);
    EXPECT_EQ(a.index, b.index);
    EXPECT_EQ(a.eval_step, b.eval_step);
    EXPECT_EQ(a.env_steps, b.env_steps);
    EXPECT_EQ(a.length, b.length);
    EXPECT_EQ(std::signbit(a.episode_return), std::signbit(b.episode_return));
    EXPECT_EQ(a.episode_return, b.episode_return);
    EXPECT_EQ(a.wall_s, b.wall_s);
  }
}

TEST_F(Journal, AMissingFileIsEmptyAndAnInMemoryDatabaseHasNone) {
  auto read = ReadJournal(dir_ + "/nothing", 1);
  ASSERT_TRUE(read);
  EXPECT_TRUE(read->empty());
  EXPECT_EQ(JournalPath(":memory:", 1), "");
  EXPECT_EQ(JournalPath("file::memory:?cache=shared", 1), "");
  auto db = Database::Open(":memory:");
  ASSERT_TRUE(db);
  auto folded = FoldJournal(*db, ":memory:", RunLease{1, {}});
  ASSERT_TRUE(folded);
  EXPECT_EQ(*folded, 0);
  EXPECT_TRUE(RemoveJournal(":memory:", 1));
}

TEST_F(Journal, ACutLastWriteIsTheEpisodeInFlightAndIsDropped) {
  const std::string path = JournalPath(db_path_, 3);
  {
    auto j = EpisodeJournal::Open(db_path_, 3);
    ASSERT_TRUE(j);
    ASSERT_TRUE(j->Append(Episode("train", 0, 1.0)));
    ASSERT_TRUE(j->Append(Episode("train", 1, 2.0)));
  }
  fs::resize_file(path, 72 + 40);
  auto read = ReadJournal(path, 3);
  ASSERT_TRUE(read) << read.error().message;
  ASSERT_EQ(read->size(), 1u);
  EXPECT_EQ((*read)[0].episode_return, 1.0);
}

TEST_F(Journal, ADamagedOrForeignRecordIsAnErrorNamingItsOffset) {
  const std::string path = JournalPath(db_path_, 3);
  {
    auto j = EpisodeJournal::Open(db_path_, 3);
    ASSERT_TRUE(j);
    ASSERT_TRUE(j->Append(Episode("train", 0, 1.0)));
    ASSERT_TRUE(j->Append(Episode("train", 1, 2.0)));
  }
  {
    std::fstream f(path, std::ios::in | std::ios::out | std::ios::binary);
    f.seekp(72 + 45);  // a byte of the second record's return
    f.put('\x7f');
  }
  auto damaged = ReadJournal(path, 3);
  ASSERT_FALSE(damaged);
  EXPECT_EQ(damaged.error().code, ErrorCode::kDatabase);
  EXPECT_NE(damaged.error().message.find("damaged at byte 72"), std::string::npos)
      << damaged.error().message;
  // The same bytes read as another run's journal: refused, not loaded.
  fs::remove(path);
  {
    auto j = EpisodeJournal::Open(db_path_, 4);
    ASSERT_TRUE(j);
    ASSERT_TRUE(j->Append(Episode("train", 0, 1.0)));
  }
  fs::rename(JournalPath(db_path_, 4), path);
  auto foreign = ReadJournal(path, 3);
  ASSERT_FALSE(foreign);
  EXPECT_NE(foreign.error().message.find("another run"), std::string::npos);
}

TEST_F(Journal, FoldingStoresEachEpisodeOnceAndKeepsWhatWasStored) {
  auto db = Database::Open(db_path_);
  ASSERT_TRUE(db) << db.error().message;
  const int64_t id = NewRun(*db);
  ASSERT_TRUE(db->AppendEpisodes(id, {Episode("train", 0, 5.0)}));
  {
    auto j = EpisodeJournal::Open(db_path_, id);
    ASSERT_TRUE(j);
    ASSERT_TRUE(j->Append(Episode("train", 0, 99.0)));  // already stored: the stored one stays
    ASSERT_TRUE(j->Append(Episode("train", 1, 6.0)));
    ASSERT_TRUE(j->Append(Episode("eval", 0, 7.0)));
  }
  for (int pass = 0; pass < 2; ++pass) {  // folding twice changes nothing
    auto folded = FoldJournal(*db, db_path_, RunLease{id, {}});
    ASSERT_TRUE(folded) << folded.error().message;
    EXPECT_EQ(*folded, 3);
    auto stored = db->Episodes(id);
    ASSERT_TRUE(stored);
    ASSERT_EQ(stored->size(), 3u);
    double sum = 0;
    for (const auto& e : *stored) sum += e.episode_return;
    EXPECT_EQ(sum, 5.0 + 6.0 + 7.0);
  }
  ASSERT_TRUE(RemoveJournal(db_path_, id));
  EXPECT_FALSE(fs::exists(JournalPath(db_path_, id)));
  EXPECT_FALSE(fs::exists(db_path_ + ".journal"));  // the folder goes with its last journal
  EXPECT_TRUE(RemoveJournal(db_path_, id));         // removing twice is fine
}

TEST_F(Journal, AFolderThatCannotBeWrittenIsAWriteError) {
  if (geteuid() == 0) {
    // root ignores permission bits: a path through a regular file fails for everyone.
    std::ofstream(dir_ + "/file") << "x";
    auto j = EpisodeJournal::Open(dir_ + "/file/x.db", 1);
    ASSERT_FALSE(j);
    EXPECT_EQ(j.error().code, ErrorCode::kWrite);
    return;
  }
  fs::create_directory(dir_ + "/ro");
  chmod((dir_ + "/ro").c_str(), 0555);
  auto j = EpisodeJournal::Open(dir_ + "/ro/x.db", 1);
  chmod((dir_ + "/ro").c_str(), 0755);
  ASSERT_FALSE(j);
  EXPECT_EQ(j.error().code, ErrorCode::kWrite);
  EXPECT_NE(j.error().message.find("episode journal"), std::string::npos);
}

}  // namespace
TEST_F(Journal, ALinkPlantedAtTheJournalIsNeverAppendedTo) {
  const std::string victim = dir_ + "/victim";
  std::ofstream(victim) << "theirs";
  fs::create_directories(db_path_ + ".journal");
  fs::create_symlink(victim, JournalPath(db_path_, 1));
  auto j = EpisodeJournal::Open(db_path_, 1);
  ASSERT_FALSE(j);
  EXPECT_EQ(j.error().code, ErrorCode::kWrite);
  EXPECT_EQ(fs::file_size(victim), 6u);
  // A planted folder link is refused before anything is opened through it.
  fs::create_directory(dir_ + "/elsewhere");
  fs::create_directory_symlink(dir_ + "/elsewhere", dir_ + "/b.db.journal");
  EXPECT_FALSE(EpisodeJournal::Open(dir_ + "/b.db", 1));
  EXPECT_TRUE(fs::is_empty(dir_ + "/elsewhere"));
}

}  // namespace eh::db
