// common/status.h: the propagation macros.
#include "common/status.h"

#include <gtest/gtest.h>

#include <string>

namespace eh {
namespace {

Result<int> Half(int x) {
  if (x % 2 != 0) return Fail(ErrorCode::kInvalidArgument, std::to_string(x) + " is odd");
  return x / 2;
}

Status CheckEven(int x) {
  EH_TRY(Half(x));
  return {};
}

// Halves twice, returning the first failure; `calls` counts how far it got.
Result<int> Quarter(int x, int* calls) {
  EH_ASSIGN_OR_RETURN(const int half, Half(x));
  ++*calls;
  int quarter = 0;
  EH_ASSIGN_OR_RETURN(quarter, Half(half));  // assigns an existing variable
  ++*calls;
  return quarter;
}

TEST(StatusMacros, EhTryReturnsTheErrorAndGoesOnOtherwise) {
  EXPECT_TRUE(CheckEven(4));
  const auto odd = CheckEven(3);
  ASSERT_FALSE(odd);
  EXPECT_EQ(odd.error().code, ErrorCode::kInvalidArgument);
  EXPECT_EQ(odd.error().message, "3 is odd");
}

TEST(StatusMacros, AssignOrReturnDeclaresOrAssignsTheValueOrReturnsTheError) {
  int calls = 0;
  auto q = Quarter(12, &calls);
  ASSERT_TRUE(q);
  EXPECT_EQ(*q, 3);
  EXPECT_EQ(calls, 2);
  calls = 0;
  auto stopped = Quarter(6, &calls);  // 6 → 3, then 3 is odd
  ASSERT_FALSE(stopped);
  EXPECT_EQ(stopped.error().message, "3 is odd");
  EXPECT_EQ(calls, 1);
  calls = 0;
  EXPECT_FALSE(Quarter(5, &calls));
  EXPECT_EQ(calls, 0);
}

}  // namespace
}  // namespace eh
