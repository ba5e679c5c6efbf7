#include <gtest/gtest.h>

#include "harness/run/run_config.h"
#include "harness/run/runner.h"
#include "harness/run/seeds.h"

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
    if (e.phase == db::Phase::kTrain) steps += episode_length;
    e.env_steps = steps;
    out += (out.empty() ? "" : " ") + std::string(e.phase == db::Phase::kTrain ? "t" : "e") +
           std::to_string(e.index) +
           (e.phase == db::Phase::kEval ? "@" + std::to_string(e.eval_step) : "");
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
  std::vector<db::EpisodeRecord> done = {{1, db::Phase::kTrain, 0, -1, 1000, 1.0, 1000, 0.1},
                                         {1, db::Phase::kEval, 0, 1000, 1000, 1.0, 1000, 0.1}};
  auto next = NextEpisode(c, done);
  ASSERT_TRUE(next && *next);
  EXPECT_EQ((*next)->phase, db::Phase::kEval);
  EXPECT_EQ((*next)->index, 1);
  EXPECT_EQ((*next)->eval_step, 1000);
  done[1].eval_step = 5000;  // not where this schedule evaluates
  EXPECT_FALSE(NextEpisode(c, done));
  done[1].eval_step = 1000;
  done.push_back({1, db::Phase::kEval, 1, 1000, 1000, 1.0, 1000, 0.1});
  done.push_back(
      {1, db::Phase::kTrain, 7, -1, 1000, 1.0, 1000, 0.1});  // a gap in the train episodes
  auto gap = NextEpisode(c, done);
  ASSERT_TRUE(gap && *gap);  // episode 1 is still to do
  EXPECT_EQ((*gap)->phase, db::Phase::kTrain);
  EXPECT_EQ((*gap)->index, 1);
}

// The episodes of run `c` with every episode `length` steps long, played to completion
// through a Schedule, as the database would store them.
std::vector<db::EpisodeRecord> PlayedRun(const RunConfig& c, int64_t length) {
  std::vector<db::EpisodeRecord> done;
  auto s = Schedule::Resume(c, done);
  EXPECT_TRUE(s);
  while (s && s->next()) {
    const auto& n = *s->next();
    const int64_t len = n.phase == db::Phase::kTrain ? length : 0;
    done.push_back({1, n.phase, n.index, n.eval_step, s->train_steps() + len, 1.0, length, 0.0});
    EXPECT_TRUE(s->Advance(length));
  }
  return done;
}

TEST(Schedule, AdvancingMatchesRewalkingEveryPrefix) {
  // The incremental schedule names the same episodes as walking every prefix from scratch.
  const auto c = Config(3000, 1500, 2);
  EXPECT_EQ(Walk(c, 700), "t0 t1 t2 e0@2100 e1@2100 t3 t4 e2@3500 e3@3500");
  const auto played = PlayedRun(c, 700);
  ASSERT_EQ(played.size(), 9u);
  for (size_t k = 0; k < played.size(); ++k) {
    std::vector<db::EpisodeRecord> prefix(played.begin(), played.begin() + k);
    auto next = NextEpisode(c, prefix);
    ASSERT_TRUE(next && *next) << k;
    EXPECT_EQ((*next)->phase, played[k].phase) << k;
    EXPECT_EQ((*next)->index, played[k].index) << k;
    EXPECT_EQ((*next)->eval_step, played[k].eval_step) << k;
  }
  auto complete = NextEpisode(c, played);
  ASSERT_TRUE(complete);
  EXPECT_FALSE(*complete);
}

TEST(Schedule, SchedulingAHundredThousandStoredEpisodesIsLinear) {
  // 100 000 train episodes of 10 steps, an evaluation episode every 100 steps (10 000 more):
  // resuming after all of them, and playing a run of that size episode by episode, each look
  // at every stored episode once (rebuilding the schedule per episode would be ~5e9 looks).
  const auto c = Config(1'000'000, 100, 1);
  const auto played = PlayedRun(c, 10);
  ASSERT_EQ(played.size(), 110'000u);
  auto resumed = Schedule::Resume(c, played);
  ASSERT_TRUE(resumed);
  EXPECT_FALSE(resumed->next());
  EXPECT_EQ(resumed->train_steps(), 1'000'000);
  EXPECT_LE(resumed->lookups(), static_cast<int64_t>(played.size()));
  // Half stored: the rest is played on from there, one lookup per episode.
  std::vector<db::EpisodeRecord> half(played.begin(), played.begin() + 55'000);
  auto s = Schedule::Resume(c, half);
  ASSERT_TRUE(s);
  int64_t steps = 0;
  while (s->next()) {
    ASSERT_TRUE(s->Advance(10));
    ++steps;
  }
  EXPECT_EQ(steps, 55'000);
  EXPECT_LE(s->lookups(), static_cast<int64_t>(played.size()) + 1);
}

TEST(Schedule, RejectsEpisodesThatDoNotFit) {
  const auto c = Config(2000, 1000, 1);
  auto played = PlayedRun(c, 1000);
  ASSERT_EQ(played.size(), 4u);  // t0 e0@1000 t1 e1@2000
  auto extra = played;
  extra.push_back({1, db::Phase::kEval, 2, 2000, 2000, 1.0, 1000, 0.0});
  auto more = Schedule::Resume(c, extra);
  ASSERT_FALSE(more);
  EXPECT_NE(more.error().message.find("more episodes stored"), std::string::npos);
  std::vector<db::EpisodeRecord> ahead = {played[3]};  // e1 stored, no training before it
  auto early = Schedule::Resume(c, ahead);
  ASSERT_FALSE(early);
  EXPECT_NE(early.error().message.find("ahead of training"), std::string::npos);
  auto done = Schedule::Resume(c, played);
  ASSERT_TRUE(done);
  EXPECT_FALSE(done->Advance(10));  // nothing left to advance past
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
