// reacher-easy through the control-suite loop: specs, episode length, init, reward,
// determinism, pixels and a random policy's return.
#include "suites/dmc/reacher.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <random>
#include <set>
#include <string>
#include <utility>
#include <vector>

#include "suites/dmc/dmc_task.h"
#include "tests/suites/dmc_test_support.h"

namespace eh::suites::dmc {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kLink = 0.12;  // shoulder to wrist and wrist to fingertip centre

using testing::Pixels;
using testing::StateOnly;

std::unique_ptr<DmcTask> Make(const EnvOptions& options) {
  return testing::MakeTask(MakeReacherEasy, options);
}

Action Act(double a, double b) {
  Action action;
  action.continuous = {a, b};
  return action;
}

// A fixed, state-independent action sequence that swings both joints.
Action Scripted(int t) { return Act(std::sin(0.3 * t), std::cos(0.17 * t)); }

// The target's world (x, y): the finger's position plus the observed finger-to-target vector.
std::pair<double, double> TargetOf(const DmcTask& env, const std::vector<double>& obs) {
  const int finger = mj_name2id(&env.model(), mjOBJ_GEOM, "finger");
  const double* p = env.data().geom_xpos + 3 * finger;
  return {p[0] + obs[2], p[1] + obs[3]};
}

// Joint angles that put the fingertip's centre at planar point (x, y) (elbow one way).
std::vector<double> Reach(double x, double y) {
  const double r2 = x * x + y * y;
  const double wrist =
      std::acos(std::clamp((r2 - 2 * kLink * kLink) / (2 * kLink * kLink), -1.0, 1.0));
  const double shoulder =
      std::atan2(y, x) - std::atan2(kLink * std::sin(wrist), kLink + kLink * std::cos(wrist));
  return {shoulder, wrist};
}

TEST(Reacher, Specs) {
  auto env = Make(Pixels());
  const EnvSpec& spec = env->spec();
  EXPECT_EQ(spec.task, "dmc/reacher-easy");
  EXPECT_EQ(spec.action.dim, 2);
  EXPECT_EQ(spec.action.low, (std::vector<double>{-1.0, -1.0}));
  EXPECT_EQ(spec.action.high, (std::vector<double>{1.0, 1.0}));
  EXPECT_EQ(spec.action_repeat, 4);
  EXPECT_EQ(spec.max_env_steps, 1000);
  EXPECT_EQ(spec.observation.state_dim, 6);
  EXPECT_EQ(spec.observation.channels, 9);
  EXPECT_EQ(env->substeps(), 1);
  EXPECT_DOUBLE_EQ(env->model().opt.timestep, 0.02);
  // dm_control's target is a world geom that each episode moves in the model: no extra dofs.
  EXPECT_EQ(env->model().nq, 2);
  EXPECT_EQ(env->model().nmocap, 0);

  TimeStep ts;
  ASSERT_TRUE(env->Reset(1, &ts));
  EXPECT_EQ(ts.observation.pixels.size(), 9u * 84u * 84u);
  EXPECT_EQ(ts.observation.state.size(), 6u);
}

TEST(Reacher, EpisodeIs1000EnvStepsEndingInTruncation) {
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

TEST(Reacher, InitialStateRanges) {
  auto env = Make(StateOnly());
  TimeStep ts;
  std::set<double> shoulders;
  for (uint64_t seed = 0; seed < 50; ++seed) {
    ASSERT_TRUE(env->Reset(seed, &ts));
    const auto& s = ts.observation.state;
    ASSERT_EQ(s.size(), 6u);
    EXPECT_GE(s[0], -kPi);
    EXPECT_LE(s[0], kPi);
    EXPECT_LE(std::abs(s[1]), 160.0 * kPi / 180.0 + 1e-12);
    EXPECT_EQ(s[4], 0.0);
    EXPECT_EQ(s[5], 0.0);
    const auto [tx, ty] = TargetOf(*env, s);
    const double radius = std::hypot(tx, ty);
    EXPECT_GE(radius, 0.05 - 1e-12) << seed;
    EXPECT_LE(radius, 0.20 + 1e-12) << seed;
    // As in dm_control, the episode placed the target by moving its geom in the model.
    const mjModel& m = env->model();
    const int target = mj_name2id(&m, mjOBJ_GEOM, "target");
    EXPECT_NEAR(m.geom_pos[3 * target + 0], tx, 1e-12);
    EXPECT_NEAR(m.geom_pos[3 * target + 1], ty, 1e-12);
    EXPECT_DOUBLE_EQ(m.geom_pos[3 * target + 2], 0.01) << "the target keeps its height";
    EXPECT_DOUBLE_EQ(m.geom_size[3 * target], 0.05) << "easy's target size";
    shoulders.insert(s[0]);
  }
  EXPECT_EQ(shoulders.size(), 50u);
}

TEST(Reacher, RewardIsOneWithinTargetPlusFingerRadius) {
  auto env = Make(StateOnly(1));
  TimeStep ts;
  for (uint64_t seed = 0; seed < 5; ++seed) {
    ASSERT_TRUE(env->Reset(seed, &ts));
    const auto [tx, ty] = TargetOf(*env, ts.observation.state);
    // Fingertip on the target.
    ASSERT_TRUE(env->SetStateForTest(Reach(tx, ty), {0.0, 0.0}));
    ASSERT_TRUE(env->Step(Act(0.0, 0.0), &ts));
    EXPECT_EQ(ts.reward, 1.0) << seed;
    EXPECT_LT(std::hypot(ts.observation.state[2], ts.observation.state[3]), 1e-6);
    // Just inside and just outside .06 along the radial direction (outwards while the arm
    // reaches that far, else inwards; the wrist limit keeps the finger .042 from the base).
    const double r = std::hypot(tx, ty);
    const double direction = r + 0.07 <= 0.23 ? 1.0 : -1.0;
    for (const auto& [offset, expected] : {std::pair{0.055, 1.0}, std::pair{0.07, 0.0}}) {
      const double scale = (r + direction * offset) / r;
      ASSERT_TRUE(env->SetStateForTest(Reach(tx * scale, ty * scale), {0.0, 0.0}));
      ASSERT_TRUE(env->Step(Act(0.0, 0.0), &ts));
      EXPECT_EQ(ts.reward, expected) << seed << " offset " << offset;
    }
    // Far side of the arena.
    ASSERT_TRUE(env->SetStateForTest(Reach(-tx, -ty), {0.0, 0.0}));
    ASSERT_TRUE(env->Step(Act(0.0, 0.0), &ts));
    EXPECT_EQ(ts.reward, 0.0) << seed;
  }
}

TEST(Reacher, SameSeedSameEpisodeDifferentSeedsDiffer) {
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

TEST(Reacher, RenderingIsNotBlankAndShowsTheArm) {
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
  EXPECT_GT(changed, 20u) << "the arm moved";
}

TEST(Reacher, RandomPolicyReturnIsSmall) {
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
  std::printf("reacher-easy random policy mean return over 5 episodes: %.1f\n", mean);
  EXPECT_GE(mean, 0.0);
  EXPECT_LT(mean, 300.0);
}

}  // namespace
}  // namespace eh::suites::dmc
