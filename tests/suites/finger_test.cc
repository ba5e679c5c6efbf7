// finger-spin through the control-suite loop: specs, episode length, contact-free init, reward,
// determinism, pixels and a random policy's return.
#include "suites/dmc/finger.h"

#include <gtest/gtest.h>

#include <algorithm>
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

constexpr double kPi = 3.14159265358979323846;

using testing::Pixels;
using testing::StateOnly;

std::unique_ptr<DmcTask> Make(const EnvOptions& options) {
  return testing::MakeTask(MakeFingerSpin, options);
}

Action Act(double a, double b) {
  Action action;
  action.continuous = {a, b};
  return action;
}

// A fixed, state-independent action sequence that sweeps the finger through the spinner.
Action Scripted(int t) { return Act(std::sin(0.2 * t), std::cos(0.31 * t)); }

// Finger folded up and back, well clear of the spinner whatever its angle.
const std::vector<double> kFingerClear = {1.9, 1.9, 0.0};

TEST(Finger, Specs) {
  auto env = Make(Pixels());
  const EnvSpec& spec = env->spec();
  EXPECT_EQ(spec.task, "dmc/finger-spin");
  EXPECT_EQ(spec.action.dim, 2);
  EXPECT_EQ(spec.action_repeat, 2);
  EXPECT_EQ(spec.max_env_steps, 1000);
  EXPECT_EQ(spec.observation.state_dim, 9);
  EXPECT_EQ(spec.observation.channels, 9);
  EXPECT_EQ(env->substeps(), 2);
  const mjModel& m = env->model();
  EXPECT_DOUBLE_EQ(m.opt.timestep, 0.01);
  EXPECT_EQ(m.opt.cone, mjCONE_ELLIPTIC);
  EXPECT_TRUE(m.opt.disableflags & mjDSBL_GRAVITY);
  const int hinge = mj_name2id(&m, mjOBJ_JOINT, "hinge");
  const int tip = mj_name2id(&m, mjOBJ_SITE, "tip");
  const int target = mj_name2id(&m, mjOBJ_SITE, "target");
  ASSERT_GE(hinge, 0);
  ASSERT_GE(tip, 0);
  ASSERT_GE(target, 0);
  // The model compiles with dm_control's hinge damping .5 and visible tip and target sites;
  // like dm_control's spin, every episode start lowers the damping to .03 and hides both sites.
  EXPECT_DOUBLE_EQ(m.dof_damping[m.jnt_dofadr[hinge]], 0.5);
  EXPECT_DOUBLE_EQ(m.dof_frictionloss[m.jnt_dofadr[hinge]], 0.1);

  TimeStep ts;
  ASSERT_TRUE(env->Reset(1, &ts));
  EXPECT_EQ(ts.observation.pixels.size(), 9u * 84u * 84u);
  EXPECT_EQ(ts.observation.state.size(), 9u);
  EXPECT_DOUBLE_EQ(m.dof_damping[m.jnt_dofadr[hinge]], 0.03) << "spin's per-episode value";
  EXPECT_EQ(m.site_rgba[4 * tip + 3], 0.0f);
  EXPECT_EQ(m.site_rgba[4 * target + 3], 0.0f);
}

TEST(Finger, EpisodeIs1000EnvStepsEndingInTruncation) {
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
    ASSERT_LE(agent_steps, 500);
  }
  EXPECT_EQ(agent_steps, 500);
  EXPECT_EQ(env_steps, 1000);
  EXPECT_TRUE(ts.truncated);
  EXPECT_NEAR(env->data().time, 20.0, 1e-9);
}

TEST(Finger, EpisodesStartContactFreeWithinTheJointRanges) {
  auto env = Make(StateOnly());
  TimeStep ts;
  const double limit = 110.0 * kPi / 180.0;
  std::set<double> tips;
  for (uint64_t seed = 0; seed < 50; ++seed) {
    ASSERT_TRUE(env->Reset(seed, &ts));
    EXPECT_EQ(env->data().ncon, 0) << seed;
    const auto& s = ts.observation.state;
    ASSERT_EQ(s.size(), 9u);
    EXPECT_LE(std::abs(s[0]), limit + 1e-12);
    EXPECT_LE(std::abs(s[1]), limit + 1e-12);
    EXPECT_NEAR(std::hypot(s[2], s[3]), 0.13, 1e-9) << "tip site .13 from the hinge";
    for (int i = 4; i < 9; ++i) EXPECT_EQ(s[static_cast<size_t>(i)], 0.0) << i;
    tips.insert(s[2]);
  }
  EXPECT_EQ(tips.size(), 50u) << "the spinner's angle is random";
}

