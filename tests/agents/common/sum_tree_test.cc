#include "agents/common/sum_tree.h"

#include <gtest/gtest.h>

#include <map>

#include "agents/common/prioritized.h"

namespace eh::agents {
namespace {

TEST(SumTree, SumsFollowUpdates) {
  SumTree t(5);  // not a power of two: the padding leaves stay zero
  EXPECT_EQ(t.Total(), 0.0);
  t.Set(0, 1.0);
  t.Set(3, 2.5);
  t.Set(4, 0.5);
  EXPECT_DOUBLE_EQ(t.Total(), 4.0);
  t.Set(3, 0.5);
  EXPECT_DOUBLE_EQ(t.Total(), 2.0);
  EXPECT_DOUBLE_EQ(t.Get(3), 0.5);
  // Many updates do not drift: sums are recomputed from the children.
  for (int i = 0; i < 10000; ++i) t.Set(i % 5, 0.1 * (i % 7));
  double sum = 0;
  for (int i = 0; i < 5; ++i) sum += t.Get(i);
  EXPECT_DOUBLE_EQ(t.Total(), sum);
}

TEST(SumTree, FindMapsPrefixSumsToLeaves) {
  SumTree t(4);
  t.Set(0, 1.0);
  t.Set(1, 0.0);
  t.Set(2, 2.0);
  t.Set(3, 1.0);
  EXPECT_EQ(t.Find(0.0), 0);
  EXPECT_EQ(t.Find(0.999), 0);
  EXPECT_EQ(t.Find(1.0), 2);  // leaf 1 has no mass and is skipped
  EXPECT_EQ(t.Find(2.999), 2);
  EXPECT_EQ(t.Find(3.0), 3);
  EXPECT_EQ(t.Find(3.999), 3);
  // Past the total (rounding) never lands on an empty leaf.
  t.Set(3, 0.0);
  EXPECT_EQ(t.Find(3.5), 2);
}

TEST(SumTree, SamplingProportionsMatchPriorities) {
  SumTree t(6);
  const std::vector<double> p = {1, 0, 3, 2, 0.5, 3.5};
  for (size_t i = 0; i < p.size(); ++i) t.Set(static_cast<int64_t>(i), p[i]);
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u(0.0, t.Total());
  std::vector<int> counts(p.size(), 0);
  const int n = 200000;
  for (int i = 0; i < n; ++i) ++counts[static_cast<size_t>(t.Find(u(rng)))];
  for (size_t i = 0; i < p.size(); ++i) {
    EXPECT_NEAR(static_cast<double>(counts[i]) / n, p[i] / 10.0, 0.005) << "leaf " << i;
  }
  EXPECT_EQ(counts[1], 0);
  // After an update the proportions follow the new priorities.
  t.Set(5, 0.0);
  t.Set(1, 3.5);
  std::fill(counts.begin(), counts.end(), 0);
  std::uniform_real_distribution<double> u2(0.0, t.Total());
  for (int i = 0; i < n; ++i) ++counts[static_cast<size_t>(t.Find(u2(rng)))];
  EXPECT_EQ(counts[5], 0);
  EXPECT_NEAR(static_cast<double>(counts[1]) / n, 0.35, 0.005);
}

// A state-only buffer holding episodes of `len` steps whose state is the step index.
void Play(ReplayBuffer* rb, PrioritySampler* ps, int episodes, int len, int* t) {
  suites::Observation o;
  for (int e = 0; e < episodes; ++e) {
    o.state = {static_cast<double>(*t)};
    rb->BeginEpisode(o);
    ps->OnBeginEpisode(*rb);
    for (int s = 0; s < len; ++s) {
      const float a = 0;
      o.state = {static_cast<double>(++*t)};
      rb->Append(&a, 1.0f, s == len - 1 ? 0.f : 1.f, o);
      ps->OnAppend(*rb);
    }
    ++*t;
  }
}

ReplayBuffer StateBuffer(int64_t capacity) {
  ReplayOptions o;
  o.capacity = capacity;
  o.state_dim = 1;
  return *ReplayBuffer::Create(o);
}

TEST(PrioritySampler, NewTransitionsEnterAtMaxPriorityAndEpisodeEndsNever) {
  auto rb = StateBuffer(100);
  PrioritySampler ps(100, 0.5);
  int t = 0;
  Play(&rb, &ps, 2, 4, &t);  // slots 0-4 and 5-9
  for (int64_t id = 0; id < rb.written(); ++id) {
    // Transitions start at every slot but an episode's last (slots 4 and 9).
    EXPECT_EQ(ps.Weight(rb, id), rb.Valid(id) ? 1.0 : 0.0) << id;
  }
  ps.Update(rb, {1}, {9.0f});
  EXPECT_DOUBLE_EQ(ps.Weight(rb, 1), 3.0);  // 9^0.5
  EXPECT_DOUBLE_EQ(ps.max_priority(), 9.0);
  Play(&rb, &ps, 1, 2, &t);
  EXPECT_DOUBLE_EQ(ps.Weight(rb, 10), 3.0);  // new ones enter at the max
}

TEST(PrioritySampler, SamplesInProportionWithImportanceWeights) {
  auto rb = StateBuffer(100);
  PrioritySampler ps(100, 1.0);
  int t = 0;
  Play(&rb, &ps, 1, 4, &t);  // ids 0..3 valid
  ps.Update(rb, {0, 1, 2, 3}, {1.0f, 2.0f, 3.0f, 4.0f});
  std::mt19937_64 rng(3);
  std::map<int64_t, int> counts;
  std::vector<int64_t> ids;
  std::vector<float> w;
  const int rounds = 20000;
  for (int r = 0; r < rounds; ++r) {
    ASSERT_TRUE(ps.Sample(rb, 4, 0.5, &rng, &ids, &w));
    for (auto id : ids) ++counts[id];
  }
  for (int64_t id = 0; id < 4; ++id) {
    EXPECT_NEAR(counts[id] / (4.0 * rounds), (id + 1) / 10.0, 0.01) << id;
  }
  // One batch's weights: (N·P)^−β normalised by the largest, so the rarest weighs 1.
  ASSERT_TRUE(ps.Sample(rb, 4, 1.0, &rng, &ids, &w));
  const double n = static_cast<double>(rb.size());
  double max_w = 0;
  for (auto id : ids) max_w = std::max(max_w, 1.0 / (n * (id + 1) / 10.0));
  for (size_t i = 0; i < ids.size(); ++i) {
    EXPECT_NEAR(w[i], 1.0 / (n * (ids[i] + 1) / 10.0) / max_w, 1e-5);
  }
}

TEST(PrioritySampler, OverwrittenSlotsLeaveTheTree) {
  auto rb = StateBuffer(8);
  PrioritySampler ps(8, 0.5);
  int t = 0;
  Play(&rb, &ps, 3, 4, &t);  // 15 slots through an 8-slot ring
  std::mt19937_64 rng(5);
  std::vector<int64_t> ids;
  std::vector<float> w;
  for (int r = 0; r < 200; ++r) {
    ASSERT_TRUE(ps.Sample(rb, 3, 0.4, &rng, &ids, &w));
    for (auto id : ids) {
      EXPECT_TRUE(rb.Valid(id)) << id;
      EXPECT_GE(id, rb.written() - rb.size());
    }
  }
  // A stale id (overwritten) is not updated.
  ps.Update(rb, {0}, {100.0f});
  EXPECT_DOUBLE_EQ(ps.max_priority(), 1.0);
  PrioritySampler empty(8, 0.5);
  EXPECT_FALSE(empty.Sample(rb, 3, 0.4, &rng, &ids, &w));
}

}  // namespace
}  // namespace eh::agents
