#include "agents/common/loss_means.h"

#include <gtest/gtest.h>

namespace eh::agents {
namespace {

TEST(LossMeans, EachTermIsAveragedOverTheUpdatesThatReportedItAndTakeStartsOver) {
  LossMeans m;
  EXPECT_TRUE(m.Take().empty());  // no update, no report
  m.BeginUpdate();
  m.Add("critic", 1.0);
  m.Add("actor", -2.0);
  m.BeginUpdate();
  m.Add("critic", 3.0);  // the actor steps every other update
  const auto first = m.Take();
  EXPECT_EQ(first["updates"], 2);
  EXPECT_DOUBLE_EQ(first["critic"].get<double>(), 2.0);
  EXPECT_DOUBLE_EQ(first["actor"].get<double>(), -2.0);
  m.BeginUpdate();
  m.Add("critic", 5.0);
  const auto second = m.Take();
  EXPECT_EQ(second["updates"], 1);
  EXPECT_DOUBLE_EQ(second["critic"].get<double>(), 5.0);
  EXPECT_FALSE(second.contains("actor"));
  EXPECT_TRUE(m.Take().empty());
}

}  // namespace
}  // namespace eh::agents
