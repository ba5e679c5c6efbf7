#include "agents/common/state_file.h"

#include <gtest/gtest.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <random>

#include "agents/common/prioritized.h"
#include "agents/common/replay.h"
#include "tests/support/temp_folder.h"

namespace eh::agents {
namespace {

namespace fs = std::filesystem;

class StateFileTest : public ::testing::Test {
 protected:
  // A small file: a value, a vector, a string and a generator.
  void WriteSample(const CheckpointIdentity& id) {
    auto w = StateWriter::Create(path_, id);
    ASSERT_TRUE(w) << w.error().message;
    w->PutValue("steps", int64_t{1234});
    w->PutVector("floats", std::vector<float>{1.5F, -2.25F, 3});
    w->PutString("name", "baseline");
    std::mt19937_64 rng(7);
    rng.discard(5);
    PutRng(*w, "rng", rng);
    auto bytes = w->Finish();
    ASSERT_TRUE(bytes) << bytes.error().message;
    EXPECT_EQ(*bytes, static_cast<int64_t>(fs::file_size(path_)));
  }

  const eh::testing::TempFolder dir_{"eh_state_"};
  const std::string path_ = (dir_.path() / "ckpt").string();
  const CheckpointIdentity id_{"baseline", "abc123:0"};
};

TEST_F(StateFileTest, SectionsComeBackInOrderWithTheirValues) {
  WriteSample(id_);
  auto r = StateReader::Open(path_, id_);
  ASSERT_TRUE(r) << r.error().message;
  int64_t steps = 0;
  std::vector<float> floats;
  std::string name;
  std::mt19937_64 rng;
  ASSERT_TRUE(r->GetValue("steps", &steps));
  ASSERT_TRUE(r->GetVector("floats", &floats, 3));
  ASSERT_TRUE(r->GetString("name", &name));
  ASSERT_TRUE(GetRng(*r, "rng", &rng));
  EXPECT_TRUE(r->Finish());
  EXPECT_EQ(steps, 1234);
  EXPECT_EQ(floats, (std::vector<float>{1.5F, -2.25F, 3}));
  EXPECT_EQ(name, "baseline");
  std::mt19937_64 expected(7);
  expected.discard(5);
  EXPECT_EQ(rng(), expected());  // the generator continues where the saved one stood
}

TEST_F(StateFileTest, ATruncatedFileIsRefused) {
  WriteSample(id_);
  for (const uintmax_t keep : {fs::file_size(path_) - 1, fs::file_size(path_) / 2, uintmax_t{9}}) {
    WriteSample(id_);
    fs::resize_file(path_, keep);
    auto r = StateReader::Open(path_, id_);
    ASSERT_FALSE(r) << keep;
    EXPECT_EQ(r.error().code, ErrorCode::kInvalidArgument);
    EXPECT_NE(r.error().message.find("truncated"), std::string::npos) << r.error().message;
  }
}

TEST_F(StateFileTest, AFlippedByteIsCaughtByTheChecksum) {
  WriteSample(id_);
  const auto size = fs::file_size(path_);
  {
    std::fstream f(path_, std::ios::in | std::ios::out | std::ios::binary);
    f.seekg(static_cast<std::streamoff>(size / 2));
    char c = 0;
    f.read(&c, 1);
    c = static_cast<char>(c ^ 0x10);
    f.seekp(static_cast<std::streamoff>(size / 2));
    f.write(&c, 1);
  }
  auto r = StateReader::Open(path_, id_);
  ASSERT_FALSE(r);
  EXPECT_NE(r.error().message.find("checksum"), std::string::npos) << r.error().message;
}

TEST_F(StateFileTest, AnotherAgentsOrRunsFileIsRefused) {
  WriteSample(id_);
  auto other_agent = StateReader::Open(path_, {"sac", id_.run_key});
  ASSERT_FALSE(other_agent);
  EXPECT_NE(other_agent.error().message.find("agent 'baseline', not 'sac'"), std::string::npos)
      << other_agent.error().message;
  auto other_run = StateReader::Open(path_, {id_.agent, "abc123:1"});
  ASSERT_FALSE(other_run);
  EXPECT_NE(other_run.error().message.find("run 'abc123:0'"), std::string::npos);
}

TEST_F(StateFileTest, MissingFilesAndForeignFilesAreRefused) {
  auto missing = StateReader::Open(path_, id_);
  ASSERT_FALSE(missing);
  EXPECT_EQ(missing.error().code, ErrorCode::kNotFound);
  std::ofstream(path_) << "{\"not\": \"a checkpoint\"}";
  auto foreign = StateReader::Open(path_, id_);
  ASSERT_FALSE(foreign);
  EXPECT_NE(foreign.error().message.find("no magic"), std::string::npos);
}

TEST_F(StateFileTest, ReadingOutOfOrderOrLeavingSectionsIsAnError) {
  WriteSample(id_);
  auto r = StateReader::Open(path_, id_);
  ASSERT_TRUE(r);
  std::vector<float> floats;
  auto wrong = r->GetVector("floats", &floats);  // the first section is "steps"
  ASSERT_FALSE(wrong);
  EXPECT_NE(wrong.error().message.find("expected section 'floats', found 'steps'"),
            std::string::npos);
  auto fresh = StateReader::Open(path_, id_);
  ASSERT_TRUE(fresh);
  int64_t steps = 0;
  ASSERT_TRUE(fresh->GetValue("steps", &steps));
  EXPECT_FALSE(fresh->Finish());  // three sections left unread
}

// Fills a buffer with `steps` transitions in episodes of 7 (so the ring wraps when small).
void Play(ReplayBuffer* rb, PrioritySampler* sampler, int steps, uint8_t salt) {
  const auto& o = rb->options();
  suites::Observation obs;
  obs.pixels.assign(static_cast<size_t>(o.frame_stack) * rb->frame_bytes(), 0);
  obs.state.assign(static_cast<size_t>(o.state_dim), 0.0);
  for (int t = 0; t < steps; ++t) {
    for (size_t i = 0; i < obs.pixels.size(); ++i) {
      obs.pixels[i] = static_cast<uint8_t>(t * 31 + static_cast<int>(i) + salt);
    }
    obs.state.assign(obs.state.size(), t * 0.5);
    if (t % 7 == 0) {
      rb->BeginEpisode(obs);
      sampler->OnBeginEpisode(*rb);
      continue;
    }
    const float a[2] = {static_cast<float>(t), -static_cast<float>(t)};
    rb->Append(a, static_cast<float>(t % 3), t % 7 == 6 ? 0.0F : 1.0F, obs);
    sampler->OnAppend(*rb);
  }
}

TEST_F(StateFileTest, ReplayAndPrioritiesRestoreToTheSameSamples) {
  ReplayOptions o;
  o.capacity = 40;
  o.height = 3;
  o.width = 4;
  o.state_dim = 2;
  o.action_dim = 2;
  for (const int steps : {25, 95}) {  // before and after the ring wraps
    auto a = ReplayBuffer::Create(o);
    ASSERT_TRUE(a);
    PrioritySampler pa(o.capacity, 0.5);
    Play(&*a, &pa, steps, 3);
    std::mt19937_64 rng(11);
    std::vector<int64_t> ids;
    std::vector<float> weights;
    ASSERT_TRUE(pa.Sample(*a, 8, 0.4, &rng, &ids, &weights));
    pa.Update(*a, ids, std::vector<float>(ids.size(), 2.5F));
    {
      auto w = StateWriter::Create(path_, id_);
      ASSERT_TRUE(w);
      a->Save(*w);
      pa.Save(*w);
      ASSERT_TRUE(w->Finish());
    }
    auto b = ReplayBuffer::Create(o);
    ASSERT_TRUE(b);
    PrioritySampler pb(o.capacity, 0.5);
    Play(&*b, &pb, 3, 99);  // different contents before the load: all must be replaced
    auto r = StateReader::Open(path_, id_);
    ASSERT_TRUE(r);
    ASSERT_TRUE(b->Load(*r)) << steps;
    ASSERT_TRUE(pb.Load(*r));
    EXPECT_TRUE(r->Finish());
    EXPECT_EQ(b->written(), a->written());
    EXPECT_EQ(b->size(), a->size());
    EXPECT_EQ(pb.max_priority(), pa.max_priority());
    std::mt19937_64 ra(5), rb(5);
    std::vector<int64_t> ia, ib;
    std::vector<float> wa, wb;
    ASSERT_TRUE(pa.Sample(*a, 16, 0.7, &ra, &ia, &wa));
    ASSERT_TRUE(pb.Sample(*b, 16, 0.7, &rb, &ib, &wb));
    EXPECT_EQ(ia, ib);
    EXPECT_EQ(wa, wb);
    ReplayBatch ba, bb;
    a->Gather(ia, 3, 0.99, &ba);
    b->Gather(ib, 3, 0.99, &bb);
    EXPECT_EQ(ba.obs, bb.obs);
    EXPECT_EQ(ba.next_obs, bb.next_obs);
    EXPECT_EQ(ba.state, bb.state);
    EXPECT_EQ(ba.action, bb.action);
    EXPECT_EQ(ba.reward, bb.reward);
    EXPECT_EQ(ba.discount, bb.discount);
  }
}

TEST_F(StateFileTest, AReplayOfAnotherShapeIsRefusedAndLeftAsItWas) {
  ReplayOptions o;
  o.capacity = 40;
  o.height = 3;
  o.width = 4;
  o.action_dim = 2;
  auto a = ReplayBuffer::Create(o);
  ASSERT_TRUE(a);
  PrioritySampler pa(o.capacity, 0.5);
  Play(&*a, &pa, 20, 1);
  {
    auto w = StateWriter::Create(path_, id_);
    ASSERT_TRUE(w);
    a->Save(*w);
    ASSERT_TRUE(w->Finish());
  }
  o.capacity = 41;
  auto b = ReplayBuffer::Create(o);
  ASSERT_TRUE(b);
  auto r = StateReader::Open(path_, id_);
  ASSERT_TRUE(r);
  auto loaded = b->Load(*r);
  ASSERT_FALSE(loaded);
  EXPECT_NE(loaded.error().message.find("capacity 40"), std::string::npos);
  EXPECT_EQ(b->written(), 0);
}

}  // namespace
}  // namespace eh::agents
