// The relevance mask an environment renders beside its frames for the agents that ask for it:
// exactly the pixels of the task's own bodies, stacked like the frames, and nothing for runs that
// do not ask.
#include <gtest/gtest.h>

#include <vector>

#include "suites/dmc/cartpole.h"
#include "suites/dmc/dmc_task.h"
#include "suites/registry.h"

namespace eh::suites {
namespace {

constexpr int kSide = 48;

EnvOptions Options(bool mask) {
  EnvOptions o;
  o.pixels = true;
  o.state = true;
  o.mask = mask;
  o.render.name = "fast";
  o.render.width = o.render.height = kSide;
  return o;
}

Action Push(double u) {
  Action a;
  a.continuous = {u};
  return a;
}

TEST(RelevanceMask, MarksExactlyThePixelsOfTheTasksBodiesInEveryStackedFrame) {
  auto env = dmc::DmcTask::Create(dmc::MakeCartpoleSwingup(), Options(true));
  ASSERT_TRUE(env) << env.error().message;
  const auto& spec = (*env)->spec();
  EXPECT_TRUE(spec.observation.has_mask);
  const size_t plane = static_cast<size_t>(kSide) * kSide;
  TimeStep ts;
  ASSERT_TRUE((*env)->Reset(3, &ts));
  // An episode starts with frame_stack copies of its first mask, as of its first frame.
  ASSERT_EQ(ts.observation.mask.size(), 3 * plane);
  for (size_t i = 0; i < plane; ++i)
    ASSERT_EQ(ts.observation.mask[i], ts.observation.mask[2 * plane + i]);
  std::vector<uint8_t> previous(ts.observation.mask.begin() + 2 * plane, ts.observation.mask.end());
  for (int step = 0; step < 4; ++step) {
    ASSERT_TRUE((*env)->Step(Push(step % 2 ? 1.0 : -1.0), &ts));
    const uint8_t* newest = ts.observation.mask.data() + 2 * plane;
    // The frame before is the previous newest: the mask stacks as the frames do.
    for (size_t i = 0; i < plane; ++i) ASSERT_EQ(ts.observation.mask[plane + i], previous[i]);
    std::vector<int> ids;
    ASSERT_TRUE((*env)->RenderSegmentationMask(&ids));
    const mjModel& m = (*env)->model();
    int marked = 0, world = 0;
    for (size_t i = 0; i < plane; ++i) {
      const int g = ids[i];
      const bool body = g >= 0 && m.geom_bodyid[g] > 0;
      ASSERT_EQ(newest[i], body ? 255 : 0) << "pixel " << i;
      ASSERT_TRUE(newest[i] == 0 || newest[i] == 255);
      marked += body ? 1 : 0;
      world += g >= 0 && m.geom_bodyid[g] == 0 ? 1 : 0;
    }
    EXPECT_GT(marked, 20);  // cart and pole are in view
    EXPECT_GT(world, 20);   // so are the floor and rails, which the mask leaves out
    previous.assign(newest, newest + plane);
  }
}

TEST(RelevanceMask, ARunThatDoesNotAskGetsNoneAndTheFramesAreTheSame) {
  auto with = dmc::DmcTask::Create(dmc::MakeCartpoleSwingup(), Options(true));
  auto without = dmc::DmcTask::Create(dmc::MakeCartpoleSwingup(), Options(false));
  ASSERT_TRUE(with && without);
  EXPECT_FALSE((*without)->spec().observation.has_mask);
  TimeStep a, b;
  ASSERT_TRUE((*with)->Reset(5, &a));
  ASSERT_TRUE((*without)->Reset(5, &b));
  for (int step = 0; step < 3; ++step) {
    EXPECT_TRUE(b.observation.mask.empty());
    EXPECT_EQ(a.observation.pixels, b.observation.pixels)
        << step;  // the extra pass changes nothing
    ASSERT_TRUE((*with)->Step(Push(0.5), &a));
    ASSERT_TRUE((*without)->Step(Push(0.5), &b));
  }
}

TEST(RelevanceMask, StateRunsAndTheGridGamesRefuseItWithTheReason) {
  auto options = Options(true);
  options.pixels = false;
  auto state = dmc::DmcTask::Create(dmc::MakeCartpoleSwingup(), options);
  ASSERT_FALSE(state);
  EXPECT_NE(state.error().message.find("needs pixel observations"), std::string::npos);
  auto game = CheckRunnable("arcade/breakout", Options(true));
  ASSERT_FALSE(game);
  EXPECT_NE(game.error().message.find("no relevance mask"), std::string::npos);
  EXPECT_TRUE(CheckRunnable("dmc/cartpole-swingup", Options(true)));
}

}  // namespace
}  // namespace eh::suites
