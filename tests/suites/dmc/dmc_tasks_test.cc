// The seven control-suite tasks through the shared DmcTask loop. One table row per task (Tasks())
// gives its spec, a scripted action, constructed states with the rewards they earn and, for the
// tasks that have them, a tracking camera, a render check and a random policy's return range;
// the parameterised tests check every row the same way. Checks that only one task has follow as
// plain tests, task by task.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <optional>
#include <ostream>
#include <random>
#include <set>
#include <string>
#include <utility>
#include <vector>

#include "suites/dmc/ball_in_cup.h"
#include "suites/dmc/cartpole.h"
#include "suites/dmc/cheetah.h"
#include "suites/dmc/dmc_task.h"
#include "suites/dmc/finger.h"
#include "suites/dmc/hopper.h"
#include "suites/dmc/reacher.h"
#include "suites/dmc/walker.h"
#include "suites/mujoco/model.h"
#include "tests/suites/dmc_test_support.h"
#include "tests/suites/mujoco_guard.h"

namespace eh::suites::dmc {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr int kEpisodeEnvSteps = 1000;

using testing::Pixels;
using testing::StateOnly;

Action Act(std::vector<double> u) {
  Action a;
  a.continuous = std::move(u);
  return a;
}

/// A state to construct with SetStateForTest.
struct State {
  std::vector<double> qpos, qvel;
};

// ---- Per-task actions and states ----------------------------------------------------------------

// Cartpole: a fixed, state-independent push that moves the cart both ways.
double CartpoleScript(int t) { return std::sin(0.3 * t) + 0.3; }
Action CartpoleScripted(int t) { return Act({CartpoleScript(t)}); }

// Cheetah: all joints at zero, lifted `lift` m above the start height, moving along x at `vx`.
State CheetahFlying(double vx, double x = 0.0, double lift = 1.0) {
  State s{std::vector<double>(9, 0.0), std::vector<double>(9, 0.0)};
  s.qpos[0] = x;
  s.qpos[1] = lift;
  s.qvel[0] = vx;
  return s;
}

// Walker: legs straight; the root (z offset from the 1.3 m start, x, pitch) as given, moving
// along x.
State WalkerRoot(double dz, double x, double pitch, double vx) {
  State s{std::vector<double>(9, 0.0), std::vector<double>(9, 0.0)};
  s.qpos[0] = dz;
  s.qpos[1] = x;
  s.qpos[2] = pitch;
  s.qvel[1] = vx;
  return s;
}

// Hopper: leg straight but for a slightly bent knee (inside its 5..150 degree range); the root
// (x, z offset from the 1 m start, pitch) as given, moving along x.
State HopperRoot(double x, double dz, double pitch, double vx) {
  State s{std::vector<double>(7, 0.0), std::vector<double>(7, 0.0)};
  s.qpos[0] = x;
  s.qpos[1] = dz;
  s.qpos[2] = pitch;
  s.qpos[5] = 0.1;
  s.qvel[0] = vx;
  return s;
}

// Hopper folded at the hip so the torso is beside the foot, moving fast.
State HopperFolded() {
  State s{std::vector<double>(7, 0.0), std::vector<double>(7, 0.0)};
  s.qpos[1] = 0.5;
  s.qpos[4] = -170.0 * kPi / 180.0;
  s.qpos[5] = 150.0 * kPi / 180.0;
  s.qvel[0] = 3.0;
  return s;
}

// Reacher: shoulder to wrist and wrist to fingertip centre.
constexpr double kReacherLink = 0.12;

// The target's world (x, y): the finger's position plus the observed finger-to-target vector.
std::pair<double, double> TargetOf(const DmcTask& env, const std::vector<double>& obs) {
  const int finger = mj_name2id(&env.model(), mjOBJ_GEOM, "finger");
  const double* p = env.data().geom_xpos + 3 * finger;
  return {p[0] + obs[2], p[1] + obs[3]};
}

// Joint angles that put the fingertip's centre at planar point (x, y) (elbow one way).
std::vector<double> Reach(double x, double y) {
  constexpr double l = kReacherLink;
  const double r2 = x * x + y * y;
  const double wrist = std::acos(std::clamp((r2 - 2 * l * l) / (2 * l * l), -1.0, 1.0));
  const double shoulder =
      std::atan2(y, x) - std::atan2(l * std::sin(wrist), l + l * std::cos(wrist));
  return {shoulder, wrist};
}

// Finger: folded up and back, well clear of the spinner whatever its angle.
const std::vector<double> kFingerClear = {1.9, 1.9, 0.0};
State FingerClearSpinning(double spinner_velocity) {
  return {kFingerClear, {0.0, 0.0, spinner_velocity}};
}

// Ball in cup: qpos is (cup x, cup z, ball x, ball z); the ball's slides are about (0, .2), the
// cup's target box centre sits at (0, .55) when the cup is at rest, i.e. ball qpos (0, .35).
constexpr double kBallInCupZ = 0.35;
State BallInCup(double cup_x, double ball_x, double ball_z) {
  return {{cup_x, 0.0, ball_x, ball_z}, {0.0, 0.0, 0.0, 0.0}};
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

// ---- The table ----------------------------------------------------------------------------------

/// What EnvSpec and the model must say.
struct SpecRow {
  const char* task = "";
  int action_dim = 0;
  int action_repeat = 0;  ///< the task's default
  int state_dim = 0;
  int substeps = 0;
  double timestep = 0.0;
  double episode_seconds = 0.0;  ///< simulated time at the end of the 1000-step episode
};

/// One constructed state and the reward a step from it earns.
struct RewardCase {
  const char* what = "";
  State state;
  double expected = 0.0;
  double tolerance = 0.0;
  bool exact = false;          ///< EXPECT_EQ instead of EXPECT_NEAR within `tolerance`
  std::vector<double> action;  ///< held for the step; empty: every actuator off
  int steps = 1;               ///< consecutive steps from the state, each earning `expected`
  void (*before)(const DmcTask& env) = nullptr;                     ///< more checks of the state
  void (*after)(const DmcTask& env, const TimeStep& ts) = nullptr;  ///< ... of the last step

  RewardCase Acting(std::vector<double> a) const {
    RewardCase c = *this;
    c.action = std::move(a);
    return c;
  }
  RewardCase For(int n) const {
    RewardCase c = *this;
    c.steps = n;
    return c;
  }
  RewardCase Before(void (*check)(const DmcTask&)) const {
    RewardCase c = *this;
    c.before = check;
    return c;
  }
  RewardCase After(void (*check)(const DmcTask&, const TimeStep&)) const {
    RewardCase c = *this;
    c.after = check;
    return c;
  }
};

RewardCase Near(const char* what, State state, double expected, double tolerance) {
  RewardCase c;
  c.what = what;
  c.state = std::move(state);
  c.expected = expected;
  c.tolerance = tolerance;
  return c;
}

RewardCase Exactly(const char* what, State state, double expected) {
  RewardCase c = Near(what, std::move(state), expected, 0.0);
  c.exact = true;
  return c;
}

/// Constructed states on one environment, in order, after one Reset.
struct RewardStates {
  uint64_t seed = 0;
  int action_repeat = 1;
  std::vector<RewardCase> cases;
  /// More states, placed from what the episode drew (reacher's target); after `cases`.
  std::vector<RewardCase> (*drawn)(const DmcTask& env, const TimeStep& first) = nullptr;
};

RewardStates AfterReset(uint64_t seed, int action_repeat, std::vector<RewardCase> cases) {
  RewardStates states;
  states.seed = seed;
  states.action_repeat = action_repeat;
  states.cases = std::move(cases);
  return states;
}

/// A camera 0 that tracks the centre of mass from the side (the locomotion tasks).
struct CameraRow {
  std::vector<double> xs;  ///< root x positions the side view is rendered at (the first is 0)
  State (*at)(double x) = nullptr;  ///< the robot upright at root x
  int min_pixels_divisor = 1;       ///< the robot covers more than 64² / this of a 64² frame
  double side_offset = 0.0;         ///< camera 0's y offset from the centre of mass
  std::vector<double> moved_qpos;   ///< a displaced, pitched and bent pose
};

/// A render that is not blank and changes when the robot is pushed.
struct RenderRow {
  std::vector<double> push;  ///< held for 5 steps
  const char* moved = "";
};

/// The mean return of uniform random actions.
struct RandomPolicyRow {
  uint64_t rng_seed = 0;
  int episodes = 0;  ///< environment seeds 0, 1, ...
  double at_least = 0.0;
  double below = 0.0;
  const char* why = "";
};

struct TaskRow {
  const char* id = "";  ///< the test-name suffix
  std::unique_ptr<DmcTaskDefinition> (*make)() = nullptr;
  SpecRow spec;
  Action (*scripted)(int t) = nullptr;    ///< a fixed, state-independent action sequence
  bool compare_pixels = false;            ///< the determinism test also compares 32² pixel frames
  bool scripted_return_positive = false;  ///< the scripted episode (seed 42) earns something
  bool seed_changes_scripted_return = false;  ///< seeds 42 and 43 earn different returns
  std::vector<RewardStates> rewards;
  std::optional<CameraRow> camera;
  std::optional<RenderRow> render;
  std::optional<RandomPolicyRow> random_policy;
};

// Names the row in gtest's messages (instead of its bytes).
void PrintTo(const TaskRow& row, std::ostream* os) { *os << row.spec.task; }

void NothingTouches(const DmcTask& env) { EXPECT_EQ(env.data().ncon, 0); }

void CartpoleObservesThePoleUpright(const DmcTask&, const TimeStep& ts) {
  EXPECT_NEAR(ts.observation.state[1], 1.0, 1e-6) << "cos";
}

TaskRow CartpoleRow() {
  TaskRow row;
  row.id = "Cartpole";
  row.make = MakeCartpoleSwingup;
  row.spec = {"dmc/cartpole-swingup",  /*action_dim=*/1, /*action_repeat=*/8,
              /*state_dim=*/5,         /*substeps=*/1,   /*timestep=*/0.01,
              /*episode_seconds=*/10.0};
  row.scripted = CartpoleScripted;
  row.compare_pixels = true;
  row.scripted_return_positive = true;
  row.seed_changes_scripted_return = true;
  const State upright{{0.0, 0.0}, {0.0, 0.0}};
  row.rewards = {
      AfterReset(
          0, 1,
          {
              Near("upright, centred, at rest, no control: every factor is 1", upright, 1.0, 1e-3)
                  .After(CartpoleObservesThePoleUpright),
              Near("full control costs a fifth: small_control = (4 + 0) / 5", upright, 0.8, 1e-2)
                  .Acting({1.0}),
              Near("pole hanging straight down: upright = (cos + 1) / 2 = 0",
                   {{0.0, kPi}, {0.0, 0.0}}, 0.0, 1e-3),
              Near("horizontal pole: upright = 1/2", {{0.0, kPi / 2}, {0.0, 0.0}}, 0.5, 1e-2),
              Near("cart 1 m off centre, half the 2 m margin: centered = (1 + 0.1^(1/4)) / 2",
                   {{1.0, 0.0}, {0.0, 0.0}}, (1.0 + std::pow(0.1, 0.25)) / 2.0, 1e-3),
              Near("spinning pole: small_velocity = (1 + 0.1) / 2 at 5 rad/s",
                   {{0.0, 0.0}, {0.0, 5.0}}, 0.55, 0.02),
          }),
      AfterReset(0, 8, {Near("rewards sum over the action repeat", upright, 8.0, 8e-3)}),
  };
  return row;
}

TaskRow CheetahRow() {
  TaskRow row;
  row.id = "Cheetah";
  row.make = MakeCheetahRun;
  row.spec = {"dmc/cheetah-run",       /*action_dim=*/6, /*action_repeat=*/4,
              /*state_dim=*/17,        /*substeps=*/1,   /*timestep=*/0.01,
              /*episode_seconds=*/10.0};  // the reset's 200 settling steps are not on the clock
  row.scripted = [](int t) { return testing::Scripted(6, t); };
  row.scripted_return_positive = true;
  row.seed_changes_scripted_return = true;
  // In the air nothing but gravity acts on the centre of mass, so its x speed holds for a step.
  row.rewards = {
      AfterReset(0, 1,
                 {
                     Near("flying at 5 m/s", CheetahFlying(5.0), 0.5, 1e-6),
                     Near("flying at 2.5 m/s", CheetahFlying(2.5), 0.25, 1e-6),
                     Near("flying at 12 m/s: clipped", CheetahFlying(12.0), 1.0, 1e-6),
                     Near("flying backwards", CheetahFlying(-3.0), 0.0, 1e-6),
                     Near("on the ground, friction slows it a little within one step",
                          CheetahFlying(5.0, 0.0, -0.1), 0.5, 0.03),
                 }),
      AfterReset(0, 4, {Near("rewards sum over the action repeat", CheetahFlying(5.0), 2.0, 1e-6)}),
  };
  row.camera = CameraRow{{0.0, 1.0, 7.0},
                         [](double x) { return CheetahFlying(0.0, x, 0.0); },
                         40,
                         -3.0,
                         {3.0, 0.5, /*root pitch=*/0.7, 0.0, 0.3, 0.0, 0.0, 0.0, 0.0}};
  row.random_policy =
      RandomPolicyRow{7, 2, 2.0, 60.0, "uniform random actions earn about 10-30 per episode"};
  return row;
}

TaskRow WalkerRow() {
  TaskRow row;
  row.id = "Walker";
  row.make = MakeWalkerWalk;
  row.spec = {"dmc/walker-walk",       /*action_dim=*/6, /*action_repeat=*/2,
              /*state_dim=*/24,        /*substeps=*/10,  /*timestep=*/0.0025,
              /*episode_seconds=*/25.0};
  row.scripted = [](int t) { return testing::Scripted(6, t); };
  row.scripted_return_positive = true;
  row.seed_changes_scripted_return = true;
  // Lying level at z .5 (in the air): standing = gaussian at 0.7 / 0.6 margins.
  const double standing = std::pow(0.1, (7.0 / 6.0) * (7.0 / 6.0));
  row.rewards = {
      AfterReset(0, 1,
                 {
                     Near("standing upright and still: stand = 1, move = 0, reward = 1/6",
                          WalkerRoot(0.0, 0.0, 0.0, 0.0), 1.0 / 6.0, 5e-3),
                     Near("upright in the air (no friction, the speed holds) at walking speed",
                          WalkerRoot(0.5, 0.0, 0.0, 1.5), 1.0, 1e-6),
                     Near("half a margin slow: move = 1 - 0.5 * 0.5 = 0.75",
                          WalkerRoot(0.5, 0.0, 0.0, 0.75), (5.0 * 0.75 + 1.0) / 6.0, 1e-6),
                     Near("lying level, fast: upright = 1/2 (the fall moves it well under 1e-3)",
                          WalkerRoot(-0.8, 0.0, kPi / 2, 2.0), (3.0 * standing + 0.5) / 4.0, 2e-3),
                     Near("upside down high in the air: standing = 1, upright = 0, stand = 3/4",
                          WalkerRoot(1.0, 0.0, kPi, 2.0), 0.75, 1e-4),
                 }),
  };
  row.camera = CameraRow{{0.0, 1.0, 5.0},
                         [](double x) { return WalkerRoot(0.0, x, 0.0, 0.0); },
                         80,
                         -2.0,
                         {0.5, 3.0, /*root pitch=*/0.7, 0.0, -0.5, 0.0, 0.0, 0.0, 0.0}};
  row.random_policy = RandomPolicyRow{
      7, 2, 10.0, 120.0, "uniform random actions earn about 25-50 (mostly the lying stand term)"};
  return row;
}

void HopperTorsoIsLow(const DmcTask& env) {
  const mjData& d = env.data();
  const double height = d.xipos[3 * 1 + 2] - d.xipos[3 * (env.model().nbody - 1) + 2];
  ASSERT_LT(height, 0.6);
}

TaskRow HopperRow() {
  TaskRow row;
  row.id = "Hopper";
  row.make = MakeHopperHop;
  row.spec = {"dmc/hopper-hop",        /*action_dim=*/4, /*action_repeat=*/4,
              /*state_dim=*/15,        /*substeps=*/4,   /*timestep=*/0.005,
              /*episode_seconds=*/20.0};
  row.scripted = [](int t) { return testing::Scripted(4, t); };
  // Upright in the air, so the speed holds: the torso is ~1 m above the foot (standing = 1) and
  // hopping = clip(v / 2, 0, 1).
  row.rewards = {
      AfterReset(
          0, 1,
          {
              Near("upright in the air at 2.5 m/s", HopperRoot(0.0, 0.5, 0.0, 2.5), 1.0, 1e-6),
              Near("upright in the air at 2 m/s", HopperRoot(0.0, 0.5, 0.0, 2.0), 1.0, 1e-6),
              Near("upright in the air at 1 m/s", HopperRoot(0.0, 0.5, 0.0, 1.0), 0.5, 1e-6),
              Near("upright in the air backwards", HopperRoot(0.0, 0.5, 0.0, -1.0), 0.0, 1e-6),
              Near("standing is measured from the foot, not the floor: 3 m up still counts",
                   HopperRoot(0.0, 3.0, 0.0, 2.5), 1.0, 1e-6),
              Exactly("lying level (torso no higher than the foot): nothing, however fast",
                      HopperRoot(0.0, 0.0, kPi / 2, 3.0), 0.0),
              Exactly("folded at the hip so the torso is beside the foot: also too low",
                      HopperFolded(), 0.0)
                  .Before(HopperTorsoIsLow),
          }),
  };
  row.camera = CameraRow{{0.0, 1.0, 5.0},
                         [](double x) { return HopperRoot(x, 0.2, 0.0, 0.0); },
                         100,
                         -2.8,
                         {3.0, 0.5, /*root pitch=*/0.7, 0.0, -0.5, 0.0, 0.0}};
  row.random_policy = RandomPolicyRow{
      7, 2, 0.0, 5.0, "uniform random actions earn essentially nothing (hopping needs speed)"};
  return row;
}

void ReacherObservesTheTargetAtTheFingertip(const DmcTask&, const TimeStep& ts) {
  EXPECT_LT(std::hypot(ts.observation.state[2], ts.observation.state[3]), 1e-6);
}

// The fingertip on the target, just inside and just outside .06 (target plus finger radius)
// along the radial direction (outwards while the arm reaches that far, else inwards; the wrist
// limit keeps the finger .042 from the base), and on the far side of the arena.
std::vector<RewardCase> ReacherStatesAroundTheTarget(const DmcTask& env, const TimeStep& first) {
  const std::pair<double, double> target = TargetOf(env, first.observation.state);
  const double tx = target.first, ty = target.second;
  const double r = std::hypot(tx, ty);
  const double direction = r + 0.07 <= 0.23 ? 1.0 : -1.0;
  const auto radial = [&](double offset) {
    const double scale = (r + direction * offset) / r;
    return State{Reach(tx * scale, ty * scale), {0.0, 0.0}};
  };
  return {
      Exactly("fingertip on the target", State{Reach(tx, ty), {0.0, 0.0}}, 1.0)
          .After(ReacherObservesTheTargetAtTheFingertip),
      Exactly("0.055 from the target", radial(0.055), 1.0),
      Exactly("0.07 from the target", radial(0.07), 0.0),
      Exactly("far side of the arena", State{Reach(-tx, -ty), {0.0, 0.0}}, 0.0),
  };
}

TaskRow ReacherRow() {
  TaskRow row;
  row.id = "Reacher";
  row.make = MakeReacherEasy;
  row.spec = {"dmc/reacher-easy",      /*action_dim=*/2, /*action_repeat=*/4,
              /*state_dim=*/6,         /*substeps=*/1,   /*timestep=*/0.02,
              /*episode_seconds=*/20.0};
  row.scripted = [](int t) { return Act({std::sin(0.3 * t), std::cos(0.17 * t)}); };
  row.scripted_return_positive = true;
  row.seed_changes_scripted_return = true;
  for (uint64_t seed = 0; seed < 5; ++seed) {
    RewardStates states = AfterReset(seed, 1, {});
    states.drawn = ReacherStatesAroundTheTarget;
    row.rewards.push_back(states);
  }
  row.render = RenderRow{{1.0, 1.0}, "the arm moved"};
  row.random_policy = RandomPolicyRow{123, 5, 0.0, 300.0, ""};
  return row;
}

void FingerSpinnerSlowsALittle(const DmcTask&, const TimeStep& ts) {
  // Damping .03 and friction loss .1 slow it by about 1 rad/s per control step.
  EXPECT_LT(ts.observation.state[6], -15.0);
  EXPECT_GT(ts.observation.state[6], -20.0);
}

TaskRow FingerRow() {
  TaskRow row;
  row.id = "Finger";
  row.make = MakeFingerSpin;
  row.spec = {"dmc/finger-spin",       /*action_dim=*/2, /*action_repeat=*/2,
              /*state_dim=*/9,         /*substeps=*/2,   /*timestep=*/0.01,
              /*episode_seconds=*/20.0};
  row.scripted = [](int t) { return Act({std::sin(0.2 * t), std::cos(0.31 * t)}); };
  row.scripted_return_positive = true;
  row.seed_changes_scripted_return = true;
  row.rewards = {
      AfterReset(
          0, 2,
          {
              Exactly("spinning at -20 rad/s: 1 per control step, summed over the repeat of 2",
                      FingerClearSpinning(-20.0), 2.0)
                  .Before(NothingTouches)
                  .After(FingerSpinnerSlowsALittle),
              Exactly("at rest", FingerClearSpinning(0.0), 0.0),
              Exactly("the positive direction does not count", FingerClearSpinning(20.0), 0.0),
              Exactly("slower than 15 rad/s", FingerClearSpinning(-14.0), 0.0),
          }),
  };
  row.render = RenderRow{{1.0, -1.0}, "the finger moved"};
  row.random_policy = RandomPolicyRow{123, 5, 0.0, 100.0, ""};
  return row;
}

TaskRow BallInCupRow() {
  TaskRow row;
  row.id = "BallInCup";
  row.make = MakeBallInCupCatch;
  row.spec = {"dmc/ball_in_cup-catch", /*action_dim=*/2, /*action_repeat=*/4,
              /*state_dim=*/8,         /*substeps=*/10,  /*timestep=*/0.002,
              /*episode_seconds=*/20.0};
  row.scripted = [](int t) { return Act({std::sin(0.25 * t), std::cos(0.4 * t)}); };
  row.rewards = {
      AfterReset(0, 1,
                 {
                     Exactly("ball at the target box centre: it settles onto the cup's bottom, "
                             "still inside the box",
                             BallInCup(0.0, 0.0, kBallInCupZ), 1.0)
                         .For(10)
                         .Before(NothingTouches),
                     Exactly("the cup moved away: the box follows the cup",
                             BallInCup(0.1, 0.0, kBallInCupZ), 0.0),
                     Exactly("ball hanging below the cup", BallInCup(0.0, 0.15, 0.2), 0.0),
                     Exactly("ball above the rim", BallInCup(0.0, 0.0, 0.45), 0.0),
                 }),
  };
  row.render = RenderRow{{1.0, 1.0}, "the cup and ball moved"};
  row.random_policy =
      RandomPolicyRow{123, 5, 0.0, 500.0, "sparse: most of 1000 steps earn nothing"};
  return row;
}

const std::vector<TaskRow>& Tasks() {
  static const std::vector<TaskRow> rows = {CartpoleRow(), CheetahRow(), WalkerRow(),   HopperRow(),
                                            ReacherRow(),  FingerRow(),  BallInCupRow()};
  return rows;
}

template <class Section>
std::vector<TaskRow> TasksWith(std::optional<Section> TaskRow::*section) {
  std::vector<TaskRow> with;
  for (const TaskRow& row : Tasks()) {
    if (row.*section) with.push_back(row);
  }
  return with;
}

std::string RowName(const ::testing::TestParamInfo<TaskRow>& info) { return info.param.id; }

std::unique_ptr<DmcTask> Make(const TaskRow& row, const EnvOptions& options) {
  return testing::MakeTask(row.make, options);
}

// ---- Every task ---------------------------------------------------------------------------------

class ControlSuiteTask : public ::testing::TestWithParam<TaskRow> {};

TEST_P(ControlSuiteTask, Specs) {
  const TaskRow& row = GetParam();
  auto env = Make(row, Pixels());
  ASSERT_NE(env, nullptr);
  const EnvSpec& spec = env->spec();
  EXPECT_EQ(spec.task, row.spec.task);
  EXPECT_EQ(spec.action.type, categories::ActionType::kContinuous);
  EXPECT_EQ(spec.action.dim, row.spec.action_dim);
  EXPECT_EQ(spec.action.low, std::vector<double>(row.spec.action_dim, -1.0));
  EXPECT_EQ(spec.action.high, std::vector<double>(row.spec.action_dim, 1.0));
  EXPECT_EQ(spec.action_repeat, row.spec.action_repeat);
  EXPECT_EQ(spec.max_env_steps, kEpisodeEnvSteps);
  EXPECT_TRUE(spec.observation.has_pixels);
  EXPECT_EQ(spec.observation.frame_stack, 3);
  EXPECT_EQ(spec.observation.channels, 9);
  EXPECT_EQ(spec.observation.height, 84);
  EXPECT_EQ(spec.observation.width, 84);
  EXPECT_EQ(spec.observation.state_dim, row.spec.state_dim);
  EXPECT_EQ(env->substeps(), row.spec.substeps);
  EXPECT_DOUBLE_EQ(env->model().opt.timestep, row.spec.timestep);

  TimeStep ts;
  ASSERT_TRUE(env->Reset(1, &ts));
  EXPECT_EQ(ts.observation.pixels.size(), 9u * 84u * 84u);
  EXPECT_EQ(ts.observation.state.size(), static_cast<size_t>(row.spec.state_dim));
}

TEST_P(ControlSuiteTask, EpisodeIs1000EnvStepsEndingInTruncation) {
  const TaskRow& row = GetParam();
  auto env = Make(row, StateOnly());
  ASSERT_NE(env, nullptr);
  const int repeat = row.spec.action_repeat;
  TimeStep ts;
  ASSERT_TRUE(env->Reset(3, &ts));
  EXPECT_TRUE(ts.first());
  EXPECT_EQ(ts.env_steps, 0);
  int agent_steps = 0, env_steps = 0;
  while (!ts.last()) {
    ASSERT_TRUE(env->Step(row.scripted(agent_steps), &ts));
    ++agent_steps;
    env_steps += ts.env_steps;
    EXPECT_EQ(ts.env_steps, repeat);
    EXPECT_DOUBLE_EQ(ts.discount, 1.0);
    EXPECT_EQ(ts.truncated, ts.last());
    if (!ts.last()) {
      EXPECT_EQ(ts.type, StepType::kMid);
    }
    ASSERT_LE(agent_steps, kEpisodeEnvSteps / repeat);
  }
  EXPECT_EQ(agent_steps, kEpisodeEnvSteps / repeat);
  EXPECT_EQ(env_steps, kEpisodeEnvSteps);
  EXPECT_TRUE(ts.truncated);
  EXPECT_DOUBLE_EQ(ts.discount, 1.0);
  EXPECT_NEAR(env->data().time, row.spec.episode_seconds, 1e-9);
  // Stepping past the end is an error until the next reset.
  const auto after = env->Step(testing::Zero(row.spec.action_dim), &ts);
  ASSERT_FALSE(after);
  EXPECT_NE(after.error().message.find("Reset"), std::string::npos);
  ASSERT_TRUE(env->Reset(4, &ts));
  EXPECT_TRUE(env->Step(testing::Zero(row.spec.action_dim), &ts));
}

/// What a scripted episode showed: the first observation, then every step's.
struct Episode {
  std::vector<double> first_state, states, rewards;
  std::vector<uint8_t> first_pixels, pixels;
  double total = 0.0;
};

void RunScripted(DmcTask* env, Action (*scripted)(int), uint64_t seed, Episode* out) {
  TimeStep ts;
  ASSERT_TRUE(env->Reset(seed, &ts));
  out->first_state = ts.observation.state;
  out->first_pixels = ts.observation.pixels;
  for (int t = 0; !ts.last(); ++t) {
    ASSERT_TRUE(env->Step(scripted(t), &ts));
    out->rewards.push_back(ts.reward);
    out->total += ts.reward;
    out->states.insert(out->states.end(), ts.observation.state.begin(), ts.observation.state.end());
    out->pixels.insert(out->pixels.end(), ts.observation.pixels.begin(),
                       ts.observation.pixels.end());
  }
}

void ExpectSameEpisode(const Episode& a, const Episode& b) {
  EXPECT_EQ(a.first_state, b.first_state);
  EXPECT_EQ(a.first_pixels, b.first_pixels);
  EXPECT_EQ(a.rewards, b.rewards);
  EXPECT_EQ(a.total, b.total);
  EXPECT_EQ(a.states, b.states);
  EXPECT_TRUE(a.pixels == b.pixels) << "pixels differ";
}

TEST_P(ControlSuiteTask, SameSeedSameEpisodeDifferentSeedsDiffer) {
  const TaskRow& row = GetParam();
  const EnvOptions options = row.compare_pixels ? Pixels(32) : StateOnly();
  auto a = Make(row, options);
  auto b = Make(row, options);
  ASSERT_TRUE(a && b);
  Episode first, twin, other, again;
  RunScripted(a.get(), row.scripted, 42, &first);
  RunScripted(b.get(), row.scripted, 42, &twin);
  RunScripted(a.get(), row.scripted, 43, &other);
  // Reset with the same seed on a used environment replays the same episode.
  RunScripted(a.get(), row.scripted, 42, &again);
  ASSERT_FALSE(HasFatalFailure());
  ASSERT_EQ(first.rewards.size(), static_cast<size_t>(kEpisodeEnvSteps / row.spec.action_repeat));
  EXPECT_EQ(first.pixels.empty(), !row.compare_pixels);
  {
    SCOPED_TRACE("same seed, another environment");
    ExpectSameEpisode(first, twin);
  }
  {
    SCOPED_TRACE("same seed, the used environment");
    ExpectSameEpisode(first, again);
  }
  EXPECT_NE(first.first_state, other.first_state) << "a different seed starts elsewhere";
  EXPECT_NE(first.states, other.states);
  if (row.seed_changes_scripted_return) {
    EXPECT_NE(first.total, other.total);
  }
  if (row.scripted_return_positive) {
    EXPECT_GT(first.total, 0.0);
  }
}

TEST_P(ControlSuiteTask, RewardAtConstructedStates) {
  const TaskRow& row = GetParam();
  ASSERT_FALSE(row.rewards.empty());
  for (const RewardStates& states : row.rewards) {
    auto env = Make(row, StateOnly(states.action_repeat));
    ASSERT_NE(env, nullptr);
    TimeStep ts;
    ASSERT_TRUE(env->Reset(states.seed, &ts));
    std::vector<RewardCase> cases = states.cases;
    if (states.drawn != nullptr) {
      const std::vector<RewardCase> drawn = states.drawn(*env, ts);
      cases.insert(cases.end(), drawn.begin(), drawn.end());
    }
    ASSERT_FALSE(cases.empty());
    for (const RewardCase& c : cases) {
      SCOPED_TRACE(::testing::Message() << "seed " << states.seed << ", action repeat "
                                        << states.action_repeat << ": " << c.what);
      ASSERT_TRUE(env->SetStateForTest(c.state.qpos, c.state.qvel));
      if (c.before != nullptr) c.before(*env);
      ASSERT_FALSE(HasFatalFailure());
      const Action action = c.action.empty() ? testing::Zero(row.spec.action_dim) : Act(c.action);
      for (int t = 0; t < c.steps; ++t) {
        ASSERT_TRUE(env->Step(action, &ts));
        EXPECT_EQ(ts.env_steps, states.action_repeat);
        if (c.exact) {
          EXPECT_EQ(ts.reward, c.expected) << "step " << t;
        } else {
          EXPECT_NEAR(ts.reward, c.expected, c.tolerance) << "step " << t;
        }
      }
      if (c.after != nullptr) c.after(*env, ts);
    }
  }
}

INSTANTIATE_TEST_SUITE_P(Dmc, ControlSuiteTask, ::testing::ValuesIn(Tasks()), RowName);

// ---- Tasks with a tracking side camera ----------------------------------------------------------

class TrackingCameraTask : public ::testing::TestWithParam<TaskRow> {};

TEST_P(TrackingCameraTask, SideCameraFollowsTheRobot) {
  const TaskRow& row = GetParam();
  const CameraRow& camera = *row.camera;
  constexpr int kSize = 64;
  auto env = Make(row, Pixels(kSize));
  ASSERT_NE(env, nullptr);
  TimeStep ts;
  ASSERT_TRUE(env->Reset(0, &ts));
  std::vector<double> columns;
  for (const double x : camera.xs) {
    const State at = camera.at(x);
    ASSERT_TRUE(env->SetStateForTest(at.qpos, at.qvel));
    ASSERT_TRUE(env->Step(testing::Zero(row.spec.action_dim), &ts));
    int count = 0;
    columns.push_back(RobotColumn(ts.observation.pixels, kSize, &count));
    // Non-blank: the robot covers a good part of the frame.
    EXPECT_GT(count, kSize * kSize / camera.min_pixels_divisor) << x;
  }
  // The robot stays near the centre wherever it is (a fixed camera would lose it far out).
  for (const double c : columns) EXPECT_NEAR(c, kSize / 2.0, kSize / 8.0);
  for (size_t i = 1; i < columns.size(); ++i) EXPECT_NEAR(columns[i], columns[0], 1.5) << i;
}

TEST_P(TrackingCameraTask, CameraZeroKeepsItsOffsetFromTheCentreOfMassAndItsOrientation) {
  // Tracking the centre of mass: the camera neither turns with the robot nor loses it.
  const TaskRow& row = GetParam();
  const CameraRow& camera = *row.camera;
  auto env = Make(row, StateOnly(1));
  ASSERT_NE(env, nullptr);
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
  ASSERT_EQ(camera.moved_qpos.size(), static_cast<size_t>(m.nq));
  const std::vector<double> qvel(static_cast<size_t>(m.nv), 0.0);
  ASSERT_TRUE(env->SetStateForTest(std::vector<double>(static_cast<size_t>(m.nq), 0.0), qvel));
  const std::vector<double> offset0 = offset();
  const std::vector<double> orientation0(d.cam_xmat, d.cam_xmat + 9);
  EXPECT_NEAR(offset0[1], camera.side_offset, 1e-9) << "to the side of the centre of mass";
  ASSERT_TRUE(env->SetStateForTest(camera.moved_qpos, qvel));
  const std::vector<double> moved = offset();
  for (int i = 0; i < 3; ++i) EXPECT_NEAR(moved[i], offset0[i], 1e-9) << i;
  for (int i = 0; i < 9; ++i) EXPECT_NEAR(d.cam_xmat[i], orientation0[i], 1e-12) << i;
}

INSTANTIATE_TEST_SUITE_P(Dmc, TrackingCameraTask, ::testing::ValuesIn(TasksWith(&TaskRow::camera)),
                         RowName);

// ---- Tasks with a render check ------------------------------------------------------------------

class RenderedTask : public ::testing::TestWithParam<TaskRow> {};

TEST_P(RenderedTask, RenderingIsNotBlankAndShowsTheRobot) {
  const TaskRow& row = GetParam();
  auto env = Make(row, Pixels());
  ASSERT_NE(env, nullptr);
  TimeStep ts;
  ASSERT_TRUE(env->Reset(7, &ts));
  const size_t frame = 3u * 84u * 84u;
  std::vector<uint8_t> first(ts.observation.pixels.end() - frame, ts.observation.pixels.end());
  const std::set<uint8_t> values(first.begin(), first.end());
  EXPECT_GT(values.size(), 20u);
  for (int t = 0; t < 5; ++t) ASSERT_TRUE(env->Step(Act(row.render->push), &ts));
  const auto& px = ts.observation.pixels;
  size_t changed = 0;
  for (size_t i = 0; i < frame; ++i) changed += px[px.size() - frame + i] != first[i];
  EXPECT_GT(changed, 20u) << row.render->moved;
}

INSTANTIATE_TEST_SUITE_P(Dmc, RenderedTask, ::testing::ValuesIn(TasksWith(&TaskRow::render)),
                         RowName);

// ---- Tasks with a random policy's return range --------------------------------------------------

class RandomPolicyTask : public ::testing::TestWithParam<TaskRow> {};

TEST_P(RandomPolicyTask, ReturnIsInTheUsualRange) {
  // Far outside the range the model or reward is off.
  const TaskRow& row = GetParam();
  const RandomPolicyRow& policy = *row.random_policy;
  auto env = Make(row, StateOnly());
  ASSERT_NE(env, nullptr);
  std::mt19937_64 rng(policy.rng_seed);
  std::uniform_real_distribution<double> uniform(-1.0, 1.0);
  double total = 0.0;
  for (int episode = 0; episode < policy.episodes; ++episode) {
    TimeStep ts;
    ASSERT_TRUE(env->Reset(static_cast<uint64_t>(episode), &ts));
    double episode_return = 0.0;
    Action a;
    while (!ts.last()) {
      a.continuous.clear();
      for (int i = 0; i < row.spec.action_dim; ++i) a.continuous.push_back(uniform(rng));
      ASSERT_TRUE(env->Step(a, &ts));
      episode_return += ts.reward;
    }
    std::printf("  seed %d: return %.1f\n", episode, episode_return);
    total += episode_return;
  }
  const double mean = total / policy.episodes;
  RecordProperty("random_mean_return", std::to_string(mean));
  std::printf("%s random policy mean return over %d episodes: %.1f\n", row.spec.task,
              policy.episodes, mean);
  EXPECT_GE(mean, policy.at_least) << policy.why;
  EXPECT_LT(mean, policy.below) << policy.why;
}

INSTANTIATE_TEST_SUITE_P(Dmc, RandomPolicyTask,
                         ::testing::ValuesIn(TasksWith(&TaskRow::random_policy)), RowName);

// ---- Cartpole -----------------------------------------------------------------------------------

std::unique_ptr<DmcTask> Cartpole(const EnvOptions& options) {
  return testing::MakeTask(MakeCartpoleSwingup, options);
}

TEST(Cartpole, ActionRepeatThatDoesNotDivideTheEpisodeEndsOnStep1000) {
  auto env = Cartpole(StateOnly(3));
  EXPECT_EQ(env->spec().action_repeat, 3);
  TimeStep ts;
  ASSERT_TRUE(env->Reset(0, &ts));
  int agent_steps = 0, env_steps = 0;
  while (!ts.last()) {
    ASSERT_TRUE(env->Step(Act({0.0}), &ts));
    ++agent_steps;
    env_steps += ts.env_steps;
  }
  EXPECT_EQ(agent_steps, 334);
  EXPECT_EQ(env_steps, 1000);
  EXPECT_EQ(ts.env_steps, 1);
}

TEST(Cartpole, InitialStateHangsDownWithSmallNoise) {
  auto env = Cartpole(StateOnly());
  TimeStep ts;
  std::vector<double> first_positions;
  for (uint64_t seed = 0; seed < 20; ++seed) {
    ASSERT_TRUE(env->Reset(seed, &ts));
    const auto& s = ts.observation.state;
    ASSERT_EQ(s.size(), 5u);
    EXPECT_LT(std::abs(s[0]), 0.05) << "cart x";
    EXPECT_NEAR(s[1], -1.0, 1e-3) << "cos";
    EXPECT_LT(std::abs(s[2]), 0.05) << "sin";
    EXPECT_NEAR(s[1] * s[1] + s[2] * s[2], 1.0, 1e-9);
    EXPECT_LT(std::abs(s[3]), 0.05);
    EXPECT_LT(std::abs(s[4]), 0.05);
    EXPECT_NE(s[1], -1.0) << "noise on the hinge";
    first_positions.push_back(s[0]);
  }
  // Noise really varies with the seed.
  EXPECT_NE(first_positions[0], first_positions[1]);
}

TEST(Cartpole, StepsMatchDmControlsCallSequenceBitForBit) {
  // The reference sequence per control step is ctrl = clip(a); mj_step (substeps = 1); mj_step1.
  // The environment skips recomputing stages that are already current; results must not move.
  auto env = Cartpole(StateOnly(1));
  TimeStep ts;
  ASSERT_TRUE(env->Reset(11, &ts));
  const mjModel& m = env->model();
  auto reference = mujoco::MakeData(m);
  ASSERT_TRUE(reference);
  mjData* d = reference->get();
  mj_copyData(d, &m, &env->data());
  for (int t = 0; t < 300; ++t) {
    const double a = 1.5 * CartpoleScript(t);
    ASSERT_TRUE(env->Step(Act({a}), &ts));
    d->ctrl[0] = std::clamp(a, -1.0, 1.0);
    mj_step(&m, d);
    mj_step1(&m, d);
    const mjData& e = env->data();
    ASSERT_EQ(std::memcmp(e.qpos, d->qpos, sizeof(mjtNum) * m.nq), 0) << t;
    ASSERT_EQ(std::memcmp(e.qvel, d->qvel, sizeof(mjtNum) * m.nv), 0) << t;
    ASSERT_EQ(std::memcmp(e.qacc, d->qacc, sizeof(mjtNum) * m.nv), 0) << t;
    ASSERT_EQ(std::memcmp(e.xmat, d->xmat, sizeof(mjtNum) * 9 * m.nbody), 0) << t;
    ASSERT_EQ(e.time, d->time);
  }
}

TEST(Cartpole, ActionsAreClippedAndValidated) {
  auto a = Cartpole(StateOnly());
  auto b = Cartpole(StateOnly());
  TimeStep ta, tb;
  ASSERT_TRUE(a->Reset(5, &ta));
  ASSERT_TRUE(b->Reset(5, &tb));
  ASSERT_TRUE(a->Step(Act({7.5}), &ta));
  ASSERT_TRUE(b->Step(Act({1.0}), &tb));
  EXPECT_EQ(ta.observation.state, tb.observation.state);
  EXPECT_EQ(ta.reward, tb.reward);

  auto wrong_size = a->Step(Act({0.0, 0.0}), &ta);
  ASSERT_FALSE(wrong_size);
  EXPECT_EQ(wrong_size.error().code, ErrorCode::kAgent);
  auto nan = a->Step(Act({std::nan("")}), &ta);
  ASSERT_FALSE(nan);
  EXPECT_EQ(nan.error().code, ErrorCode::kAgent);
}

TEST(Cartpole, DivergenceIsASimulationError) {
  // MuJoCo warns about the bad state before the environment turns it into an error.
  suites::testing::ExpectMujocoMessagesInThisTest();
  auto env = Cartpole(StateOnly());
  TimeStep ts;
  ASSERT_TRUE(env->Reset(0, &ts));
  ASSERT_TRUE(env->SetStateForTest({0.0, 0.0}, {0.0, 1e12}));
  const auto status = env->Step(Act({0.0}), &ts);
  ASSERT_FALSE(status);
  EXPECT_EQ(status.error().code, ErrorCode::kSimulation);
  EXPECT_FALSE(env->Step(Act({0.0}), &ts)) << "the episode is over after a divergence";
  EXPECT_TRUE(env->Reset(0, &ts));
}

TEST(Cartpole, PixelFramesStackAndChange) {
  auto env = Cartpole(Pixels(32));
  TimeStep ts;
  ASSERT_TRUE(env->Reset(9, &ts));
  const size_t frame = 3u * 32u * 32u;
  const auto& px = ts.observation.pixels;
  ASSERT_EQ(px.size(), 3 * frame);
  // The first observation is three copies of the first frame.
  EXPECT_TRUE(std::equal(px.begin(), px.begin() + frame, px.begin() + frame));
  EXPECT_TRUE(std::equal(px.begin(), px.begin() + frame, px.begin() + 2 * frame));
  const std::vector<uint8_t> first(px.begin(), px.begin() + frame);

  // Push the cart hard for a few agent steps: the newest frame moves away from the first, and
  // the stack shifts (the previous newest becomes the middle frame).
  std::vector<uint8_t> previous_newest;
  for (int t = 0; t < 4; ++t) {
    previous_newest.assign(px.end() - frame, px.end());
    ASSERT_TRUE(env->Step(Act({1.0}), &ts));
    EXPECT_TRUE(std::equal(previous_newest.begin(), previous_newest.end(), px.begin() + frame));
  }
  const std::vector<uint8_t> newest(px.end() - frame, px.end());
  size_t changed = 0;
  for (size_t i = 0; i < frame; ++i) changed += newest[i] != first[i];
  EXPECT_GT(changed, frame / 50);
}

TEST(Cartpole, StateOnlyAndPixelsOnlyModes) {
  auto state_only = Cartpole(StateOnly());
  TimeStep ts;
  ASSERT_TRUE(state_only->Reset(0, &ts));
  EXPECT_TRUE(ts.observation.pixels.empty());
  EXPECT_EQ(ts.observation.state.size(), 5u);
  EXPECT_FALSE(state_only->spec().observation.has_pixels);

  EnvOptions options = Pixels(16);
  options.state = false;
  options.frame_stack = 1;
  auto pixels_only = Cartpole(options);
  ASSERT_TRUE(pixels_only->Reset(0, &ts));
  EXPECT_TRUE(ts.observation.state.empty());
  EXPECT_EQ(ts.observation.pixels.size(), 3u * 16u * 16u);
  EXPECT_EQ(pixels_only->spec().observation.state_dim, 0);
  EXPECT_EQ(pixels_only->spec().observation.channels, 3);
}

TEST(Cartpole, DmcRenderSettingRunsAnEpisodeStart) {
  EnvOptions options = Pixels(32);
  options.render.name = "dmc";
  auto env = Cartpole(options);
  TimeStep ts;
  ASSERT_TRUE(env->Reset(0, &ts));
  ASSERT_TRUE(env->Step(Act({0.5}), &ts));
  EXPECT_EQ(ts.observation.pixels.size(), 9u * 32u * 32u);
}

// ---- Cheetah ------------------------------------------------------------------------------------

TEST(Cheetah, TotalMassIs14) {
  auto env = testing::MakeTask(MakeCheetahRun, StateOnly());
  double mass = 0.0;
  for (int b = 0; b < env->model().nbody; ++b) mass += env->model().body_mass[b];
  EXPECT_NEAR(mass, 14.0, 1e-9);
}

TEST(Cheetah, InitialStateIsSettledOnTheGroundAndVariesWithTheSeed) {
  auto env = testing::MakeTask(MakeCheetahRun, StateOnly());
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
    ASSERT_EQ(ts.observation.state.size(), 17u);
    EXPECT_EQ(ts.observation.state[0], d.qpos[1]) << "observation starts at root z";
    EXPECT_EQ(ts.observation.state[8], d.qvel[0]) << "then all velocities";
    starts.push_back(ts.observation.state);
  }
  EXPECT_NE(starts[0], starts[1]);
}

// ---- Walker -------------------------------------------------------------------------------------

TEST(Walker, InitialStateRandomisesJointsAndPitchButNotPosition) {
  auto env = testing::MakeTask(MakeWalkerWalk, StateOnly());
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
    ASSERT_EQ(s.size(), 24u);
    EXPECT_NEAR(s[0], std::cos(pitch), 1e-9);
    EXPECT_NEAR(s[1], std::sin(pitch), 1e-9);
    EXPECT_NEAR(s[14], 1.3, 1e-9);
    starts.push_back(s);
  }
  EXPECT_LT(min_pitch, -kPi / 2);
  EXPECT_GT(max_pitch, kPi / 2);
  EXPECT_NE(starts[0], starts[1]);
}

