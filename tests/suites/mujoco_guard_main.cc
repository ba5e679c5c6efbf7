// main() of suites_tests: Google Test with a listener that notes every test during which
// MuJoCo's error trap counted a message (suites/mujoco/error_trap.h). A listener cannot fail a
// test that has ended, so the program fails instead: it lists those tests and exits 1, which
// ctest (one test per process) reports as that test's failure.
#include <gtest/gtest.h>

#include <cstdint>
#include <cstdio>
#include <string>
#include <vector>

#include "suites/mujoco/error_trap.h"
#include "tests/suites/mujoco_guard.h"

namespace eh::suites::testing {
namespace {

bool g_expected = false;  // the running test expects MuJoCo messages

class MujocoMessageGuard final : public ::testing::EmptyTestEventListener {
 public:
  void OnTestStart(const ::testing::TestInfo& /*info*/) override {
    g_expected = false;
    mujoco::InstallErrorTrap();
    start_ = mujoco::TrappedMessageCount();
  }

  void OnTestEnd(const ::testing::TestInfo& info) override {
    const uint64_t count = mujoco::TrappedMessageCount() - start_;
    if (count == 0 || g_expected) return;
    std::string name = std::string(info.test_suite_name()) + "." + info.name();
    const auto warning = mujoco::TrappedWarning();
    const auto error = mujoco::TrappedError();
    std::string last = error ? "error: " + *error : warning ? "warning: " + *warning : "";
    std::printf("[ MUJOCO   ] %s: MuJoCo reported %llu message(s)%s%s\n", name.c_str(),
                static_cast<unsigned long long>(count), last.empty() ? "" : "; last ",
                last.c_str());
    offenders_.push_back(std::move(name));
  }

  const std::vector<std::string>& offenders() const { return offenders_; }

 private:
  uint64_t start_ = 0;
  std::vector<std::string> offenders_;
};

}  // namespace

void ExpectMujocoMessagesInThisTest() { g_expected = true; }

}  // namespace eh::suites::testing

int main(int argc, char** argv) {
  ::testing::InitGoogleTest(&argc, argv);
  auto* guard = new eh::suites::testing::MujocoMessageGuard;  // owned by gtest's listener list
  ::testing::UnitTest::GetInstance()->listeners().Append(guard);
  const int rc = RUN_ALL_TESTS();
  if (!guard->offenders().empty()) {
    std::printf(
        "[ MUJOCO   ] %zu test(s) made MuJoCo report errors or warnings; call "
        "ExpectMujocoMessagesInThisTest() in a test that does so on purpose\n",
        guard->offenders().size());
    return 1;
  }
  return rc;
}
