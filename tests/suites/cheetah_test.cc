// cheetah-run through the control-suite loop: specs, episode length, settled initial state,
// reward at constructed states, determinism and the tracking camera.
#include "suites/dmc/cheetah.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <vector>

#include "suites/dmc/dmc_task.h"
#include "tests/suites/dmc_test_support.h"

namespace eh::suites::dmc {
namespace {

constexpr int kActionDim = 6;
constexpr int kStateDim = 17;

using testing::Pixels;
using testing::StateOnly;

std::unique_ptr<DmcTask> Make(const EnvOptions& options) {
  return testing::MakeTask(MakeCheetahRun, options);
}

Action Scripted(int t) { return testing::Scripted(kActionDim, t); }

Action Zero() { return testing::Zero(kActionDim); }

// All joints at zero, lifted `lift` m above the start height, moving along x at `vx`.
void SetFlying(DmcTask* env, double vx, double x = 0.0, double lift = 1.0) {
  std::vector<double> qpos(9, 0.0), qvel(9, 0.0);
  qpos[0] = x;
  qpos[1] = lift;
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

TEST(Cheetah, Specs) {
  auto env = Make(Pixels());
  const EnvSpec& spec = env->spec();
  EXPECT_EQ(spec.task, "dmc/cheetah-run");
  EXPECT_EQ(spec.action.dim, kActionDim);
  EXPECT_EQ(spec.action.low, std::vector<double>(kActionDim, -1.0));
  EXPECT_EQ(spec.action.high, std::vector<double>(kActionDim, 1.0));
  EXPECT_EQ(spec.action_repeat, 4);
  EXPECT_EQ(spec.max_env_steps, 1000);
  EXPECT_EQ(spec.observation.state_dim, kStateDim);
  EXPECT_EQ(env->substeps(), 1);
  EXPECT_DOUBLE_EQ(env->model().opt.timestep, 0.01);
  double mass = 0.0;
  for (int b = 0; b < env->model().nbody; ++b) mass += env->model().body_mass[b];
  EXPECT_NEAR(mass, 14.0, 1e-9);

  TimeStep ts;
  ASSERT_TRUE(env->Reset(1, &ts));
  EXPECT_EQ(ts.observation.pixels.size(), 9u * 84u * 84u);
  EXPECT_EQ(ts.observation.state.size(), static_cast<size_t>(kStateDim));
}

TEST(Cheetah, EpisodeIs1000EnvStepsEndingInTruncation) {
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
  // The 200 settling steps of the reset are not on the episode clock.
  EXPECT_NEAR(env->data().time, 10.0, 1e-9);
}

TEST(Cheetah, InitialStateIsSettledOnTheGroundAndVariesWithTheSeed) {
  auto env = Make(StateOnly());
  TimeStep ts;
  std::vector<std::vector<double>> starts;
  for (uint64_t seed = 0; seed < 8; ++seed) {
    ASSERT_TRUE(env->Reset(seed, &ts));
    const mjModel& m = env->model();
    const mjData& d = env->data();
    EXPECT_EQ(d.time, 0.0);
    // Leg joints stay within their ranges (up to the soft limits' give).
    for (int j = 3; j < m.njnt; ++j) {
      EXPECT_GE(d.qpos[j], m.jnt_range[2 * j] - 0.1) << "joint " << j << " seed " << seed;
      EXPECT_LE(d.qpos[j], m.jnt_range[2 * j + 1] + 0.1) << "joint " << j << " seed " << seed;
    }
    // The torso (started at z .7) has come down onto its legs or back and is nearly at rest.
    EXPECT_LT(d.xpos[3 * 1 + 2], 0.7) << seed;
    EXPECT_GT(d.xpos[3 * 1 + 2], 0.0) << seed;
    EXPECT_LT(std::abs(d.qvel[0]), 0.5) << seed;
    ASSERT_EQ(ts.observation.state.size(), static_cast<size_t>(kStateDim));
    EXPECT_EQ(ts.observation.state[0], d.qpos[1]) << "observation starts at root z";
    EXPECT_EQ(ts.observation.state[8], d.qvel[0]) << "then all velocities";
    starts.push_back(ts.observation.state);
  }
  EXPECT_NE(starts[0], starts[1]);
}

TEST(Cheetah, RewardIsForwardSpeedOverTenClipped) {
  auto env = Make(StateOnly(1));
  TimeStep ts;
  ASSERT_TRUE(env->Reset(0, &ts));
  // In the air nothing but gravity acts on the centre of mass, so its x speed holds for a step.
  for (const auto& [vx, expected] :
       std::vector<std::pair<double, double>>{{5.0, 0.5}, {2.5, 0.25}, {12.0, 1.0}, {-3.0, 0.0}}) {
    SetFlying(env.get(), vx);
    ASSERT_TRUE(env->Step(Zero(), &ts));
    EXPECT_NEAR(ts.reward, expected, 1e-6) << vx;
  }
  // On the ground, friction slows it a little within one step.
  SetFlying(env.get(), 5.0, 0.0, -0.1);
  ASSERT_TRUE(env->Step(Zero(), &ts));
  EXPECT_NEAR(ts.reward, 0.5, 0.03);
  // Rewards sum over the action repeat.
  auto repeated = Make(StateOnly(4));
  ASSERT_TRUE(repeated->Reset(0, &ts));
  SetFlying(repeated.get(), 5.0);
  ASSERT_TRUE(repeated->Step(Zero(), &ts));
  EXPECT_NEAR(ts.reward, 2.0, 1e-6);
}

TEST(Cheetah, SameSeedSameEpisodeDifferentSeedsDiffer) {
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

TEST(Cheetah, SideCameraFollowsTheCheetah) {
  constexpr int kSize = 64;
  auto env = Make(Pixels(kSize));
  TimeStep ts;
  ASSERT_TRUE(env->Reset(0, &ts));
  std::vector<double> columns;
  for (const double x : {0.0, 1.0, 7.0}) {
    SetFlying(env.get(), 0.0, x, 0.0);
    ASSERT_TRUE(env->Step(Zero(), &ts));
    int count = 0;
    columns.push_back(RobotColumn(ts.observation.pixels, kSize, &count));
    // Non-blank: the robot covers a good part of the frame.
    EXPECT_GT(count, kSize * kSize / 40) << x;
  }
  // The robot stays near the centre wherever it is (a fixed camera would lose it at x = 7).
  for (const double c : columns) EXPECT_NEAR(c, kSize / 2.0, kSize / 8.0);
  EXPECT_NEAR(columns[1], columns[0], 1.5);
  EXPECT_NEAR(columns[2], columns[0], 1.5);
}

TEST(Cheetah, CameraZeroKeepsItsOffsetFromTheCentreOfMassAndItsOrientation) {
  // Tracking the centre of mass: the camera neither turns with the cheetah nor loses it.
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
  EXPECT_NEAR(offset0[1], -3.0, 1e-9) << "to the side of the centre of mass";
  qpos[0] = 3.0;
  qpos[1] = 0.5;
  qpos[2] = 0.7;  // root pitch
  qpos[4] = 0.3;
  ASSERT_TRUE(env->SetStateForTest(qpos, qvel));
  const std::vector<double> moved = offset();
  for (int i = 0; i < 3; ++i) EXPECT_NEAR(moved[i], offset0[i], 1e-9) << i;
  for (int i = 0; i < 9; ++i) EXPECT_NEAR(d.cam_xmat[i], orientation0[i], 1e-12) << i;
}

TEST(Cheetah, RandomPolicyReturnIsInTheUsualRange) {
  // Uniform random actions earn about 10-30 per episode (a slow shuffle); far outside that range
  // the model or reward is off.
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
  EXPECT_GE(total / kEpisodes, 2.0);
  EXPECT_LE(total / kEpisodes, 60.0);
}

}  // namespace
}  // namespace eh::suites::dmc
