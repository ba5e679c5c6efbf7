#include "results_db/layout.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>

#include "results_db/database.h"
#include "tests/support/temp_folder.h"

namespace eh::db {
namespace {

namespace fs = std::filesystem;

class Layout : public ::testing::Test {
 protected:
  void SetUp() override {
    fs::create_directory(victim_);
    std::ofstream(victim_ + "/keep") << "not the harness's";
  }
  // Whether the victim folder still holds exactly its one file, untouched.
  bool VictimIntact() const {
    size_t n = 0;
    for (const auto& e : fs::directory_iterator(victim_)) {
      (void)e;
      ++n;
    }
    std::ifstream in(victim_ + "/keep");
    std::string text;
    std::getline(in, text);
    return n == 1 && text == "not the harness's";
  }
  const eh::testing::TempFolder folder_{"eh_layout_test_"};
  const std::string dir_ = folder_.path().string();
  const std::string db_ = dir_ + "/r.db";
  const std::string victim_ = dir_ + "/victim";
};

TEST_F(Layout, EveryPathIsNamedFromTheDatabaseAndTheRun) {
  EXPECT_EQ(JournalPath(db_, 3), db_ + ".journal/run-3");
  EXPECT_EQ(RunCheckpointFolder(db_, 3), db_ + ".checkpoints/run-3");
  EXPECT_EQ(CheckpointPath(db_, 3, 8000), db_ + ".checkpoints/run-3/step-8000");
  EXPECT_EQ(LossLogPath(db_, 3), db_ + ".losses/run-3.jsonl");
  EXPECT_EQ(DefaultShardDir(db_), db_ + ".shards");
  for (const std::string mem : {":memory:", "", "file::memory:?cache=shared"}) {
    EXPECT_EQ(JournalPath(mem, 1), "");
    EXPECT_EQ(CheckpointPath(mem, 1, 1), "");
    EXPECT_EQ(LossLogPath(mem, 1), "");
  }
}

TEST_F(Layout, MakesItsFoldersAndRefusesAPlantedLinkOnTheWay) {
  ASSERT_TRUE(MakeOwnedFolder(db_, RunCheckpointFolder(db_, 1)));
  EXPECT_TRUE(fs::is_directory(db_ + ".checkpoints/run-1"));
  // `<db>.losses` planted as a link to someone else's folder: nothing is made through it.
  fs::create_directory_symlink(victim_, db_ + ".losses");
  auto through = MakeOwnedFolder(db_, db_ + ".losses");
  ASSERT_FALSE(through);
  EXPECT_EQ(through.error().code, ErrorCode::kWrite);
  EXPECT_NE(through.error().message.find("symbolic link"), std::string::npos)
      << through.error().message;
  // A link one level down (a run's folder) is refused as well.
  fs::create_directory_symlink(victim_, db_ + ".checkpoints/run-2");
  EXPECT_FALSE(MakeOwnedFolder(db_, RunCheckpointFolder(db_, 2)));
  EXPECT_TRUE(VictimIntact());
  // Folders that are not the database's are not its to make.
  EXPECT_FALSE(MakeOwnedFolder(db_, dir_ + "/elsewhere"));
  EXPECT_FALSE(fs::exists(dir_ + "/elsewhere"));
}

TEST_F(Layout, DeletesOnlyInsideItsOwnFoldersAndNeverThroughALink) {
  // A path a hostile database row could name: outside every folder of the database.
  for (const std::string& outside :
       {victim_, victim_ + "/keep", dir_, db_, db_ + ".checkpoints/../victim", db_ + ".checkpoints",
        std::string("/")}) {
    auto removed = RemoveOwned(db_, outside);
    ASSERT_FALSE(removed) << outside;
    EXPECT_EQ(removed.error().code, ErrorCode::kInvalidArgument) << outside;
  }
  EXPECT_TRUE(VictimIntact());
  // A link planted as a run's folder: deleting "inside" it would delete the victim's files.
  ASSERT_TRUE(MakeOwnedFolder(db_, db_ + ".checkpoints"));
  fs::create_directory_symlink(victim_, db_ + ".checkpoints/run-1");
  EXPECT_FALSE(RemoveOwned(db_, db_ + ".checkpoints/run-1/keep"));
  EXPECT_TRUE(VictimIntact());
  // The link itself may go (remove_all removes a link, not its target).
  EXPECT_TRUE(RemoveOwned(db_, db_ + ".checkpoints/run-1"));
  EXPECT_FALSE(fs::exists(fs::symlink_status(db_ + ".checkpoints/run-1")));
  EXPECT_TRUE(VictimIntact());
  // A real checkpoint folder with a link inside it: the folder goes, the link's target stays.
  ASSERT_TRUE(MakeOwnedFolder(db_, CheckpointPath(db_, 2, 100)));
  fs::create_directory_symlink(victim_, CheckpointPath(db_, 2, 100) + "/link");
  EXPECT_TRUE(RemoveOwned(db_, RunCheckpointFolder(db_, 2)));
  EXPECT_FALSE(fs::exists(RunCheckpointFolder(db_, 2)));
  EXPECT_TRUE(VictimIntact());
  EXPECT_TRUE(RemoveOwned(db_, CheckpointPath(db_, 9, 1)));  // nothing there: not an error
}

TEST_F(Layout, AppendingNeverFollowsALinkAtTheFileName) {
  ASSERT_TRUE(MakeOwnedFolder(db_, db_ + ".losses"));
  fs::create_symlink(victim_ + "/keep", LossLogPath(db_, 1));
  EXPECT_LT(OpenForAppendNoFollow(LossLogPath(db_, 1)), 0);
  EXPECT_EQ(errno, ELOOP);
  EXPECT_TRUE(VictimIntact());
  const int fd = OpenForAppendNoFollow(LossLogPath(db_, 2));
  ASSERT_GE(fd, 0);
  close(fd);
}

TEST_F(Layout, AShardNamedByTheHarnessIsNeverOpenedThroughALink) {
  // A dangling link at a shard's name: following it would make SQLite create its target.
  const std::string target = dir_ + "/created-elsewhere.db";
  const std::string shard = dir_ + "/run-abc-s0.db";
  fs::create_symlink(target, shard);
  auto db = Database::Open(shard, OpenMode::kReadWrite, 1000, Links::kRefuse);
  ASSERT_FALSE(db);
  EXPECT_EQ(db.error().code, ErrorCode::kDatabase);
  EXPECT_NE(db.error().message.find("symbolic link"), std::string::npos) << db.error().message;
  EXPECT_FALSE(fs::exists(target));
  // A real file opens as ever.
  EXPECT_TRUE(Database::Open(dir_ + "/real.db", OpenMode::kReadWrite, 1000, Links::kRefuse));
}

}  // namespace
}  // namespace eh::db
