#include "common/files.h"

#include <gtest/gtest.h>
#include <sys/stat.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <sstream>

#include "tests/support/temp_folder.h"

namespace eh {
namespace {

namespace fs = std::filesystem;

class AtomicWrite : public ::testing::Test {
 protected:
  void SetUp() override {
    std::ofstream(victim_) << "theirs";
    chmod(victim_.c_str(), 0600);
  }
  static std::string Text(const std::string& path) {
    std::ifstream in(path);
    std::stringstream s;
    s << in.rdbuf();
    return s.str();
  }
  const eh::testing::TempFolder folder_{"eh_files_test_"};
  const std::string dir_ = folder_.path().string();
  const std::string victim_ = dir_ + "/victim";
};

TEST_F(AtomicWrite, WritesTheFileWithItsModeAndLeavesNoTemporary) {
  const std::string out = dir_ + "/report.md";
  ASSERT_TRUE(WriteFileAtomically(out, "hello", 0755));
  EXPECT_EQ(Text(out), "hello");
  EXPECT_EQ(fs::status(out).permissions() & fs::perms::all,
            fs::perms::owner_all | fs::perms::group_read | fs::perms::group_exec |
                fs::perms::others_read | fs::perms::others_exec);
  for (const auto& e : fs::directory_iterator(dir_)) {
    EXPECT_EQ(e.path().filename().string().find(".tmp."), std::string::npos) << e.path();
  }
}

TEST_F(AtomicWrite, LinksPlantedAtTheOldTemporaryNameOrAtTheTargetNeverRedirectIt) {
  const std::string out = dir_ + "/report.md";
  // The name the temporary file once had (pid-based) and a link at the target itself.
  fs::create_symlink(victim_, out + ".tmp." + std::to_string(getpid()));
  fs::create_symlink(victim_, out);
  ASSERT_TRUE(WriteFileAtomically(out, "ours", 0755));
  EXPECT_EQ(Text(victim_), "theirs");
  EXPECT_EQ(fs::status(victim_).permissions() & fs::perms::all,
            fs::perms::owner_read | fs::perms::owner_write);
  EXPECT_FALSE(fs::is_symlink(out));  // the link was replaced by the file, not written through
  EXPECT_EQ(Text(out), "ours");
}

TEST_F(AtomicWrite, AWriteThatFailsPartWayLeavesTheOldFileAndNoTemporary) {
  // The fault-injection hook fails the write after half the text, as a full disk would.
  const std::string out = dir_ + "/report.md";
  std::ofstream(out) << "the old report";
  auto st =
      WriteFileAtomically(out, std::string(4096, 'x'), 0644, FolderPolicy::kMustExist, ENOSPC);
  ASSERT_FALSE(st);
  EXPECT_EQ(st.error().code, ErrorCode::kWrite);
  EXPECT_NE(st.error().message.find("cannot write " + out), std::string::npos);
  EXPECT_NE(st.error().message.find("No space left on device"), std::string::npos)
      << st.error().message;
  EXPECT_EQ(Text(out), "the old report");
  for (const auto& e : fs::directory_iterator(dir_)) {
    EXPECT_EQ(e.path().filename().string().find(".tmp."), std::string::npos) << e.path();
  }
}

TEST_F(AtomicWrite, AMissingFolderIsAnErrorWhenItMustExist) {
  auto st = WriteFileAtomically(dir_ + "/typo/report.md", "x", 0644, FolderPolicy::kMustExist);
  ASSERT_FALSE(st);
  EXPECT_EQ(st.error().code, ErrorCode::kWrite);
  EXPECT_FALSE(fs::exists(dir_ + "/typo"));
}

}  // namespace
}  // namespace eh
