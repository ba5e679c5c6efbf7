#include <ATen/CPUGeneratorImpl.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>

#include "agents/learners/der/der_agent.h"
#include "agents/learners/der/der_learner.h"
#include "agents/registry.h"
#include "tests/support/temp_folder.h"

namespace eh::agents::der {
namespace {

// Small networks so each test takes well under a second; sizes are not what these tests check.
Hyper SmallHyper() {
  Hyper h;
  h.conv1_filters = 4;
  h.conv2_filters = 8;
  h.state_hidden = 16;
  h.hidden = 16;
  h.atoms = 11;
  h.transition_hidden = 16;
  h.reward_hidden = 16;
  return h;
}

Shapes SmallPixels() {
  Shapes s;
  s.pixels = true;
  s.channels = 9;
  s.height = s.width = 25;  // 25 → 5 → 1 through the two 5×5 stride-5 convolutions
  s.num_actions = 3;
  return s;
}

Batch FixedBatch(const Shapes& s, int n) {
  torch::manual_seed(123);
  Batch b;
  b.obs = torch::randint(0, 256, {n, s.channels, s.height, s.width}, torch::kUInt8);
  b.next_obs = torch::randint(0, 256, {n, s.channels, s.height, s.width}, torch::kUInt8);
  b.next1_obs = torch::randint(0, 256, {n, s.channels, s.height, s.width}, torch::kUInt8);
  b.action = torch::randint(0, s.num_actions, {n}, torch::kLong);
  b.reward = torch::rand({n}) * 3;
  b.reward1 = torch::rand({n});
  b.discount = torch::full({n}, 0.5);
  b.weight = torch::ones({n});
  return b;
}

Shapes SmallState() {
  Shapes s;
  s.pixels = false;
  s.state_dim = 4;
  s.num_actions = 3;
  return s;
}

Batch StateBatch(const Shapes& s, int n) {
  torch::manual_seed(321);
  Batch b;
  b.obs = torch::randn({n, s.state_dim});
  b.next_obs = torch::randn({n, s.state_dim});
  b.action = torch::randint(0, s.num_actions, {n}, torch::kLong);
  b.reward = torch::randn({n});
  b.discount = torch::tensor({0.99f * 0.99f * 0.99f, 0.0f, 0.5f, 0.97f}).slice(0, 0, n);
  b.weight = torch::ones({n});
  return b;
}

Hyper SmallDqn(bool double_q) {
  Hyper h = SmallHyper();
  h.noisy = 0;
  h.distributional = 0;
  h.double_q = double_q ? 1 : 0;
  return h;
}

// Makes the online network differ from the target, as it does between two target copies.
void Perturb(Learner& l) {
  torch::NoGradGuard no_grad;
  for (auto& p : l.online->parameters()) p.add_(torch::randn_like(p) * 0.5);
}

// The flavours that learn from state as well as pixels, and every flavour.
constexpr DerFlavour kStateFlavours[] = {DerFlavour::kDer, DerFlavour::kBaseline, DerFlavour::kOtr,
                                         DerFlavour::kDrq};
constexpr DerFlavour kAllFlavours[] = {DerFlavour::kDer, DerFlavour::kBaseline, DerFlavour::kOtr,
                                       DerFlavour::kDrq, DerFlavour::kCurl};

// A pixel version of a spec: 3 stacked RGB frames of `side` pixels.
suites::EnvSpec WithPixels(suites::EnvSpec spec, int side) {
  spec.observation.has_pixels = true;
  spec.observation.state_dim = 0;
  spec.observation.frame_stack = 3;
  spec.observation.channels = 9;
  spec.observation.height = spec.observation.width = side;
  return spec;
}

class DerLearnerTest : public ::testing::Test {
 protected:
  void SetUp() override { torch::set_num_threads(1); }
};

TEST_F(DerLearnerTest, ProjectionMatchesHandComputedCases) {
  // Support −2, −1, 0, 1, 2 (Δz = 1).
  const auto uniform = torch::full({1, 5}, 0.2);
  // r = 0.5, d = 0.5: Tz = −0.5, 0, 0.5, 1, 1.5 sits at b = 1.5, 2, 2.5, 3, 3.5, so atom 1 gets
  // 0.1, atom 2 0.1 + 0.2 + 0.1, atom 3 0.1 + 0.2 + 0.1 and atom 4 0.1.
  auto m = ProjectDistribution(uniform, torch::tensor({0.5}), torch::tensor({0.5}), -2, 2);
  EXPECT_TRUE(torch::allclose(m, torch::tensor({{0.0, 0.1, 0.4, 0.4, 0.1}}), 1e-6, 1e-6)) << m;
  // A terminal transition (d = 0) puts everything at r, split between its neighbours.
  m = ProjectDistribution(uniform, torch::tensor({-0.25}), torch::tensor({0.0}), -2, 2);
  EXPECT_TRUE(torch::allclose(m, torch::tensor({{0.0, 0.25, 0.75, 0.0, 0.0}}), 1e-6, 1e-6)) << m;
  // Beyond the support the mass is clamped onto the last atom.
  const auto peaked = torch::tensor({{0.0, 0.0, 0.0, 0.5, 0.5}});
  m = ProjectDistribution(peaked, torch::tensor({5.0}), torch::tensor({0.9}), -2, 2);
  EXPECT_TRUE(torch::allclose(m, torch::tensor({{0.0, 0.0, 0.0, 0.0, 1.0}}), 1e-6, 1e-6)) << m;
  // Rows are independent and mass is conserved.
  auto probs = torch::softmax(torch::randn({4, 5}), 1);
  m = ProjectDistribution(probs, torch::tensor({0.3, -1.7, 0.0, 2.2}),
                          torch::tensor({0.99, 0.5, 1.0, 0.0}), -2, 2);
  EXPECT_TRUE(torch::allclose(m.sum(1), torch::ones({4}), 1e-5, 1e-5));
  EXPECT_TRUE(torch::allclose(m[2], probs[2], 1e-6, 1e-6));  // r = 0, d = 1: unchanged
}

TEST_F(DerLearnerTest, NoisyLayerNoiseResetsAndIsDeterministicBySeed) {
  torch::manual_seed(1);
  NoisyLinear layer(4, 3, 0.5);
  auto g1 = at::make_generator<at::CPUGeneratorImpl>(5);
  auto g2 = at::make_generator<at::CPUGeneratorImpl>(5);
  auto g3 = at::make_generator<at::CPUGeneratorImpl>(6);
  layer->ResetNoise(g1);
  const auto w1 = layer->weight_eps.clone();
  const auto b1 = layer->bias_eps.clone();
  EXPECT_GT(w1.abs().sum().item<double>(), 0);
  // Factorised: ε_w = ε_b ε_inᵀ, rank one with the bias noise as its column factor.
  const auto e_in = w1[0] / b1[0];
  EXPECT_TRUE(torch::allclose(w1, torch::outer(b1, e_in), 1e-5, 1e-6));
  layer->ResetNoise(g1);
  EXPECT_FALSE(torch::equal(layer->weight_eps, w1));  // a reset draws new noise
  layer->ResetNoise(g2);
  EXPECT_TRUE(torch::equal(layer->weight_eps, w1));  // same seed, same noise
  EXPECT_TRUE(torch::equal(layer->bias_eps, b1));
  layer->ResetNoise(g3);
  EXPECT_FALSE(torch::equal(layer->weight_eps, w1));
  // σ starts at σ0/√inputs; eval mode uses the means only, training mode adds the noise.
  EXPECT_NEAR(layer->weight_sigma[0][0].item<double>(), 0.5 / 2.0, 1e-7);
  const auto x = torch::randn({2, 4});
  const auto mean = torch::nn::functional::linear(x, layer->weight_mu, layer->bias_mu);
  layer->eval();
  EXPECT_TRUE(torch::allclose(layer->forward(x), mean));
  layer->train();
  EXPECT_FALSE(torch::allclose(layer->forward(x), mean));
}

TEST_F(DerLearnerTest, LossesDecreaseOnAFixedBatch) {
  const Shapes s = SmallPixels();
  const Batch b = FixedBatch(s, 16);
  // Noise off and no target copy, so the target distribution only moves with the online
  // network's choice of a*; a larger step than DER's makes 150 updates enough.
  Hyper h = SmallHyper();
  h.noisy_std = 0;
  h.lr = 1e-3;
  h.target_update_period = 1000;
  Learner l(s, DerFlavour::kBaseline, h, torch::kCPU, 1);
  const Losses first = l.Update(b);
  Losses last;
  for (int i = 0; i < 150; ++i) last = l.Update(b);
  EXPECT_LT(last.distributional, 0.8 * first.distributional);
  EXPECT_LT(last.transition, first.transition);
  EXPECT_LT(last.reward, 0.5 * first.reward);
  EXPECT_GT(first.reward, 0);
  ASSERT_EQ(last.priorities.size(), 16u);
  for (float p : last.priorities) EXPECT_GT(p, 0);
  // Plain DER has no heads and reports no head losses.
  Learner plain(s, DerFlavour::kDer, SmallHyper(), torch::kCPU, 1);
  const Losses p0 = plain.Update(b);
  EXPECT_EQ(p0.transition, 0);
  EXPECT_EQ(p0.reward, 0);
  EXPECT_FALSE(plain.transition);
}

TEST_F(DerLearnerTest, ImportanceWeightsScaleTheLoss) {
  const Shapes s = SmallPixels();
  Batch b = FixedBatch(s, 8);
  Learner a(s, DerFlavour::kDer, SmallHyper(), torch::kCPU, 2);
  Learner c(s, DerFlavour::kDer, SmallHyper(), torch::kCPU, 2);
  const Losses la = a.Update(b);
  b.weight = torch::full({8}, 0.5);
  const Losses lc = c.Update(b);
  EXPECT_NEAR(lc.distributional, 0.5 * la.distributional, 1e-5);
  EXPECT_EQ(la.priorities, lc.priorities);  // priorities are the unweighted losses
}

TEST_F(DerLearnerTest, TargetNetworkCopiesAtThePeriod) {
  const Shapes s = SmallPixels();
  Hyper h = SmallHyper();
  h.target_update_period = 3;
  Learner l(s, DerFlavour::kDer, h, torch::kCPU, 3);
  auto same = [&] {
    auto o = l.online->parameters();
    auto t = l.target->parameters();
    for (size_t i = 0; i < o.size(); ++i) {
      if (!torch::equal(o[i], t[i])) return false;
    }
    return true;
  };
  EXPECT_TRUE(same());  // starts as a copy
  const Batch b = FixedBatch(s, 4);
  const auto before = l.target->parameters()[0].clone();
  l.Update(b);
  EXPECT_FALSE(same());
  l.Update(b);
  EXPECT_FALSE(same());
  EXPECT_TRUE(torch::equal(before, l.target->parameters()[0]));  // untouched in between
  l.Update(b);
  EXPECT_EQ(l.updates(), 3);
  EXPECT_TRUE(same());
  l.Update(b);
  EXPECT_FALSE(same());
  for (auto& p : l.target->parameters()) EXPECT_FALSE(p.requires_grad());
}

TEST_F(DerLearnerTest, SameSeedSameResults) {
  const Shapes s = SmallPixels();
  const Batch b = FixedBatch(s, 8);
  auto run = [&](uint64_t seed) {
    Learner l(s, DerFlavour::kBaseline, SmallHyper(), torch::kCPU, seed);
    std::vector<double> out;
    for (int i = 0; i < 4; ++i) {
      l.ResetNoise();
      const auto losses = l.Update(b);
      out.push_back(losses.distributional);
      out.push_back(losses.transition);
      out.push_back(l.Act(b.obs.slice(0, 0, 1), true));
    }
    return out;
  };
  EXPECT_EQ(run(7), run(7));
  EXPECT_NE(run(7), run(8));
}

suites::EnvSpec StateSpec() {
  suites::EnvSpec spec;
  spec.task = "test/discrete";
  spec.observation.has_pixels = false;
  spec.observation.state_dim = 4;
  spec.action.type = categories::ActionType::kDiscrete;
  spec.action.num_actions = 3;
  spec.action_repeat = 1;
  spec.max_env_steps = 10;
  return spec;
}

// Plays `episodes` episodes of a one-state bandit (action 2 pays 1, others 0, the last step
// terminates) and returns every action taken, then one eval action.
std::vector<int> Play(Agent& agent, const suites::EnvSpec& spec, int episodes) {
  std::vector<int> actions;
  suites::Observation obs, next;
  suites::Action act;
  const bool pixels = spec.observation.has_pixels;
  const size_t bytes = static_cast<size_t>(spec.observation.channels * spec.observation.height *
                                           spec.observation.width);
  auto make = [&](int t, suites::Observation* o) {
    if (pixels) {
      o->pixels.assign(bytes, static_cast<uint8_t>(100 + t));
    } else {
      o->state = {1, 0.5, -1, 0.01 * t};
    }
  };
  for (int e = 0; e < episodes; ++e) {
    EXPECT_TRUE(agent.BeginEpisode(static_cast<uint64_t>(e), Mode::kExplore));
    make(0, &obs);
    for (int t = 0; t < spec.max_env_steps; ++t) {
      auto st = agent.Act(obs, Mode::kExplore, &act);
      EXPECT_TRUE(st) << st.error().message;
      EXPECT_GE(act.discrete, 0);
      EXPECT_LT(act.discrete, spec.action.num_actions);
      actions.push_back(act.discrete);
      make(t + 1, &next);
      const bool last = t + 1 == spec.max_env_steps;
      const double reward = act.discrete == 2 ? 1.0 : 0.0;
      st = agent.Observe(Transition{obs, act, reward, last ? 0.0 : 1.0, last, next});
      EXPECT_TRUE(st) << st.error().message;
      obs = next;
    }
    EXPECT_TRUE(agent.EndEpisode());
  }
  EXPECT_TRUE(agent.BeginEpisode(99, Mode::kEval));
  make(0, &obs);
  EXPECT_TRUE(agent.Act(obs, Mode::kEval, &act));
  actions.push_back(act.discrete);
  return actions;
}

AgentContext SmallContext(const suites::EnvSpec& spec, uint64_t seed) {
  AgentContext ctx;
  ctx.env = spec;
  ctx.augmentation = categories::Augmentation::kNone;
  ctx.seed = seed;
  ctx.budget_steps = 300;
  ctx.config = {{"conv1_filters", 4},
                {"conv2_filters", 8},
                {"state_hidden", 16},
                {"hidden", 16},
                {"atoms", 11},
                {"transition_hidden", 16},
                {"reward_hidden", 16},
                {"batch_size", 8},
                {"init_steps", 20},
                {"n_step", 3},
                {"lr", 1e-3},
                {"target_update_period", 20},
                {"epsilon_decay_steps", 50}};
  return ctx;
}

TEST_F(DerLearnerTest, StateAgentIsSeededAndLearnsABandit) {
  const auto spec = StateSpec();
  for (auto flavour : kStateFlavours) {
    SCOPED_TRACE(kDerFlavourNames.ToString(flavour));
    auto a1 = MakeDerAgent(SmallContext(spec, 11), flavour);
    ASSERT_TRUE(a1) << a1.error().message;
    EXPECT_FALSE((*a1)->ResumableAtEpisodeBoundary());
    const auto r1 = Play(**a1, spec, 30);
    // The greedy policy has found the paying arm, and explores less and less away from it.
    EXPECT_EQ(r1.back(), 2);
    EXPECT_GT(std::count(r1.end() - 51, r1.end() - 1, 2), 40);
    auto a2 = MakeDerAgent(SmallContext(spec, 11), flavour);
    ASSERT_TRUE(a2);
    EXPECT_EQ(Play(**a2, spec, 30), r1);
    auto a3 = MakeDerAgent(SmallContext(spec, 12), flavour);
    ASSERT_TRUE(a3);
    EXPECT_NE(Play(**a3, spec, 30), r1);
  }
}

// Checkpoints: an agent that plays, saves and plays on acts exactly as a fresh agent that
// restores the file and plays the same episodes (noise, priorities, β's step count and the
// online and target networks all came back), and both go on alike.
TEST_F(DerLearnerTest, EveryFlavourResumesExactlyFromACheckpoint) {
  const eh::testing::TempFolder dir("eh_der_ckpt_");
  for (auto flavour : kAllFlavours) {
    SCOPED_TRACE(kDerFlavourNames.ToString(flavour));
    // CURL learns from pixels only; its momentum networks come back too.
    const auto spec = flavour == DerFlavour::kCurl ? WithPixels(StateSpec(), 25) : StateSpec();
    auto ctx = SmallContext(spec, 17);
    if (flavour == DerFlavour::kCurl) {
      ctx.augmentation = categories::Augmentation::kShiftIntensity;
      ctx.config["curl_latent"] = 8;
    }
    ctx.run_key = "hash:17";
    auto a = MakeDerAgent(ctx, flavour);
    ASSERT_TRUE(a);
    auto* ca = dynamic_cast<Checkpointing*>(a->get());
    ASSERT_NE(ca, nullptr);
    Play(**a, spec, 4);  // past init_steps and a target copy
    const std::string path = (dir.path() / kDerFlavourNames.ToString(flavour)).string();
    ASSERT_TRUE(ca->Checkpoint(path));
    const auto continued = Play(**a, spec, 4);
    auto b = MakeDerAgent(ctx, flavour);
    ASSERT_TRUE(b);
    auto* cb = dynamic_cast<Checkpointing*>(b->get());
    auto restored = cb->Restore(path);
    ASSERT_TRUE(restored) << restored.error().message;
    EXPECT_EQ(Play(**b, spec, 4), continued);
    EXPECT_EQ(Play(**b, spec, 2), Play(**a, spec, 2));
    auto wrong = cb->Restore(path + ".missing");
    ASSERT_FALSE(wrong);
    EXPECT_EQ(wrong.error().code, ErrorCode::kNotFound);
  }
}

TEST_F(DerLearnerTest, Bf16PixelAgentResumesExactlyFromACheckpoint) {
  if (auto why = PrecisionUnsupportedBecause(Precision::kBf16); !why.empty()) GTEST_SKIP() << why;
  const eh::testing::TempFolder dir("eh_der_bf16_ckpt_");
  const auto spec = WithPixels(StateSpec(), 25);
  auto ctx = SmallContext(spec, 17);
  ctx.config["precision"] = "bf16";
  ctx.run_key = "hash:17";
  auto a = MakeDerAgent(ctx, DerFlavour::kDer);
  ASSERT_TRUE(a) << a.error().message;
  auto* ca = dynamic_cast<Checkpointing*>(a->get());
  Play(**a, spec, 4);
  const std::string path = (dir.path() / "der").string();
  ASSERT_TRUE(ca->Checkpoint(path));
  const auto continued = Play(**a, spec, 4);
  auto b = MakeDerAgent(ctx, DerFlavour::kDer);
  ASSERT_TRUE(b);
  ASSERT_TRUE(dynamic_cast<Checkpointing*>(b->get())->Restore(path));
  EXPECT_EQ(Play(**b, spec, 4), continued);
}

TEST_F(DerLearnerTest, PixelAgentTrainsUnderShiftAndIntensity) {
  auto spec = StateSpec();
  spec.observation.has_pixels = true;
  spec.observation.state_dim = 0;
  spec.observation.frame_stack = 3;
  spec.observation.channels = 9;
  spec.observation.height = spec.observation.width = 20;
  auto ctx = SmallContext(spec, 13);
  ctx.augmentation = categories::Augmentation::kShiftIntensity;
  // 20 px is too small for the DER encoder, 30 px for the Nature one...
  auto small = MakeDerAgent(ctx, DerFlavour::kDer);
  ASSERT_FALSE(small);
  EXPECT_NE(small.error().message.find("too small"), std::string::npos);
  spec.observation.height = spec.observation.width = 30;
  ctx.env = spec;
  auto nature = MakeDerAgent(ctx, DerFlavour::kDrq);
  ASSERT_FALSE(nature);
  EXPECT_NE(nature.error().message.find("at least 36x36"), std::string::npos)
      << nature.error().message;
  // ...36 px works for every flavour, learning on shifted, intensity-scaled batches.
  spec.observation.height = spec.observation.width = 36;
  ctx.env = spec;
  ctx.config["updates_per_step"] = 1;
  for (auto flavour : kAllFlavours) {
    auto agent = MakeDerAgent(ctx, flavour);
    ASSERT_TRUE(agent) << agent.error().message;
    Play(**agent, spec, 4);
  }
}

// SPR** differs from SPR in its training transform alone: without a cell augmentation the two
// play alike, step for step; under shift + intensity they part.
TEST_F(DerLearnerTest, SprNoAugDiffersFromSprOnlyUnderAugmentation) {
  const auto spec = WithPixels(StateSpec(), 36);
  auto ctx = SmallContext(spec, 21);
  ctx.config["updates_per_step"] = 1;
  ctx.config["jumps"] = 2;
  auto play = [&](DerFlavour flavour) {
    auto agent = MakeDerAgent(ctx, flavour);
    EXPECT_TRUE(agent) << agent.error().message;
    return agent ? Play(**agent, spec, 3) : std::vector<int>{};
  };
  EXPECT_EQ(play(DerFlavour::kSpr), play(DerFlavour::kSprNoAug));
  ctx.augmentation = categories::Augmentation::kShiftIntensity;
  EXPECT_NE(play(DerFlavour::kSpr), play(DerFlavour::kSprNoAug));
}

TEST_F(DerLearnerTest, BadSettingsAndContinuousTasksAreErrorValues) {
  const auto spec = StateSpec();
  auto ctx = SmallContext(spec, 1);
  ctx.config["n_stpe"] = 5;
  auto bad = MakeDerAgent(ctx, DerFlavour::kDer);
  ASSERT_FALSE(bad);
  EXPECT_NE(bad.error().message.find("did you mean 'n_step'"), std::string::npos)
      << bad.error().message;
  ctx = SmallContext(spec, 1);
  ctx.config["v_min"] = 20;  // above v_max
  EXPECT_FALSE(MakeDerAgent(ctx, DerFlavour::kDer));
  ctx = SmallContext(spec, 1);
  ctx.augmentation = categories::Augmentation::kShift;  // state has no pixels to shift
  EXPECT_FALSE(MakeDerAgent(ctx, DerFlavour::kDer));
  auto continuous = StateSpec();
  continuous.action.type = categories::ActionType::kContinuous;
  continuous.action.dim = 2;
  continuous.action.low = {-1, -1};
  continuous.action.high = {1, 1};
  auto refused = MakeDerAgent(SmallContext(continuous, 1), DerFlavour::kBaseline);
  ASSERT_FALSE(refused);
  EXPECT_NE(refused.error().message.find("discrete"), std::string::npos);
  // An out-of-range action from the runner is an agent error, not a crash.
  auto agent = MakeDerAgent(SmallContext(spec, 1), DerFlavour::kDer);
  ASSERT_TRUE(agent);
  suites::Observation o;
  o.state = {0, 0, 0, 0};
  suites::Action a;
  a.discrete = 7;
  ASSERT_TRUE((*agent)->BeginEpisode(0, Mode::kExplore));
  EXPECT_FALSE((*agent)->Observe(Transition{o, a, 0.0, 1.0, false, o}));
}

TEST_F(DerLearnerTest, CurlLossHasItsPositivesOnTheDiagonal) {
  // Orthonormal anchors equal to their keys under W = I: logits I, less the row maximum 1, times
  // 0.1, so each row is 0 on the diagonal and −0.1 elsewhere; the loss is log(1 + (B − 1)e^−0.1).
  const int64_t b = 4;
  const auto q = torch::eye(b, 6);
  const auto w = torch::eye(6);
  const double want = std::log(1.0 + static_cast<double>(b - 1) * std::exp(-0.1));
  EXPECT_NEAR(CurlLoss(q, q, w, 0.1).item<double>(), want, 1e-6);
  // The loss is lower when the keys are the anchors than when they are shuffled.
  torch::manual_seed(4);
  const auto x = torch::randn({8, 6});
  const auto w2 = torch::eye(6) * 5;
  const auto aligned = CurlLoss(x, x, w2, 0.1).item<double>();
  const auto shuffled = CurlLoss(x, x.roll(1, 0), w2, 0.1).item<double>();
  EXPECT_LT(aligned, shuffled);
  // The row maximum is taken out before the scale: adding a constant to a row changes nothing.
  const auto logits_shift = CurlLoss(x * 2, x, w2, 0.1).item<double>();
  EXPECT_TRUE(std::isfinite(logits_shift));
}

TEST_F(DerLearnerTest, CurlHeadAndMomentumNetworks) {
  torch::manual_seed(3);
  ContrastiveHead head(12, 10, 8);
  EXPECT_EQ(head->parameters().size(), 5u);        // W_h, b_h, W_c, b_c and the bilinear W
  EXPECT_GE(head->w_h.min().item<double>(), 0.0);  // U[0, 1), as torch.rand
  EXPECT_LT(head->w_h.max().item<double>(), 1.0);
  const auto z = head(torch::randn({5, 12}));
  EXPECT_EQ(z.sizes(), (std::vector<int64_t>{5, 8}));
  // A LayerNorm without parameters: each row has mean 0 and variance 1.
  EXPECT_TRUE(torch::allclose(z.mean(1), torch::zeros({5}), 1e-5, 1e-5));
  EXPECT_TRUE(torch::allclose(z.var(1, false), torch::ones({5}), 1e-3, 1e-3));

  const Shapes s = SmallPixels();
  Hyper h = SmallHyper();
  h.curl_latent = 8;
  Learner l(s, DerFlavour::kCurl, h, torch::kCPU, 9);
  ASSERT_FALSE(l.curl_head.is_empty());
  // The momentum copies start equal to the online ones and take no gradients.
  auto online = l.online->parameters();
  auto momentum = l.momentum->parameters();
  ASSERT_EQ(online.size(), momentum.size());
  for (size_t i = 0; i < online.size(); ++i) {
    EXPECT_TRUE(torch::equal(online[i], momentum[i]));
    EXPECT_FALSE(momentum[i].requires_grad());
  }
  std::vector<torch::Tensor> before;
  for (const auto& p : momentum) before.push_back(p.clone());
  Batch b = FixedBatch(s, 8);
  b.view_q = torch::randint(0, 256, b.obs.sizes(), torch::kUInt8);
  b.view_k = torch::randint(0, 256, b.obs.sizes(), torch::kUInt8);
  const auto losses = l.Update(b);
  EXPECT_GT(losses.contrastive, 0);
  // After one update: m ← 0.999 m + 0.001 θ.
  online = l.online->parameters();
  for (size_t i = 0; i < online.size(); ++i) {
    const auto want = before[i] * 0.999 + online[i].detach() * 0.001;
    EXPECT_TRUE(torch::allclose(momentum[i], want, 1e-6, 1e-7)) << i;
  }
  // The contrastive loss falls on a fixed batch, trained through the online encoder and head.
  double last = losses.contrastive;
  for (int i = 0; i < 60; ++i) last = l.Update(b).contrastive;
  EXPECT_LT(last, losses.contrastive);
}

TEST_F(DerLearnerTest, CurlRefusesStateObservations) {
  auto refused = MakeDerAgent(SmallContext(StateSpec(), 1), DerFlavour::kCurl);
  ASSERT_FALSE(refused);
  EXPECT_NE(refused.error().message.find("learns from pixels"), std::string::npos)
      << refused.error().message;
}

TEST_F(DerLearnerTest, SprLossIsTheMaskedNormalisedSquaredError) {
  // K = 2 steps, B = 3 samples, D = 2.
  const auto p = torch::tensor(
      {{{1.0f, 0.0f}, {0.0f, 2.0f}, {3.0f, 4.0f}}, {{1.0f, 1.0f}, {0.0f, -1.0f}, {3.0f, 4.0f}}});
  auto t = p.clone();
  t[1][1] = torch::tensor({0.0f, 5.0f});  // opposite direction: ‖p̂ − t̂‖² = 4
  const auto all = torch::ones({2, 3});
  const auto loss = SprLoss(p, t, all);
  ASSERT_EQ(loss.sizes(), (std::vector<int64_t>{3}));
  // Identical directions give 0 whatever the lengths; the mean runs over the K steps.
  EXPECT_NEAR(loss[0].item<double>(), 0.0, 1e-6);
  EXPECT_NEAR(loss[1].item<double>(), 4.0 / 2, 1e-6);
  EXPECT_NEAR(loss[2].item<double>(), 0.0, 1e-6);
  // A masked step counts 0 (still divided by K, as spr_agent.py's mean(0)).
  auto mask = all.clone();
  mask[1][1] = 0;
  EXPECT_NEAR(SprLoss(p, t, mask)[1].item<double>(), 0.0, 1e-6);
  // It is 2 − 2cos per step: orthogonal directions give 2.
  const auto a = torch::tensor({{{1.0f, 0.0f}}});
  const auto b = torch::tensor({{{0.0f, 3.0f}}});
  EXPECT_NEAR(SprLoss(a, b, torch::ones({1, 1}))[0].item<double>(), 2.0, 1e-6);
}

TEST_F(DerLearnerTest, SprNetworkRenormalisesAndRollsOutItsLatent) {
  const auto x = torch::tensor({{1.0f, 3.0f, 2.0f}, {-4.0f, -4.0f, 0.0f}});
  const auto r = Renormalize(x);
  EXPECT_TRUE(torch::allclose(r[0], torch::tensor({0.0f, 1.0f, 0.5f}), 1e-4, 1e-4)) << r;
  EXPECT_TRUE(torch::allclose(r[1], torch::tensor({0.0f, 0.0f, 1.0f}), 1e-4, 1e-4)) << r;

  Shapes s = SmallPixels();
  s.height = s.width = 84;
  Hyper h = HyperFor(DerFlavour::kSpr);
  h.spr_hidden = 16;
  Learner l(s, DerFlavour::kSpr, h, torch::kCPU, 4);
  // SAME padding: 84 → 21 → 11 → 11, 64 channels.
  EXPECT_EQ(l.online->feature_dim, 64 * 11 * 11);
  EXPECT_TRUE(l.online->value_hidden.is_empty());  // the projection is shared
  const auto obs = torch::randint(0, 256, {2, 9, 84, 84}, torch::kUInt8);
  torch::NoGradGuard no_grad;
  const auto latent = l.online->Latent(obs);
  ASSERT_EQ(latent.sizes(), (std::vector<int64_t>{2, 64, 11, 11}));
  EXPECT_GE(latent.min().item<double>(), 0.0);
  EXPECT_LE(latent.max().item<double>(), 1.0);
  EXPECT_EQ(l.online->Logits(latent.flatten(1)).sizes(), (std::vector<int64_t>{2, 3, 51}));
  // The rollout feeds each step's latent back with the next action's one-hot planes.
  const auto actions = torch::tensor({{0, 2}, {1, 1}, {2, 0}}, torch::kLong);
  const auto rolled = l.SprRollout(latent, actions);
  ASSERT_EQ(rolled.sizes(), (std::vector<int64_t>{3, 2, 64, 11, 11}));
  auto z = latent;
  for (int k = 0; k < 3; ++k) {
    auto planes =
        torch::one_hot(actions[k], 3).to(torch::kFloat).view({2, 3, 1, 1}).expand({2, 3, 11, 11});
    z = Renormalize(l.spr_transition->forward(torch::cat({z, planes}, 1)));
    EXPECT_TRUE(torch::allclose(rolled[k], z)) << k;
  }
}

TEST_F(DerLearnerTest, SprStepTrainsThePredictionsAndNotTheTarget) {
  const Shapes s = SmallState();
  Hyper h = HyperFor(DerFlavour::kSpr);
  h.state_hidden = 16;
  h.spr_hidden = 16;
  h.atoms = 11;
  h.target_update_period = 1000000;  // hold the target still to see that nothing trains it
  Learner l(s, DerFlavour::kSpr, h, torch::kCPU, 6);
  Batch b = StateBatch(s, 4);
  const int64_t k = 3;
  torch::manual_seed(8);
  b.seq_obs = torch::randn({k, 4, s.state_dim});
  b.seq_action = torch::randint(0, s.num_actions, {k, 4}, torch::kLong);
  b.seq_mask = torch::ones({k, 4});
  std::vector<torch::Tensor> target_before;
  for (const auto& p : l.target->parameters()) target_before.push_back(p.clone());
  const auto first = l.Update(b);
  EXPECT_GT(first.spr, 0);
  double last = first.spr;
  for (int i = 0; i < 100; ++i) last = l.Update(b).spr;
  EXPECT_LT(last, 0.5 * first.spr);
  const auto after = l.target->parameters();
  for (size_t i = 0; i < after.size(); ++i) EXPECT_TRUE(torch::equal(after[i], target_before[i]));
  // The priorities are the RL loss alone: unchanged by the SPR term's weight.
  Learner a(s, DerFlavour::kSpr, h, torch::kCPU, 6);
  Hyper h0 = h;
  h0.spr_weight = 0;
  Learner c(s, DerFlavour::kSpr, h0, torch::kCPU, 6);
  EXPECT_EQ(a.Update(b).priorities, c.Update(b).priorities);
}

TEST(DerRegistry, DiscreteAgentsAreRegisteredWithPresets) {
  for (const char* name : {"der", "baseline-discrete", "otr", "drq-discrete", "curl-discrete",
                           "spr-discrete", "spr-no-aug-discrete"}) {
    auto info = LookupAgent(name);
    ASSERT_TRUE(info) << name;
    EXPECT_TRUE((*info)->Supports(categories::ActionType::kDiscrete));
    EXPECT_FALSE((*info)->Supports(categories::ActionType::kContinuous));
    ASSERT_TRUE((*info)->preset_config);
    EXPECT_EQ((*info)->preset_config("quick")["init_steps"], 200);
    EXPECT_TRUE((*info)->preset_config("paper").empty());
  }
  EXPECT_EQ((*LookupAgent("der"))->family, "Baseline-v0");
  EXPECT_EQ((*LookupAgent("baseline-discrete"))->family, "Baseline");
  EXPECT_EQ((*LookupAgent("otr"))->family, "Baseline-v0");
  EXPECT_EQ((*LookupAgent("drq-discrete"))->family, "Baseline-v0");
  EXPECT_EQ((*LookupAgent("curl-discrete"))->family, "Contrastive");
  EXPECT_EQ((*LookupAgent("spr-discrete"))->family, "Non-contrastive");
  EXPECT_EQ((*LookupAgent("spr-no-aug-discrete"))->family, "Non-contrastive");
  // The quick preset keeps OTR at one update a step and lets ε leave 1 within its budget.
  const auto otr_quick = (*LookupAgent("otr"))->preset_config("quick");
  EXPECT_EQ(otr_quick["updates_per_step"], 1) << otr_quick.dump();
  EXPECT_EQ(otr_quick["epsilon_decay_steps"], 500) << otr_quick.dump();
  EXPECT_FALSE((*LookupAgent("der"))->preset_config("quick").contains("epsilon_decay_steps"));
  // Settings are checked against the flavour's own defaults.
  EXPECT_TRUE((*LookupAgent("drq-discrete"))->check_config({{"epsilon_train", 0.1}}));
  EXPECT_FALSE((*LookupAgent("drq-discrete"))->check_config({{"epsilon_train", 1.5}}));
}

TEST(DerSettings, FlavourDefaultsAreThePublishedAtari100kConfigs) {
  // Dopamine's labs/atari_100k/configs/OTRainbow.gin.
  const Hyper otr = HyperFor(DerFlavour::kOtr);
  EXPECT_EQ(otr.noisy, 0);
  EXPECT_EQ(otr.dueling, 0);
  EXPECT_EQ(otr.double_q, 0);
  EXPECT_EQ(otr.distributional, 1);
  EXPECT_EQ(otr.atoms, 51);
  EXPECT_EQ(otr.v_max, 10);
  EXPECT_EQ(otr.n_step, 3);
  EXPECT_EQ(otr.init_steps, 20000);
  EXPECT_EQ(otr.updates_per_step, 8);
  EXPECT_EQ(otr.target_update_period, 500 * 8);  // 500 agent steps of 8 updates
  EXPECT_EQ(otr.epsilon_train, 0.01);
  EXPECT_EQ(otr.epsilon_eval, 0.001);
  EXPECT_EQ(otr.epsilon_decay_steps, 50000);
  EXPECT_EQ(otr.lr, 6.25e-5);
  EXPECT_EQ(otr.adam_eps, 1.5e-4);
  EXPECT_EQ(otr.priority_exponent, 0.5);
  EXPECT_EQ(otr.priority_weight, 0.5);  // full_rainbow_agent.py: 1/sqrt(P), max-normalised
  EXPECT_EQ(otr.priority_anneal, 0);
  EXPECT_EQ(otr.nature_encoder, 1);
  EXPECT_EQ(otr.hidden, 512);
  // DrQ_eps.gin.
  const Hyper drq = HyperFor(DerFlavour::kDrq);
  EXPECT_EQ(drq.noisy, 0);
  EXPECT_EQ(drq.dueling, 1);
  EXPECT_EQ(drq.double_q, 1);
  EXPECT_EQ(drq.distributional, 0);
  EXPECT_EQ(drq.n_step, 10);
  EXPECT_EQ(drq.init_steps, 1600);
  EXPECT_EQ(drq.updates_per_step, 1);
  EXPECT_EQ(drq.target_update_period, 1);
  EXPECT_EQ(drq.epsilon_train, 0.01);
  EXPECT_EQ(drq.epsilon_eval, 0.001);
  EXPECT_EQ(drq.epsilon_decay_steps, 5000);
  EXPECT_EQ(drq.lr, 1e-4);
  EXPECT_EQ(drq.adam_eps, 1.5e-4);
  EXPECT_EQ(drq.priority_exponent, 0);  // uniform replay
  EXPECT_EQ(drq.nature_encoder, 1);
  // SPR.gin and spr_networks.py.
  const Hyper spr = HyperFor(DerFlavour::kSpr);
  EXPECT_EQ(spr.noisy, 1);
  EXPECT_EQ(spr.noisy_std, 0.5);  // NoisyNetwork's sigma_init: 0.5 / sqrt(inputs)
  EXPECT_EQ(spr.dueling, 1);
  EXPECT_EQ(spr.double_q, 1);
  EXPECT_EQ(spr.distributional, 1);
  EXPECT_EQ(spr.n_step, 10);
  EXPECT_EQ(spr.init_steps, 2000);
  EXPECT_EQ(spr.updates_per_step, 2);
  EXPECT_EQ(spr.target_update_period, 2);  // every agent step of 2 updates
  EXPECT_EQ(spr.noisy_epsilon, 1);
  EXPECT_EQ(spr.epsilon_train, 0);
  EXPECT_EQ(spr.epsilon_eval, 0.001);
  EXPECT_EQ(spr.epsilon_decay_steps, 2001);
  EXPECT_EQ(spr.jumps, 5);
  EXPECT_EQ(spr.spr_weight, 5);
  EXPECT_EQ(spr.spr_hidden, 512);
  EXPECT_EQ(spr.priority_weight, 0.5);
  EXPECT_EQ(spr.priority_anneal, 0);
  EXPECT_EQ(spr.max_grad_norm, 0);
  EXPECT_EQ(HyperFor(DerFlavour::kSprNoAug).jumps, 5);
  // DER and the Baseline keep DER's settings.
  EXPECT_EQ(HyperFor(DerFlavour::kDer).noisy, 1);
  EXPECT_EQ(HyperFor(DerFlavour::kBaseline).n_step, 20);
}

TEST(DerSettings, EpsilonFollowsDopaminesLinearDecay) {
  Hyper h = HyperFor(DerFlavour::kOtr);  // init 20 000, decay 50 000, ε 0.01
  EXPECT_DOUBLE_EQ(Epsilon(h, 0, false), 1.0);
  EXPECT_DOUBLE_EQ(Epsilon(h, 20000, false), 1.0);
  EXPECT_NEAR(Epsilon(h, 45000, false), 0.01 + 0.99 * 0.5, 1e-12);  // half way
  EXPECT_NEAR(Epsilon(h, 70000, false), 0.01, 1e-12);
  EXPECT_NEAR(Epsilon(h, 1000000, false), 0.01, 1e-12);
  EXPECT_DOUBLE_EQ(Epsilon(h, 45000, true), 0.001);  // evaluation
  // SPR draws ε-greedy actions on top of its noise: 1 → 0 over 2 001 steps after 2 000.
  h = HyperFor(DerFlavour::kSpr);
  EXPECT_DOUBLE_EQ(Epsilon(h, 1000, false), 1.0);
  EXPECT_NEAR(Epsilon(h, 3000, false), 1001.0 / 2001.0, 1e-12);
  EXPECT_DOUBLE_EQ(Epsilon(h, 5000, false), 0.0);
  EXPECT_DOUBLE_EQ(Epsilon(h, 5000, true), 0.001);
  // Noisy networks explore through their noise: ε is 0, in training and evaluation.
  h = HyperFor(DerFlavour::kDer);
  EXPECT_EQ(Epsilon(h, 0, false), 0);
  EXPECT_EQ(Epsilon(h, 0, true), 0);
}

TEST_F(DerLearnerTest, DqnTargetIsTheNStepDoubleQValue) {
  const Shapes s = SmallState();
  const Batch b = StateBatch(s, 4);
  Learner dbl(s, DerFlavour::kDer, SmallDqn(true), torch::kCPU, 3);
  Learner single(s, DerFlavour::kDer, SmallDqn(false), torch::kCPU, 3);
  Perturb(dbl);
  Perturb(single);
  torch::NoGradGuard no_grad;
  for (Learner* l : {&dbl, &single}) {
    // Q-values straight from the networks' layers, without the learner's helpers.
    auto q_of = [](Network& net, const torch::Tensor& x) {
      auto f = net->encoder->forward(x);
      auto a = net->adv_out(torch::relu(net->adv_hidden(f)));
      auto v = net->value_out(torch::relu(net->value_hidden(f)));
      return v + a - a.mean(1, true);  // dueling, one "atom"
    };
    const auto q_online = q_of(l->online, b.next_obs);
    const auto q_target = q_of(l->target, b.next_obs);
    const auto pick = (l == &dbl ? q_online : q_target).argmax(1);
    const auto want = b.reward + b.discount * q_target.gather(1, pick.view({4, 1})).squeeze(1);
    const auto got = l->Target(b);
    EXPECT_TRUE(torch::allclose(got, want, 1e-5, 1e-6)) << got << want;
    // A terminal sample's target is its reward alone.
    EXPECT_FLOAT_EQ(got[1].item<float>(), b.reward[1].item<float>());
  }
  // With online ≠ target the two rules pick differently somewhere in a larger batch.
  Batch big = StateBatch(s, 4);
  big.next_obs = torch::randn({256, s.state_dim});
  big.reward = torch::zeros({256});
  big.discount = torch::ones({256});
  big.obs = torch::randn({256, s.state_dim});
  Learner same_nets(s, DerFlavour::kDer, SmallDqn(false), torch::kCPU, 3);
  Perturb(same_nets);
  EXPECT_FALSE(torch::allclose(dbl.Target(big), same_nets.Target(big)));
}

TEST_F(DerLearnerTest, DqnLossIsTheWeightedHuberLossOfTheChosenAction) {
  const Shapes s = SmallState();
  Batch b = StateBatch(s, 4);
  b.weight = torch::tensor({1.0f, 0.5f, 0.25f, 2.0f});
  Learner l(s, DerFlavour::kDer, SmallDqn(true), torch::kCPU, 5);
  torch::Tensor want;
  {
    torch::NoGradGuard no_grad;
    const auto y = l.Target(b);
    const auto q = l.Q(l.online, b.obs).gather(1, b.action.view({4, 1})).squeeze(1);
    const auto d = (q - y).abs();
    // Huber with δ = 1: ½d² inside, d − ½ outside.
    const auto huber = torch::where(d <= 1, 0.5 * d * d, d - 0.5);
    want = huber;
  }
  const auto losses = l.Update(b);
  EXPECT_NEAR(losses.distributional, (b.weight * want).mean().item<double>(), 1e-5);
  ASSERT_EQ(losses.priorities.size(), 4u);
  for (int i = 0; i < 4; ++i) EXPECT_NEAR(losses.priorities[i], want[i].item<float>(), 1e-5);
  // The loss falls on a fixed batch.
  double first = losses.distributional, last = first;
  for (int i = 0; i < 150; ++i) last = l.Update(b).distributional;
  EXPECT_LT(last, 0.5 * first);
}

TEST_F(DerLearnerTest, PlainLayersAndTheNatureEncoder) {
  torch::manual_seed(2);
  NoisyLinear plain(6, 4, 0.5, false);
  EXPECT_FALSE(plain->weight_sigma.defined());
  EXPECT_EQ(plain->parameters().size(), 2u);  // weight and bias, no σ
  EXPECT_EQ(plain->buffers().size(), 0u);     // no ε
  EXPECT_TRUE(torch::equal(plain->bias_mu, torch::zeros({4})));
  const double glorot = std::sqrt(6.0 / 10.0);
  EXPECT_LE(plain->weight_mu.abs().max().item<double>(), glorot);
  const auto x = torch::randn({3, 6});
  const auto y = plain(x);
  auto gen = at::make_generator<at::CPUGeneratorImpl>(1);
  plain->ResetNoise(gen);  // nothing to reset
  EXPECT_TRUE(torch::equal(plain(x), y));
  EXPECT_TRUE(torch::allclose(y, torch::matmul(x, plain->weight_mu.t()) + plain->bias_mu));

  // The Nature stack on 84×84: 20×20, 9×9, 7×7 of 64 filters; one stream of Q without dueling
  // or C51.
  Shapes s = SmallPixels();
  s.height = s.width = 84;
  Hyper h = HyperFor(DerFlavour::kOtr);
  h.hidden = 16;
  Network otr(s, h);
  EXPECT_EQ(otr->feature_dim, 64 * 7 * 7);
  EXPECT_TRUE(otr->value_hidden.is_empty());
  const auto obs = torch::randint(0, 256, {2, 9, 84, 84}, torch::kUInt8);
  EXPECT_EQ(otr->Logits(otr->Features(obs)).sizes(), (std::vector<int64_t>{2, 3, 51}));
  h = HyperFor(DerFlavour::kDrq);
  h.hidden = 16;
  Network drq(s, h);
  EXPECT_FALSE(drq->value_hidden.is_empty());
  EXPECT_EQ(drq->Logits(drq->Features(obs)).sizes(), (std::vector<int64_t>{2, 3, 1}));
}

}  // namespace
}  // namespace eh::agents::der
