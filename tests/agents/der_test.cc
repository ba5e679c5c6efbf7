#include <ATen/CPUGeneratorImpl.h>
#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <filesystem>

#include "agents/der/der_agent.h"
#include "agents/der/der_learner.h"
#include "agents/registry.h"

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
  Learner l(s, /*heads=*/true, h, torch::kCPU, 1);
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
  Learner plain(s, false, SmallHyper(), torch::kCPU, 1);
  const Losses p0 = plain.Update(b);
  EXPECT_EQ(p0.transition, 0);
  EXPECT_EQ(p0.reward, 0);
  EXPECT_FALSE(plain.transition);
}

TEST_F(DerLearnerTest, ImportanceWeightsScaleTheLoss) {
  const Shapes s = SmallPixels();
  Batch b = FixedBatch(s, 8);
  Learner a(s, false, SmallHyper(), torch::kCPU, 2);
  Learner c(s, false, SmallHyper(), torch::kCPU, 2);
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
  Learner l(s, false, h, torch::kCPU, 3);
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
    Learner l(s, true, SmallHyper(), torch::kCPU, seed);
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
  ctx.config = {{"conv1_filters", 4},  {"conv2_filters", 8}, {"state_hidden", 16},
                {"hidden", 16},        {"atoms", 11},        {"transition_hidden", 16},
                {"reward_hidden", 16}, {"batch_size", 8},    {"init_steps", 20},
                {"n_step", 3},         {"lr", 1e-3},         {"target_update_period", 20}};
  return ctx;
}

TEST_F(DerLearnerTest, StateAgentIsSeededAndLearnsABandit) {
  const auto spec = StateSpec();
  for (auto flavour : {DerFlavour::kDer, DerFlavour::kBaseline}) {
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
TEST_F(DerLearnerTest, BothFlavoursResumeExactlyFromACheckpoint) {
  const auto spec = StateSpec();
  const auto dir =
      std::filesystem::temp_directory_path() / ("eh_der_ckpt_" + std::to_string(getpid()));
  std::filesystem::create_directories(dir);
  for (auto flavour : {DerFlavour::kDer, DerFlavour::kBaseline}) {
    auto ctx = SmallContext(spec, 17);
    ctx.run_key = "hash:17";
    auto a = MakeDerAgent(ctx, flavour);
    ASSERT_TRUE(a);
    auto* ca = dynamic_cast<Checkpointing*>(a->get());
    ASSERT_NE(ca, nullptr);
    Play(**a, spec, 4);  // past init_steps and a target copy
    const std::string path = (dir / kDerFlavourNames.ToString(flavour)).string();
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
  std::filesystem::remove_all(dir);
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
  // 20 px is too small for the DER encoder...
  auto small = MakeDerAgent(ctx, DerFlavour::kDer);
  ASSERT_FALSE(small);
  EXPECT_NE(small.error().message.find("too small"), std::string::npos);
  // ...30 px works, learning on shifted, intensity-scaled batches.
  spec.observation.height = spec.observation.width = 30;
  ctx.env = spec;
  for (auto flavour : {DerFlavour::kDer, DerFlavour::kBaseline}) {
    auto agent = MakeDerAgent(ctx, flavour);
    ASSERT_TRUE(agent) << agent.error().message;
    Play(**agent, spec, 4);
  }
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

TEST(DerRegistry, DiscreteAgentsAreRegisteredWithPresets) {
  for (const char* name : {"der", "baseline-discrete"}) {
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
}

}  // namespace
}  // namespace eh::agents::der
