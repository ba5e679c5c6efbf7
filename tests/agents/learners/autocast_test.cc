// bf16 convolutions: the autocast scope, the conv stacks under it, and that learners in bf16
// stay seeded and fp32 everywhere but inside their convs.
#include "agents/learners/common/autocast.h"

#include <ATen/autocast_mode.h>
#include <gtest/gtest.h>

#include "agents/learners/der/der_learner.h"
#include "agents/learners/sac/sac_learner.h"

namespace eh::agents {
namespace {

class AutocastTest : public ::testing::Test {
 protected:
  void SetUp() override {
    torch::set_num_threads(1);
    if (auto why = PrecisionUnsupportedBecause(Precision::kBf16); !why.empty()) GTEST_SKIP() << why;
  }
};

TEST_F(AutocastTest, ScopeRunsConvsInBf16AndRestoresTheState) {
  torch::nn::Conv2d conv(torch::nn::Conv2dOptions(3, 4, 3));
  const auto x = torch::rand({2, 3, 8, 8});
  ASSERT_FALSE(at::autocast::is_cpu_enabled());
  {
    ConvAutocast scope(Precision::kBf16);
    EXPECT_TRUE(at::autocast::is_cpu_enabled());
    EXPECT_EQ(conv(x).scalar_type(), torch::kBFloat16);
    {
      ConvAutocast inner(Precision::kBf16);  // nested scopes keep the outer one's state
    }
    EXPECT_TRUE(at::autocast::is_cpu_enabled());
  }
  EXPECT_FALSE(at::autocast::is_cpu_enabled());
  EXPECT_EQ(conv(x).scalar_type(), torch::kFloat);
  {
    ConvAutocast off(Precision::kFp32);
    EXPECT_FALSE(at::autocast::is_cpu_enabled());
    EXPECT_EQ(conv(x).scalar_type(), torch::kFloat);
  }
}

TEST_F(AutocastTest, ScopeCastsAWeightChangedInPlaceAfresh) {
  // Autocast caches the bf16 copy of a leaf weight for its scope; a second scope after an
  // in-place update must see the new weight, as every update after an optimiser step does.
  torch::nn::Conv2d conv(torch::nn::Conv2dOptions(1, 1, 1).bias(false));
  const auto x = torch::ones({1, 1, 2, 2});
  torch::Tensor first, second;
  {
    ConvAutocast scope(Precision::kBf16);
    first = conv(x).to(torch::kFloat);
  }
  {
    torch::NoGradGuard no_grad;
    conv->weight.add_(1.0);
  }
  {
    ConvAutocast scope(Precision::kBf16);
    second = conv(x).to(torch::kFloat);
  }
  EXPECT_NEAR((second - first).mean().item<double>(), 1.0, 1e-2);
}

sac::Shapes SmallPixels() {
  sac::Shapes s;
  s.pixels = true;
  s.channels = 9;
  s.height = s.width = 16;
  s.action_dim = 2;
  return s;
}

sac::Hyper Small(Precision p) {
  sac::Hyper h;
  h.latent = 8;
  h.hidden = 32;
  h.conv_filters = 8;
  h.conv_layers = 2;
  h.transition_hidden = 16;
  h.reward_hidden = 16;
  h.precision = p;
  return h;
}

TEST_F(AutocastTest, Bf16EncoderIsCloseToFp32AndTrainsFp32Weights) {
  const auto s = SmallPixels();
  torch::manual_seed(5);
  sac::Encoder fp32(s, Small(Precision::kFp32));
  sac::Encoder bf16(s, Small(Precision::kBf16));
  {
    torch::NoGradGuard no_grad;
    auto dst = bf16->parameters();
    auto src = fp32->parameters();
    for (size_t i = 0; i < dst.size(); ++i) dst[i].copy_(src[i]);
  }
  const auto x = torch::randint(0, 256, {4, 9, 16, 16}, torch::kUInt8);
  const auto f32 = fp32->features(x);
  const auto f16 = bf16->features(x);
  EXPECT_EQ(f16.scalar_type(), torch::kFloat);
  // bf16 keeps 8 bits of mantissa: within a few percent of fp32, and not bit-identical to it
  // (so the convs did run in bf16).
  const double rel = ((f16 - f32).norm() / f32.norm()).item<double>();
  EXPECT_LT(rel, 0.03);
  EXPECT_GT(rel, 0.0);
  bf16->forward(x).sum().backward();
  for (const auto& p : bf16->parameters()) {
    ASSERT_TRUE(p.grad().defined());
    EXPECT_EQ(p.scalar_type(), torch::kFloat);
    EXPECT_EQ(p.grad().scalar_type(), torch::kFloat);
  }
}

TEST_F(AutocastTest, StateEncodersIgnoreBf16) {
  auto s = SmallPixels();
  s.pixels = false;
  s.state_dim = 5;
  sac::Encoder e(s, Small(Precision::kBf16));
  EXPECT_EQ(e->precision, Precision::kFp32);
}

TEST_F(AutocastTest, Bf16LearnersAreSeededAndKeepFp32Outputs) {
  const auto s = SmallPixels();
  torch::manual_seed(9);
  sac::Batch b;
  b.obs = torch::randint(0, 256, {8, 9, 16, 16}, torch::kUInt8);
  b.next_obs = torch::randint(0, 256, {8, 9, 16, 16}, torch::kUInt8);
  b.action = torch::rand({8, 2}) * 2 - 1;
  b.reward = torch::rand({8, 1});
  b.discount = torch::full({8, 1}, 0.99);
  auto run = [&](Precision p, uint64_t seed) {
    // SAC-AE's variant: encoder and transposed-conv decoder both under the precision.
    const auto h = Small(p);
    sac::Learner l(s, sac::VariantFor(SacFlavour::kSacAe, true, h), h, torch::kCPU, seed);
    std::vector<double> out;
    for (int i = 0; i < 4; ++i) {
      const auto losses = l.Update(b);
      out.push_back(losses.critic);
      out.push_back(losses.reconstruction);
    }
    const auto a = l.Act(b.obs.slice(0, 0, 1), false);
    EXPECT_EQ(a.scalar_type(), torch::kFloat);
    out.push_back(a[0][0].item<double>());
    return out;
  };
  EXPECT_EQ(run(Precision::kBf16, 3), run(Precision::kBf16, 3));
  EXPECT_NE(run(Precision::kBf16, 3), run(Precision::kBf16, 4));
  EXPECT_NE(run(Precision::kBf16, 3), run(Precision::kFp32, 3));
}

TEST_F(AutocastTest, DerNetworkRunsItsConvsInBf16) {
  der::Shapes s;
  s.pixels = true;
  s.channels = 4;
  s.height = s.width = 84;
  s.num_actions = 3;
  der::Hyper h = der::HyperFor(DerFlavour::kDer);
  h.precision = Precision::kBf16;
  torch::manual_seed(2);
  der::Network net(s, h);
  EXPECT_EQ(net->precision, Precision::kBf16);
  const auto x = torch::randint(0, 256, {2, 4, 84, 84}, torch::kUInt8);
  const auto logp = net->forward(x);
  EXPECT_EQ(logp.scalar_type(), torch::kFloat);
  EXPECT_EQ(logp.sizes(), (std::vector<int64_t>{2, 3, h.atoms}));
}

}  // namespace
}  // namespace eh::agents