TEST(Finger, RewardIsOneWhenSpinningFasterThan15RadPerSecondNegative) {
  auto env = Make(StateOnly());
  TimeStep ts;
  ASSERT_TRUE(env->Reset(0, &ts));
  ASSERT_TRUE(env->SetStateForTest(kFingerClear, {0.0, 0.0, -20.0}));
  EXPECT_EQ(env->data().ncon, 0);
  ASSERT_TRUE(env->Step(Act(0.0, 0.0), &ts));
  EXPECT_EQ(ts.env_steps, 2);
  EXPECT_EQ(ts.reward, 2.0) << "1 per control step, summed over the repeat of 2";
  // Damping .03 and friction loss .1 slow it by about 1 rad/s per control step.
  EXPECT_LT(ts.observation.state[6], -15.0);
  EXPECT_GT(ts.observation.state[6], -20.0);

  ASSERT_TRUE(env->SetStateForTest(kFingerClear, {0.0, 0.0, 0.0}));
  ASSERT_TRUE(env->Step(Act(0.0, 0.0), &ts));
  EXPECT_EQ(ts.reward, 0.0);

  ASSERT_TRUE(env->SetStateForTest(kFingerClear, {0.0, 0.0, 20.0}));
  ASSERT_TRUE(env->Step(Act(0.0, 0.0), &ts));
  EXPECT_EQ(ts.reward, 0.0) << "the positive direction does not count";

  ASSERT_TRUE(env->SetStateForTest(kFingerClear, {0.0, 0.0, -14.0}));
  ASSERT_TRUE(env->Step(Act(0.0, 0.0), &ts));
  EXPECT_EQ(ts.reward, 0.0);
}

TEST(Finger, TouchSensorsFireWhenTheTipPressesTheSpinner) {
  auto env = Make(StateOnly(1));
  TimeStep ts;
  ASSERT_TRUE(env->Reset(0, &ts));
  // Finger straight at the spinner (qpos 0 points it along +x), spinner upright: they touch.
  ASSERT_TRUE(env->SetStateForTest({0.0, 0.0, 0.0}, {0.0, 0.0, 0.0}));
  double touch = 0.0;
  for (int t = 0; t < 5; ++t) {
    ASSERT_TRUE(env->Step(Act(1.0, 0.0), &ts));
    touch = std::max(touch, ts.observation.state[7] + ts.observation.state[8]);
  }
  EXPECT_GT(touch, 0.0);
}

TEST(Finger, SameSeedSameEpisodeDifferentSeedsDiffer) {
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

TEST(Finger, RenderingIsNotBlankAndShowsTheFinger) {
  auto env = Make(Pixels());
  TimeStep ts;
  ASSERT_TRUE(env->Reset(7, &ts));
  const size_t frame = 3u * 84u * 84u;
  std::vector<uint8_t> first(ts.observation.pixels.end() - frame, ts.observation.pixels.end());
  const std::set<uint8_t> values(first.begin(), first.end());
  EXPECT_GT(values.size(), 20u);
  for (int t = 0; t < 5; ++t) ASSERT_TRUE(env->Step(Act(1.0, -1.0), &ts));
  const auto& px = ts.observation.pixels;
  size_t changed = 0;
  for (size_t i = 0; i < frame; ++i) changed += px[px.size() - frame + i] != first[i];
  EXPECT_GT(changed, 20u) << "the finger moved";
}

TEST(Finger, RandomPolicyReturnIsSmall) {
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
  std::printf("finger-spin random policy mean return over 5 episodes: %.1f\n", mean);
  EXPECT_GE(mean, 0.0);
  EXPECT_LT(mean, 100.0);
}

}  // namespace
}  // namespace eh::suites::dmc
