#include <gtest/gtest.h>

#include "harness/run_config.h"
#include "harness/runner.h"
#include "harness/seeds.h"

namespace eh::harness {
namespace {

RunConfig Config(int64_t budget, int64_t every, int64_t episodes) {
  RunConfig c;
  c.agent = "random";
  c.agent_version = "1";
  c.task = "dmc/cartpole-swingup";
  c.budget_steps = budget;
  c.eval_every = every;
  c.eval_episodes = episodes;
  return c;
}

// Plays the schedule with fixed-length episodes and returns it as "t0 e0@1000 ..." text.
std::string Walk(const RunConfig& c, int64_t episode_length) {
  std::vector<db::EpisodeRecord> done;
  std::string out;
  int64_t steps = 0;
  for (int guard = 0; guard < 1000; ++guard) {
    auto next = NextEpisode(c, done);
    EXPECT_TRUE(next) << next.error().message;
    if (!next || !*next) break;
    db::EpisodeRecord e;
    e.phase = (*next)->phase;
    e.index = (*next)->index;
    e.eval_step = (*next)->eval_step;
    e.length = episode_length;
    if (e.phase == "train") steps += episode_length;
    e.env_steps = steps;
    out += (out.empty() ? "" : " ") + std::string(e.phase == "train" ? "t" : "e") +
           std::to_string(e.index) + (e.phase == "eval" ? "@" + std::to_string(e.eval_step) : "");
    done.push_back(e);
  }
  return out;
}

TEST(Schedule, EvaluatesEveryNStepsAndAtTheEnd) {
  EXPECT_EQ(Walk(Config(3000, 1000, 2), 1000),
            "t0 e0@1000 e1@1000 t1 e2@2000 e3@2000 t2 e4@3000 e5@3000");
  EXPECT_EQ(Walk(Config(2000, 0, 1), 1000), "t0 t1 e0@2000");
  // Budgets round up to whole episodes; the final evaluation is not repeated.
  EXPECT_EQ(Walk(Config(1500, 1000, 1), 1000), "t0 e0@1000 t1 e1@2000");
  // Evaluation points that fall inside an episode happen after it.
  EXPECT_EQ(Walk(Config(3000, 1500, 1), 1000), "t0 t1 e0@2000 t2 e1@3000");
}

TEST(Schedule, ResumesFromAnyPrefixAndRejectsForeignEpisodes) {
  const auto c = Config(2000, 1000, 2);
  std::vector<db::EpisodeRecord> done = {{1, "train", 0, -1, 1000, 1.0, 1000, 0.1},
                                         {1, "eval", 0, 1000, 1000, 1.0, 1000, 0.1}};
  auto next = NextEpisode(c, done);
  ASSERT_TRUE(next && *next);
  EXPECT_EQ((*next)->phase, "eval");
  EXPECT_EQ((*next)->index, 1);
  EXPECT_EQ((*next)->eval_step, 1000);
  done[1].eval_step = 5000;  // not where this schedule evaluates
  EXPECT_FALSE(NextEpisode(c, done));
  done[1].eval_step = 1000;
  done.push_back({1, "eval", 1, 1000, 1000, 1.0, 1000, 0.1});
  done.push_back({1, "train", 7, -1, 1000, 1.0, 1000, 0.1});  // a gap in the train episodes
  auto gap = NextEpisode(c, done);
  ASSERT_TRUE(gap && *gap);  // episode 1 is still to do
  EXPECT_EQ((*gap)->phase, "train");
  EXPECT_EQ((*gap)->index, 1);
}

TEST(Seeds, DerivedSeedsAreDistinctAndStable) {
  EXPECT_NE(DeriveSeed(0, SeedStream::kTrainEnv, 0), DeriveSeed(0, SeedStream::kEvalEnv, 0));
  EXPECT_NE(DeriveSeed(0, SeedStream::kTrainEnv, 0), DeriveSeed(1, SeedStream::kTrainEnv, 0));
  EXPECT_NE(DeriveSeed(0, SeedStream::kTrainEnv, 0), DeriveSeed(0, SeedStream::kTrainEnv, 1));
  // Pinned so that stored results stay reproducible across releases.
  EXPECT_EQ(DeriveSeed(0, SeedStream::kTrainEnv, 0), 4964578127960768432ULL);
  EXPECT_EQ(DeriveSeed(42, SeedStream::kEvalAgent, 7), 6584169638589050312ULL);
}

TEST(RunConfig, JsonRoundTripsAndKeysTheRun) {
  auto c = Config(2000, 1000, 2);
  c.seed = 3;
  c.pipeline.augmentation = categories::Augmentation::kCrop;
  c.env.render.name = "dmc";
  c.env.render.width = c.env.render.height = 100;
  auto back = RunConfigFromJson(ToJson(c));
  ASSERT_TRUE(back) << back.error().message;
  EXPECT_EQ(ToJson(*back), ToJson(c));
  EXPECT_EQ(back->pipeline.augmentation, categories::Augmentation::kCrop);
  const auto spec = ToRunSpec(c);
  EXPECT_EQ(spec.seed, 3);
  EXPECT_EQ(spec.augmentation, "crop");
  EXPECT_EQ(spec.config_json.find("\"seed\""), std::string::npos);  // the seed is keyed apart
  auto j = ToJson(c);
  j.erase("budget_steps");
  EXPECT_FALSE(RunConfigFromJson(j));
}

}  // namespace
}  // namespace eh::harness
