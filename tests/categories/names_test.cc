#include "common/names.h"

#include <gtest/gtest.h>

namespace eh {
namespace {

TEST(EditDistance, CountsEditsCaseInsensitively) {
  EXPECT_EQ(EditDistance("kitten", "sitting"), 3);
  EXPECT_EQ(EditDistance("C8", "c8"), 0);
  EXPECT_EQ(EditDistance("", "abc"), 3);
}

TEST(NearestName, FindsTyposAndUnqualifiedTaskNames) {
  const std::vector<std::string> names = {"dmc/cartpole-swingup", "dmc/cheetah-run", "ale/Alien"};
  EXPECT_EQ(NearestName("cartpole-swingup", names), "dmc/cartpole-swingup");
  EXPECT_EQ(NearestName("dmc/cheeta-run", names), "dmc/cheetah-run");
  EXPECT_EQ(NearestName("zzzzzzzzzzzz", names), std::nullopt);
}

TEST(UnknownNameMessage, SuggestsOrListsKnownNames) {
  EXPECT_EQ(UnknownNameMessage("agent", "randm", {"random"}),
            "unknown agent 'randm' (did you mean 'random'?)");
  EXPECT_EQ(UnknownNameMessage("agent", "qqqqqqqq", {"random", "sac"}),
            "unknown agent 'qqqqqqqq'; known: random, sac");
}

}  // namespace
}  // namespace eh
