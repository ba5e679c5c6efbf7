#include "agents/common/replay.h"

#include <gtest/gtest.h>

namespace eh::agents {
namespace {

// An observation whose stacked frames are each filled with one byte: frame j of the stack holds
// the value of step (t - k + 1 + j), clamped to the episode's first step, like the env's stack.
suites::Observation Obs(int k, size_t frame_bytes, int t, int episode_start, int state_dim) {
  suites::Observation o;
  o.pixels.resize(static_cast<size_t>(k) * frame_bytes);
  for (int j = 0; j < k; ++j) {
    const int step = std::max(episode_start, t - k + 1 + j);
    std::fill_n(
        o.pixels.begin() + static_cast<std::ptrdiff_t>(static_cast<size_t>(j) * frame_bytes),
        frame_bytes, static_cast<uint8_t>(step % 251));
  }
  o.state.assign(static_cast<size_t>(state_dim), t);
  return o;
}

ReplayOptions Small(int64_t capacity) {
  ReplayOptions o;
  o.capacity = capacity;
  o.frame_stack = 3;
  o.height = 4;
  o.width = 5;
  o.state_dim = 2;
  o.action_dim = 2;
  return o;
}

// Plays episodes of `len` steps with reward = step index, the last one terminating.
void Fill(ReplayBuffer* rb, int episodes, int len, int* t) {
  const auto fb = rb->frame_bytes();
  for (int e = 0; e < episodes; ++e) {
    const int start = *t;
    rb->BeginEpisode(Obs(3, fb, *t, start, 2));
    for (int s = 0; s < len; ++s) {
      const float a[2] = {static_cast<float>(*t), -1};
      ++*t;
      rb->Append(a, static_cast<float>(*t), s == len - 1 ? 0.f : 1.f, Obs(3, fb, *t, start, 2));
    }
    ++*t;  // a gap between episodes makes wrong stacks visible
  }
}

TEST(Replay, StoresEachFrameOnceByByteCount) {
  ReplayOptions o;
  o.capacity = 1000;
  o.frame_stack = 3;
  o.height = 84;
  o.width = 84;
  o.action_dim = 6;
  auto rb = ReplayBuffer::Create(o);
  ASSERT_TRUE(rb);
  const size_t frame = 3 * 84 * 84;
  EXPECT_GE(rb->MemoryBytes(), 1000 * frame);
  EXPECT_LE(static_cast<double>(rb->MemoryBytes()), 1.1 * 1000 * frame);
  // Filling it (with episode starts costing one slot each) allocates nothing more.
  int t = 0;
  auto obs = [&](int step) { return Obs(3, frame, step, 0, 0); };
  for (int e = 0; e < 30; ++e) {
    rb->BeginEpisode(obs(t));
    for (int s = 0; s < 100; ++s) {
      const float a[6] = {0};
      rb->Append(a, 0, 1, obs(++t));
    }
  }
  EXPECT_EQ(rb->size(), 1000);
  EXPECT_LE(static_cast<double>(rb->MemoryBytes()), 1.1 * 1000 * frame);
}

TEST(Replay, AssemblesStacksWithEpisodeStartRepeats) {
  auto rb = ReplayBuffer::Create(Small(1000));
  ASSERT_TRUE(rb);
  int t = 0;
  Fill(&*rb, 5, 10, &t);
  std::mt19937_64 rng(1);
  ReplayBatch b;
  ASSERT_TRUE(rb->Sample(256, 1, 0.99, &rng, &b));
  const size_t fb = rb->frame_bytes();
  for (int i = 0; i < b.size; ++i) {
    const int step = static_cast<int>(b.state[static_cast<size_t>(i) * 2]);
    const int start = (step / 11) * 11;  // episodes start every 11 steps
    const auto want = Obs(3, fb, step, start, 2);
    const auto want_next = Obs(3, fb, step + 1, start, 2);
    ASSERT_EQ(std::vector<uint8_t>(b.obs.begin() + static_cast<std::ptrdiff_t>(i * 3 * fb),
                                   b.obs.begin() + static_cast<std::ptrdiff_t>((i + 1) * 3 * fb)),
              want.pixels);
    ASSERT_EQ(
        std::vector<uint8_t>(b.next_obs.begin() + static_cast<std::ptrdiff_t>(i * 3 * fb),
                             b.next_obs.begin() + static_cast<std::ptrdiff_t>((i + 1) * 3 * fb)),
        want_next.pixels);
    ASSERT_EQ(b.action[static_cast<size_t>(i) * 2], static_cast<float>(step));
    ASSERT_EQ(b.reward[static_cast<size_t>(i)], static_cast<float>(step + 1));
    const bool terminal = step - start == 9;
    ASSERT_FLOAT_EQ(b.discount[static_cast<size_t>(i)], terminal ? 0.f : 0.99f);
  }
}

TEST(Replay, NStepReturnsStopAtTermination) {
  auto rb = ReplayBuffer::Create(Small(1000));
  ASSERT_TRUE(rb);
  int t = 0;
  Fill(&*rb, 3, 10, &t);
  std::mt19937_64 rng(2);
  ReplayBatch b;
  ASSERT_TRUE(rb->Sample(200, 3, 0.5, &rng, &b));
  for (int i = 0; i < b.size; ++i) {
    const int step = static_cast<int>(b.state[static_cast<size_t>(i) * 2]);
    const int start = (step / 11) * 11;
    const int left = start + 10 - step;  // steps until the terminal one
    const int m = std::min(3, left);
    double ret = 0, disc = 1;
    for (int j = 0; j < m; ++j) {
      ret += disc * (step + 1 + j);
      disc *= 0.5;
    }
    if (left <= 3) disc = 0;
    ASSERT_NEAR(b.reward[static_cast<size_t>(i)], ret, 1e-4) << step;
    ASSERT_FLOAT_EQ(b.discount[static_cast<size_t>(i)], static_cast<float>(disc));
    ASSERT_EQ(b.next_state[static_cast<size_t>(i) * 2], static_cast<float>(step + m));
  }
}

TEST(Replay, WrapsAroundAndNeverSamplesOverwrittenStacks) {
  auto rb = ReplayBuffer::Create(Small(50));
  ASSERT_TRUE(rb);
  int t = 0;
  Fill(&*rb, 20, 10, &t);
  EXPECT_EQ(rb->size(), 50);
  std::mt19937_64 rng(3);
  ReplayBatch b;
  ASSERT_TRUE(rb->Sample(500, 1, 0.99, &rng, &b));
  const size_t fb = rb->frame_bytes();
  for (int i = 0; i < b.size; ++i) {
    const int step = static_cast<int>(b.state[static_cast<size_t>(i) * 2]);
    ASSERT_GE(step, t - 60);  // only recent steps survive
    const int start = (step / 11) * 11;
    const auto want = Obs(3, fb, step, start, 2);
    ASSERT_EQ(std::vector<uint8_t>(b.obs.begin() + static_cast<std::ptrdiff_t>(i * 3 * fb),
                                   b.obs.begin() + static_cast<std::ptrdiff_t>((i + 1) * 3 * fb)),
              want.pixels);
  }
}

TEST(Replay, EmptyAndBadOptions) {
  auto rb = ReplayBuffer::Create(Small(10));
  ASSERT_TRUE(rb);
  std::mt19937_64 rng(4);
  ReplayBatch b;
  EXPECT_FALSE(rb->Sample(4, 1, 0.99, &rng, &b));
  ReplayOptions bad = Small(1);
  EXPECT_FALSE(ReplayBuffer::Create(bad));
  bad = Small(10);
  bad.height = bad.width = 0;
  bad.state_dim = 0;
  EXPECT_FALSE(ReplayBuffer::Create(bad));
}

TEST(Replay, SizingFromTheBudget) {
  // 100k env steps at repeat 8 are 12 500 decisions; a partial decision still counts.
  EXPECT_EQ(AgentSteps(100000, 8), 12500);
  EXPECT_EQ(AgentSteps(100001, 8), 12501);
  EXPECT_EQ(AgentSteps(0, 8), 0);
  EXPECT_EQ(AgentSteps(10, 0), 10);  // no repeat is a repeat of 1
  // 12 500 transitions in episodes of 125: 100 episode starts and two spare slots.
  EXPECT_EQ(SlotsFor(12500, 125), 12602);
  EXPECT_EQ(SlotsFor(100, 4), 127);
  EXPECT_EQ(SlotsFor(7, 0), 7 + 7 + 2);  // episodes of no length count as one step
}

}  // namespace
}  // namespace eh::agents
