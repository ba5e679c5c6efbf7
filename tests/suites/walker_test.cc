// walker-walk through the control-suite loop: specs, episode length, randomised initial state,
// reward at constructed states, determinism and the tracking camera.
#include "suites/dmc/walker.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <vector>

#include "suites/dmc/dmc_task.h"
#include "tests/suites/dmc_test_support.h"

namespace eh::suites::dmc {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr int kActionDim = 6;
constexpr int kStateDim = 24;

using testing::Pixels;
using testing::StateOnly;

std::unique_ptr<DmcTask> Make(const EnvOptions& options) {
  return testing::MakeTask(MakeWalkerWalk, options);
}

Action Scripted(int t) { return testing::Scripted(kActionDim, t); }

Action Zero() { return testing::Zero(kActionDim); }

// Legs straight; the root (z offset from the 1.3 m start, x, pitch) as given, moving along x.
void SetRoot(DmcTask* env, double dz, double x, double pitch, double vx) {
  std::vector<double> qpos(9, 0.0), qvel(9, 0.0);
  qpos[0] = dz;
  qpos[1] = x;
  qpos[2] = pitch;
  qvel[1] = vx;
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

TEST(Walker, Specs) {
  auto env = Make(Pixels());
  const EnvSpec& spec = env->spec();
  EXPECT_EQ(spec.task, "dmc/walker-walk");
  EXPECT_EQ(spec.action.dim, kActionDim);
  EXPECT_EQ(spec.action.low, std::vector<double>(kActionDim, -1.0));
  EXPECT_EQ(spec.action.high, std::vector<double>(kActionDim, 1.0));
  EXPECT_EQ(spec.action_repeat, 2);
  EXPECT_EQ(spec.max_env_steps, 1000);
  EXPECT_EQ(spec.observation.state_dim, kStateDim);
  EXPECT_EQ(env->substeps(), 10);
  EXPECT_DOUBLE_EQ(env->model().opt.timestep, 0.0025);

  TimeStep ts;
  ASSERT_TRUE(env->Reset(1, &ts));
  EXPECT_EQ(ts.observation.pixels.size(), 9u * 84u * 84u);
  EXPECT_EQ(ts.observation.state.size(), static_cast<size_t>(kStateDim));
}

TEST(Walker, EpisodeIs1000EnvStepsEndingInTruncation) {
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
    ASSERT_LE(agent_steps, 500);
  }
  EXPECT_EQ(agent_steps, 500);
  EXPECT_EQ(env_steps, 1000);
  EXPECT_TRUE(ts.truncated);
  EXPECT_NEAR(env->data().time, 25.0, 1e-9);
}

TEST(Walker, InitialStateRandomisesJointsAndPitchButNotPosition) {
  auto env = Make(StateOnly());
  TimeStep ts;
  double min_pitch = kPi, max_pitch = -kPi;
  std::vector<std::vector<double>> starts;
  for (uint64_t seed = 0; seed < 20; ++seed) {
    ASSERT_TRUE(env->Reset(seed, &ts));
    const mjModel& m = env->model();
    const mjData& d = env->data();
    EXPECT_EQ(d.qpos[0], 0.0) << "root z untouched";
    EXPECT_EQ(d.qpos[1], 0.0) << "root x untouched";
    const double pitch = d.qpos[2];
    EXPECT_GT(pitch, -kPi);
    EXPECT_LT(pitch, kPi);
    min_pitch = std::min(min_pitch, pitch);
    max_pitch = std::max(max_pitch, pitch);
    for (int j = 3; j < m.njnt; ++j) {
      EXPECT_GE(d.qpos[j], m.jnt_range[2 * j]) << "joint " << j;
      EXPECT_LE(d.qpos[j], m.jnt_range[2 * j + 1]) << "joint " << j;
    }
    for (int i = 0; i < m.nv; ++i) EXPECT_EQ(d.qvel[i], 0.0);
    // Observation: torso orientation (cos, sin of the pitch), ..., torso height, velocities.
    const auto& s = ts.observation.state;
    ASSERT_EQ(s.size(), static_cast<size_t>(kStateDim));
    EXPECT_NEAR(s[0], std::cos(pitch), 1e-9);
    EXPECT_NEAR(s[1], std::sin(pitch), 1e-9);
    EXPECT_NEAR(s[14], 1.3, 1e-9);
    starts.push_back(s);
  }
  EXPECT_LT(min_pitch, -kPi / 2);
  EXPECT_GT(max_pitch, kPi / 2);
  EXPECT_NE(starts[0], starts[1]);
}

TEST(Walker, RewardAtConstructedStates) {
  auto env = Make(StateOnly(1));
  TimeStep ts;
  ASSERT_TRUE(env->Reset(0, &ts));
  // Standing upright and still: stand = 1, move = 0, reward = 1 / 6.
  SetRoot(env.get(), 0.0, 0.0, 0.0, 0.0);
  ASSERT_TRUE(env->Step(Zero(), &ts));
  EXPECT_NEAR(ts.reward, 1.0 / 6.0, 5e-3);
  // Upright in the air (no friction, so the speed holds) at walking speed or faster: 1.
  SetRoot(env.get(), 0.5, 0.0, 0.0, 1.5);
  ASSERT_TRUE(env->Step(Zero(), &ts));
  EXPECT_NEAR(ts.reward, 1.0, 1e-6);
  // Half a margin slow: move = 1 - 0.5 * 0.5 = 0.75.
  SetRoot(env.get(), 0.5, 0.0, 0.0, 0.75);
  ASSERT_TRUE(env->Step(Zero(), &ts));
  EXPECT_NEAR(ts.reward, (5.0 * 0.75 + 1.0) / 6.0, 1e-6);
  // Lying level at z .5 (in the air), fast: upright = 1/2, standing = gaussian at 0.7 / 0.6
  // margins = 0.1^((7/6)^2); the fall during the step moves it by well under 1e-3.
  SetRoot(env.get(), -0.8, 0.0, kPi / 2, 2.0);
  ASSERT_TRUE(env->Step(Zero(), &ts));
  const double standing = std::pow(0.1, (7.0 / 6.0) * (7.0 / 6.0));
  EXPECT_NEAR(ts.reward, (3.0 * standing + 0.5) / 4.0, 2e-3);
  // Upside down high in the air: standing = 1, upright = 0 → stand = 3/4.
  SetRoot(env.get(), 1.0, 0.0, kPi, 2.0);
  ASSERT_TRUE(env->Step(Zero(), &ts));
  EXPECT_NEAR(ts.reward, 0.75, 1e-4);
}

TEST(Walker, PositiveHipSwingsTheThighForwardAndTheKneeBendsBack) {
  // dm_control's leg hinges turn about -y (our earlier model used +y), so a positive hip angle
  // lifts the thigh forward and the knee's negative range folds the shin backwards.
  auto env = Make(StateOnly(1));
  TimeStep ts;
  ASSERT_TRUE(env->Reset(0, &ts));
  const mjModel& m = env->model();
  const mjData& d = env->data();
  const int thigh = mj_name2id(&m, mjOBJ_BODY, "right_thigh");
  const int foot = mj_name2id(&m, mjOBJ_BODY, "right_foot");
  const int hip = mj_name2id(&m, mjOBJ_JOINT, "right_hip");
  const int knee = mj_name2id(&m, mjOBJ_JOINT, "right_knee");
  ASSERT_GE(thigh, 0);
  ASSERT_GE(foot, 0);
  ASSERT_GE(hip, 0);
  ASSERT_GE(knee, 0);
  std::vector<double> qpos(static_cast<size_t>(m.nq), 0.0), qvel(static_cast<size_t>(m.nv), 0.0);
  qpos[static_cast<size_t>(m.jnt_qposadr[hip])] = 0.5;
  ASSERT_TRUE(env->SetStateForTest(qpos, qvel));
  EXPECT_GT(d.xipos[3 * thigh + 0], 0.05) << "thigh centre ahead of the hip";
  qpos[static_cast<size_t>(m.jnt_qposadr[hip])] = 0.0;
  qpos[static_cast<size_t>(m.jnt_qposadr[knee])] = -1.0;
  ASSERT_TRUE(env->SetStateForTest(qpos, qvel));
  EXPECT_LT(d.xpos[3 * foot + 0], -0.2) << "ankle behind the knee";
}

TEST(Walker, SameSeedSameEpisodeDifferentSeedsDiffer) {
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
  EXPECT_NE(ra, rc);
}

TEST(Walker, SideCameraFollowsTheWalker) {
  constexpr int kSize = 64;
  auto env = Make(Pixels(kSize));
  TimeStep ts;
  ASSERT_TRUE(env->Reset(0, &ts));
  std::vector<double> columns;
  for (const double x : {0.0, 1.0, 5.0}) {
    SetRoot(env.get(), 0.0, x, 0.0, 0.0);
    ASSERT_TRUE(env->Step(Zero(), &ts));
    int count = 0;
    columns.push_back(RobotColumn(ts.observation.pixels, kSize, &count));
    EXPECT_GT(count, kSize * kSize / 80) << x;
  }
  for (const double c : columns) EXPECT_NEAR(c, kSize / 2.0, kSize / 8.0);
  EXPECT_NEAR(columns[1], columns[0], 1.5);
  EXPECT_NEAR(columns[2], columns[0], 1.5);
}

TEST(Walker, CameraZeroKeepsItsOffsetFromTheCentreOfMassAndItsOrientation) {
  // Tracking the centre of mass: the camera neither turns with the walker nor loses it.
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
  EXPECT_NEAR(offset0[1], -2.0, 1e-9) << "to the side of the centre of mass";
  qpos[1] = 3.0;
  qpos[0] = 0.5;
  qpos[2] = 0.7;  // root pitch
  qpos[4] = -0.5;
  ASSERT_TRUE(env->SetStateForTest(qpos, qvel));
  const std::vector<double> moved = offset();
  for (int i = 0; i < 3; ++i) EXPECT_NEAR(moved[i], offset0[i], 1e-9) << i;
  for (int i = 0; i < 9; ++i) EXPECT_NEAR(d.cam_xmat[i], orientation0[i], 1e-12) << i;
}

TEST(Walker, RandomPolicyReturnIsInTheUsualRange) {
  // Uniform random actions earn about 25-50 (mostly the lying-down stand term); far outside that
  // range the model or reward is off.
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
  EXPECT_GE(total / kEpisodes, 10.0);
  EXPECT_LE(total / kEpisodes, 120.0);
}

}  // namespace
}  // namespace eh::suites::dmc
