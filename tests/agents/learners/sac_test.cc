#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <optional>

#include "agents/common/state_file.h"
#include "agents/learners/sac/sac_agent.h"
#include "agents/learners/sac/sac_learner.h"
#include "agents/registry.h"
#include "tests/support/temp_folder.h"

namespace eh::agents::sac {
namespace {

// Small networks so each test takes well under a second; sizes are not what these tests check.
Hyper SmallHyper() {
  Hyper h;
  h.latent = 8;
  h.hidden = 32;
  h.conv_filters = 8;
  h.conv_layers = 2;
  h.transition_hidden = 16;
  h.reward_hidden = 16;
  return h;
}

Shapes SmallPixels() {
  Shapes s;
  s.pixels = true;
  s.channels = 9;
  s.height = s.width = 16;
  s.action_dim = 2;
  return s;
}

Batch FixedBatch(const Shapes& s, int n) {
  torch::manual_seed(123);
  Batch b;
  b.obs = torch::randint(0, 256, {n, s.channels, s.height, s.width}, torch::kUInt8);
  b.next_obs = torch::randint(0, 256, {n, s.channels, s.height, s.width}, torch::kUInt8);
  b.action = torch::rand({n, s.action_dim}) * 2 - 1;
  b.reward = torch::rand({n, 1});
  b.discount = torch::full({n, 1}, 0.99);
  return b;
}

class SacLearnerTest : public ::testing::Test {
 protected:
  void SetUp() override { torch::set_num_threads(1); }
};

TEST_F(SacLearnerTest, LossesDecreaseOnAFixedBatch) {
  const Shapes s = SmallPixels();
  const Batch b = FixedBatch(s, 16);
  Learner l(s, {true, RewardHead::kAfterTransition}, SmallHyper(), torch::kCPU, 1);
  const Losses first = l.Update(b);
  Losses last;
  for (int i = 0; i < 150; ++i) last = l.Update(b);
  EXPECT_LT(last.critic, 0.5 * first.critic);
  EXPECT_LT(last.reward, 0.5 * first.reward);
  EXPECT_LT(last.transition, first.transition);
  EXPECT_GT(first.transition, 0);
}

TEST_F(SacLearnerTest, EveryAblationTrainsItsHeads) {
  const Shapes s = SmallPixels();
  const Batch b = FixedBatch(s, 8);
  const std::vector<Variant> variants = {{false, RewardHead::kNone},
                                         {true, RewardHead::kNone},
                                         {false, RewardHead::kStateAction},
                                         {true, RewardHead::kLinearAfterTransition},
                                         {true, RewardHead::kStateActionNext}};
  for (const auto& v : variants) {
    Learner l(s, v, SmallHyper(), torch::kCPU, 2);
    const Losses first = l.Update(b);
    Losses last;
    for (int i = 0; i < 60; ++i) last = l.Update(b);
    EXPECT_EQ(first.transition > 0, v.transition);
    EXPECT_EQ(first.reward > 0, v.reward != RewardHead::kNone);
    if (v.reward != RewardHead::kNone) {
      EXPECT_LT(last.reward, first.reward);
    }
    EXPECT_LT(last.critic, first.critic);
  }
}

// A state-mode batch whose observations take gradients, so a test can see which inputs the
// losses reach.
Batch StateBatchWithInputGradients(int n, int state_dim, int action_dim) {
  torch::manual_seed(321);
  Batch b;
  b.obs = torch::randn({n, state_dim}).set_requires_grad(true);
  b.next_obs = torch::randn({n, state_dim}).set_requires_grad(true);
  b.action = torch::rand({n, action_dim}) * 2 - 1;
  b.reward = torch::rand({n, 1});
  b.discount = torch::full({n, 1}, 0.99);
  return b;
}

TEST_F(SacLearnerTest, TheTransitionTargetIsTheDetachedEncodingOfTheNextObservation) {
  // The paper's Baseline (agents/agent_sac_base.py:166-167) detaches the encoded s': the
  // transition loss reaches the encoder through s only.
  Shapes s;
  s.pixels = false;
  s.state_dim = 5;
  s.action_dim = 2;
  for (const Variant v :
       {Variant{true, RewardHead::kNone}, Variant{true, RewardHead::kAfterTransition}}) {
    Learner l(s, v, SmallHyper(), torch::kCPU, 3);
    Batch b = StateBatchWithInputGradients(8, s.state_dim, s.action_dim);
    Losses losses;
    l.AuxiliaryLoss(b, &losses).backward();
    EXPECT_GT(losses.transition, 0);
    ASSERT_TRUE(b.obs.grad().defined());
    EXPECT_GT(b.obs.grad().abs().sum().item<double>(), 0);
    EXPECT_FALSE(b.next_obs.grad().defined() && b.next_obs.grad().abs().sum().item<double>() > 0);
  }
  // R(s, a, s') reads s' itself, so there the next observation does get a gradient.
  Learner rsas(s, {true, RewardHead::kStateActionNext}, SmallHyper(), torch::kCPU, 3);
  Batch b = StateBatchWithInputGradients(8, s.state_dim, s.action_dim);
  Losses losses;
  rsas.AuxiliaryLoss(b, &losses).backward();
  ASSERT_TRUE(b.next_obs.grad().defined());
  EXPECT_GT(b.next_obs.grad().abs().sum().item<double>(), 0);
}

TEST_F(SacLearnerTest, TheHeadsTakeTheirOwnStepAfterTheCritic) {
  // The critic's loss never reaches the heads; an update moves them (their own optimiser).
  const Shapes s = SmallPixels();
  const Batch b = FixedBatch(s, 8);
  Learner l(s, {true, RewardHead::kAfterTransition}, SmallHyper(), torch::kCPU, 5);
  Losses losses;
  l.CriticLoss(b, &losses).backward();
  for (auto* head : {&l.transition, &l.reward}) {
    for (auto& p : (*head)->parameters()) {
      EXPECT_TRUE(!p.grad().defined() || p.grad().abs().sum().item<double>() == 0.0);
    }
  }
  EXPECT_EQ(losses.transition, 0);
  std::vector<torch::Tensor> before;
  for (auto& p : l.transition->parameters()) before.push_back(p.detach().clone());
  const Losses first = l.Update(b);
  EXPECT_GT(first.transition, 0);
  EXPECT_GT(first.reward, 0);
  double moved = 0;
  auto after = l.transition->parameters();
  for (size_t i = 0; i < before.size(); ++i) {
    moved += (after[i].detach() - before[i]).abs().sum().item<double>();
  }
  EXPECT_GT(moved, 0);
  // Plain SAC has no heads and no auxiliary loss.
  Learner plain(s, {false, RewardHead::kNone}, SmallHyper(), torch::kCPU, 5);
  EXPECT_EQ(plain.AuxiliaryLoss(b, &losses).item<double>(), 0.0);
}

TEST_F(SacLearnerTest, TargetsTrackTheOnlineNetworksByEma) {
  const Shapes s = SmallPixels();
  Hyper h = SmallHyper();
  Learner l(s, {}, h, torch::kCPU, 3);
  // Targets start as copies.
  auto online = l.encoder->parameters();
  auto target = l.target_encoder->parameters();
  for (size_t i = 0; i < online.size(); ++i) ASSERT_TRUE(torch::equal(online[i], target[i]));
  {
    torch::NoGradGuard ng;
    for (auto& p : l.encoder->parameters()) p.add_(1.0);
    for (auto& p : l.q1->parameters()) p.add_(1.0);
  }
  std::vector<torch::Tensor> before;
  for (auto& p : l.target_encoder->parameters()) before.push_back(p.clone());
  for (auto& p : l.q1_target->parameters()) before.push_back(p.clone());
  l.SoftUpdateTargets();
  size_t k = 0;
  auto check = [&](torch::nn::Module& tgt, torch::nn::Module& src, double tau) {
    auto t = tgt.parameters();
    auto o = src.parameters();
    for (size_t i = 0; i < t.size(); ++i, ++k) {
      ASSERT_TRUE(torch::allclose(t[i], (1 - tau) * before[k] + tau * o[i], 1e-6, 1e-6));
    }
  };
  check(*l.target_encoder, *l.encoder, h.encoder_tau);
  check(*l.q1_target, *l.q1, h.tau);
  // Update() moves the targets only every target_update_every steps.
  const Batch b = FixedBatch(s, 4);
  auto snap = l.q2_target->parameters()[0].clone();
  l.Update(b);
  EXPECT_TRUE(torch::equal(snap, l.q2_target->parameters()[0]));
  l.Update(b);
  EXPECT_FALSE(torch::equal(snap, l.q2_target->parameters()[0]));
}

TEST_F(SacLearnerTest, EncoderReceivesNoActorGradient) {
  const Shapes s = SmallPixels();
  Learner l(s, {true, RewardHead::kAfterTransition}, SmallHyper(), torch::kCPU, 4);
  const Batch b = FixedBatch(s, 8);
  torch::Tensor log_prob;
  auto loss = l.ActorLoss(b.obs, &log_prob);
  loss.backward();
  for (auto& p : l.encoder->parameters()) {
    EXPECT_TRUE(!p.grad().defined() || p.grad().abs().sum().item<double>() == 0.0);
  }
  double actor_grad = 0;
  for (auto& p : l.actor->parameters()) actor_grad += p.grad().abs().sum().item<double>();
  EXPECT_GT(actor_grad, 0);
  // The critic loss does reach the encoder.
  Losses losses;
  l.CriticLoss(b, &losses).backward();
  double enc_grad = 0;
  for (auto& p : l.encoder->parameters()) enc_grad += p.grad().abs().sum().item<double>();
  EXPECT_GT(enc_grad, 0);
}

TEST_F(SacLearnerTest, SameSeedSameResults) {
  const Shapes s = SmallPixels();
  const Batch b = FixedBatch(s, 8);
  auto run = [&](uint64_t seed) {
    Learner l(s, {true, RewardHead::kAfterTransition}, SmallHyper(), torch::kCPU, seed);
    std::vector<double> out;
    for (int i = 0; i < 5; ++i) {
      const auto losses = l.Update(b);
      out.push_back(losses.critic);
      out.push_back(losses.actor);
    }
    auto a = l.Act(b.obs.slice(0, 0, 1), false);
    out.push_back(a[0][0].item<double>());
    return out;
  };
  EXPECT_EQ(run(7), run(7));
  EXPECT_NE(run(7), run(8));
}

suites::EnvSpec StateSpec() {
  suites::EnvSpec spec;
  spec.task = "test/state";
  spec.observation.has_pixels = false;
  spec.observation.state_dim = 4;
  spec.action.type = categories::ActionType::kContinuous;
  spec.action.dim = 2;
  spec.action.low = {-1, -2};
  spec.action.high = {1, 2};
  spec.action_repeat = 1;
  spec.max_env_steps = 20;
  return spec;
}

// Plays `episodes` fake episodes (state = step counter) and returns every action taken.
std::vector<double> Play(Agent& agent, const suites::EnvSpec& spec, int episodes) {
  std::vector<double> actions;
  suites::Observation obs, next;
  suites::Action act;
  const bool pixels = spec.observation.has_pixels;
  const size_t bytes = static_cast<size_t>(spec.observation.channels * spec.observation.height *
                                           spec.observation.width);
  auto make = [&](int t, suites::Observation* o) {
    if (pixels) {
      o->pixels.assign(bytes, static_cast<uint8_t>(t * 7));
      if (spec.observation.has_mask) {
        // A relevance mask whose marked pixels move with the step.
        const auto plane = static_cast<size_t>(spec.observation.height * spec.observation.width);
        o->mask.assign(static_cast<size_t>(spec.observation.frame_stack) * plane, 0);
        for (size_t i = static_cast<size_t>(t) % 5; i < o->mask.size(); i += 5) o->mask[i] = 255;
      }
    } else {
      o->state = {0.1 * t, 1, -1, 0.5};
    }
  };
  for (int e = 0; e < episodes; ++e) {
    EXPECT_TRUE(agent.BeginEpisode(static_cast<uint64_t>(e), Mode::kExplore));
    make(0, &obs);
    for (int t = 0; t < spec.max_env_steps; ++t) {
      EXPECT_TRUE(agent.Act(obs, Mode::kExplore, &act));
      for (size_t i = 0; i < act.continuous.size(); ++i) {
        EXPECT_GE(act.continuous[i], spec.action.low[i]);
        EXPECT_LE(act.continuous[i], spec.action.high[i]);
      }
      actions.insert(actions.end(), act.continuous.begin(), act.continuous.end());
      make(t + 1, &next);
      const bool last = t + 1 == spec.max_env_steps;
      EXPECT_TRUE(agent.Observe(Transition{obs, act, act.continuous[0], 1.0, last, next}));
      obs = next;
    }
    EXPECT_TRUE(agent.EndEpisode());
  }
  EXPECT_TRUE(agent.BeginEpisode(99, Mode::kEval));
  EXPECT_TRUE(agent.Act(obs, Mode::kEval, &act));
  actions.insert(actions.end(), act.continuous.begin(), act.continuous.end());
  return actions;
}

AgentContext SmallContext(const suites::EnvSpec& spec, uint64_t seed) {
  AgentContext ctx;
  ctx.env = spec;
  ctx.augmentation = categories::Augmentation::kNone;  // AgentContext leaves it uninitialised
  ctx.seed = seed;
  ctx.budget_steps = 200;
  ctx.config = {
      {"hidden", 32},      {"latent", 8},      {"conv_filters", 8},       {"conv_layers", 2},
      {"batch_size", 8},   {"init_steps", 10}, {"transition_hidden", 16}, {"reward_hidden", 16},
      {"state_hidden", 16}};
  return ctx;
}

// The state spec's actions and episode length with `side` px, three-frame pixel observations.
suites::EnvSpec SmallPixelSpec(int side) {
  auto spec = StateSpec();
  spec.observation.has_pixels = true;
  spec.observation.state_dim = 0;
  spec.observation.frame_stack = 3;
  spec.observation.channels = 9;
  spec.observation.height = spec.observation.width = side;
  return spec;
}

// Two `flavour` agents of `seed` play `episodes` with the same actions; with `other_seed`, an
// agent of that seed plays other ones.
void ExpectSeeded(const suites::EnvSpec& spec, SacFlavour flavour, uint64_t seed, int episodes,
                  std::optional<uint64_t> other_seed) {
  auto a1 = MakeSacAgent(SmallContext(spec, seed), flavour);
  ASSERT_TRUE(a1) << a1.error().message;
  const auto r1 = Play(**a1, spec, episodes);
  auto a2 = MakeSacAgent(SmallContext(spec, seed), flavour);
  ASSERT_TRUE(a2);
  EXPECT_EQ(Play(**a2, spec, episodes), r1);
  if (!other_seed) return;
  auto a3 = MakeSacAgent(SmallContext(spec, *other_seed), flavour);
  ASSERT_TRUE(a3);
  EXPECT_NE(Play(**a3, spec, episodes), r1);
}

TEST_F(SacLearnerTest, StateAgentIsSeededAndStaysInTheActionBox) {
  const auto spec = StateSpec();
  auto a1 = MakeSacAgent(SmallContext(spec, 11), SacFlavour::kBaseline);
  ASSERT_TRUE(a1) << a1.error().message;
  EXPECT_FALSE((*a1)->ResumableAtEpisodeBoundary());
  const auto r1 = Play(**a1, spec, 3);
  auto a2 = MakeSacAgent(SmallContext(spec, 11), SacFlavour::kBaseline);
  ASSERT_TRUE(a2);
  EXPECT_EQ(Play(**a2, spec, 3), r1);
  auto a3 = MakeSacAgent(SmallContext(spec, 12), SacFlavour::kBaseline);
  ASSERT_TRUE(a3);
  EXPECT_NE(Play(**a3, spec, 3), r1);
}

TEST_F(SacLearnerTest, PixelAgentCropsHundredToEightyFour) {
  auto spec = SmallPixelSpec(24);
  auto ctx = SmallContext(spec, 13);
  ctx.augmentation = categories::Augmentation::kCrop;
  ctx.config["conv_layers"] = 1;
  // 24 px stands in for 100: the crop size is 84, so a 24 px image must be rejected...
  EXPECT_FALSE(MakeSacAgent(ctx, SacFlavour::kSac));
  // ...and 100 px works, training on random 84 px crops.
  spec.observation.height = spec.observation.width = 100;
  ctx.env = spec;
  auto agent = MakeSacAgent(ctx, SacFlavour::kSac);
  ASSERT_TRUE(agent) << agent.error().message;
  Play(**agent, spec, 1);
}

TEST_F(SacLearnerTest, BadSettingsAreErrorValues) {
  const auto spec = StateSpec();
  auto ctx = SmallContext(spec, 1);
  ctx.config["no_such_setting"] = 1;
  auto bad = MakeSacAgent(ctx, SacFlavour::kSac);
  ASSERT_FALSE(bad);
  EXPECT_NE(bad.error().message.find("no_such_setting"), std::string::npos);
  ctx = SmallContext(spec, 1);
  ctx.device = "no-such-device";
  EXPECT_FALSE(MakeSacAgent(ctx, SacFlavour::kSac));
  auto discrete = StateSpec();
  discrete.action.type = categories::ActionType::kDiscrete;
  discrete.action.num_actions = 4;
  EXPECT_FALSE(MakeSacAgent(SmallContext(discrete, 1), SacFlavour::kSac));
}

// CURL (curl_sac.py): the variant the `curl` agent uses.
Variant CurlVariant() {
  Variant v;
  v.contrastive = true;
  v.latent_tanh = false;
  v.actor_head = true;
  v.conv_init = ConvInit::kDeltaOrthogonal;
  return v;
}

Batch CurlBatch(const Shapes& s, int n) {
  Batch b = FixedBatch(s, n);
  b.obs_pos = torch::randint(0, 256, {n, s.channels, s.height, s.width}, torch::kUInt8);
  return b;
}

TEST_F(SacLearnerTest, CurlLogitsAreTheBilinearSimilarityLessEachRowsMaximum) {
  const Shapes s = SmallPixels();
  Hyper h = SmallHyper();
  h.latent = 3;
  Learner l(s, CurlVariant(), h, torch::kCPU, 1);
  // W starts as torch.rand: uniform on [0, 1).
  EXPECT_GE(l.W.min().item<float>(), 0.0f);
  EXPECT_LT(l.W.max().item<float>(), 1.0f);
  {
    torch::NoGradGuard no_grad;
    l.W.copy_(torch::diag(torch::tensor({1.0f, 2.0f, 3.0f})));
  }
  const auto za = torch::tensor({1.0f, 0.0f, 0.0f, 0.0f, 1.0f, 0.0f}).view({2, 3});
  const auto zp = torch::tensor({1.0f, 1.0f, 0.0f, 0.0f, 0.0f, 1.0f}).view({2, 3});
  // z_a W z_pᵀ = [[1, 0], [2, 0]]; minus each row's maximum: [[0, -1], [0, -2]].
  const auto logits = l.ContrastiveLogits(za, zp);
  const auto expected = torch::tensor({0.0f, -1.0f, 0.0f, -2.0f}).view({2, 2});
  EXPECT_TRUE(torch::allclose(logits, expected)) << logits;
}

TEST_F(SacLearnerTest, CurlLossIsCrossEntropyOnTheDiagonalWithNoGradientIntoTheKeyEncoder) {
  const Shapes s = SmallPixels();
  Learner l(s, CurlVariant(), SmallHyper(), torch::kCPU, 2);
  const Batch b = CurlBatch(s, 6);
  Losses losses;
  auto loss = l.ContrastiveLoss(b, &losses);
  torch::Tensor manual;
  {
    torch::NoGradGuard no_grad;
    const auto logits =
        l.ContrastiveLogits(l.encoder->forward(b.obs), l.target_encoder->forward(b.obs_pos));
    manual = -torch::log_softmax(logits, 1).diagonal().mean();
  }
  EXPECT_NEAR(loss.item<double>(), manual.item<double>(), 1e-5);
  EXPECT_EQ(losses.contrastive, loss.item<double>());
  loss.backward();
  EXPECT_TRUE(l.W.grad().defined());
  EXPECT_GT(l.W.grad().abs().sum().item<double>(), 0);
  for (const auto& p : l.encoder->parameters()) EXPECT_TRUE(p.grad().defined());
  for (const auto& p : l.target_encoder->parameters()) EXPECT_FALSE(p.grad().defined());
}

TEST_F(SacLearnerTest, CurlStepMovesWAndTheEncoderAndTheKeyEncoderOnlyByEma) {
  const Shapes s = SmallPixels();
  Hyper h = SmallHyper();
  h.target_update_every = 1000;  // no EMA step during this test
  Learner l(s, CurlVariant(), h, torch::kCPU, 3);
  const auto w0 = l.W.clone();
  const auto key0 = l.target_encoder->fc->weight.clone();
  const auto conv0 = l.encoder->trunk->parameters()[0].clone();
  const Losses first = l.Update(CurlBatch(s, 8));
  EXPECT_GT(first.contrastive, 0);
  EXPECT_FALSE(torch::equal(l.W, w0));
  EXPECT_FALSE(torch::equal(l.encoder->trunk->parameters()[0], conv0));
  EXPECT_TRUE(torch::equal(l.target_encoder->fc->weight, key0));
  // On a fixed batch the key encoder lags, but the InfoNCE still falls.
  const Batch b = CurlBatch(s, 8);
  const double start = l.Update(b).contrastive;
  double last = start;
  for (int i = 0; i < 60; ++i) last = l.Update(b).contrastive;
  EXPECT_LT(last, start);
}

TEST_F(SacLearnerTest, CurlNetworksFollowCurlsCode) {
  const Shapes s = SmallPixels();
  Learner l(s, CurlVariant(), SmallHyper(), torch::kCPU, 4);
  // Delta-orthogonal convs: only the centre tap is non-zero, and it is orthogonal with gain √2.
  for (const auto& m : l.encoder->trunk->children()) {
    auto* conv = m->as<torch::nn::Conv2d>();
    if (!conv) continue;
    const auto w = conv->weight;
    const auto centre = w.select(3, 1).select(2, 1);
    EXPECT_NEAR(w.abs().sum().item<double>(), centre.abs().sum().item<double>(), 1e-4);
    // Orthogonal rows (out ≤ in) or columns (out > in), scaled by the gain.
    const auto gram =
        centre.size(0) <= centre.size(1) ? centre.matmul(centre.t()) : centre.t().matmul(centre);
    EXPECT_TRUE(torch::allclose(gram, 2.0 * torch::eye(gram.size(0)), 1e-4, 1e-4)) << gram;
    EXPECT_EQ(conv->bias.abs().sum().item<double>(), 0);
  }
  // No tanh on the latent (output_logits=True): LayerNorm values beyond ±1 come through.
  const Batch b = CurlBatch(s, 4);
  torch::NoGradGuard no_grad;
  EXPECT_GT(l.encoder->forward(b.obs).abs().max().item<double>(), 1.0);
  // The actor's own head over the critic's convs: another linear layer than the critic's.
  ASSERT_TRUE(l.actor_head);
  EXPECT_FALSE(torch::equal(l.actor_head->fc->weight, l.encoder->fc->weight));
}

TEST_F(SacLearnerTest, PixelLearnersHaveThePapersNetworksAndStateOnesKeepTheirs) {
  // agents/auxiliary_funcs.py of the paper's code: Actor and Critic encoders with
  // output_logits=True, actor.encoder.copy_conv_weights_from(critic.encoder), weight_init's
  // delta-orthogonal convs; for every continuous flavour, the heads untouched.
  for (auto f :
       {SacFlavour::kSac, SacFlavour::kBaseline, SacFlavour::kNoReward, SacFlavour::kNoTransition,
        SacFlavour::kLinearReward, SacFlavour::kRewardStateActionNext, SacFlavour::kCurl,
        SacFlavour::kSacAe, SacFlavour::kReconstruction, SacFlavour::kDbc}) {
    const Variant px = VariantFor(f, true, Hyper{});
    EXPECT_TRUE(px.actor_head);
    EXPECT_EQ(px.conv_init, ConvInit::kDeltaOrthogonal);
    EXPECT_FALSE(px.latent_tanh);
    Hyper tanh_on;
    tanh_on.latent_tanh = 1;
    EXPECT_TRUE(VariantFor(f, true, tanh_on).latent_tanh);
    const Variant st = VariantFor(f, false, Hyper{});
    EXPECT_EQ(st.transition, px.transition);
    EXPECT_EQ(st.reward, px.reward);
    EXPECT_EQ(st.contrastive, f == SacFlavour::kCurl);
    if (f != SacFlavour::kCurl) {
      EXPECT_FALSE(st.actor_head);
      EXPECT_TRUE(st.latent_tanh);
    }
  }
  EXPECT_TRUE(VariantFor(SacFlavour::kBaseline, true, Hyper{}).transition);
  EXPECT_EQ(VariantFor(SacFlavour::kBaseline, true, Hyper{}).reward, RewardHead::kAfterTransition);
  // A baseline built so trains its actor head, not the convs, from the actor loss.
  const Shapes s = SmallPixels();
  Learner l(s, VariantFor(SacFlavour::kBaseline, true, SmallHyper()), SmallHyper(), torch::kCPU, 6);
  torch::Tensor log_prob;
  l.ActorLoss(CurlBatch(s, 4).obs, &log_prob).backward();
  for (const auto& p : l.encoder->parameters()) {
    EXPECT_FALSE(p.grad().defined() && p.grad().abs().sum().item<double>() > 0);
  }
  EXPECT_GT(l.actor_head->fc->weight.grad().abs().sum().item<double>(), 0);
}

TEST_F(SacLearnerTest, CurlActorTrainsItsOwnHeadButNotTheConvs) {
  const Shapes s = SmallPixels();
  Learner l(s, CurlVariant(), SmallHyper(), torch::kCPU, 5);
  torch::Tensor log_prob;
  auto loss = l.ActorLoss(CurlBatch(s, 4).obs, &log_prob);
  loss.backward();
  for (const auto& p : l.encoder->parameters()) {
    EXPECT_FALSE(p.grad().defined() && p.grad().abs().sum().item<double>() > 0);
  }
  EXPECT_TRUE(l.actor_head->fc->weight.grad().defined());
  EXPECT_GT(l.actor_head->fc->weight.grad().abs().sum().item<double>(), 0);
}

TEST_F(SacLearnerTest, CurlAgentTrainsOnPixelsIsSeededAndRefusesState) {
  auto spec = StateSpec();
  EXPECT_FALSE(MakeSacAgent(SmallContext(spec, 1), SacFlavour::kCurl));  // state: refused
  ExpectSeeded(SmallPixelSpec(16), SacFlavour::kCurl, 21, 2, std::nullopt);
  EXPECT_EQ(CurlDefaultsFor("dmc/walker-walk").tau, 0.01);
  EXPECT_EQ(CurlDefaultsFor("dmc/walker-walk").encoder_tau, 0.05);
  EXPECT_EQ(CurlDefaultsFor("dmc/cheetah-run").lr, 2e-4);
}

// SAC-AE (sac_ae.py): the variant the `sac-ae` agent builds on pixels.
Variant SacAeVariant() { return VariantFor(SacFlavour::kSacAe, true, SacAeDefaultsFor("")); }

TEST_F(SacLearnerTest, SacAeDecoderGivesBackTheObservationsShape) {
  // decoder.py: fc to [filters, 35, 35] for 84 px and 4 layers, then 3 transposed convs of
  // stride 1 and one of stride 2 with output_padding 1: 35 → 37 → 39 → 41 → 84. Odd sides
  // need no padding; both come back exactly.
  for (int side : {84, 17, 16}) {
    Shapes s = SmallPixels();
    s.height = side;
    s.width = side == 84 ? 84 : side + 1;
    Hyper h = SmallHyper();
    if (side == 84) h.conv_layers = 4;
    Learner l(s, SacAeVariant(), h, torch::kCPU, 1);
    ASSERT_TRUE(l.decoder);
    if (side == 84) {
      EXPECT_EQ(l.decoder->side_h, 35);
      EXPECT_EQ(l.decoder->fc->weight.size(0), 8 * 35 * 35);
    }
    torch::NoGradGuard no_grad;
    const auto obs = torch::randint(0, 256, {2, s.channels, s.height, s.width}, torch::kUInt8);
    const auto rec = l.decoder->forward(l.encoder->forward(obs));
    EXPECT_EQ(rec.sizes(), obs.sizes()) << side;
  }
  // weight_init covers the transposed convs: delta-orthogonal, zero biases.
  Learner l(SmallPixels(), SacAeVariant(), SmallHyper(), torch::kCPU, 2);
  for (const auto& m : l.decoder->deconvs->children()) {
    auto* deconv = m->as<torch::nn::ConvTranspose2d>();
    if (!deconv) continue;
    const auto w = deconv->weight;
    EXPECT_NEAR(w.abs().sum().item<double>(),
                w.select(3, 1).select(2, 1).abs().sum().item<double>(), 1e-4);
    EXPECT_EQ(deconv->bias.abs().sum().item<double>(), 0);
  }
  // SAC-AE's encoder ends in tanh (encoder.py), unlike CURL's.
  const Batch b = FixedBatch(SmallPixels(), 4);
  torch::NoGradGuard no_grad;
  EXPECT_LE(l.encoder->forward(b.obs).abs().max().item<double>(), 1.0);
}

TEST_F(SacLearnerTest, SacAeTargetIsFiveBitFramesWithOneBinOfNoise) {
  Learner l(SmallPixels(), SacAeVariant(), SmallHyper(), torch::kCPU, 3);
  const auto obs = torch::tensor({0, 7, 8, 100, 255}, torch::kUInt8).repeat({200});
  const auto t = l.ReconstructionTarget(obs);
  // utils.preprocess_obs(bits=5): floor(x / 8) / 32 + U[0, 1) / 32 − 0.5.
  const auto base = torch::floor(obs.to(torch::kFloat) / 8) / 32 - 0.5;
  const auto noise = (t - base) * 32;
  EXPECT_GE(noise.min().item<double>(), 0.0);
  EXPECT_LT(noise.max().item<double>(), 1.0 + 1e-5);
  EXPECT_NEAR(noise.mean().item<double>(), 0.5, 0.05);
  EXPECT_NEAR(base[1].item<double>(), -0.5, 1e-7);  // 7 and 0 share a bin
  EXPECT_NEAR(base[4].item<double>(), 31.0 / 32 - 0.5, 1e-7);
}

TEST_F(SacLearnerTest, SacAeLossIsReconstructionPlusTheLatentPenalty) {
  Hyper h = SacAeDefaultsFor("");
  const Hyper small = SmallHyper();
  h.latent = small.latent;
  h.hidden = small.hidden;
  h.conv_filters = small.conv_filters;
  h.conv_layers = small.conv_layers;
  h.decoder_latent_lambda = 0.25;  // large enough to see
  const Shapes s = SmallPixels();
  const Batch b = FixedBatch(s, 6);
  // Two learners of one seed have the same weights and the same noise stream.
  Learner l(s, SacAeVariant(), h, torch::kCPU, 4);
  Learner twin(s, SacAeVariant(), h, torch::kCPU, 4);
  Losses losses;
  const auto loss = l.ReconstructionLoss(b, &losses);
  torch::NoGradGuard no_grad;
  const auto z = twin.encoder->forward(b.obs);
  const auto target = twin.ReconstructionTarget(b.obs);
  const double rec = (twin.decoder->forward(z) - target).pow(2).mean().item<double>();
  const double penalty = (0.5 * z.pow(2).sum(1)).mean().item<double>();
  EXPECT_GT(penalty, 0);
  EXPECT_NEAR(loss.item<double>(), rec + 0.25 * penalty, 1e-5);
  EXPECT_EQ(losses.reconstruction, loss.item<double>());
}

TEST_F(SacLearnerTest, SacAeStepTrainsTheEncoderAndDecoderAndTheLossFalls) {
  const Shapes s = SmallPixels();
  Hyper h = SmallHyper();
  h.target_update_every = 1000;  // no EMA step during this test
  Learner l(s, SacAeVariant(), h, torch::kCPU, 5);
  // Frames an 8-number latent can hold: one grey level per sample and channel (uniform noise
  // pixels could only be predicted by their mean).
  Batch b = FixedBatch(s, 8);
  b.obs = torch::randint(0, 256, {8, s.channels, 1, 1}, torch::kUInt8)
              .expand({8, s.channels, s.height, s.width})
              .contiguous();
  const auto dec0 = l.decoder->fc->weight.clone();
  const auto key0 = l.target_encoder->fc->weight.clone();
  const double first = l.Update(b).reconstruction;
  EXPECT_GT(first, 0);
  EXPECT_FALSE(torch::equal(l.decoder->fc->weight, dec0));
  EXPECT_TRUE(torch::equal(l.target_encoder->fc->weight, key0));
  double last = first;
  for (int i = 0; i < 150; ++i) last = l.Update(b).reconstruction;
  EXPECT_LT(last, 0.7 * first);
  // decoder_update_every spaces the steps: every third update only.
  h.decoder_update_every = 3;
  Learner sparse(s, SacAeVariant(), h, torch::kCPU, 5);
  EXPECT_EQ(sparse.Update(b).reconstruction, 0);
  EXPECT_EQ(sparse.Update(b).reconstruction, 0);
  EXPECT_GT(sparse.Update(b).reconstruction, 0);
}

TEST_F(SacLearnerTest, SacAeAgentTrainsOnPixelsIsSeededAndRefusesState) {
  auto spec = StateSpec();
  auto state = MakeSacAgent(SmallContext(spec, 1), SacFlavour::kSacAe);
  ASSERT_FALSE(state);
  EXPECT_NE(state.error().message.find("sac-ae: learns from pixels"), std::string::npos);
  ExpectSeeded(SmallPixelSpec(16), SacFlavour::kSacAe, 31, 2, 32);
  // pytorch_sac_ae train.py's settings where they differ from the paper's.
  const Hyper d = HyperFor(SacFlavour::kSacAe, "dmc/walker-walk");
  EXPECT_EQ(d.tau, 0.01);
  EXPECT_EQ(d.encoder_tau, 0.05);
  EXPECT_EQ(d.latent_tanh, 1);
  EXPECT_EQ(d.decoder_lr, 1e-3);
  EXPECT_EQ(d.decoder_latent_lambda, 1e-6);
  EXPECT_EQ(d.decoder_weight_lambda, 1e-7);
  EXPECT_EQ(d.decoder_update_every, 1);
  EXPECT_EQ(d.init_temperature, 0.1);
  EXPECT_EQ(d.alpha_lr, 1e-4);
  EXPECT_EQ(d.alpha_beta1, 0.5);
  EXPECT_EQ(d.batch_size, 128);
  EXPECT_EQ(HyperFor(SacFlavour::kSacAe, "dmc/cheetah-run").lr, 2e-4);
  EXPECT_TRUE(VariantFor(SacFlavour::kSacAe, true, d).latent_tanh);
  EXPECT_TRUE(VariantFor(SacFlavour::kSacAe, true, d).reconstruction);
  EXPECT_FALSE(VariantFor(SacFlavour::kSac, true, HyperFor(SacFlavour::kSac, "")).reconstruction);
}

TEST_F(SacLearnerTest, NextFrameDecoderHasThePapersShapeAndGivesBackTheFrames) {
  // multistep_utils.py conv_mlp_decoder(depth 2) after obs_dec_fc: 9 → 20 → 41 → 84 with output
  // paddings 1, 0, 1; other sides are solved the same way.
  for (int side : {84, 16, 17}) {
    Shapes s = SmallPixels();
    s.height = side;
    s.width = side == 84 ? 84 : side + 3;
    Learner l(s, VariantFor(SacFlavour::kReconstruction, true, SmallHyper()), SmallHyper(),
              torch::kCPU, 1);
    ASSERT_TRUE(l.next_frame_decoder);
    if (side == 84) {
      EXPECT_EQ(l.next_frame_decoder->side_h, 9);
      EXPECT_EQ(l.next_frame_decoder->fc->weight.size(0), 32 * 9 * 9);
      std::vector<int64_t> pads;
      for (const auto& m : l.next_frame_decoder->deconvs->children()) {
        if (auto* d = m->as<torch::nn::ConvTranspose2d>()) {
          pads.push_back(d->options.output_padding()->at(0));
        }
      }
      EXPECT_EQ(pads, (std::vector<int64_t>{1, 0, 1}));
    }
    torch::NoGradGuard no_grad;
    const auto z = torch::randn({3, SmallHyper().latent});
    EXPECT_EQ(l.next_frame_decoder->forward(z).sizes(),
              (std::vector<int64_t>{3, s.channels, s.height, s.width}))
        << side;
  }
}

TEST_F(SacLearnerTest, NextFrameLossIsTheRawPixelErrorOfTheDecodedPrediction) {
  const Shapes s = SmallPixels();
  Learner l(s, VariantFor(SacFlavour::kReconstruction, true, SmallHyper()), SmallHyper(),
            torch::kCPU, 2);
  const Batch b = FixedBatch(s, 6);
  Losses losses;
  const auto loss = l.AuxiliaryLoss(b, &losses);
  torch::NoGradGuard no_grad;
  const auto predicted =
      l.transition->forward(torch::cat({l.encoder->forward(b.obs), b.action}, -1));
  const double manual = (l.next_frame_decoder->forward(predicted) - b.next_obs.to(torch::kFloat))
                            .pow(2)
                            .mean()
                            .item<double>();
  EXPECT_NEAR(losses.next_frame, manual, 1e-3 * manual);
  EXPECT_GT(losses.next_frame, 1000);  // pixel units, as the reference: frames in [0, 255]
  EXPECT_NEAR(loss.item<double>(), losses.transition + losses.reward + losses.next_frame,
              1e-4 * loss.item<double>());
}

TEST_F(SacLearnerTest, NextFrameStepTrainsDecoderAndEncoderAndTheLossFalls) {
  const Shapes s = SmallPixels();
  Learner l(s, VariantFor(SacFlavour::kReconstruction, true, SmallHyper()), SmallHyper(),
            torch::kCPU, 3);
  Batch b = FixedBatch(s, 8);
  b.next_obs = torch::randint(0, 256, {8, s.channels, 1, 1}, torch::kUInt8)
                   .expand({8, s.channels, s.height, s.width})
                   .contiguous();
  const auto dec0 = l.next_frame_decoder->fc->weight.clone();
  const auto conv0 = l.encoder->trunk->parameters()[0].clone();
  const double first = l.Update(b).next_frame;
  EXPECT_FALSE(torch::equal(l.next_frame_decoder->fc->weight, dec0));
  EXPECT_FALSE(torch::equal(l.encoder->trunk->parameters()[0], conv0));
  // In pixel units the loss starts near the frames' second moment and first rises while the
  // critic's steps move the encoder under the decoder; then it falls.
  double early = first;
  for (int i = 0; i < 10; ++i) early = std::max(early, l.Update(b).next_frame);
  double last = early;
  for (int i = 0; i < 190; ++i) last = l.Update(b).next_frame;
  EXPECT_LT(last, 0.5 * early);
  // Plain baseline has no such decoder.
  Learner plain(s, VariantFor(SacFlavour::kBaseline, true, SmallHyper()), SmallHyper(), torch::kCPU,
                3);
  EXPECT_FALSE(plain.next_frame_decoder);
  EXPECT_EQ(plain.Update(b).next_frame, 0);
}

// DBC (deep_bisim4control agent/bisim_agent.py).
Variant DbcVariant() { return VariantFor(SacFlavour::kDbc, true, DbcDefaultsFor("")); }

TEST_F(SacLearnerTest, DbcTargetIsTheRewardGapPlusTheDiscountedW2OfTheNextLatents) {
  // Two transitions, a 2-number latent. Rewards 3 and 0.5: smooth L1 of the gap 2.5 is
  // 2.5 − 0.5 = 2. Dimension 0: μ 1 vs 4, σ 0.5 vs 4.5, W₂ = sqrt(3² + 4²) = 5; dimension 1:
  // equal Gaussians, W₂ = 0. With γ = 0.9 the targets are 2 + 4.5 = 6.5 and 2.
  const auto r_i = torch::tensor({{3.0f}});
  const auto r_j = torch::tensor({{0.5f}});
  const auto mu_i = torch::tensor({{1.0f, 0.0f}});
  const auto mu_j = torch::tensor({{4.0f, 0.0f}});
  const auto sigma_i = torch::tensor({{0.5f, 1.0f}});
  const auto sigma_j = torch::tensor({{4.5f, 1.0f}});
  const auto t = Learner::BisimTarget(r_i, r_j, mu_i, sigma_i, mu_j, sigma_j, 0.9);
  ASSERT_EQ(t.sizes(), (std::vector<int64_t>{1, 2}));
  EXPECT_NEAR(t[0][0].item<double>(), 6.5, 1e-5);
  EXPECT_NEAR(t[0][1].item<double>(), 2.0, 1e-5);
  // A gap under 1 is in smooth L1's quadratic part: 0.4 → ½ · 0.16 = 0.08. With a one-number
  // latent the per-dimension W₂ is the whole sqrt(‖μ_i − μ_j‖² + ‖σ_i − σ_j‖²).
  const auto small = Learner::BisimTarget(torch::tensor({{0.2f}}), torch::tensor({{0.6f}}),
                                          torch::tensor({{0.0f}}), torch::tensor({{1.0f}}),
                                          torch::tensor({{0.6f}}), torch::tensor({{1.8f}}), 0.5);
  EXPECT_NEAR(small.item<double>(), 0.08 + 0.5 * 1.0, 1e-5);
}

TEST_F(SacLearnerTest, DbcBisimLossIsZeroWhenLatentDistancesEqualTheTargets) {
  // Smooth L1 per dimension of z_i − z_j: 7 → 6.5 and 2.5 → 2, the targets of the case above.
  const auto target = torch::tensor({{6.5f, 2.0f}});
  const auto z_i = torch::tensor({{0.0f, 0.0f}});
  EXPECT_NEAR(Learner::BisimMatch(z_i, torch::tensor({{7.0f, 2.5f}}), target).item<double>(), 0,
              1e-10);
  // One dimension off by 1: mean of (1², 0²) = 0.5.
  EXPECT_NEAR(Learner::BisimMatch(z_i, torch::tensor({{8.0f, 2.5f}}), target).item<double>(), 0.5,
              1e-5);
  // On a learner, j = i everywhere makes every distance and every target 0.
  const Shapes s = SmallPixels();
  Learner l(s, DbcVariant(), SmallHyper(), torch::kCPU, 1);
  const Batch b = FixedBatch(s, 6);
  Losses losses;
  EXPECT_NEAR(l.BisimulationLoss(b, torch::arange(6), &losses).item<double>(), 0, 1e-10);
}

TEST_F(SacLearnerTest, DbcBisimLossMatchesItsPartsAndTrainsOnlyTheEncoder) {
  const Shapes s = SmallPixels();
  const Hyper h = SmallHyper();
  Learner l(s, DbcVariant(), h, torch::kCPU, 2);
  const Batch b = FixedBatch(s, 6);
  const auto perm = torch::tensor({3, 0, 5, 1, 2, 4}, torch::kLong);
  Losses losses;
  const auto loss = l.BisimulationLoss(b, perm, &losses);
  {
    torch::NoGradGuard no_grad;
    const auto z = l.encoder->forward(b.obs);
    auto [mu, sigma] = l.dbc_transition->forward(torch::cat({z, b.action}, -1));
    const auto target =
        Learner::BisimTarget(b.reward, b.reward.index_select(0, perm), mu, sigma,
                             mu.index_select(0, perm), sigma.index_select(0, perm), h.discount);
    const double manual = Learner::BisimMatch(z, z.index_select(0, perm), target).item<double>();
    EXPECT_NEAR(losses.bisimulation, manual, 1e-5 * manual);
    EXPECT_GT(manual, 0);
  }
  loss.backward();
  // The target side (the transition model's prediction, the rewards) is detached as in the
  // reference: no gradient reaches the transition model or the reward decoder.
  for (const auto& p : l.dbc_transition->parameters()) {
    EXPECT_FALSE(p.grad().defined() && p.grad().abs().sum().item<double>() > 0);
  }
  for (const auto& p : l.reward_decoder->parameters()) {
    EXPECT_FALSE(p.grad().defined() && p.grad().abs().sum().item<double>() > 0);
  }
  ASSERT_TRUE(l.encoder->fc->weight.grad().defined());
  EXPECT_GT(l.encoder->fc->weight.grad().abs().sum().item<double>(), 0);
  EXPECT_GT(l.encoder->trunk->parameters()[0].grad().abs().sum().item<double>(), 0);
}

TEST_F(SacLearnerTest, DbcTransitionLossIsTheGaussianNegativeLogLikelihoodOfTheNextLatent) {
  // ½((1 − 3)/2)² + log 2 = 0.5 + 0.6931 and ½ · 0² + log 1 = 0: mean 0.59657.
  const auto tl = Learner::GaussianTransitionLoss(
      torch::tensor({{1.0f, 0.0f}}), torch::tensor({{2.0f, 1.0f}}), torch::tensor({{3.0f, 0.0f}}));
  EXPECT_NEAR(tl.item<double>(), (0.5 + std::log(2.0)) / 2, 1e-5);
  // σ is bounded to (1e-4, 10) by a scaled sigmoid (transition_model.py).
  GaussianTransition model(4, 2, 8);
  torch::NoGradGuard no_grad;
  auto [mu, sigma] = model->forward(torch::randn({5, 6}) * 100);
  EXPECT_EQ(mu.sizes(), (std::vector<int64_t>{5, 4}));
  EXPECT_GE(sigma.min().item<double>(), 1e-4);
  EXPECT_LE(sigma.max().item<double>(), 10);
}

TEST_F(SacLearnerTest, DbcModelLossReachesTheEncoderThroughSOnly) {
  // The transition target is the detached encoding of s'; the reward decoder reads a sample of
  // the predicted Gaussian.
  Shapes s;
  s.pixels = false;
  s.state_dim = 5;
  s.action_dim = 2;
  Learner l(s, VariantFor(SacFlavour::kDbc, false, SmallHyper()), SmallHyper(), torch::kCPU, 3);
  Batch b = StateBatchWithInputGradients(8, s.state_dim, s.action_dim);
  Losses losses;
  const auto loss = l.DbcModelLoss(b, &losses);
  EXPECT_NEAR(loss.item<double>(), losses.transition + losses.reward, 1e-5);
  EXPECT_GT(losses.reward, 0);
  loss.backward();
  ASSERT_TRUE(b.obs.grad().defined());
  EXPECT_GT(b.obs.grad().abs().sum().item<double>(), 0);
  EXPECT_FALSE(b.next_obs.grad().defined() && b.next_obs.grad().abs().sum().item<double>() > 0);
  EXPECT_GT(l.dbc_transition->fc_sigma->weight.grad().abs().sum().item<double>(), 0);
  EXPECT_GT(l.reward_decoder->parameters()[0].grad().abs().sum().item<double>(), 0);
}

TEST_F(SacLearnerTest, DbcStepMovesTheEncoderBeyondTheCriticsStepAndTheModels) {
  // Plain SAC from the same seed starts with the same encoder and takes the same critic step,
  // so after one update only DBC's step separates the two encoders.
  const Shapes s = SmallPixels();
  const Hyper h = SmallHyper();
  const Batch b = FixedBatch(s, 8);
  Learner dbc(s, DbcVariant(), h, torch::kCPU, 7);
  Learner sac(s, VariantFor(SacFlavour::kSac, true, h), h, torch::kCPU, 7);
  ASSERT_TRUE(torch::equal(dbc.encoder->fc->weight, sac.encoder->fc->weight));
  const auto trans0 = dbc.dbc_transition->fc->weight.clone();
  const auto rew0 = dbc.reward_decoder->parameters()[0].clone();
  const Losses first = dbc.Update(b);
  EXPECT_GT(first.bisimulation, 0);
  EXPECT_GT(first.reward, 0);
  EXPECT_FALSE(torch::equal(dbc.dbc_transition->fc->weight, trans0));
  EXPECT_FALSE(torch::equal(dbc.reward_decoder->parameters()[0], rew0));
  const Losses plain = sac.Update(b);
  EXPECT_FALSE(torch::equal(dbc.encoder->fc->weight, sac.encoder->fc->weight));
  EXPECT_FALSE(
      torch::equal(dbc.encoder->trunk->parameters()[0], sac.encoder->trunk->parameters()[0]));
  // Other flavours have no such models.
  EXPECT_FALSE(sac.dbc_transition);
  EXPECT_EQ(plain.bisimulation, 0);
}

TEST_F(SacLearnerTest, DbcLossesFallOnAFixedBatch) {
  // State input keeps this fast; the losses are the same functions of the latent.
  Shapes s;
  s.pixels = false;
  s.state_dim = 5;
  s.action_dim = 2;
  Hyper h = SmallHyper();
  h.state_hidden = 16;
  h.target_update_every = 1000;  // no EMA step during this test
  Learner l(s, VariantFor(SacFlavour::kDbc, false, h), h, torch::kCPU, 4);
  torch::manual_seed(5);
  Batch b;
  b.obs = torch::randn({16, s.state_dim});
  b.next_obs = torch::randn({16, s.state_dim});
  b.action = torch::rand({16, s.action_dim}) * 2 - 1;
  b.reward = torch::rand({16, 1});
  b.discount = torch::full({16, 1}, 0.99);
  // The reward decoder reads a sample μ + σ·ε, so its loss is a noisy figure: compare means.
  auto mean_reward = [&] {
    torch::NoGradGuard no_grad;
    double sum = 0;
    for (int i = 0; i < 10; ++i) {
      Losses probe;
      l.DbcModelLoss(b, &probe);
      sum += probe.reward;
    }
    return sum / 10;
  };
  const double reward0 = mean_reward();
  const Losses first = l.Update(b);
  Losses last;
  for (int i = 0; i < 120; ++i) last = l.Update(b);
  EXPECT_LT(last.transition, first.transition);
  EXPECT_LT(mean_reward(), 0.7 * reward0) << reward0;
  EXPECT_LT(last.bisimulation, first.bisimulation);
}

TEST_F(SacLearnerTest, DbcStateAgentIsSeeded) {
  ExpectSeeded(StateSpec(), SacFlavour::kDbc, 41, 2, 42);
}

TEST_F(SacLearnerTest, DbcPixelAgentIsSeeded) {
  ExpectSeeded(SmallPixelSpec(16), SacFlavour::kDbc, 41, 2, 42);
}

TEST_F(SacLearnerTest, DbcDefaultsAreTrainPysArguments) {
  // deep_bisim4control train.py's argument defaults, and the widths bisim_agent.py and
  // transition_model.py fix.
  const Hyper d = HyperFor(SacFlavour::kDbc, "dmc/walker-walk");
  EXPECT_EQ(d.hidden, 256);
  EXPECT_EQ(d.batch_size, 512);
  EXPECT_EQ(d.latent, 50);
  EXPECT_EQ(d.conv_layers, 4);
  EXPECT_EQ(d.conv_filters, 32);
  EXPECT_EQ(d.lr, 1e-3);
  EXPECT_EQ(d.decoder_lr, 1e-3);
  EXPECT_EQ(d.decoder_weight_lambda, 0);
  EXPECT_EQ(d.bisim_coef, 0.5);
  EXPECT_EQ(d.init_temperature, 0.01);
  EXPECT_EQ(d.alpha_lr, 1e-3);
  EXPECT_EQ(d.alpha_beta1, 0.9);
  EXPECT_EQ(d.tau, 0.005);
  EXPECT_EQ(d.encoder_tau, 0.005);
  EXPECT_EQ(d.actor_update_every, 2);
  EXPECT_EQ(d.target_update_every, 2);
  EXPECT_EQ(d.discount, 0.99);
  EXPECT_EQ(d.log_std_min, -10);
  EXPECT_EQ(d.log_std_max, 2);
  EXPECT_EQ(d.init_steps, 1000);
  EXPECT_EQ(d.transition_hidden, 512);
  EXPECT_EQ(d.reward_hidden, 512);
  EXPECT_EQ(d.latent_tanh, 0);
  EXPECT_EQ(HyperFor(SacFlavour::kDbc, "dmc/cheetah-run").lr, 2e-4);
  const Variant v = VariantFor(SacFlavour::kDbc, true, d);
  EXPECT_TRUE(v.bisimulation);
  EXPECT_FALSE(v.latent_tanh);  // encoder.py: the LayerNorm's output, no tanh
  EXPECT_FALSE(v.transition);
  EXPECT_EQ(v.reward, RewardHead::kNone);
  EXPECT_FALSE(VariantFor(SacFlavour::kSac, true, Hyper{}).bisimulation);
}

TEST(SacRegistry, AllSacFlavoursAreRegistered) {
  for (const char* name :
       {"sac", "baseline", "baseline-no-reward", "baseline-no-transition", "baseline-linear-reward",
        "baseline-rsas", "curl", "sac-ae", "baseline-reconstruction", "dbc"}) {
    auto info = LookupAgent(name);
    ASSERT_TRUE(info) << name;
    EXPECT_TRUE((*info)->Supports(categories::ActionType::kContinuous));
    EXPECT_FALSE((*info)->Supports(categories::ActionType::kDiscrete));
    ASSERT_TRUE((*info)->preset_config);
    EXPECT_FALSE((*info)->preset_config("quick").empty());
  }
  EXPECT_EQ((*LookupAgent("curl"))->family, "Contrastive");
  EXPECT_EQ((*LookupAgent("sac-ae"))->family, "Reconstruction");
  EXPECT_EQ((*LookupAgent("baseline-reconstruction"))->family, "Reconstruction");
  EXPECT_EQ((*LookupAgent("dbc"))->family, "State metric");
  EXPECT_EQ((*LookupAgent("dbc"))->version, "1");
  EXPECT_TRUE(HasTorchAgents());
}

// Checkpoints: an agent that plays two episodes, saves, and plays three more acts exactly as a
// fresh agent that restores the saved file and plays the same three (its weights, optimiser
// moments, replay, generators and counters all came back), and both go on alike (two more
// episodes: the same actions). Checkpoint bytes are not compared: libtorch's archive names
// tensor storages by allocation order, which differs between a fresh and a restored learner.
void ExpectExactResume(const suites::EnvSpec& spec, SacFlavour flavour,
                       const nlohmann::json& extra = nlohmann::json::object()) {
  const std::string name = kSacFlavourNames.ToString(flavour);
  const eh::testing::TempFolder dir("eh_sac_ckpt_" + name + "_");
  auto ctx = SmallContext(spec, 31);
  ctx.config.update(extra);
  ctx.run_key = "hash:31";
  auto a = MakeSacAgent(ctx, flavour);
  ASSERT_TRUE(a) << a.error().message;
  auto* ca = dynamic_cast<Checkpointing*>(a->get());
  ASSERT_NE(ca, nullptr);
  EXPECT_TRUE(ca->WantsCheckpoints());
  Play(**a, spec, 2);
  const std::string path = (dir.path() / "step").string();
  auto saved = ca->Checkpoint(path);
  ASSERT_TRUE(saved) << saved.error().message;
  EXPECT_TRUE(*saved);
  const auto continued = Play(**a, spec, 3);

  auto b = MakeSacAgent(ctx, flavour);
  ASSERT_TRUE(b);
  auto* cb = dynamic_cast<Checkpointing*>(b->get());
  auto restored = cb->Restore(path);
  ASSERT_TRUE(restored) << name << ": " << restored.error().message;
  EXPECT_EQ(Play(**b, spec, 3), continued) << name;
  EXPECT_EQ(Play(**b, spec, 2), Play(**a, spec, 2)) << name;

  // Another run's file is refused before anything is loaded.
  auto other_ctx = ctx;
  other_ctx.run_key = "hash:32";
  auto c = MakeSacAgent(other_ctx, flavour);
  ASSERT_TRUE(c);
  auto refused = dynamic_cast<Checkpointing*>(c->get())->Restore(path);
  ASSERT_FALSE(refused);
  EXPECT_NE(refused.error().message.find("written for run 'hash:31'"), std::string::npos)
      << refused.error().message;
}

TEST_F(SacLearnerTest, EveryFlavourResumesExactlyFromACheckpoint) {
  // Each flavour once, on state where it takes state; pixels for the pixel networks (the conv
  // encoder, the actor's own head) through `sac`, and for the flavours whose parts need images.
  for (const auto& [flavour, name] : kSacFlavourNames.entries()) {
    const bool masked = InfoOf(flavour).wants_mask;
    const bool pixels_only = *InfoOf(flavour).pixels_only_because != '\0';
    auto pixel_spec = SmallPixelSpec(16);
    pixel_spec.observation.has_mask = masked;
    if (pixels_only || flavour == SacFlavour::kSac) ExpectExactResume(pixel_spec, flavour);
    if (!pixels_only) ExpectExactResume(StateSpec(), flavour);
  }
}

TEST(SacSettings, DefaultsAreThePapersCodesArguments) {
  // RAD's and the paper's code's train.py: --critic_tau 0.01, --encoder_tau 0.05,
  // --init_steps 1000 (the appendix's 0.005 is not what produced the published curves), for sac
  // and every Baseline flavour alike.
  for (auto flavour : {SacFlavour::kSac, SacFlavour::kBaseline, SacFlavour::kMultistep,
                       SacFlavour::kSpr, SacFlavour::kReconstruction}) {
    const Hyper h = HyperFor(flavour, "dmc/cartpole-swingup");
    EXPECT_EQ(h.tau, 0.01) << kSacFlavourNames.ToString(flavour);
    EXPECT_EQ(h.encoder_tau, 0.05) << kSacFlavourNames.ToString(flavour);
    EXPECT_EQ(h.init_steps, 1000);
    EXPECT_EQ(h.precision, Precision::kFp32);
  }
}

// DrQ's K/M averaging on a hand-built batch. A near-deterministic policy (σ ≈ 1e-9, α ≈ 1e-6)
// makes each view's target a function of the weights alone, so the hand computation can repeat
// it.
TEST_F(SacLearnerTest, DrqTargetAveragesTwoViewsOfTheNextFrameAndTheLossSumsTwoViews) {
  const Shapes s = SmallPixels();
  Hyper h = SmallHyper();
  h.log_std_min = -20;
  h.log_std_max = -19.9;
  h.init_temperature = 1e-6;
  Batch b = FixedBatch(s, 8);
  torch::manual_seed(77);
  b.obs_aug = torch::randint(0, 256, b.obs.sizes(), torch::kUInt8);
  b.next_obs_aug = torch::randint(0, 256, b.next_obs.sizes(), torch::kUInt8);
  Learner drq(s, VariantFor(SacFlavour::kDrq, true, h), h, torch::kCPU, 5);
  ASSERT_TRUE(VariantFor(SacFlavour::kDrq, true, h).drq);
  Losses losses;
  const double loss = drq.CriticLoss(b, &losses).item<double>();
  const auto target = (drq.SoftTarget(b.next_obs, b) + drq.SoftTarget(b.next_obs_aug, b)) / 2;
  const double by_hand =
      (drq.QLoss(b.obs, b.action, target) + drq.QLoss(b.obs_aug, b.action, target)).item<double>();
  EXPECT_NEAR(loss, by_hand, 1e-4 * std::abs(by_hand));
  EXPECT_DOUBLE_EQ(losses.critic, loss);
  // Each view's target is the one-view soft target: K = 1 and M = 1 give plain SAC's loss.
  const double one_view = drq.QLoss(b.obs, b.action, drq.SoftTarget(b.next_obs, b)).item<double>();
  EXPECT_GT(std::abs(loss - one_view), 1e-3 * std::abs(one_view));
  // Identical views: the same target twice and the same error twice.
  Batch same = b;
  same.obs_aug = b.obs;
  same.next_obs_aug = b.next_obs;
  EXPECT_NEAR(drq.CriticLoss(same, &losses).item<double>(), 2 * one_view, 1e-4 * one_view);
  // The critic trains through both views of s: the encoder's gradient differs from one view's.
  drq.CriticLoss(b, &losses).backward();
  const auto both = drq.encoder->parameters()[0].grad().clone();
  for (auto& p : drq.encoder->parameters()) p.mutable_grad() = torch::Tensor();
  drq.QLoss(b.obs, b.action, target).backward();
  EXPECT_FALSE(torch::allclose(both, drq.encoder->parameters()[0].grad()));
}

TEST_F(SacLearnerTest, DrqConvsStartWholeKernelOrthogonal) {
  // utils.py weight_init: each conv's [out, in·k·k] kernel is orthogonal with ReLU's gain, every
  // tap set (RAD's and CURL's delta-orthogonal init leaves all but the centre tap zero).
  const Shapes s = SmallPixels();
  const Hyper h = SmallHyper();
  const Variant v = VariantFor(SacFlavour::kDrq, true, h);
  ASSERT_EQ(v.conv_init, ConvInit::kOrthogonal);
  Learner l(s, v, h, torch::kCPU, 2);
  const auto w = l.encoder->parameters()[0].flatten(1);  // first conv: [8, 9·3·3]
  const auto gram = torch::matmul(w, w.t());
  EXPECT_TRUE(torch::allclose(gram, 2.0 * torch::eye(w.size(0)), 1e-4, 1e-4));
  EXPECT_GT(w.ne(0).sum().item<int64_t>(), w.size(0) * 9);  // not only centre taps
  Learner sac(s, VariantFor(SacFlavour::kSac, true, h), h, torch::kCPU, 2);
  const auto centre_only = sac.encoder->parameters()[0].flatten(1);
  EXPECT_EQ(centre_only.ne(0).sum().item<int64_t>(), centre_only.size(0) * 9);
}

TEST(SacSettings, DrqDefaultsAreDrqsConfig) {
  const Hyper d = HyperFor(SacFlavour::kDrq, "dmc/cheetah-run");
  EXPECT_EQ(d.batch_size, 512);
  EXPECT_EQ(d.lr, 1e-3);  // one lr for every task, cheetah-run included
  EXPECT_EQ(d.tau, 0.01);
  EXPECT_EQ(d.encoder_tau, 0.01);
  EXPECT_EQ(d.latent_tanh, 1);
  EXPECT_EQ(d.alpha_lr, 1e-3);
  EXPECT_EQ(d.alpha_beta1, 0.9);
  EXPECT_EQ(d.init_steps, 1000);
  EXPECT_EQ(d.init_temperature, 0.1);
  EXPECT_EQ(d.actor_update_every, 2);
  EXPECT_EQ(d.target_update_every, 2);
  EXPECT_EQ(d.hidden, 1024);
  EXPECT_EQ(d.latent, 50);
  const auto& info = InfoOf(SacFlavour::kDrq);
  EXPECT_STREQ(info.family, "Baseline-v0");
  EXPECT_NE(std::string(info.pixels_only_because), "");
}

TEST_F(SacLearnerTest, DrqAgentTrainsOnPixelsIsSeededAndRefusesState) {
  auto spec = SmallPixelSpec(16);
  ExpectSeeded(spec, SacFlavour::kDrq, 3, 2, 4);
  auto state = MakeSacAgent(SmallContext(StateSpec(), 1), SacFlavour::kDrq);
  ASSERT_FALSE(state);
  EXPECT_NE(state.error().message.find("augmented images"), std::string::npos)
      << state.error().message;
}

TEST_F(SacLearnerTest, Bf16ResumesExactlyFromACheckpoint) {
  if (auto why = PrecisionUnsupportedBecause(Precision::kBf16); !why.empty()) GTEST_SKIP() << why;
  // The conv encoder (sac) and the transposed-conv decoder (sac-ae) under bf16.
  ExpectExactResume(SmallPixelSpec(16), SacFlavour::kSac, {{"precision", "bf16"}});
  ExpectExactResume(SmallPixelSpec(16), SacFlavour::kSacAe, {{"precision", "bf16"}});
}

}  // namespace
}  // namespace eh::agents::sac
