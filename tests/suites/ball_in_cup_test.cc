// ball_in_cup-catch through the control-suite loop: specs, episode length, contact-free init,
// the sparse in-cup reward, determinism, pixels and a random policy's return.
#include "suites/dmc/ball_in_cup.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <random>
#include <set>
#include <string>
#include <vector>

#include "suites/dmc/dmc_task.h"
#include "tests/suites/dmc_test_support.h"

namespace eh::suites::dmc {
namespace {

using testing::Pixels;
using testing::StateOnly;

std::unique_ptr<DmcTask> Make(const EnvOptions& options) {
  return testing::MakeTask(MakeBallInCupCatch, options);
}

Action Act(double a, double b) {
  Action action;
  action.continuous = {a, b};
  return action;
}

// A fixed, state-independent action sequence that shakes the cup both ways.
Action Scripted(int t) { return Act(std::sin(0.25 * t), std::cos(0.4 * t)); }

// qpos is (cup x, cup z, ball x, ball z); the ball's slides are about (0, .2), the cup's
// target box centre sits at (0, .55) when the cup is at rest, i.e. ball qpos (0, .35).
constexpr double kBallInCupZ = 0.35;

TEST(BallInCup, Specs) {
  auto env = Make(Pixels());
  const EnvSpec& spec = env->spec();
  EXPECT_EQ(spec.task, "dmc/ball_in_cup-catch");
  EXPECT_EQ(spec.action.dim, 2);
  EXPECT_EQ(spec.action_repeat, 4);
  EXPECT_EQ(spec.max_env_steps, 1000);
  EXPECT_EQ(spec.observation.state_dim, 8);
  EXPECT_EQ(spec.observation.channels, 9);
  EXPECT_EQ(env->substeps(), 10);
  EXPECT_DOUBLE_EQ(env->model().opt.timestep, 0.002);
  EXPECT_EQ(env->model().ntendon, 1);

  TimeStep ts;
  ASSERT_TRUE(env->Reset(1, &ts));
  EXPECT_EQ(ts.observation.pixels.size(), 9u * 84u * 84u);
  EXPECT_EQ(ts.observation.state.size(), 8u);
}

TEST(BallInCup, EpisodeIs1000EnvStepsEndingInTruncation) {
  auto env = Make(StateOnly());
  TimeStep ts;
  ASSERT_TRUE(env->Reset(3, &ts));
  int agent_steps = 0, env_steps = 0;
  while (!ts.last()) {
    ASSERT_TRUE(env->Step(Scripted(agent_steps), &ts));
    ++agent_steps;
    env_steps += ts.env_steps;
    EXPECT_DOUBLE_EQ(ts.discount, 1.0);
    if (!ts.last()) {
      EXPECT_FALSE(ts.truncated);
    }
    ASSERT_LE(agent_steps, 250);
  }
  EXPECT_EQ(agent_steps, 250);
  EXPECT_EQ(env_steps, 1000);
  EXPECT_TRUE(ts.truncated);
  EXPECT_NEAR(env->data().time, 20.0, 1e-9);
}

TEST(BallInCup, InitialStateRangesContactFreeStringSlack) {
  auto env = Make(StateOnly());
  TimeStep ts;
  std::set<double> xs;
  for (uint64_t seed = 0; seed < 50; ++seed) {
    ASSERT_TRUE(env->Reset(seed, &ts));
    const auto& s = ts.observation.state;
    ASSERT_EQ(s.size(), 8u);
    EXPECT_EQ(s[0], 0.0) << "cup x";
    EXPECT_EQ(s[1], 0.0) << "cup z";
    EXPECT_GE(s[2], -0.2);
    EXPECT_LE(s[2], 0.2);
    EXPECT_GE(s[3], 0.2);
    EXPECT_LE(s[3], 0.5);
    for (int i = 4; i < 8; ++i) EXPECT_EQ(s[static_cast<size_t>(i)], 0.0);
    EXPECT_EQ(env->data().ncon, 0) << seed;
    EXPECT_LT(env->data().ten_length[0], 0.3) << "the string starts slack";
    xs.insert(s[2]);
  }
  EXPECT_EQ(xs.size(), 50u);
}

TEST(BallInCup, RewardIsOneOnlyWithTheBallInTheCup) {
  auto env = Make(StateOnly(1));
  TimeStep ts;
  ASSERT_TRUE(env->Reset(0, &ts));
  // Ball at the target box centre: it settles onto the cup's bottom, still inside the box.
  ASSERT_TRUE(env->SetStateForTest({0.0, 0.0, 0.0, kBallInCupZ}, {0.0, 0.0, 0.0, 0.0}));
  EXPECT_EQ(env->data().ncon, 0);
  for (int t = 0; t < 10; ++t) {
    ASSERT_TRUE(env->Step(Act(0.0, 0.0), &ts));
    EXPECT_EQ(ts.reward, 1.0) << t;
  }
  // The cup moved away: box follows the cup (cup x .1, ball under the old place).
  ASSERT_TRUE(env->SetStateForTest({0.1, 0.0, 0.0, kBallInCupZ}, {0.0, 0.0, 0.0, 0.0}));
  ASSERT_TRUE(env->Step(Act(0.0, 0.0), &ts));
  EXPECT_EQ(ts.reward, 0.0);
  // Ball hanging below the cup, and ball above the rim.
  ASSERT_TRUE(env->SetStateForTest({0.0, 0.0, 0.15, 0.2}, {0.0, 0.0, 0.0, 0.0}));
  ASSERT_TRUE(env->Step(Act(0.0, 0.0), &ts));
  EXPECT_EQ(ts.reward, 0.0);
  ASSERT_TRUE(env->SetStateForTest({0.0, 0.0, 0.0, 0.45}, {0.0, 0.0, 0.0, 0.0}));
  ASSERT_TRUE(env->Step(Act(0.0, 0.0), &ts));
  EXPECT_EQ(ts.reward, 0.0);
}

TEST(BallInCup, SameSeedSameEpisodeDifferentSeedsDiffer) {
  auto a = Make(StateOnly());
  auto b = Make(StateOnly());
  auto run = [](DmcTask& env, uint64_t seed, std::vector<double>* rewards) {
    TimeStep ts;
    EXPECT_TRUE(env.Reset(seed, &ts));
    std::vector<double> states = ts.observation.state;
    for (int t = 0; !ts.last(); ++t) {
      EXPECT_TRUE(env.Step(Scripted(t), &ts));
      rewards->push_back(ts.reward);
      states.insert(states.end(), ts.observation.state.begin(), ts.observation.state.end());
    }
    return states;
  };
  std::vector<double> ra, rb, rc;
  const auto sa = run(*a, 42, &ra);
  const auto sb = run(*b, 42, &rb);
  EXPECT_EQ(ra, rb);
  EXPECT_EQ(sa, sb);
  const auto sc = run(*a, 43, &rc);
  EXPECT_NE(sa, sc);
}

TEST(BallInCup, RenderingIsNotBlankAndShowsTheCup) {
  auto env = Make(Pixels());
  TimeStep ts;
  ASSERT_TRUE(env->Reset(7, &ts));
  const size_t frame = 3u * 84u * 84u;
  std::vector<uint8_t> first(ts.observation.pixels.end() - frame, ts.observation.pixels.end());
  const std::set<uint8_t> values(first.begin(), first.end());
  EXPECT_GT(values.size(), 20u);
  for (int t = 0; t < 5; ++t) ASSERT_TRUE(env->Step(Act(1.0, 1.0), &ts));
  const auto& px = ts.observation.pixels;
  size_t changed = 0;
  for (size_t i = 0; i < frame; ++i) changed += px[px.size() - frame + i] != first[i];
  EXPECT_GT(changed, 20u) << "the cup and ball moved";
}

TEST(BallInCup, RandomPolicyIsMostlyUnrewarded) {
  auto env = Make(StateOnly());
  std::mt19937_64 rng(123);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  double total = 0.0;
  for (uint64_t seed = 0; seed < 5; ++seed) {
    TimeStep ts;
    ASSERT_TRUE(env->Reset(seed, &ts));
    double episode = 0.0;
    while (!ts.last()) {
      ASSERT_TRUE(env->Step(Act(u(rng), u(rng)), &ts));
      episode += ts.reward;
    }
    std::printf("  seed %d: return %.1f\n", static_cast<int>(seed), episode);
    total += episode;
  }
  const double mean = total / 5.0;
  RecordProperty("random_mean_return", std::to_string(mean));
  std::printf("ball_in_cup-catch random policy mean return over 5 episodes: %.1f\n", mean);
  EXPECT_GE(mean, 0.0);
  EXPECT_LT(mean, 500.0) << "sparse: most of 1000 steps earn nothing";
}

}  // namespace
}  // namespace eh::suites::dmc
