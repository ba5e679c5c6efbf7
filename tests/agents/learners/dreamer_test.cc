// The world-model learners (dreamer, tia): their loss pieces on hand-built tensors, the networks'
// shapes, which parameters each loss moves, seeding and exact resume of the agents.
#include <ATen/CPUGeneratorImpl.h>
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <vector>

#include "agents/learners/dreamer/dreamer_agent.h"
#include "agents/learners/dreamer/dreamer_learner.h"
#include "agents/registry.h"
#include "tests/support/temp_folder.h"

namespace eh::agents::dreamer {
namespace {

at::Generator Gen(uint64_t seed) { return at::make_generator<at::CPUGeneratorImpl>(seed); }

// Small networks over the real 64×64 frame geometry, so a test update takes milliseconds.
Hyper SmallHyper() {
  Hyper h;
  h.cnn_depth = 2;
  h.deter = 8;
  h.stoch = 4;
  h.hidden = 8;
  h.units = 16;
  h.batch_size = 3;
  h.batch_length = 5;
  h.horizon = 4;
  h.disen_cnn_depth = 2;
  h.disen_deter = 6;
  h.disen_stoch = 3;
  h.num_reward_opt_iters = 2;
  return h;
}

Batch FixedBatch(const Shapes& s, int64_t t, int64_t b, uint64_t seed) {
  torch::manual_seed(static_cast<int64_t>(seed));
  Batch out;
  out.obs = torch::randint(0, 256, {t, b, s.channels, s.size, s.size}, torch::kUInt8);
  out.action =
      s.discrete
          ? torch::one_hot(torch::randint(0, s.action_dim, {t, b}), s.action_dim).to(torch::kFloat)
          : torch::rand({t, b, s.action_dim}) * 2 - 1;
  out.reward = torch::rand({t, b});
  out.discount = torch::ones({t, b});
  return out;
}

std::vector<torch::Tensor> Clone(const std::vector<torch::Tensor>& params) {
  std::vector<torch::Tensor> out;
  for (const auto& p : params) out.push_back(p.detach().clone());
  return out;
}

bool Same(const std::vector<torch::Tensor>& a, const std::vector<torch::Tensor>& b) {
  if (a.size() != b.size()) return false;
  for (size_t i = 0; i < a.size(); ++i) {
    if (!torch::equal(a[i], b[i])) return false;
  }
  return true;
}

TEST(DreamerMath, GaussianKlMatchesTheClosedFormAndIsZeroForEqualDistributions) {
  auto m1 = torch::tensor({{0.5, -1.0}}), s1 = torch::tensor({{1.0, 2.0}});
  auto m2 = torch::tensor({{0.0, 0.0}}), s2 = torch::tensor({{2.0, 1.0}});
  // Per dimension: log(s2/s1) + (s1² + (m1 − m2)²) / (2 s2²) − 1/2.
  const double d0 = std::log(2.0) + (1.0 + 0.25) / 8.0 - 0.5;
  const double d1 = std::log(0.5) + (4.0 + 1.0) / 2.0 - 0.5;
  EXPECT_NEAR(GaussianKl(m1, s1, m2, s2).item<double>(), d0 + d1, 1e-6);
  EXPECT_NEAR(GaussianKl(m1, s1, m1, s1).item<double>(), 0.0, 1e-7);
}

TEST(DreamerMath, FreeNatsFloorTheMeanAndPassNoGradientBelowIt) {
  auto below = torch::tensor(2.0, torch::requires_grad());
  auto v = FreeNats(below, 3.0);
  EXPECT_DOUBLE_EQ(v.item<double>(), 3.0);
  v.backward();
  EXPECT_DOUBLE_EQ(below.grad().item<double>(), 0.0);
  auto above = torch::tensor(4.5, torch::requires_grad());
  auto w = FreeNats(above, 3.0);
  EXPECT_DOUBLE_EQ(w.item<double>(), 4.5);
  w.backward();
  EXPECT_DOUBLE_EQ(above.grad().item<double>(), 1.0);
}

TEST(DreamerMath, LambdaReturnMatchesAHandLoop) {
  torch::manual_seed(3);
  const int64_t h = 5, n = 2;
  auto reward = torch::rand({h, n}, torch::kDouble);
  auto value = torch::rand({h, n}, torch::kDouble);
  auto pcont = 0.9 + 0.1 * torch::rand({h, n}, torch::kDouble);
  auto bootstrap = torch::rand({n}, torch::kDouble);
  const double lambda = 0.95;
  auto got = LambdaReturn(reward, value, pcont, bootstrap, lambda);
  ASSERT_EQ(got.sizes(), reward.sizes());
  for (int64_t i = 0; i < n; ++i) {
    // R_t = r_t + γ_t ((1 − λ) v_{t+1} + λ R_{t+1}), v_H = R_H = bootstrap.
    double next_r = bootstrap[i].item<double>();
    for (int64_t t = h - 1; t >= 0; --t) {
      const double next_v =
          t + 1 < h ? value[t + 1][i].item<double>() : bootstrap[i].item<double>();
      const double r = reward[t][i].item<double>() +
                       pcont[t][i].item<double>() * ((1 - lambda) * next_v + lambda * next_r);
      EXPECT_NEAR(got[t][i].item<double>(), r, 1e-12) << t << "," << i;
      next_r = r;
    }
  }
  // λ = 1 is the discounted Monte-Carlo return with the bootstrap at the end.
  auto mc = LambdaReturn(reward, value, pcont, bootstrap, 1.0);
  auto tail = bootstrap.clone();
  for (int64_t t = h - 1; t >= 0; --t) {
    tail = reward[t] + pcont[t] * tail;
    EXPECT_TRUE(torch::allclose(mc[t], tail));
  }
}

TEST(DreamerMath, StraightThroughOneHotIsASampleForwardAndTheSoftmaxBackward) {
  auto logits = torch::tensor({{0.3, -1.2, 2.0}, {1.0, 1.0, -0.5}}, torch::requires_grad());
  auto gen = Gen(5);
  auto y = StraightThroughOneHot(logits, gen);
  // Forward: exactly one 1 per row.
  EXPECT_TRUE(torch::allclose(y.sum(-1), torch::ones({2})));
  EXPECT_TRUE(torch::allclose(y, y.round(), 0, 1e-6));
  auto w = torch::tensor({{1.0, 2.0, 3.0}, {-1.0, 0.5, 4.0}});
  (y * w).sum().backward();
  auto straight = logits.grad().clone();
  logits.mutable_grad() = torch::Tensor();
  (torch::softmax(logits, -1) * w).sum().backward();
  EXPECT_TRUE(torch::allclose(straight, logits.grad(), 1e-6, 1e-7));
  // Draws follow the probabilities: the 2.0 logit of row 0 wins most of 2 000 draws.
  auto probs = torch::softmax(logits.detach(), -1);
  int wins = 0;
  for (int i = 0; i < 2000; ++i) {
    wins += StraightThroughOneHot(logits.detach(), gen)[0][2].item<double>() > 0.5 ? 1 : 0;
  }
  EXPECT_NEAR(wins / 2000.0, probs[0][2].item<double>(), 0.04);
}

TEST(DreamerMath, MaskedCompositionTakesEachSourceWhereTheMaskIsOneOrZero) {
  torch::manual_seed(1);
  auto task = torch::rand({2, 3, 4, 4}), dis = torch::rand({2, 3, 4, 4});
  EXPECT_TRUE(torch::equal(ComposeMasked(task, dis, torch::ones({2, 1, 4, 4})), task));
  EXPECT_TRUE(torch::equal(ComposeMasked(task, dis, torch::zeros({2, 1, 4, 4})), dis));
  // A mask of 0s and 1s gives back the image whose halves came from each source.
  auto mask = (torch::rand({2, 1, 4, 4}) > 0.5).to(torch::kFloat);
  auto image = torch::rand({2, 3, 4, 4});
  auto composed = ComposeMasked(image * mask, image * (1 - mask), mask);
  EXPECT_TRUE(torch::allclose(composed, image));
}

TEST(DreamerMath, UnitNormalLogProbSumsTheEvent) {
  auto mean = torch::zeros({2, 3});
  auto target = torch::tensor({{0.0, 1.0, 2.0}, {0.0, 0.0, 0.0}});
  auto lp = UnitNormalLogProb(mean, target, 1);
  const double c = -0.5 * std::log(2 * M_PI);
  EXPECT_NEAR(lp[0].item<double>(), 3 * c - 0.5 * (0 + 1 + 4), 1e-6);
  EXPECT_NEAR(lp[1].item<double>(), 3 * c, 1e-6);
}

TEST(DreamerNetworks, EncoderAndDecoderHaveTheReferenceGeometry) {
  // models.py: 64 → 31 → 14 → 6 → 2 under four 4×4 stride-2 convs, 32·depth features; the
  // decoder's transposed convs 5, 5, 6, 6 take a 1×1 image back to 64×64.
  ConvEncoder enc(3, 32, Precision::kFp32);
  EXPECT_EQ(enc->embed_size(), 1024);
  auto x = torch::zeros({2, 3, 64, 64});
  EXPECT_EQ(enc(x).sizes(), (std::vector<int64_t>{2, 1024}));
  ConvDecoder dec(230, 32, 3, Precision::kFp32);
  EXPECT_EQ(dec(torch::zeros({2, 230})).sizes(), (std::vector<int64_t>{2, 3, 64, 64}));
  ConvDecoder mask_dec(230, 26, 6, Precision::kFp32);
  EXPECT_EQ(mask_dec(torch::zeros({1, 230})).sizes(), (std::vector<int64_t>{1, 6, 64, 64}));
}

TEST(DreamerNetworks, TheDecodersFirstLayerAsAProductIsItsTransposedConvolution) {
  // forward() computes the first transposed conv (on a 1×1 image) as a matrix product; the
  // stack's own layers give the same image.
  torch::manual_seed(8);
  ConvDecoder dec(20, 4, 3, Precision::kFp32);
  auto f = torch::randn({5, 20});
  auto reference = dec->deconvs->forward(dec->fc(f).view({5, 32 * 4, 1, 1}));
  EXPECT_TRUE(torch::allclose(dec(f), reference, 1e-5, 1e-5));
}

TEST(DreamerNetworks, RssmStepsKeepShapesAndThePosteriorSharesThePriorsDeterministicState) {
  torch::manual_seed(2);
  Rssm rssm(30, 200, 200, 6, 1024);
  auto gen = Gen(1);
  auto s0 = rssm->Initial(4, torch::TensorOptions());
  EXPECT_TRUE(torch::equal(Features(s0), torch::zeros({4, 230})));
  auto [post, prior] = rssm->ObsStep(s0, torch::zeros({4, 6}), torch::randn({4, 1024}), gen);
  EXPECT_EQ(Features(post).sizes(), (std::vector<int64_t>{4, 230}));
  EXPECT_TRUE(torch::equal(post.deter, prior.deter));
  // σ = softplus + 0.1 (models.py): never below the floor.
  EXPECT_GE(post.std.min().item<double>(), 0.1);
  EXPECT_GE(prior.std.min().item<double>(), 0.1);
  auto embed = torch::randn({7, 4, 1024});
  auto seq = Observe(rssm, embed, torch::zeros({7, 4, 6}), gen);
  EXPECT_EQ(seq.post.stoch.sizes(), (std::vector<int64_t>{7, 4, 30}));
  EXPECT_EQ(seq.prior.deter.sizes(), (std::vector<int64_t>{7, 4, 200}));
}

TEST(DreamerNetworks, ActorStartsNearItsInitialSpreadAndItsModeIsInTheBox) {
  Hyper h;
  torch::manual_seed(4);
  Actor actor(230, h, 2, false);
  auto gen = Gen(2);
  auto f = torch::zeros({1, 230});
  // At zero features (and zero biases) the pre-tanh σ is softplus(softplus⁻¹(5)) + 1e-4 = 5.
  auto out = actor->net(f);
  EXPECT_NEAR(torch::nn::functional::softplus(out.chunk(2, -1)[1] + actor->raw_init_std)
                  .mean()
                  .item<double>(),
              5.0, 0.5);
  auto a = actor->Sample(torch::randn({16, 230}), gen);
  EXPECT_LE(a.abs().max().item<double>(), 1.0);
  auto m = actor->Mode(torch::randn({3, 230}), gen);
  EXPECT_EQ(m.sizes(), (std::vector<int64_t>{3, 2}));
  EXPECT_LE(m.abs().max().item<double>(), 1.0);
  Actor discrete(230, h, 4, true);
  auto one_hot = discrete->Mode(torch::randn({3, 230}), gen);
  EXPECT_TRUE(torch::allclose(one_hot.sum(-1), torch::ones({3})));
}

class DreamerLearnerTest : public ::testing::Test {
 protected:
  Shapes Continuous() const {
    Shapes s;
    s.action_dim = 2;
    return s;
  }
};

TEST_F(DreamerLearnerTest, AnUpdateReportsFiniteLossesAndTheModelLearnsAFixedBatch) {
  const Shapes s = Continuous();
  Hyper h = SmallHyper();
  h.model_lr = 3e-3;
  Learner l(s, DreamerFlavour::kDreamer, h, torch::kCPU, 7);
  const Batch b = FixedBatch(s, h.batch_length, h.batch_size, 1);
  const Losses first = l.Update(b);
  for (double v : {first.model, first.kl, first.image, first.reward, first.actor, first.value}) {
    EXPECT_TRUE(std::isfinite(v));
  }
  Losses last;
  for (int i = 0; i < 30; ++i) last = l.Update(b);
  EXPECT_LT(last.image, first.image);
  EXPECT_LT(last.reward, first.reward);
}

TEST_F(DreamerLearnerTest, TheActorsLossMovesOnlyTheActor) {
  // Two learners of one seed, one with an actor rate too small to change a float: after an
  // update their world models and values are identical, their actors differ. The actor's loss is
  // differentiated through the RSSM (Dreamer's value gradients), but only the actor steps on it.
  const Shapes s = Continuous();
  Hyper h = SmallHyper();
  Hyper frozen = h;
  frozen.actor_lr = 1e-30;
  Learner a(s, DreamerFlavour::kDreamer, h, torch::kCPU, 9);
  Learner b(s, DreamerFlavour::kDreamer, frozen, torch::kCPU, 9);
  const Batch batch = FixedBatch(s, h.batch_length, h.batch_size, 2);
  const auto actor_before = Clone(b.actor()->parameters());
  a.Update(batch);
  b.Update(batch);
  EXPECT_TRUE(Same(a.rssm()->parameters(), b.rssm()->parameters()));
  EXPECT_TRUE(Same(a.encoder()->parameters(), b.encoder()->parameters()));
  EXPECT_TRUE(Same(a.reward()->parameters(), b.reward()->parameters()));
  EXPECT_TRUE(Same(a.value()->parameters(), b.value()->parameters()));
  EXPECT_FALSE(Same(a.actor()->parameters(), b.actor()->parameters()));
  // (Its zero-initialised biases move by the rate itself, 1e-30: nothing else does.)
  const auto after = b.actor()->parameters();
  for (size_t i = 0; i < after.size(); ++i) {
    EXPECT_LT((after[i] - actor_before[i]).abs().max().item<double>(), 1e-20);
  }
}

TEST_F(DreamerLearnerTest, TheValueRegressesOnStoppedReturnsOfDetachedFeatures) {
  // The value's loss reaches neither the actor nor the world model; the actor's reaches the
  // actor and (through imagination) the RSSM, never the encoder: rollouts start from detached
  // posteriors.
  const Shapes s = Continuous();
  const Hyper h = SmallHyper();
  Learner l(s, DreamerFlavour::kDreamer, h, torch::kCPU, 3);
  torch::manual_seed(5);
  auto rssm_state = l.rssm()->Initial(6, torch::TensorOptions());
  rssm_state.stoch = torch::randn({6, h.stoch});
  rssm_state.deter = torch::randn({6, h.deter});
  auto [actor_loss, value_loss] = l.BehaviourLosses(rssm_state);
  auto reaches = [](const torch::Tensor& loss, const std::vector<torch::Tensor>& params) {
    auto grads = torch::autograd::grad({loss}, params, {}, true, false, true);
    for (const auto& g : grads) {
      if (g.defined() && g.abs().sum().item<double>() > 0) return true;
    }
    return false;
  };
  EXPECT_FALSE(reaches(value_loss, l.actor()->parameters()));
  EXPECT_FALSE(reaches(value_loss, l.rssm()->parameters()));
  EXPECT_TRUE(reaches(value_loss, l.value()->parameters()));
  EXPECT_TRUE(reaches(actor_loss, l.actor()->parameters()));
  EXPECT_TRUE(reaches(actor_loss, l.rssm()->parameters()));
  EXPECT_FALSE(reaches(actor_loss, l.encoder()->parameters()));
}

TEST_F(DreamerLearnerTest, TiaTrainsBothStreamsAndTheAdversarialHead) {
  Shapes s = Continuous();
  Hyper h = SmallHyper();
  Learner l(s, DreamerFlavour::kTia, h, torch::kCPU, 11);
  const Batch b = FixedBatch(s, h.batch_length, h.batch_size, 3);
  const Losses out = l.Update(b);
  for (double v : {out.model, out.kl, out.image, out.reward, out.actor, out.value, out.disen_kl,
                   out.disen_image, out.disen_reward}) {
    EXPECT_TRUE(std::isfinite(v));
    EXPECT_NE(v, 0.0);
  }
  // The distractor stream has parameters of its own beside a Dreamer of the same sizes.
  Learner d(s, DreamerFlavour::kDreamer, h, torch::kCPU, 11);
  EXPECT_GT(l.ParameterCount(), d.ParameterCount());
}

TEST_F(DreamerLearnerTest, ViewsDecodeEveryFrameOfASequence) {
  // Dreamer shows its reconstruction, TIA the joint image, its halves, the mask and the
  // distractor alone: one [T, 3, 64, 64] uint8 image stack each.
  const Shapes s = Continuous();
  const Hyper h = SmallHyper();
  const Batch b = FixedBatch(s, 5, 1, 6);
  Learner d(s, DreamerFlavour::kDreamer, h, torch::kCPU, 1);
  auto dv = d.Views(b.obs, b.action);
  ASSERT_EQ(dv.size(), 1u);
  EXPECT_EQ(dv[0].first, "reconstruction");
  EXPECT_EQ(dv[0].second.sizes(), (std::vector<int64_t>{5, 3, 64, 64}));
  EXPECT_EQ(dv[0].second.scalar_type(), torch::kUInt8);
  Learner t(s, DreamerFlavour::kTia, h, torch::kCPU, 1);
  std::vector<std::string> names;
  for (const auto& [name, images] : t.Views(b.obs, b.action)) {
    names.push_back(name);
    EXPECT_EQ(images.sizes(), (std::vector<int64_t>{5, 3, 64, 64})) << name;
  }
  EXPECT_EQ(names,
            (std::vector<std::string>{"joint", "task", "distractor", "mask", "distractor alone"}));
}

TEST_F(DreamerLearnerTest, DiscreteActionsAreOneHotAndExploreEpsilonGreedily) {
  Shapes s;
  s.discrete = true;
  s.action_dim = 4;
  const Hyper h = SmallHyper();
  Learner l(s, DreamerFlavour::kDreamer, h, torch::kCPU, 13);
  auto state = l.InitialState();
  auto obs = torch::zeros({1, 3, 64, 64}, torch::kUInt8);
  auto a = l.Act(obs, torch::zeros({1, 4}), true, &state);
  EXPECT_TRUE(torch::allclose(a.sum(-1), torch::ones({1})));
  int changed = 0;
  for (int i = 0; i < 400; ++i) {
    changed += torch::equal(l.Explore(a, 0.5), a) ? 0 : 1;
  }
  // ε = 0.5 picks a uniform action half the time, which is another one 3 times in 4.
  EXPECT_NEAR(changed / 400.0, 0.375, 0.08);
  const Losses out = l.Update(FixedBatch(s, h.batch_length, h.batch_size, 4));
  EXPECT_TRUE(std::isfinite(out.actor));
}

// ---- the agents ----

suites::EnvSpec PixelSpec(bool discrete) {
  suites::EnvSpec spec;
  spec.task = "test/pixels";
  spec.observation.has_pixels = true;
  spec.observation.frame_stack = 1;
  spec.observation.channels = 3;
  spec.observation.height = spec.observation.width = 64;
  if (discrete) {
    spec.action.type = categories::ActionType::kDiscrete;
    spec.action.num_actions = 3;
  } else {
    spec.action.type = categories::ActionType::kContinuous;
    spec.action.dim = 2;
    spec.action.low = {-1, -2};
    spec.action.high = {1, 2};
  }
  spec.action_repeat = 2;
  spec.max_env_steps = 24;
  return spec;
}

AgentContext SmallContext(const suites::EnvSpec& spec, uint64_t seed) {
  AgentContext ctx;
  ctx.env = spec;
  ctx.augmentation = categories::Augmentation::kNone;
  ctx.seed = seed;
  ctx.budget_steps = 400;
  ctx.config = {{"cnn_depth", 2},       {"deter", 8},
                {"stoch", 4},           {"hidden", 8},
                {"units", 16},          {"batch_size", 2},
                {"batch_length", 4},    {"horizon", 3},
                {"prefill", 20},        {"train_every", 10},
                {"train_steps", 1},     {"pretrain", 2},
                {"disen_cnn_depth", 2}, {"disen_deter", 6},
                {"disen_stoch", 3},     {"num_reward_opt_iters", 1}};
  return ctx;
}

// Plays `episodes` hand-made episodes (frames whose shade is the step) and returns every action
// taken, then one evaluation action.
std::vector<double> Play(Agent& agent, const suites::EnvSpec& spec, int episodes) {
  std::vector<double> actions;
  const bool discrete = spec.action.type == categories::ActionType::kDiscrete;
  const int steps = spec.max_env_steps / spec.action_repeat;
  suites::Observation obs, next;
  suites::Action act;
  auto frame = [&](int t, suites::Observation* o) {
    o->pixels.assign(static_cast<size_t>(3 * 64 * 64), static_cast<uint8_t>(t * 19));
  };
  auto record = [&] {
    if (discrete) {
      actions.push_back(act.discrete);
    } else {
      actions.insert(actions.end(), act.continuous.begin(), act.continuous.end());
    }
  };
  for (int e = 0; e < episodes; ++e) {
    EXPECT_TRUE(agent.BeginEpisode(static_cast<uint64_t>(e), Mode::kExplore));
    frame(0, &obs);
    for (int t = 0; t < steps; ++t) {
      EXPECT_TRUE(agent.Act(obs, Mode::kExplore, &act));
      record();
      frame(t + 1, &next);
      const bool last = t + 1 == steps;
      const double reward = discrete ? (act.discrete == 1 ? 1.0 : 0.0) : act.continuous[0];
      EXPECT_TRUE(agent.Observe(Transition{obs, act, reward, 1.0, last, next}));
      obs = next;
    }
    EXPECT_TRUE(agent.EndEpisode());
  }
  EXPECT_TRUE(agent.BeginEpisode(99, Mode::kEval));
  EXPECT_TRUE(agent.Act(obs, Mode::kEval, &act));
  record();
  return actions;
}

TEST(DreamerAgents, EachIsSeededOnBothActionTypesAndReportsItsLosses) {
  for (auto flavour : {DreamerFlavour::kDreamer, DreamerFlavour::kTia}) {
    for (bool discrete : {false, true}) {
      const auto spec = PixelSpec(discrete);
      auto a1 = MakeDreamerAgent(SmallContext(spec, 5), flavour);
      ASSERT_TRUE(a1) << a1.error().message;
      const auto r1 = Play(**a1, spec, 3);
      auto stats = dynamic_cast<TrainingStats*>(a1->get())->TakeTrainingStats();
      ASSERT_TRUE(stats.contains("updates")) << stats.dump();
      EXPECT_GT(stats["updates"].get<int64_t>(), 0) << stats.dump();
      EXPECT_TRUE(stats.contains("image") && stats.contains("kl") && stats.contains("actor"))
          << stats.dump();
      if (flavour == DreamerFlavour::kTia) {
        EXPECT_TRUE(stats.contains("disen_image"));
      }
      auto a2 = MakeDreamerAgent(SmallContext(spec, 5), flavour);
      ASSERT_TRUE(a2);
      EXPECT_EQ(Play(**a2, spec, 3), r1);
      auto a3 = MakeDreamerAgent(SmallContext(spec, 6), flavour);
      ASSERT_TRUE(a3);
      EXPECT_NE(Play(**a3, spec, 3), r1);
    }
  }
}

TEST(DreamerAgents, EachResumesExactlyFromACheckpoint) {
  for (auto flavour : {DreamerFlavour::kDreamer, DreamerFlavour::kTia}) {
    const std::string name(kDreamerFlavourNames.ToString(flavour));
    const auto spec = PixelSpec(false);
    const eh::testing::TempFolder dir("eh_dreamer_ckpt_" + name + "_");
    auto ctx = SmallContext(spec, 21);
    ctx.run_key = "hash:21";
    auto a = MakeDreamerAgent(ctx, flavour);
    ASSERT_TRUE(a) << a.error().message;
    Play(**a, spec, 2);
    const std::string path = (dir.path() / "ckpt").string();
    auto* ca = dynamic_cast<Checkpointing*>(a->get());
    ASSERT_TRUE(ca->WantsCheckpoints());
    auto saved = ca->Checkpoint(path);
    ASSERT_TRUE(saved) << saved.error().message;
    const auto continued = Play(**a, spec, 2);
    auto b = MakeDreamerAgent(ctx, flavour);
    ASSERT_TRUE(b);
    auto restored = dynamic_cast<Checkpointing*>(b->get())->Restore(path);
    ASSERT_TRUE(restored) << name << ": " << restored.error().message;
    EXPECT_EQ(Play(**b, spec, 2), continued) << name;
  }
}

TEST(DreamerAgents, RefuseWhatTheirNetworksCannotRead) {
  auto state = PixelSpec(false);
  state.observation.has_pixels = false;
  state.observation.state_dim = 4;
  auto r = MakeDreamerAgent(SmallContext(state, 1), DreamerFlavour::kDreamer);
  ASSERT_FALSE(r);
  EXPECT_NE(r.error().message.find("--observation"), std::string::npos) << r.error().message;
  auto big = PixelSpec(false);
  big.observation.height = big.observation.width = 84;
  r = MakeDreamerAgent(SmallContext(big, 1), DreamerFlavour::kTia);
  ASSERT_FALSE(r);
  EXPECT_NE(r.error().message.find("64x64"), std::string::npos) << r.error().message;
  auto stacked = PixelSpec(false);
  stacked.observation.frame_stack = 3;
  stacked.observation.channels = 9;
  r = MakeDreamerAgent(SmallContext(stacked, 1), DreamerFlavour::kDreamer);
  ASSERT_FALSE(r);
  EXPECT_NE(r.error().message.find("one RGB frame"), std::string::npos) << r.error().message;
  // Under crop the cell renders 76 px and the agent cuts 64 from them.
  auto crop = PixelSpec(false);
  crop.observation.height = crop.observation.width = 76;
  auto ctx = SmallContext(crop, 1);
  ctx.augmentation = categories::Augmentation::kCrop;
  auto ok = MakeDreamerAgent(ctx, DreamerFlavour::kDreamer);
  EXPECT_TRUE(ok) << ok.error().message;
}

TEST(DreamerSettings, DefaultsAreTheReferencesAndEveryFlavourHasOneRow) {
  // dreamer.py define_config.
  const Hyper d = InfoOf(DreamerFlavour::kDreamer).defaults();
  EXPECT_EQ(d.deter, 200);
  EXPECT_EQ(d.stoch, 30);
  EXPECT_EQ(d.units, 400);
  EXPECT_EQ(d.cnn_depth, 32);
  EXPECT_EQ(d.free_nats, 3.0);
  EXPECT_EQ(d.model_lr, 6e-4);
  EXPECT_EQ(d.value_lr, 8e-5);
  EXPECT_EQ(d.actor_lr, 8e-5);
  EXPECT_EQ(d.grad_clip, 100.0);
  EXPECT_EQ(d.batch_size, 50);
  EXPECT_EQ(d.batch_length, 50);
  EXPECT_EQ(d.horizon, 15);
  EXPECT_EQ(d.lambda, 0.95);
  EXPECT_EQ(d.expl_amount, 0.3);
  EXPECT_EQ(d.prefill, 5000);
  EXPECT_EQ(d.train_every, 1000);
  EXPECT_EQ(d.train_steps, 100);
  // tia.yaml: depth 26 per stream and its adversarial weights.
  const Hyper t = InfoOf(DreamerFlavour::kTia).defaults();
  EXPECT_EQ(t.cnn_depth, 26);
  EXPECT_EQ(t.disen_cnn_depth, 26);
  EXPECT_EQ(t.disen_neg_rew_scale, 20000.0);
  EXPECT_EQ(t.disen_rec_scale, 1.5);
  EXPECT_EQ(t.num_reward_opt_iters, 20);
  for (const auto& [flavour, name] : kDreamerFlavourNames.entries()) {
    int rows = 0;
    for (const auto& f : Flavours()) rows += f.flavour == flavour ? 1 : 0;
    EXPECT_EQ(rows, 1) << name;
    auto info = LookupAgent(std::string(name));
    ASSERT_TRUE(info) << name;
    EXPECT_EQ((*info)->family, "Reconstruction");
    EXPECT_EQ((*info)->frame_size, kImageSize);
    EXPECT_TRUE((*info)->Supports(categories::ActionType::kDiscrete));
  }
  Hyper h;
  EXPECT_FALSE(ApplyConfig({{"horizn", 3}}, &h));
  EXPECT_FALSE(ApplyConfig({{"batch_length", 1}}, &h));
  EXPECT_NEAR(ExplorationAmount(
                  [] {
                    Hyper x;
                    x.expl_decay = 1000;
                    return x;
                  }(),
                  2000),
              0.075, 1e-12);
}

}  // namespace
}  // namespace eh::agents::dreamer
