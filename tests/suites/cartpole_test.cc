// cartpole-swingup through the control-suite loop: specs, episode length, init, reward,
// determinism and pixels.
#include "suites/dmc/cartpole.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <vector>

#include "suites/dmc/dmc_task.h"
#include "suites/mujoco/model.h"
#include "tests/suites/mujoco_guard.h"

namespace eh::suites::dmc {
namespace {

constexpr double kPi = 3.14159265358979323846;

EnvOptions StateOnly(int action_repeat = 0) {
  EnvOptions o;
  o.pixels = false;
  o.state = true;
  o.action_repeat = action_repeat;
  return o;
}

EnvOptions Pixels(int size = 84) {
  EnvOptions o;
  o.pixels = true;
  o.state = true;
  o.render.name = "fast";
  o.render.width = size;
  o.render.height = size;
  return o;
}

std::unique_ptr<DmcTask> Make(const EnvOptions& options) {
  auto env = DmcTask::Create(MakeCartpoleSwingup(), options);
  EXPECT_TRUE(env) << env.error().message;
  return env ? std::move(*env) : nullptr;
}

Action Act(double u) {
  Action a;
  a.continuous = {u};
  return a;
}

// A fixed, state-independent action sequence that moves the cart both ways.
double ScriptedAction(int t) { return std::sin(0.3 * t) + 0.3; }

TEST(Cartpole, Specs) {
  auto env = Make(Pixels());
  const EnvSpec& spec = env->spec();
  EXPECT_EQ(spec.task, "dmc/cartpole-swingup");
  EXPECT_EQ(spec.action.type, categories::ActionType::kContinuous);
  EXPECT_EQ(spec.action.dim, 1);
  EXPECT_EQ(spec.action.low, std::vector<double>{-1.0});
  EXPECT_EQ(spec.action.high, std::vector<double>{1.0});
  EXPECT_EQ(spec.action_repeat, 8);
  EXPECT_EQ(spec.max_env_steps, 1000);
  EXPECT_TRUE(spec.observation.has_pixels);
  EXPECT_EQ(spec.observation.frame_stack, 3);
  EXPECT_EQ(spec.observation.channels, 9);
  EXPECT_EQ(spec.observation.height, 84);
  EXPECT_EQ(spec.observation.width, 84);
  EXPECT_EQ(spec.observation.state_dim, 5);
  EXPECT_EQ(env->substeps(), 1);

  TimeStep ts;
  ASSERT_TRUE(env->Reset(1, &ts));
  EXPECT_EQ(ts.observation.pixels.size(), 9u * 84u * 84u);
  EXPECT_EQ(ts.observation.state.size(), 5u);
}

TEST(Cartpole, EpisodeIs125AgentStepsOf8EndingInTruncation) {
  auto env = Make(StateOnly());
  TimeStep ts;
  ASSERT_TRUE(env->Reset(3, &ts));
  EXPECT_TRUE(ts.first());
  EXPECT_EQ(ts.env_steps, 0);
  int agent_steps = 0, env_steps = 0;
  while (!ts.last()) {
    ASSERT_TRUE(env->Step(Act(ScriptedAction(agent_steps)), &ts));
    ++agent_steps;
    env_steps += ts.env_steps;
    EXPECT_EQ(ts.env_steps, 8);
    EXPECT_DOUBLE_EQ(ts.discount, 1.0);
    if (!ts.last()) {
      EXPECT_EQ(ts.type, StepType::kMid);
      EXPECT_FALSE(ts.truncated);
    }
    ASSERT_LE(agent_steps, 125);
  }
  EXPECT_EQ(agent_steps, 125);
  EXPECT_EQ(env_steps, 1000);
  EXPECT_TRUE(ts.truncated);
  EXPECT_DOUBLE_EQ(ts.discount, 1.0);
  EXPECT_NEAR(env->data().time, 10.0, 1e-9);
  // Stepping past the end is an error until the next reset.
  const auto after = env->Step(Act(0.0), &ts);
  ASSERT_FALSE(after);
  EXPECT_NE(after.error().message.find("Reset"), std::string::npos);
  ASSERT_TRUE(env->Reset(4, &ts));
  EXPECT_TRUE(env->Step(Act(0.0), &ts));
}

TEST(Cartpole, ActionRepeatThatDoesNotDivideTheEpisodeEndsOnStep1000) {
  auto env = Make(StateOnly(3));
  EXPECT_EQ(env->spec().action_repeat, 3);
  TimeStep ts;
  ASSERT_TRUE(env->Reset(0, &ts));
  int agent_steps = 0, env_steps = 0;
  while (!ts.last()) {
    ASSERT_TRUE(env->Step(Act(0.0), &ts));
    ++agent_steps;
    env_steps += ts.env_steps;
  }
  EXPECT_EQ(agent_steps, 334);
  EXPECT_EQ(env_steps, 1000);
  EXPECT_EQ(ts.env_steps, 1);
}

TEST(Cartpole, InitialStateHangsDownWithSmallNoise) {
  auto env = Make(StateOnly());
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
  auto env = Make(StateOnly(1));
  TimeStep ts;
  ASSERT_TRUE(env->Reset(11, &ts));
  const mjModel& m = env->model();
  auto reference = mujoco::MakeData(m);
  ASSERT_TRUE(reference);
  mjData* d = reference->get();
  mj_copyData(d, &m, &env->data());
  for (int t = 0; t < 300; ++t) {
    const double a = 1.5 * ScriptedAction(t);
    ASSERT_TRUE(env->Step(Act(a), &ts));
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

TEST(Cartpole, RewardAtConstructedStates) {
  auto env = Make(StateOnly(1));
  TimeStep ts;
  ASSERT_TRUE(env->Reset(0, &ts));
  // Upright, centred, at rest, no control: every factor is 1.
  ASSERT_TRUE(env->SetStateForTest({0.0, 0.0}, {0.0, 0.0}));
  ASSERT_TRUE(env->Step(Act(0.0), &ts));
  EXPECT_EQ(ts.env_steps, 1);
  EXPECT_NEAR(ts.reward, 1.0, 1e-3);
  EXPECT_NEAR(ts.observation.state[1], 1.0, 1e-6);

  // Full control costs a fifth: small_control = (4 + 0) / 5.
  ASSERT_TRUE(env->SetStateForTest({0.0, 0.0}, {0.0, 0.0}));
  ASSERT_TRUE(env->Step(Act(1.0), &ts));
  EXPECT_NEAR(ts.reward, 0.8, 1e-2);

  // Pole hanging straight down: upright = (cos + 1) / 2 = 0.
  ASSERT_TRUE(env->SetStateForTest({0.0, kPi}, {0.0, 0.0}));
  ASSERT_TRUE(env->Step(Act(0.0), &ts));
  EXPECT_NEAR(ts.reward, 0.0, 1e-3);

  // Horizontal pole: upright = 1/2.
  ASSERT_TRUE(env->SetStateForTest({0.0, kPi / 2}, {0.0, 0.0}));
  ASSERT_TRUE(env->Step(Act(0.0), &ts));
  EXPECT_NEAR(ts.reward, 0.5, 1e-2);

  // Cart 1 m off centre, half the 2 m margin: centered = (1 + 0.1^(1/4)) / 2.
  ASSERT_TRUE(env->SetStateForTest({1.0, 0.0}, {0.0, 0.0}));
  ASSERT_TRUE(env->Step(Act(0.0), &ts));
  EXPECT_NEAR(ts.reward, (1.0 + std::pow(0.1, 0.25)) / 2.0, 1e-3);

  // Spinning pole: small_velocity = (1 + 0.1) / 2 at 5 rad/s.
  ASSERT_TRUE(env->SetStateForTest({0.0, 0.0}, {0.0, 5.0}));
  ASSERT_TRUE(env->Step(Act(0.0), &ts));
  EXPECT_NEAR(ts.reward, 0.55, 0.02);
}

TEST(Cartpole, RewardsSumOverTheActionRepeat) {
  auto env = Make(StateOnly(8));
  TimeStep ts;
  ASSERT_TRUE(env->Reset(0, &ts));
  ASSERT_TRUE(env->SetStateForTest({0.0, 0.0}, {0.0, 0.0}));
  ASSERT_TRUE(env->Step(Act(0.0), &ts));
  EXPECT_NEAR(ts.reward, 8.0, 8e-3);
}

TEST(Cartpole, ActionsAreClippedAndValidated) {
  auto a = Make(StateOnly());
  auto b = Make(StateOnly());
  TimeStep ta, tb;
  ASSERT_TRUE(a->Reset(5, &ta));
  ASSERT_TRUE(b->Reset(5, &tb));
  ASSERT_TRUE(a->Step(Act(7.5), &ta));
  ASSERT_TRUE(b->Step(Act(1.0), &tb));
  EXPECT_EQ(ta.observation.state, tb.observation.state);
  EXPECT_EQ(ta.reward, tb.reward);

  Action two;
  two.continuous = {0.0, 0.0};
  auto wrong_size = a->Step(two, &ta);
  ASSERT_FALSE(wrong_size);
  EXPECT_EQ(wrong_size.error().code, ErrorCode::kAgent);
  auto nan = a->Step(Act(std::nan("")), &ta);
  ASSERT_FALSE(nan);
  EXPECT_EQ(nan.error().code, ErrorCode::kAgent);
}

TEST(Cartpole, DivergenceIsASimulationError) {
  // MuJoCo warns about the bad state before the environment turns it into an error.
  suites::testing::ExpectMujocoMessagesInThisTest();
  auto env = Make(StateOnly());
  TimeStep ts;
  ASSERT_TRUE(env->Reset(0, &ts));
  ASSERT_TRUE(env->SetStateForTest({0.0, 0.0}, {0.0, 1e12}));
  const auto status = env->Step(Act(0.0), &ts);
  ASSERT_FALSE(status);
  EXPECT_EQ(status.error().code, ErrorCode::kSimulation);
  EXPECT_FALSE(env->Step(Act(0.0), &ts)) << "the episode is over after a divergence";
  EXPECT_TRUE(env->Reset(0, &ts));
}

TEST(Cartpole, SameSeedSameEpisodeIncludingPixels) {
  EnvOptions options = Pixels(32);
  auto a = Make(options);
  auto b = Make(options);
  TimeStep ta, tb;
  ASSERT_TRUE(a->Reset(42, &ta));
  ASSERT_TRUE(b->Reset(42, &tb));
  ASSERT_EQ(ta.observation.pixels, tb.observation.pixels);
  ASSERT_EQ(ta.observation.state, tb.observation.state);
  double return_a = 0.0, return_b = 0.0;
  for (int t = 0; !ta.last(); ++t) {
    ASSERT_TRUE(a->Step(Act(ScriptedAction(t)), &ta));
    ASSERT_TRUE(b->Step(Act(ScriptedAction(t)), &tb));
    ASSERT_EQ(ta.reward, tb.reward) << t;
    ASSERT_EQ(ta.observation.state, tb.observation.state) << t;
    ASSERT_EQ(ta.observation.pixels, tb.observation.pixels) << t;
    return_a += ta.reward;
    return_b += tb.reward;
  }
  EXPECT_EQ(return_a, return_b);
  EXPECT_GT(return_a, 0.0);

  // Reset with the same seed on a used environment replays the same episode.
  TimeStep tc;
  ASSERT_TRUE(a->Reset(42, &tc));
  ASSERT_TRUE(b->Reset(42, &tb));
  EXPECT_EQ(tc.observation.pixels, tb.observation.pixels);
  EXPECT_EQ(tc.observation.state, tb.observation.state);
}

TEST(Cartpole, DifferentSeedsDiffer) {
  auto env = Make(StateOnly());
  auto run = [&](uint64_t seed) {
    TimeStep ts;
    EXPECT_TRUE(env->Reset(seed, &ts));
    double total = 0.0;
    for (int t = 0; !ts.last(); ++t) {
      EXPECT_TRUE(env->Step(Act(ScriptedAction(t)), &ts));
      total += ts.reward;
    }
    return total;
  };
  const double r1 = run(1), r2 = run(2), r1_again = run(1);
  EXPECT_NE(r1, r2);
  EXPECT_EQ(r1, r1_again);
}

TEST(Cartpole, PixelFramesStackAndChange) {
  auto env = Make(Pixels(32));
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
    ASSERT_TRUE(env->Step(Act(1.0), &ts));
    EXPECT_TRUE(std::equal(previous_newest.begin(), previous_newest.end(), px.begin() + frame));
  }
  const std::vector<uint8_t> newest(px.end() - frame, px.end());
  size_t changed = 0;
  for (size_t i = 0; i < frame; ++i) changed += newest[i] != first[i];
  EXPECT_GT(changed, frame / 50);
}

TEST(Cartpole, StateOnlyAndPixelsOnlyModes) {
  auto state_only = Make(StateOnly());
  TimeStep ts;
  ASSERT_TRUE(state_only->Reset(0, &ts));
  EXPECT_TRUE(ts.observation.pixels.empty());
  EXPECT_EQ(ts.observation.state.size(), 5u);
  EXPECT_FALSE(state_only->spec().observation.has_pixels);

  EnvOptions options = Pixels(16);
  options.state = false;
  options.frame_stack = 1;
  auto pixels_only = Make(options);
  ASSERT_TRUE(pixels_only->Reset(0, &ts));
  EXPECT_TRUE(ts.observation.state.empty());
  EXPECT_EQ(ts.observation.pixels.size(), 3u * 16u * 16u);
  EXPECT_EQ(pixels_only->spec().observation.state_dim, 0);
  EXPECT_EQ(pixels_only->spec().observation.channels, 3);
}

TEST(Cartpole, DmcRenderSettingRunsAnEpisodeStart) {
  EnvOptions options = Pixels(32);
  options.render.name = "dmc";
  auto env = Make(options);
  TimeStep ts;
  ASSERT_TRUE(env->Reset(0, &ts));
  ASSERT_TRUE(env->Step(Act(0.5), &ts));
  EXPECT_EQ(ts.observation.pixels.size(), 9u * 32u * 32u);
}

}  // namespace
}  // namespace eh::suites::dmc
