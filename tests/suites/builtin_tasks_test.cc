#include "suites/builtin_tasks.h"

#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "suites/registry.h"

namespace eh::suites {
namespace {

using categories::ActionType;
using categories::BuiltinSuite;
using categories::RewardDensity;

TEST(BuiltinTasks, TagTheControlSuiteAtari100kAndArcadeTasks) {
  const auto& table = BuiltinTaskTable();
  EXPECT_EQ(table.all().size(), 7u + 26u + 5u);
  auto cartpole = table.Find("dmc/cartpole-swingup");
  ASSERT_TRUE(cartpole);
  EXPECT_EQ((*cartpole)->action_type, ActionType::kContinuous);
  EXPECT_DOUBLE_EQ((*cartpole)->normalisation.Apply(500.0), 0.5);
  auto ball = table.Find("dmc/ball_in_cup-catch");
  ASSERT_TRUE(ball);
  EXPECT_EQ((*ball)->reward_density, RewardDensity::kSparse);
  auto pong = table.Find("ale/Pong");
  ASSERT_TRUE(pong);
  EXPECT_EQ((*pong)->action_type, ActionType::kDiscrete);
  EXPECT_EQ((*pong)->reward_density, RewardDensity::kDensePlus);
  // Human-normalised: random -20.7, human 14.6 (atari100k_random_human.csv).
  EXPECT_NEAR((*pong)->normalisation.Apply(14.6), 1.0, 1e-12);
  EXPECT_NEAR((*pong)->normalisation.Apply(-20.7), 0.0, 1e-12);
  EXPECT_EQ((*table.Find("ale/Freeway"))->reward_density, RewardDensity::kSparse);
  auto breakout = table.Find("arcade/breakout");
  ASSERT_TRUE(breakout);
  EXPECT_EQ((*breakout)->groups, (std::vector<std::string>{"dense", "human-optimal"}));
  EXPECT_NEAR((*breakout)->normalisation.Apply(19.70), 1.0, 1e-12);
  auto typo = table.Find("dmc/cartpole-swingpu");
  ASSERT_FALSE(typo);
  EXPECT_NE(typo.error().message.find("dmc/cartpole-swingup"), std::string::npos);
}

// Each row is one task: named for its suite, with the factory its suite builds (a MuJoCo task
// definition, a grid game, or none for the Atari games), and the table, the registry and the
// control-suite list are that catalogue in its order.
TEST(BuiltinTasks, EachRowIsOneTaskWithItsSuitesFactory) {
  std::vector<std::string> implemented, control, tagged;
  for (const auto& row : BuiltinTasks()) {
    const auto& t = row.info;
    EXPECT_EQ(t.name.substr(0, t.name.find('/')), t.suite) << t.name;
    EXPECT_FALSE(t.registered) << t.name;
    tagged.push_back(t.name);
    if (categories::InSuite(t, BuiltinSuite::kDmc)) {
      EXPECT_TRUE(row.make_control && !row.make_game) << t.name;
      EXPECT_EQ(t.action_type, ActionType::kContinuous) << t.name;
      control.push_back(t.name);
      implemented.push_back(t.name);
    } else if (categories::InSuite(t, BuiltinSuite::kArcade)) {
      EXPECT_TRUE(row.make_game && !row.make_control) << t.name;
      EXPECT_EQ(t.action_type, ActionType::kDiscrete) << t.name;
      implemented.push_back(t.name);
    } else {
      EXPECT_TRUE(categories::InSuite(t, BuiltinSuite::kAle)) << t.name;
      EXPECT_TRUE(!row.make_control && !row.make_game) << t.name;
    }
  }
  EXPECT_EQ(ImplementedTasks(), implemented);
  EXPECT_EQ(implemented.size(), 12u);  // 7 control-suite tasks, 5 games
  std::vector<std::string> listed;
  for (const auto& t : ControlTasks()) listed.push_back(t.name);
  EXPECT_EQ(listed, control);
  EXPECT_EQ(BuiltinTaskTable().Names(), tagged);
}

}  // namespace
}  // namespace eh::suites
