// The rollout learners of the SAC family (baseline-multistep, spr, spr-no-aug,
// baseline-contrastive, baseline-value-aware): the multi-step replay they sample from, their
// losses on hand-built batches, what each step trains, and seeding.
#include <gtest/gtest.h>

#include <cmath>

#include "agents/common/replay.h"
#include "agents/learners/sac/sac_agent.h"
#include "agents/learners/sac/sac_learner.h"
#include "agents/registry.h"

namespace eh::agents::sac {
namespace {

namespace F = torch::nn::functional;

Hyper Small(int horizon) {
  Hyper h;
  h.latent = 8;
  h.hidden = 32;
  h.conv_filters = 8;
  h.conv_layers = 2;
  h.state_hidden = 16;
  h.transition_hidden = 16;
  h.reward_hidden = 16;
  h.spr_hidden = 16;
  h.horizon = horizon;
  return h;
}

Shapes StateShapes() {
  Shapes s;
  s.pixels = false;
  s.state_dim = 5;
  s.action_dim = 2;
  return s;
}

Shapes PixelShapes() {
  Shapes s;
  s.pixels = true;
  s.channels = 9;
  s.height = s.width = 16;
  s.action_dim = 2;
  return s;
}

// A batch of n rows with k future steps, consistent as the agent builds it (next_obs is the
// first future observation, action the first future action, reward the first future reward).
Batch RolloutBatch(const Shapes& s, int n, int k) {
  torch::manual_seed(321);
  Batch b;
  auto frames = [&](std::vector<int64_t> lead) {
    if (!s.pixels) {
      lead.push_back(s.state_dim);
      return torch::randn(lead);
    }
    for (int64_t d : {s.channels, s.height, s.width}) lead.push_back(d);
    return torch::randint(0, 256, lead, torch::kUInt8);
  };
  b.obs = frames({n});
  b.future_obs = frames({k, n});
  b.future_action = torch::rand({k, n, s.action_dim}) * 2 - 1;
  b.future_reward = torch::rand({k, n, 1});
  b.next_obs = b.future_obs[0];
  b.action = b.future_action[0];
  b.reward = b.future_reward[0];
  b.discount = torch::full({n, 1}, 0.99);
  return b;
}

Variant VariantOf(SacFlavour f, bool pixels, const Hyper& h) { return VariantFor(f, pixels, h); }

// Copies of every parameter of `m`, to compare after a step.
std::vector<torch::Tensor> Snapshot(torch::nn::Module& m) {
  std::vector<torch::Tensor> out;
  for (const auto& p : m.parameters()) out.push_back(p.detach().clone());
  return out;
}

bool Moved(torch::nn::Module& m, const std::vector<torch::Tensor>& before) {
  const auto now = m.parameters();
  for (size_t i = 0; i < now.size(); ++i) {
    if (!torch::equal(now[i], before[i])) return true;
  }
  return false;
}

class SacRolloutTest : public ::testing::Test {
 protected:
  void SetUp() override { torch::set_num_threads(1); }
};

// ---- the multi-step replay ----

ReplayBuffer StateReplay(int64_t capacity) {
  ReplayOptions o;
  o.capacity = capacity;
  o.state_dim = 1;
  o.action_dim = 1;
  auto r = ReplayBuffer::Create(o);
  EXPECT_TRUE(r);
  return std::move(*r);
}

suites::Observation StateObs(double x) {
  suites::Observation o;
  o.state = {x};
  return o;
}

// Two episodes, states 0..4 then 10..12; step t's action is 100 + state, its reward the state
// it led to.
void FillTwoEpisodes(ReplayBuffer* r) {
  for (const auto& [start, steps] : std::vector<std::pair<int, int>>{{0, 4}, {10, 2}}) {
    r->BeginEpisode(StateObs(start));
    for (int t = 0; t < steps; ++t) {
      const float a = 100.0F + static_cast<float>(start + t);
      r->Append(&a, static_cast<float>(start + t + 1), 1.0F, StateObs(start + t + 1));
    }
  }
}

TEST(MultiStepReplay, ASequenceStaysInOneEpisode) {
  auto r = StateReplay(16);
  FillTwoEpisodes(&r);
  // Ids 0..4 are the first episode's slots, 5..7 the second's.
  EXPECT_TRUE(r.Valid(0, 4));   // 0 → 4, the whole first episode
  EXPECT_FALSE(r.Valid(1, 4));  // would run into the second episode's first slot
  EXPECT_TRUE(r.Valid(1, 3));
  EXPECT_TRUE(r.Valid(5, 2));
  EXPECT_FALSE(r.Valid(5, 3));  // past the newest slot
  EXPECT_FALSE(r.Valid(4, 1));  // the first episode's last state has no step after it
  std::mt19937_64 rng(3);
  auto ids = r.SampleIds(64, &rng, 3);
  ASSERT_TRUE(ids);
  for (int64_t id : *ids) EXPECT_TRUE(id == 0 || id == 1) << id;
  EXPECT_FALSE(r.SampleIds(4, &rng, 5));  // no episode has five steps
}

TEST(MultiStepReplay, GatherSequenceLaysOutTheStepsAfterEachSample) {
  auto r = StateReplay(16);
  FillTwoEpisodes(&r);
  ReplayBatch b;
  r.Gather({1, 0}, 1, 0.99, &b);
  r.GatherSequence({1, 0}, 3, &b);
  ASSERT_EQ(b.horizon, 3);
  // Row-major [step, sample]: sample 0 starts at state 1, sample 1 at state 0.
  const std::vector<float> states = {2, 1, 3, 2, 4, 3};
  const std::vector<float> actions = {101, 100, 102, 101, 103, 102};
  EXPECT_EQ(b.seq_state, states);
  EXPECT_EQ(b.seq_action, actions);
  EXPECT_EQ(b.seq_reward, states);  // the reward of a step is the state it led to here
  // The first step is the one-step transition's.
  EXPECT_EQ(b.next_state[0], b.seq_state[0]);
  EXPECT_EQ(b.action[1], b.seq_action[1]);
  EXPECT_EQ(b.reward[0], b.seq_reward[0]);
}

TEST(MultiStepReplay, StepsPastTheEpisodeAreMaskedAndRepeatTheLastOne) {
  auto r = StateReplay(16);
  FillTwoEpisodes(&r);
  ReplayBatch b;
  // Sample 0 (state 2) has two steps left in its episode; sample 1 (state 10) two before the
  // newest slot; sample 2 (state 0) all four.
  r.GatherSequence({2, 5, 0}, 4, &b);
  const std::vector<float> mask = {1, 1, 1, 1, 1, 1, 0, 0, 1, 0, 0, 1};
  EXPECT_EQ(b.seq_mask, mask);
  const std::vector<float> states = {3, 11, 1, 4, 12, 2, 4, 12, 3, 4, 12, 4};
  EXPECT_EQ(b.seq_state, states);
  // Valid sequences are laid out as before, mask all ones.
  r.GatherSequence({1, 0}, 3, &b);
  EXPECT_EQ(b.seq_mask, std::vector<float>(6, 1.0f));
}

// ---- baseline-multistep ----

TEST_F(SacRolloutTest, RolloutFeedsEachPredictionBackIntoTheTransition) {
  const auto h = Small(3);
  Learner l(StateShapes(), VariantOf(SacFlavour::kMultistep, false, h), h, torch::kCPU, 1);
  auto b = RolloutBatch(StateShapes(), 4, 3);
  torch::NoGradGuard no_grad;
  const auto z0 = l.encoder->forward(b.obs);
  const auto out = l.Rollout(z0, b.future_action);
  ASSERT_EQ(out.sizes(), (std::vector<int64_t>{3, 4, 8}));
  auto z = z0;
  for (int k = 0; k < 3; ++k) {
    z = l.transition->forward(torch::cat({z, b.future_action[k]}, -1));
    EXPECT_TRUE(torch::allclose(out[k], z)) << k;
  }
}

TEST_F(SacRolloutTest, MultistepLossesAreTheMeanSquaredErrorsOverTheWholeRollout) {
  const auto h = Small(3);
  Learner l(StateShapes(), VariantOf(SacFlavour::kMultistep, false, h), h, torch::kCPU, 2);
  auto b = RolloutBatch(StateShapes(), 6, 3);
  Losses losses;
  const auto loss = l.AuxiliaryLoss(b, &losses);
  torch::NoGradGuard no_grad;
  const auto pred = l.Rollout(l.encoder->forward(b.obs), b.future_action);
  std::vector<torch::Tensor> targets;
  for (int k = 0; k < 3; ++k) targets.push_back(l.encoder->forward(b.future_obs[k]));
  const double tl = (pred - torch::stack(targets)).pow(2).mean().item<double>();
  const double rl = (l.reward->forward(pred) - b.future_reward).pow(2).mean().item<double>();
  EXPECT_NEAR(losses.transition, tl, 1e-6);
  EXPECT_NEAR(losses.reward, rl, 1e-6);
  EXPECT_NEAR(loss.item<double>(), tl + rl, 1e-5);
}

TEST_F(SacRolloutTest, MultistepTargetsCarryNoGradient) {
  const auto h = Small(3);
  Learner l(StateShapes(), VariantOf(SacFlavour::kMultistep, false, h), h, torch::kCPU, 3);
  auto b = RolloutBatch(StateShapes(), 4, 3);
  b.obs.set_requires_grad(true);
  b.future_obs.set_requires_grad(true);
  Losses losses;
  l.AuxiliaryLoss(b, &losses).backward();
  ASSERT_TRUE(b.obs.grad().defined());
  EXPECT_GT(b.obs.grad().abs().sum().item<double>(), 0);
  EXPECT_FALSE(b.future_obs.grad().defined() && b.future_obs.grad().abs().sum().item<double>() > 0);
}

TEST_F(SacRolloutTest, HorizonOneIsTheOneStepBaseline) {
  const auto h = Small(1);
  Learner one(StateShapes(), VariantOf(SacFlavour::kBaseline, false, h), h, torch::kCPU, 4);
  Learner multi(StateShapes(), VariantOf(SacFlavour::kMultistep, false, h), h, torch::kCPU, 4);
  auto b = RolloutBatch(StateShapes(), 5, 1);
  Losses lo, lm;
  EXPECT_NEAR(one.AuxiliaryLoss(b, &lo).item<double>(), multi.AuxiliaryLoss(b, &lm).item<double>(),
              1e-7);
  EXPECT_NEAR(lo.transition, lm.transition, 1e-7);
}

// ---- spr ----

TEST_F(SacRolloutTest, SprLossIsMinusTheStepsSummedBatchMeanCosine) {
  const auto h = Small(5);
  Learner l(PixelShapes(), VariantOf(SacFlavour::kSpr, true, h), h, torch::kCPU, 5);
  auto b = RolloutBatch(PixelShapes(), 4, 5);
  Losses losses;
  const double loss = l.SprLoss(b, &losses).item<double>();
  torch::NoGradGuard no_grad;
  const auto pred = l.Rollout(l.encoder->forward(b.obs), b.future_action);
  double expected = 0;
  for (int k = 0; k < 5; ++k) {
    const auto y = l.projection->forward(l.prediction->forward(pred[k]));
    const auto t = l.target_projection->forward(l.spr_target_encoder->forward(b.future_obs[k]));
    for (int i = 0; i < 4; ++i) {
      const double dot = (y[i] * t[i]).sum().item<double>();
      expected -= dot / (y[i].norm().item<double>() * t[i].norm().item<double>()) / 4;
    }
  }
  EXPECT_NEAR(loss, expected, 1e-5);
  EXPECT_NEAR(losses.spr, loss, 1e-9);
  EXPECT_GE(loss, -5.0 - 1e-6);
}

TEST_F(SacRolloutTest, SprCosineTermIsMinusOneForIdenticalProjections) {
  const auto y = torch::randn({6, 8});
  const auto cos = F::cosine_similarity(y, y, F::CosineSimilarityFuncOptions().dim(-1).eps(1e-6));
  EXPECT_NEAR(-cos.mean().item<double>(), -1.0, 1e-6);
}

TEST_F(SacRolloutTest, SprTargetsStartAsCopiesGetNoGradientAndFollowByCopy) {
  const auto h = Small(3);
  Learner l(StateShapes(), VariantOf(SacFlavour::kSpr, false, h), h, torch::kCPU, 6);
  const auto enc = l.encoder->parameters();
  const auto tgt = l.spr_target_encoder->parameters();
  for (size_t i = 0; i < enc.size(); ++i) EXPECT_TRUE(torch::equal(enc[i], tgt[i]));
  for (const auto& p : tgt) EXPECT_FALSE(p.requires_grad());
  for (const auto& p : l.target_projection->parameters()) EXPECT_FALSE(p.requires_grad());

  auto b = RolloutBatch(StateShapes(), 4, 3);
  Losses losses;
  l.SprLoss(b, &losses).backward();
  for (const auto& p : l.spr_target_encoder->parameters()) EXPECT_FALSE(p.grad().defined());
  for (const auto& p : l.target_projection->parameters()) EXPECT_FALSE(p.grad().defined());
  bool projection_grad = false;
  for (const auto& p : l.projection->parameters()) {
    projection_grad =
        projection_grad || (p.grad().defined() && p.grad().abs().sum().item<double>() > 0);
  }
  EXPECT_TRUE(projection_grad);

  // After updates the online encoder moved; SprFollow (τ = 1) copies it again.
  for (int i = 0; i < 3; ++i) l.Update(b);
  l.SprFollow();
  const auto enc2 = l.encoder->parameters();
  const auto tgt2 = l.spr_target_encoder->parameters();
  for (size_t i = 0; i < enc2.size(); ++i) EXPECT_TRUE(torch::equal(enc2[i], tgt2[i]));
}

TEST_F(SacRolloutTest, SprWithATauBelowOneIsAnEma) {
  auto h = Small(2);
  h.spr_target_tau = 0.25;
  Learner l(StateShapes(), VariantOf(SacFlavour::kSpr, false, h), h, torch::kCPU, 7);
  {
    torch::NoGradGuard no_grad;
    for (auto& p : l.encoder->parameters()) p.add_(1.0);
  }
  const auto before = Snapshot(*l.spr_target_encoder);
  l.SprFollow();
  const auto enc = l.encoder->parameters();
  const auto tgt = l.spr_target_encoder->parameters();
  for (size_t i = 0; i < tgt.size(); ++i) {
    EXPECT_TRUE(torch::allclose(tgt[i], 0.75 * before[i] + 0.25 * enc[i], 1e-5, 1e-6));
  }
}

TEST_F(SacRolloutTest, SprStepTrainsEncoderHeadsAndTransitionAndTheLossFalls) {
  const auto h = Small(3);
  Learner l(StateShapes(), VariantOf(SacFlavour::kSpr, false, h), h, torch::kCPU, 8);
  auto b = RolloutBatch(StateShapes(), 16, 3);
  const auto trans = Snapshot(*l.transition);
  const auto proj = Snapshot(*l.projection);
  const auto pred = Snapshot(*l.prediction);
  const double first = l.Update(b).spr;
  EXPECT_TRUE(Moved(*l.transition, trans));
  EXPECT_TRUE(Moved(*l.projection, proj));
  EXPECT_TRUE(Moved(*l.prediction, pred));
  double last = first;
  for (int i = 0; i < 40; ++i) last = l.Update(b).spr;
  EXPECT_LT(last, first);
  EXPECT_FALSE(l.reward);  // SPR has no reward head
}

// ---- baseline-contrastive ----

TEST_F(SacRolloutTest, EnergyIsTheScaledSquaredDistance) {
  const auto h = Small(1);
  Learner l(StateShapes(), VariantOf(SacFlavour::kContrastiveTransition, false, h), h, torch::kCPU,
            9);
  const auto x = torch::tensor({{1.0F, 2.0F}, {0.0F, 0.0F}});
  const auto y = torch::tensor({{1.0F, 0.0F}, {3.0F, 4.0F}});
  // 0.5 / 0.5² = 2: rows 2·4 and 2·25.
  const auto e = l.Energy(x, y);
  EXPECT_NEAR(e[0].item<double>(), 8.0, 1e-6);
  EXPECT_NEAR(e[1].item<double>(), 50.0, 1e-5);
}

TEST_F(SacRolloutTest, EnergyContrastiveLossIsThePositiveEnergyPlusTheHingedNegative) {
  const auto h = Small(1);
  Learner l(StateShapes(), VariantOf(SacFlavour::kContrastiveTransition, false, h), h, torch::kCPU,
            10);
  torch::NoGradGuard no_grad;
  const auto z = torch::randn({4, 8}) * 0.1;
  const auto a = torch::rand({4, 2});
  const auto next = torch::randn({4, 8});
  const auto perm = torch::tensor({1, 2, 3, 0}, torch::kLong);
  const auto pred = l.transition->forward(torch::cat({z, a}, -1));
  const double pos = (2.0 * (pred - next).pow(2).sum(1)).mean().item<double>();
  const double neg =
      torch::relu(1.0 - 2.0 * (z - z.index_select(0, perm)).pow(2).sum(1)).mean().item<double>();
  EXPECT_GT(neg, 0);  // latents this close lie inside the hinge
  EXPECT_NEAR(l.EnergyContrastiveLoss(z, next, a, perm).item<double>(), pos + neg, 1e-5);
  // Far-apart negatives cost nothing.
  const auto spread = torch::eye(4, 8) * 10;
  const auto pred2 = l.transition->forward(torch::cat({spread, a}, -1));
  const double pos2 = (2.0 * (pred2 - next).pow(2).sum(1)).mean().item<double>();
  EXPECT_NEAR(l.EnergyContrastiveLoss(spread, next, a, perm).item<double>(), pos2, 1e-4);
}

TEST_F(SacRolloutTest, ContrastiveStepComesAfterTheActorAndTrainsTransitionAndReward) {
  const auto h = Small(3);
  Learner l(StateShapes(), VariantOf(SacFlavour::kContrastiveTransition, false, h), h, torch::kCPU,
            11);
  auto b = RolloutBatch(StateShapes(), 16, 3);
  const auto trans = Snapshot(*l.transition);
  const auto rew = Snapshot(*l.reward);
  const Losses first = l.Update(b);
  EXPECT_GT(first.contrastive, 0);
  EXPECT_GT(first.reward, 0);
  EXPECT_EQ(first.transition, 0);  // the squared error is replaced
  EXPECT_TRUE(Moved(*l.transition, trans));
  EXPECT_TRUE(Moved(*l.reward, rew));
  Losses last = first;
  for (int i = 0; i < 40; ++i) last = l.Update(b);
  EXPECT_LT(last.contrastive + last.reward, first.contrastive + first.reward);
}

// ---- baseline-value-aware ----

TEST_F(SacRolloutTest, ValueAwareLossTrainsTheTransitionAndEncoderButNotTheCriticHere) {
  const auto h = Small(1);
  Learner l(StateShapes(), VariantOf(SacFlavour::kValueAwareNoReward, false, h), h, torch::kCPU,
            12);
  EXPECT_FALSE(l.reward);
  auto b = RolloutBatch(StateShapes(), 8, 1);
  b.next_obs.set_requires_grad(true);
  Losses losses;
  auto loss = l.ValueAwareLoss(b, &losses);
  EXPECT_GT(losses.value, 0);
  EXPECT_NEAR(loss.item<double>(), losses.value, 1e-9);
  loss.backward();
  // The target side (s' through the encoder) carries no gradient; P does.
  EXPECT_FALSE(b.next_obs.grad().defined() && b.next_obs.grad().abs().sum().item<double>() > 0);
  bool transition_grad = false;
  for (const auto& p : l.transition->parameters()) {
    transition_grad = transition_grad || p.grad().abs().sum().item<double>() > 0;
  }
  EXPECT_TRUE(transition_grad);
}

TEST_F(SacRolloutTest, ValueAwareWithRewardAddsTheRewardHeadsError) {
  const auto h = Small(1);
  Learner l(StateShapes(), VariantOf(SacFlavour::kValueAware, false, h), h, torch::kCPU, 13);
  ASSERT_TRUE(l.reward);
  auto b = RolloutBatch(StateShapes(), 8, 1);
  Losses losses;
  const double loss = l.ValueAwareLoss(b, &losses).item<double>();
  EXPECT_GT(losses.reward, 0);
  EXPECT_NEAR(loss, losses.value + losses.reward, 1e-5);
  const auto trans = Snapshot(*l.transition);
  const Losses first = l.Update(b);
  EXPECT_TRUE(Moved(*l.transition, trans));
  Losses last = first;
  for (int i = 0; i < 40; ++i) last = l.Update(b);
  EXPECT_LT(last.reward, first.reward);
}

// ---- baseline-relevant-reconstruction ----

TEST_F(SacRolloutTest, RelevantLossIsTheMeanSquaredErrorOverTheMaskedPixelsOnly) {
  const auto h = Small(1);
  Learner l(PixelShapes(), VariantOf(SacFlavour::kRelevantReconstruction, true, h), h, torch::kCPU,
            14);
  torch::manual_seed(5);
  const auto decoded = torch::rand({2, 9, 16, 16}) * 255;
  const auto target = torch::rand({2, 9, 16, 16}) * 255;
  auto mask = torch::zeros({2, 3, 16, 16});
  mask.index_put_({0, 1, torch::indexing::Slice(2, 6), torch::indexing::Slice(3, 9)}, 1.0);
  mask.index_put_({1, 2, 0, 0}, 1.0);
  // By hand: frame f's mask covers channels 3f..3f+2.
  double sum = 0, count = 0;
  for (int i = 0; i < 2; ++i) {
    for (int c = 0; c < 9; ++c) {
      const auto m = mask[i][c / 3];
      sum += ((decoded[i][c] - target[i][c]).pow(2) * m).sum().item<double>();
      count += m.sum().item<double>();
    }
  }
  const double loss = l.NextFrameLoss(decoded, target, mask).item<double>();
  EXPECT_NEAR(loss, sum / count, 1e-3 * sum / count);
  // Pixels outside the mask do not count: change them all and the loss stays.
  const auto outside = mask.repeat_interleave(3, 1).eq(0);
  const auto other = torch::where(outside, torch::zeros_like(decoded), decoded);
  EXPECT_NEAR(l.NextFrameLoss(other, target, mask).item<double>(), loss, 1e-3);
  // An empty mask gives 0, not a division by zero.
  EXPECT_EQ(l.NextFrameLoss(decoded, target, torch::zeros_like(mask)).item<double>(), 0.0);
  // baseline-reconstruction's loss is the plain mean over every pixel.
  Learner full(PixelShapes(), VariantOf(SacFlavour::kReconstruction, true, h), h, torch::kCPU, 14);
  EXPECT_NEAR(full.NextFrameLoss(decoded, target, mask).item<double>(),
              (decoded - target).pow(2).mean().item<double>(), 1e-2);
}

TEST(MultiStepReplay, MasksAreStoredOncePerFrameAndStackedWithTheNextObservation) {
  ReplayOptions o;
  o.capacity = 8;
  o.frame_stack = 2;
  o.frame_channels = 3;
  o.height = o.width = 2;
  o.mask = true;
  auto r = ReplayBuffer::Create(o);
  ASSERT_TRUE(r);
  auto obs = [](uint8_t v) {
    suites::Observation x;
    x.pixels.assign(2 * 3 * 4, v);
    x.mask.assign(2 * 4, 0);
    x.mask[4 + v % 4] = 255;  // the newest frame's mask marks pixel v % 4
    return x;
  };
  r->BeginEpisode(obs(0));
  const float a = 0;
  r->Append(&a, 1, 1, obs(1));
  r->Append(&a, 1, 1, obs(2));
  ReplayBatch b;
  r->Gather({1}, 1, 0.99, &b);
  // next_obs is the stack (obs 1, obs 2): masks of pixel 1 then pixel 2.
  const std::vector<uint8_t> expected = {0, 255, 0, 0, 0, 0, 255, 0};
  EXPECT_EQ(b.next_mask, expected);
  EXPECT_FALSE(ReplayBuffer::Create([] {
    ReplayOptions s;
    s.state_dim = 2;
    s.mask = true;  // a mask without pixels is refused
    return s;
  }()));
}

// ---- the agents ----

TEST(SacRolloutRegistry, EachIsRegisteredWithItsFamilyAndDefaults) {
  const std::vector<std::pair<const char*, const char*>> families = {
      {"baseline-multistep", "Baseline"},   {"spr", "Non-contrastive"},
      {"spr-no-aug", "Non-contrastive"},    {"baseline-contrastive", "Contrastive"},
      {"baseline-value-aware", "Baseline"}, {"baseline-value-aware-no-reward", "Baseline"}};
  for (const auto& [name, family] : families) {
    auto info = LookupAgent(name);
    ASSERT_TRUE(info) << name;
    EXPECT_EQ((*info)->family, family) << name;
    EXPECT_TRUE((*info)->Supports(categories::ActionType::kContinuous));
    EXPECT_EQ((*info)->wants_mask, std::string(name) == "baseline-relevant-reconstruction");
  }
  // train.py --horizon 3; case 8 (SPR) sets 5; the value-aware file reads one step.
  EXPECT_EQ(HyperFor(SacFlavour::kMultistep, "").horizon, 3);
  EXPECT_EQ(HyperFor(SacFlavour::kContrastiveTransition, "").horizon, 3);
  EXPECT_EQ(HyperFor(SacFlavour::kSpr, "").horizon, 5);
  EXPECT_EQ(HyperFor(SacFlavour::kSprNoAug, "").horizon, 5);
  EXPECT_EQ(HyperFor(SacFlavour::kValueAware, "").horizon, 1);
  EXPECT_EQ(HyperFor(SacFlavour::kBaseline, "").horizon, 1);
  EXPECT_EQ(HyperFor(SacFlavour::kSpr, "").spr_target_tau, 1.0);
  EXPECT_EQ(HyperFor(SacFlavour::kContrastiveTransition, "").energy_sigma, 0.5);
  EXPECT_EQ(HyperFor(SacFlavour::kContrastiveTransition, "").energy_hinge, 1.0);
}

suites::EnvSpec Spec(bool pixels) {
  suites::EnvSpec spec;
  spec.task = "test/rollout";
  spec.observation.has_pixels = pixels;
  if (pixels) {
    spec.observation.frame_stack = 3;
    spec.observation.channels = 9;
    spec.observation.height = spec.observation.width = 16;
  } else {
    spec.observation.state_dim = 3;
  }
  spec.action.type = categories::ActionType::kContinuous;
  spec.action.dim = 1;
  spec.action.low = {-1};
  spec.action.high = {1};
  spec.action_repeat = 1;
  spec.max_env_steps = 12;
  return spec;
}

AgentContext Context(const suites::EnvSpec& spec, uint64_t seed, categories::Augmentation aug) {
  AgentContext ctx;
  ctx.env = spec;
  ctx.augmentation = aug;
  ctx.seed = seed;
  ctx.budget_steps = 100;
  ctx.config = {{"hidden", 16},           {"latent", 8},        {"conv_filters", 4},
                {"conv_layers", 2},       {"batch_size", 4},    {"init_steps", 6},
                {"transition_hidden", 8}, {"reward_hidden", 8}, {"state_hidden", 8},
                {"spr_hidden", 8}};
  return ctx;
}

// Actions of three episodes (state or pixels = a function of the step) and one evaluation act.
std::vector<double> Actions(Agent& agent, const suites::EnvSpec& spec) {
  std::vector<double> out;
  suites::Observation obs, next;
  suites::Action act;
  const auto& o = spec.observation;
  auto make = [&](int t, suites::Observation* x) {
    if (o.has_pixels) {
      x->pixels.assign(static_cast<size_t>(o.channels * o.height * o.width),
                       static_cast<uint8_t>(t * 11));
    } else {
      x->state = {0.1 * t, std::sin(t), 1.0};
    }
  };
  for (int e = 0; e < 3; ++e) {
    EXPECT_TRUE(agent.BeginEpisode(static_cast<uint64_t>(e), Mode::kExplore));
    make(0, &obs);
    for (int t = 0; t < spec.max_env_steps; ++t) {
      EXPECT_TRUE(agent.Act(obs, Mode::kExplore, &act));
      out.push_back(act.continuous[0]);
      make(t + 1, &next);
      const bool last = t + 1 == spec.max_env_steps;
      EXPECT_TRUE(agent.Observe(Transition{obs, act, 0.1 * t, 1.0, last, next}));
      obs = next;
    }
  }
  EXPECT_TRUE(agent.BeginEpisode(9, Mode::kEval));
  EXPECT_TRUE(agent.Act(obs, Mode::kEval, &act));
  out.push_back(act.continuous[0]);
  return out;
}

TEST(SacRolloutAgents, EachLearnsOnStateAndPixelsAndIsSeeded) {
  for (const auto flavour : {SacFlavour::kMultistep, SacFlavour::kSpr, SacFlavour::kSprNoAug,
                             SacFlavour::kContrastiveTransition, SacFlavour::kValueAware,
                             SacFlavour::kValueAwareNoReward}) {
    const std::string name = kSacFlavourNames.ToString(flavour);
    for (const bool pixels : {false, true}) {
      const auto spec = Spec(pixels);
      const auto aug = pixels ? categories::Augmentation::kShift : categories::Augmentation::kNone;
      auto a = MakeSacAgent(Context(spec, 5, aug), flavour);
      ASSERT_TRUE(a) << name << ": " << a.error().message;
      const auto first = Actions(**a, spec);
      auto b = MakeSacAgent(Context(spec, 5, aug), flavour);
      ASSERT_TRUE(b);
      EXPECT_EQ(Actions(**b, spec), first) << name << (pixels ? " pixels" : " state");
      auto c = MakeSacAgent(Context(spec, 6, aug), flavour);
      ASSERT_TRUE(c);
      EXPECT_NE(Actions(**c, spec), first) << name;
    }
  }
}

TEST(SacRolloutAgents, AHorizonOnAnAgentWithoutARolloutIsRefusedByName) {
  const auto spec = Spec(false);
  auto ctx = Context(spec, 1, categories::Augmentation::kNone);
  ctx.config["horizon"] = 3;
  for (const auto flavour : {SacFlavour::kSac, SacFlavour::kCurl, SacFlavour::kDbc,
                             SacFlavour::kValueAware, SacFlavour::kRewardStateActionNext}) {
    auto a = MakeSacAgent(ctx, flavour);
    ASSERT_FALSE(a) << kSacFlavourNames.ToString(flavour);
    EXPECT_NE(a.error().message.find("horizon 3"), std::string::npos) << a.error().message;
  }
  EXPECT_TRUE(MakeSacAgent(ctx, SacFlavour::kBaseline));  // the Baseline rolls out too
  ctx.config["horizon"] = 0;
  auto zero = MakeSacAgent(ctx, SacFlavour::kBaseline);
  ASSERT_FALSE(zero);
  EXPECT_NE(zero.error().message.find("horizon"), std::string::npos);
}

}  // namespace
}  // namespace eh::agents::sac
