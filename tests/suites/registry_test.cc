// The task table: what runs, what does not and why, and option validation.
#include "suites/registry.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <string>
#include <vector>

#include "categories/tasks.h"

namespace eh::suites {
namespace {

EnvOptions StateOnly() {
  EnvOptions o;
  o.pixels = false;
  return o;
}

void ExpectError(const Status& status, ErrorCode code, const std::string& fragment) {
  ASSERT_FALSE(status) << "expected an error containing: " << fragment;
  EXPECT_EQ(status.error().code, code) << status.error().message;
  EXPECT_NE(status.error().message.find(fragment), std::string::npos) << status.error().message;
}

TEST(Registry, ImplementedTasks) {
  EXPECT_EQ(ImplementedTasks().front(), "dmc/cartpole-swingup");
  const std::vector<std::string> implemented = ImplementedTasks();
  for (const char* task : {"dmc/reacher-easy", "dmc/finger-spin", "dmc/ball_in_cup-catch"}) {
    EXPECT_NE(std::find(implemented.begin(), implemented.end(), task), implemented.end()) << task;
    EXPECT_TRUE(CheckRunnable(task, EnvOptions{})) << task;
  }
  EXPECT_TRUE(CheckRunnable("dmc/cartpole-swingup", EnvOptions{}));
}

TEST(Registry, UnknownTaskSuggestsTheNearest) {
  ExpectError(CheckRunnable("dmc/cartpole-swingpu", EnvOptions{}), ErrorCode::kInvalidArgument,
              "did you mean 'dmc/cartpole-swingup'");
  ExpectError(CheckRunnable("cartpole-swingup", EnvOptions{}), ErrorCode::kInvalidArgument,
              "did you mean 'dmc/cartpole-swingup'");
  ExpectError(CheckRunnable("dmc/walker-walkk", EnvOptions{}), ErrorCode::kInvalidArgument,
              "did you mean 'dmc/walker-walk'");
}

TEST(Registry, LocomotionControlSuiteTasksAreImplemented) {
  const std::vector<std::string> implemented = ImplementedTasks();
  for (const char* task : {"dmc/cheetah-run", "dmc/walker-walk", "dmc/hopper-hop"}) {
    EXPECT_NE(std::find(implemented.begin(), implemented.end(), task), implemented.end()) << task;
    EXPECT_TRUE(CheckRunnable(task, EnvOptions{})) << task;
  }
}

TEST(Registry, AtariHasNoEmulator) {
  ExpectError(CheckRunnable("ale/Pong", EnvOptions{}), ErrorCode::kUnavailable,
              "Atari: no emulator in this build; results can be imported");
  auto env = MakeEnvironment("ale/Alien", EnvOptions{});
  ASSERT_FALSE(env);
  EXPECT_EQ(env.error().code, ErrorCode::kUnavailable);
}

TEST(Registry, PipelinePropertiesRun) {
  EnvOptions distractor;
  distractor.pipeline.distractor = categories::Distractor::kNaturalVideo;
  EXPECT_TRUE(CheckRunnable("dmc/cartpole-swingup", distractor));
  distractor.distractor.videos_dir = "/nonexistent/videos";
  ExpectError(CheckRunnable("dmc/cartpole-swingup", distractor), ErrorCode::kInvalidArgument,
              "videos dir '/nonexistent/videos' does not exist");
  for (auto centring : {categories::Centring::kOffCentre, categories::Centring::kZoomedOut}) {
    EnvOptions o;
    o.pipeline.centring = centring;
    EXPECT_TRUE(CheckRunnable("dmc/cartpole-swingup", o));
  }
  // Augmentation is applied by the agent, so every value runs.
  EnvOptions augmented;
  augmented.pipeline.augmentation = categories::Augmentation::kShiftIntensity;
  EXPECT_TRUE(CheckRunnable("dmc/cartpole-swingup", augmented));
}

TEST(Registry, BadOptionsAreInvalidArguments) {
  const std::string task = "dmc/cartpole-swingup";
  auto with = [](auto edit) {
    EnvOptions o;
    edit(o);
    return o;
  };
  ExpectError(CheckRunnable(task, with([](EnvOptions& o) { o.render.width = 15; })),
              ErrorCode::kInvalidArgument, "render width must be in 16..1024, got 15");
  ExpectError(CheckRunnable(task, with([](EnvOptions& o) { o.render.height = 1025; })),
              ErrorCode::kInvalidArgument, "render height");
  ExpectError(CheckRunnable(task, with([](EnvOptions& o) { o.frame_stack = 0; })),
              ErrorCode::kInvalidArgument, "frame stack");
  ExpectError(CheckRunnable(task, with([](EnvOptions& o) { o.frame_stack = 17; })),
              ErrorCode::kInvalidArgument, "frame stack");
  ExpectError(CheckRunnable(task, with([](EnvOptions& o) { o.action_repeat = -1; })),
              ErrorCode::kInvalidArgument, "action repeat");
  ExpectError(CheckRunnable(task, with([](EnvOptions& o) {
                              o.pixels = false;
                              o.state = false;
                            })),
              ErrorCode::kInvalidArgument, "observation would be empty");
  ExpectError(CheckRunnable(task, with([](EnvOptions& o) { o.render.name = "dmcc"; })),
              ErrorCode::kInvalidArgument, "did you mean 'dmc'");
  EXPECT_TRUE(CheckRunnable(task, with([](EnvOptions& o) {
                              o.render.width = 16;
                              o.render.height = 1024;
                              o.frame_stack = 16;
                            })));
}

TEST(Registry, MakeEnvironmentBuildsARunnableTask) {
  auto env = MakeEnvironment("dmc/cartpole-swingup", StateOnly());
  ASSERT_TRUE(env) << env.error().message;
  EXPECT_EQ((*env)->spec().task, "dmc/cartpole-swingup");
  TimeStep ts;
  ASSERT_TRUE((*env)->Reset(0, &ts));
  Action a;
  a.continuous = {0.0};
  ASSERT_TRUE((*env)->Step(a, &ts));
  EXPECT_EQ(ts.env_steps, 8);

  auto bad = MakeEnvironment("dmc/cartpole-swingup", [] {
    EnvOptions o;
    o.frame_stack = 99;
    return o;
  }());
  ASSERT_FALSE(bad);
  EXPECT_EQ(bad.error().code, ErrorCode::kInvalidArgument);
}

}  // namespace
}  // namespace eh::suites
