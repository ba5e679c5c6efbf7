// hopper-hop through the control-suite loop: specs, episode length, randomised initial state,
// reward at constructed states, touch observations, determinism and the tracking camera.
#include "suites/dmc/hopper.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>
#include <vector>

#include "suites/dmc/dmc_task.h"
#include "tests/suites/dmc_test_support.h"

namespace eh::suites::dmc {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr int kActionDim = 4;
constexpr int kStateDim = 15;
constexpr double kKneeBent = 0.1;  // inside the knee's 5..150 degree range

using testing::Pixels;
using testing::StateOnly;

std::unique_ptr<DmcTask> Make(const EnvOptions& options) {
  return testing::MakeTask(MakeHopperHop, options);
}

Action Scripted(int t) { return testing::Scripted(kActionDim, t); }

Action Zero() { return testing::Zero(kActionDim); }

// Leg straight but for a slightly bent knee; the root (x, z offset from the 1 m start, pitch) as
// given, moving along x.
void SetRoot(DmcTask* env, double x, double dz, double pitch, double vx) {
  std::vector<double> qpos(7, 0.0), qvel(7, 0.0);
  qpos[0] = x;
  qpos[1] = dz;
  qpos[2] = pitch;
  qpos[5] = kKneeBent;
  qvel[0] = vx;
  ASSERT_TRUE(env->SetStateForTest(qpos, qvel));
}

// Mean column of the robot's pixels (orange: red well above blue) in the newest CHW frame of a
// stack, or -1 if there are none; `count` receives how many there are.
double RobotColumn(const std::vector<uint8_t>& pixels, int size, int* count) {
  const size_t plane = static_cast<size_t>(size) * size;
  const uint8_t* r = pixels.data() + pixels.size() - 3 * plane;
  const uint8_t* b = r + 2 * plane;
  double sum = 0.0;
  *count = 0;
  for (size_t i = 0; i < plane; ++i) {
    if (r[i] > b[i] + 40) {
      sum += static_cast<double>(i % static_cast<size_t>(size));
      ++*count;
    }
  }
  return *count > 0 ? sum / *count : -1.0;
}

TEST(Hopper, Specs) {
  auto env = Make(Pixels());
  const EnvSpec& spec = env->spec();
  EXPECT_EQ(spec.task, "dmc/hopper-hop");
  EXPECT_EQ(spec.action.dim, kActionDim);
  EXPECT_EQ(spec.action.low, std::vector<double>(kActionDim, -1.0));
  EXPECT_EQ(spec.action.high, std::vector<double>(kActionDim, 1.0));
  EXPECT_EQ(spec.action_repeat, 4);
  EXPECT_EQ(spec.max_env_steps, 1000);
  EXPECT_EQ(spec.observation.state_dim, kStateDim);
  EXPECT_EQ(env->substeps(), 4);
  EXPECT_DOUBLE_EQ(env->model().opt.timestep, 0.005);

  TimeStep ts;
  ASSERT_TRUE(env->Reset(1, &ts));
  EXPECT_EQ(ts.observation.pixels.size(), 9u * 84u * 84u);
  EXPECT_EQ(ts.observation.state.size(), static_cast<size_t>(kStateDim));
}

TEST(Hopper, EpisodeIs1000EnvStepsEndingInTruncation) {
  auto env = Make(StateOnly());
  TimeStep ts;
  ASSERT_TRUE(env->Reset(3, &ts));
  int agent_steps = 0, env_steps = 0;
  while (!ts.last()) {
    ASSERT_TRUE(env->Step(Scripted(agent_steps), &ts));
    ++agent_steps;
    env_steps += ts.env_steps;
    EXPECT_DOUBLE_EQ(ts.discount, 1.0);
    EXPECT_EQ(ts.truncated, ts.last());
    ASSERT_LE(agent_steps, 250);
  }
  EXPECT_EQ(agent_steps, 250);
  EXPECT_EQ(env_steps, 1000);
  EXPECT_TRUE(ts.truncated);
  EXPECT_NEAR(env->data().time, 20.0, 1e-9);
}

TEST(Hopper, InitialStateRandomisesJointsAndPitchButNotPosition) {
  auto env = Make(StateOnly());
  TimeStep ts;
  double min_pitch = kPi, max_pitch = -kPi;
  std::vector<std::vector<double>> starts;
  for (uint64_t seed = 0; seed < 20; ++seed) {
    ASSERT_TRUE(env->Reset(seed, &ts));
    const mjModel& m = env->model();
    const mjData& d = env->data();
    EXPECT_EQ(d.qpos[0], 0.0) << "root x untouched";
    EXPECT_EQ(d.qpos[1], 0.0) << "root z untouched";
    EXPECT_GT(d.qpos[2], -kPi);
    EXPECT_LT(d.qpos[2], kPi);
    min_pitch = std::min(min_pitch, d.qpos[2]);
    max_pitch = std::max(max_pitch, d.qpos[2]);
    for (int j = 3; j < m.njnt; ++j) {
      EXPECT_GE(d.qpos[j], m.jnt_range[2 * j]) << "joint " << j;
      EXPECT_LE(d.qpos[j], m.jnt_range[2 * j + 1]) << "joint " << j;
    }
    const auto& s = ts.observation.state;
    ASSERT_EQ(s.size(), static_cast<size_t>(kStateDim));
    for (int i = 0; i < 6; ++i) EXPECT_EQ(s[i], d.qpos[i + 1]);
    for (int i = 0; i < 7; ++i) EXPECT_EQ(s[6 + i], 0.0);
    EXPECT_GE(s[13], 0.0);
    EXPECT_GE(s[14], 0.0);
    starts.push_back(s);
  }
  EXPECT_LT(min_pitch, -kPi / 2);
  EXPECT_GT(max_pitch, kPi / 2);
  EXPECT_NE(starts[0], starts[1]);
}

TEST(Hopper, RewardIsStandingTimesHopping) {
  auto env = Make(StateOnly(1));
  TimeStep ts;
  ASSERT_TRUE(env->Reset(0, &ts));
  // Upright in the air, so the speed holds: the torso is ~1 m above the foot (standing = 1) and
  // hopping = clip(v / 2, 0, 1).
  for (const auto& [vx, expected] :
       std::vector<std::pair<double, double>>{{2.5, 1.0}, {2.0, 1.0}, {1.0, 0.5}, {-1.0, 0.0}}) {
    SetRoot(env.get(), 0.0, 0.5, 0.0, vx);
    ASSERT_TRUE(env->Step(Zero(), &ts));
    EXPECT_NEAR(ts.reward, expected, 1e-6) << vx;
  }
  // Standing is measured from the foot, not the floor: 3 m up still counts.
  SetRoot(env.get(), 0.0, 3.0, 0.0, 2.5);
  ASSERT_TRUE(env->Step(Zero(), &ts));
  EXPECT_NEAR(ts.reward, 1.0, 1e-6);
  // Lying level (torso no higher than the foot): nothing, however fast.
  SetRoot(env.get(), 0.0, 0.0, kPi / 2, 3.0);
  ASSERT_TRUE(env->Step(Zero(), &ts));
  EXPECT_EQ(ts.reward, 0.0);
  // Folded at the hip so the torso is beside the foot: also too low.
  std::vector<double> qpos(7, 0.0), qvel(7, 0.0);
  qpos[1] = 0.5;
  qpos[4] = -170.0 * kPi / 180.0;
  qpos[5] = 150.0 * kPi / 180.0;
  qvel[0] = 3.0;
  ASSERT_TRUE(env->SetStateForTest(qpos, qvel));
  const mjData& d = env->data();
  const double height = d.xipos[3 * 1 + 2] - d.xipos[3 * (env->model().nbody - 1) + 2];
  ASSERT_LT(height, 0.6);
  ASSERT_TRUE(env->Step(Zero(), &ts));
  EXPECT_EQ(ts.reward, 0.0);
}

TEST(Hopper, TouchIsZeroInTheAirAndPositiveOnTheFloor) {
  auto env = Make(StateOnly(1));
  TimeStep ts;
  ASSERT_TRUE(env->Reset(0, &ts));
  SetRoot(env.get(), 0.0, 0.5, 0.0, 0.0);
  ASSERT_TRUE(env->Step(Zero(), &ts));
  EXPECT_EQ(ts.observation.state[13], 0.0);
  EXPECT_EQ(ts.observation.state[14], 0.0);
  // Dropped from just above the floor, the foot lands within a few steps.
  SetRoot(env.get(), 0.0, -0.05, 0.0, 0.0);
  double most = 0.0;
  for (int t = 0; t < 10; ++t) {
    ASSERT_TRUE(env->Step(Zero(), &ts));
    most = std::max({most, ts.observation.state[13], ts.observation.state[14]});
  }
  EXPECT_GT(most, 0.1);
}

TEST(Hopper, SameSeedSameEpisodeDifferentSeedsDiffer) {
  auto a = Make(StateOnly());
  auto b = Make(StateOnly());
  auto run = [](DmcTask* env, uint64_t seed, std::vector<double>* rewards,
                std::vector<double>* states) {
    TimeStep ts;
    ASSERT_TRUE(env->Reset(seed, &ts));
    for (int t = 0; !ts.last(); ++t) {
      ASSERT_TRUE(env->Step(Scripted(t), &ts));
      rewards->push_back(ts.reward);
      states->insert(states->end(), ts.observation.state.begin(), ts.observation.state.end());
    }
  };
  std::vector<double> ra, sa, rb, sb, rc, sc;
  run(a.get(), 42, &ra, &sa);
  run(b.get(), 42, &rb, &sb);
  run(a.get(), 43, &rc, &sc);
  EXPECT_EQ(ra, rb);
  EXPECT_EQ(sa, sb);
  EXPECT_NE(sa, sc);
}

TEST(Hopper, CameraFollowsTheHopper) {
  constexpr int kSize = 64;
  auto env = Make(Pixels(kSize));
  TimeStep ts;
  ASSERT_TRUE(env->Reset(0, &ts));
  std::vector<double> columns;
  for (const double x : {0.0, 1.0, 5.0}) {
    SetRoot(env.get(), x, 0.2, 0.0, 0.0);
    ASSERT_TRUE(env->Step(Zero(), &ts));
    int count = 0;
    columns.push_back(RobotColumn(ts.observation.pixels, kSize, &count));
    EXPECT_GT(count, kSize * kSize / 100) << x;
  }
  for (const double c : columns) EXPECT_NEAR(c, kSize / 2.0, kSize / 8.0);
  EXPECT_NEAR(columns[1], columns[0], 1.5);
  EXPECT_NEAR(columns[2], columns[0], 1.5);
}

TEST(Hopper, CameraZeroKeepsItsOffsetFromTheCentreOfMassAndItsOrientation) {
  // Tracking the centre of mass: the camera neither turns with the hopper nor loses it.
  auto env = Make(StateOnly(1));
  TimeStep ts;
  ASSERT_TRUE(env->Reset(0, &ts));
  const mjModel& m = env->model();
  EXPECT_EQ(m.cam_mode[0], mjCAMLIGHT_TRACKCOM);
  const mjData& d = env->data();
  const int body = m.cam_bodyid[0];
  auto offset = [&] {
    std::vector<double> o(3);
    for (int i = 0; i < 3; ++i) o[i] = d.cam_xpos[i] - d.subtree_com[3 * body + i];
    return o;
  };
  std::vector<double> qpos(static_cast<size_t>(m.nq), 0.0), qvel(static_cast<size_t>(m.nv), 0.0);
  ASSERT_TRUE(env->SetStateForTest(qpos, qvel));
  const std::vector<double> offset0 = offset();
  const std::vector<double> orientation0(d.cam_xmat, d.cam_xmat + 9);
  EXPECT_NEAR(offset0[1], -2.8, 1e-9) << "to the side of the centre of mass";
  qpos[0] = 3.0;
  qpos[1] = 0.5;
  qpos[2] = 0.7;  // root pitch
  qpos[4] = -0.5;
  ASSERT_TRUE(env->SetStateForTest(qpos, qvel));
  const std::vector<double> moved = offset();
  for (int i = 0; i < 3; ++i) EXPECT_NEAR(moved[i], offset0[i], 1e-9) << i;
  for (int i = 0; i < 9; ++i) EXPECT_NEAR(d.cam_xmat[i], orientation0[i], 1e-12) << i;
}

TEST(Hopper, RandomPolicyReturnIsInTheUsualRange) {
  // Uniform random actions earn essentially nothing (hopping needs speed and height); far outside
  // that range the model or reward is off.
  auto env = Make(StateOnly());
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> uniform(-1.0, 1.0);
  double total = 0.0;
  constexpr int kEpisodes = 2;
  for (int episode = 0; episode < kEpisodes; ++episode) {
    TimeStep ts;
    ASSERT_TRUE(env->Reset(static_cast<uint64_t>(episode), &ts));
    Action a;
    while (!ts.last()) {
      a.continuous.clear();
      for (int i = 0; i < kActionDim; ++i) a.continuous.push_back(uniform(rng));
      ASSERT_TRUE(env->Step(a, &ts));
      total += ts.reward;
    }
  }
  EXPECT_GE(total / kEpisodes, 0.0);
  EXPECT_LE(total / kEpisodes, 5.0);
}

}  // namespace
}  // namespace eh::suites::dmc
