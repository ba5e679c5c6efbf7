// The libtorch module as the harness loads it: every learner the registry names is made through
// the module's entry point, and the settings tables agree with what the learners read.
#include "agents/module_loader.h"

#include <gtest/gtest.h>

#include <cstdlib>

#include "agents/der/der_settings.h"
#include "agents/registry.h"
#include "agents/sac/sac_settings.h"
#include "common/module.h"

namespace eh::agents {
namespace {

suites::EnvSpec Spec(categories::ActionType type) {
  suites::EnvSpec spec;
  spec.task = "test/state";
  spec.observation.has_pixels = false;
  spec.observation.state_dim = 4;
  spec.action.type = type;
  spec.action.dim = type == categories::ActionType::kContinuous ? 2 : 1;
  spec.action.num_actions = 3;
  spec.action.low = {-1, -1};
  spec.action.high = {1, 1};
  spec.action_repeat = 1;
  spec.max_env_steps = 20;
  return spec;
}

TEST(TorchModule, EveryRegisteredLearnerIsMadeThroughTheLoadedModule) {
  // The module built beside this test, found through the last place the loader looks.
  setenv(kTorchModuleVariable, EVALHARNESS_TORCH_MODULE_PATH, 1);
  auto found = FindTorchModule();
  ASSERT_TRUE(found) << found.error().message;
  auto module = LoadTorchModule();
  ASSERT_TRUE(module) << module.error().message;
  EXPECT_EQ((*module)->header.abi, kTorchModuleAbi);
  EXPECT_STREQ((*module)->header.build, BuildId());
  int learners = 0, pixel_only = 0;
  for (const auto& a : AllAgents()) {
    if (!a.in_torch_module) continue;
    ++learners;
    EXPECT_EQ(Availability(a), "yes") << a.name;
    AgentContext ctx;
    ctx.env = Spec(a.action_types.at(0));
    ctx.augmentation = categories::Augmentation::kNone;
    ctx.budget_steps = 100;
    ctx.config = {{"hidden", 16}, {"state_hidden", 16}, {"batch_size", 4}, {"init_steps", 5}};
    // The world models (their own settings; one frame of the size they ask for).
    const bool world_model = a.frame_size > 0;
    if (world_model) ctx.config = {{"cnn_depth", 2}, {"deter", 8}, {"stoch", 4}, {"units", 8}};
    auto made = a.make(ctx);
    if (!made && made.error().message.find("learns from pixels") != std::string::npos) {
      // The pixel-only learners (CURL, SAC-AE, the reconstructions, CURL-Rainbow, the world
      // models) refuse state with the reason; small images work: 16 pixels for the SAC family's
      // two convolutions, DER's encoder's 25 for the discrete ones, the world models' own size.
      ++pixel_only;
      const bool discrete = a.Supports(categories::ActionType::kDiscrete);
      ctx.env.observation.has_pixels = true;
      ctx.env.observation.state_dim = 0;
      ctx.env.observation.frame_stack = 3;
      ctx.env.observation.channels = 9;
      ctx.env.observation.height = ctx.env.observation.width = discrete ? 25 : 16;
      ctx.env.observation.has_mask = a.wants_mask;
      if (world_model) {
        ctx.env.observation.frame_stack = a.frame_stack;
        ctx.env.observation.channels = 3 * a.frame_stack;
        ctx.env.observation.height = ctx.env.observation.width = a.frame_size;
      } else if (!discrete) {
        ctx.config.update({{"conv_layers", 2}, {"conv_filters", 4}, {"latent", 4}});
      }
      made = a.make(ctx);
    }
    EXPECT_TRUE(made) << a.name << ": " << made.error().message;
  }
  EXPECT_EQ(learners, 27);
  EXPECT_EQ(pixel_only, 8);
  // A run stored as `drq` on a discrete task (before the continuous DrQ took the name) still
  // gets the learner it began with, DrQ(epsilon), now registered as drq-discrete.
  {
    AgentContext ctx;
    ctx.env = Spec(categories::ActionType::kDiscrete);
    ctx.augmentation = categories::Augmentation::kNone;
    ctx.budget_steps = 100;
    ctx.config = {{"hidden", 16}, {"state_hidden", 16}, {"batch_size", 4}, {"init_steps", 5}};
    auto legacy = (*LookupAgent("drq"))->make(ctx);
    EXPECT_TRUE(legacy) << legacy.error().message;
    EXPECT_FALSE((*LookupAgent("drq"))->Supports(categories::ActionType::kDiscrete));
  }
  auto unknown = (*module)->make("no-such-learner", AgentContext{});
  ASSERT_FALSE(unknown);
  EXPECT_EQ(unknown.error().code, ErrorCode::kInvalidArgument);
  EXPECT_TRUE(LibtorchMapped());
}

TEST(SettingsTables, EveryFieldIsOneRowAndRoundTrips) {
  // Each table's JSON has one key per row, and reading it back changes nothing.
  sac::Hyper s;
  const auto sj = sac::ToJson(s);
  EXPECT_EQ(sj.size(), sac::Settings().size());
  sac::Hyper s2;
  s2.lr = 0.5;
  ASSERT_TRUE(sac::ApplyConfig(sj, &s2));
  EXPECT_EQ(sac::ToJson(s2), sj);
  der::Hyper d;
  const auto dj = der::ToJson(d);
  EXPECT_EQ(dj.size(), der::Settings().size());
  der::Hyper d2;
  ASSERT_TRUE(der::ApplyConfig(dj, &d2));
  EXPECT_EQ(der::ToJson(d2), dj);
  // Ranges, integer-ness, cross-field checks and suggestions.
  EXPECT_FALSE(der::ApplyConfig({{"v_min", 5}, {"v_max", 1}}, &d2));
  EXPECT_FALSE(der::ApplyConfig({{"atoms", 1}}, &d2));
  EXPECT_FALSE(der::ApplyConfig({{"n_step", 2.5}}, &d2));
  auto typo = sac::ApplyConfig({{"batchsize", 8}}, &s2);
  ASSERT_FALSE(typo);
  EXPECT_NE(typo.error().message.find("did you mean 'batch_size'"), std::string::npos)
      << typo.error().message;
  EXPECT_EQ(sac::ToJson(s2), sj);  // unchanged by the failures
  EXPECT_EQ(sac::DefaultsFor("dmc/cheetah-run").lr, 2e-4);
}

}  // namespace
}  // namespace eh::agents
