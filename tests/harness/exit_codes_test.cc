#include "harness/exit_codes.h"

#include <gtest/gtest.h>

#include <cerrno>
#include <stdexcept>

#include "common/files.h"

namespace eh::harness {
namespace {

TEST(ExitCodes, AnEscapedExceptionIsAnInternalErrorNotAnAbort) {
  testing::internal::CaptureStderr();
  EXPECT_EQ(RunGuarded([]() -> int { throw std::runtime_error("boom"); }), kExitInternal);
  const std::string err = testing::internal::GetCapturedStderr();
  EXPECT_NE(err.find("evalharness: error: unexpected exception: boom"), std::string::npos) << err;
  EXPECT_EQ(RunGuarded([]() -> int { throw 42; }), kExitInternal);
  EXPECT_EQ(RunGuarded([] { return kExitBusy; }), kExitBusy);
}

TEST(ExitCodes, AFailedWriteHasItsOwnCode) {
  // /proc takes no new folders, whoever runs the test (root included).
  auto st = WriteFileAtomically("/proc/evalharness-no-such-dir/report.md", "x");
  ASSERT_FALSE(st);
  EXPECT_EQ(st.error().code, ErrorCode::kWrite);
  EXPECT_NE(st.error().message.find("/proc/evalharness-no-such-dir/report.md"), std::string::npos);
  EXPECT_EQ(ExitCodeFor(st.error()), kExitWrite);
  EXPECT_NE(ExitCodeFor(st.error()), kExitUsage);
}

}  // namespace
}  // namespace eh::harness