TEST(Walker, PositiveHipSwingsTheThighForwardAndTheKneeBendsBack) {
  // dm_control's leg hinges turn about -y (our earlier model used +y), so a positive hip angle
  // lifts the thigh forward and the knee's negative range folds the shin backwards.
  auto env = testing::MakeTask(MakeWalkerWalk, StateOnly(1));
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

// ---- Hopper -------------------------------------------------------------------------------------

TEST(Hopper, InitialStateRandomisesJointsAndPitchButNotPosition) {
  auto env = testing::MakeTask(MakeHopperHop, StateOnly());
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
    ASSERT_EQ(s.size(), 15u);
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

TEST(Hopper, TouchIsZeroInTheAirAndPositiveOnTheFloor) {
  auto env = testing::MakeTask(MakeHopperHop, StateOnly(1));
  TimeStep ts;
  ASSERT_TRUE(env->Reset(0, &ts));
  const State in_the_air = HopperRoot(0.0, 0.5, 0.0, 0.0);
  ASSERT_TRUE(env->SetStateForTest(in_the_air.qpos, in_the_air.qvel));
  ASSERT_TRUE(env->Step(testing::Zero(4), &ts));
  EXPECT_EQ(ts.observation.state[13], 0.0);
  EXPECT_EQ(ts.observation.state[14], 0.0);
  // Dropped from just above the floor, the foot lands within a few steps.
  const State dropped = HopperRoot(0.0, -0.05, 0.0, 0.0);
  ASSERT_TRUE(env->SetStateForTest(dropped.qpos, dropped.qvel));
  double most = 0.0;
  for (int t = 0; t < 10; ++t) {
    ASSERT_TRUE(env->Step(testing::Zero(4), &ts));
    most = std::max({most, ts.observation.state[13], ts.observation.state[14]});
  }
  EXPECT_GT(most, 0.1);
}

// ---- Reacher ------------------------------------------------------------------------------------

TEST(Reacher, InitialStateRanges) {
  auto env = testing::MakeTask(MakeReacherEasy, StateOnly());
  // dm_control's target is a world geom that each episode moves in the model: no extra dofs.
  EXPECT_EQ(env->model().nq, 2);
  EXPECT_EQ(env->model().nmocap, 0);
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

// ---- Finger -------------------------------------------------------------------------------------

TEST(Finger, EpisodeStartLowersTheHingeDampingAndHidesTheSites) {
  auto env = testing::MakeTask(MakeFingerSpin, StateOnly());
  const mjModel& m = env->model();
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
  EXPECT_DOUBLE_EQ(m.dof_damping[m.jnt_dofadr[hinge]], 0.03) << "spin's per-episode value";
  EXPECT_EQ(m.site_rgba[4 * tip + 3], 0.0f);
  EXPECT_EQ(m.site_rgba[4 * target + 3], 0.0f);
}

TEST(Finger, EpisodesStartContactFreeWithinTheJointRanges) {
  auto env = testing::MakeTask(MakeFingerSpin, StateOnly());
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

TEST(Finger, TouchSensorsFireWhenTheTipPressesTheSpinner) {
  auto env = testing::MakeTask(MakeFingerSpin, StateOnly(1));
  TimeStep ts;
  ASSERT_TRUE(env->Reset(0, &ts));
  // Finger straight at the spinner (qpos 0 points it along +x), spinner upright: they touch.
  ASSERT_TRUE(env->SetStateForTest({0.0, 0.0, 0.0}, {0.0, 0.0, 0.0}));
  double touch = 0.0;
  for (int t = 0; t < 5; ++t) {
    ASSERT_TRUE(env->Step(Act({1.0, 0.0}), &ts));
    touch = std::max(touch, ts.observation.state[7] + ts.observation.state[8]);
  }
  EXPECT_GT(touch, 0.0);
}

// ---- Ball in cup --------------------------------------------------------------------------------

TEST(BallInCup, InitialStateRangesContactFreeStringSlack) {
  auto env = testing::MakeTask(MakeBallInCupCatch, StateOnly());
  EXPECT_EQ(env->model().ntendon, 1) << "the string";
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

}  // namespace
}  // namespace eh::suites::dmc
