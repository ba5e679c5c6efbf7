#include "harness/diagnostics/tag_measure.h"

#include <gtest/gtest.h>

namespace eh::harness {
namespace {

TEST(TagMeasure, CartpoleRewardsAlmostEveryRandomStep) {
  auto m = MeasureRewardDensity(suites::TaskCatalogue::Builtin(), "dmc/cartpole-swingup", 1, 0);
  ASSERT_TRUE(m) << m.error().message;
  ASSERT_EQ(m->size(), 2u);
  EXPECT_EQ((*m)[0].key, "nonzero_reward_fraction");
  EXPECT_GT((*m)[0].value, 0.9);  // upright · centred · ... is positive unless exactly hanging
  EXPECT_EQ((*m)[1].key, "mean_step_reward");
  EXPECT_GT((*m)[1].value, 0.0);
  EXPECT_LT((*m)[1].value, 0.2);  // a random policy keeps the pole mostly down
  auto again = MeasureRewardDensity(suites::TaskCatalogue::Builtin(), "dmc/cartpole-swingup", 1, 0);
  EXPECT_EQ((*again)[1].value, (*m)[1].value);
  EXPECT_FALSE(
      MeasureRewardDensity(suites::TaskCatalogue::Builtin(), "dmc/cartpole-swingup", 0, 0));
  EXPECT_FALSE(MeasureRewardDensity(suites::TaskCatalogue::Builtin(), "ale/Pong", 1, 0));
}

TEST(TagMeasure, DisagreementsAreNamed) {
  using categories::RewardDensity;
  EXPECT_EQ(DensityDisagreement("t", RewardDensity::kDense, 0.5), "");
  EXPECT_NE(DensityDisagreement("t", RewardDensity::kDense, 0.01).find("declared dense"),
            std::string::npos);
  EXPECT_EQ(DensityDisagreement("t", RewardDensity::kSparse, 0.01), "");
  EXPECT_NE(DensityDisagreement("t", RewardDensity::kSparse, 0.9).find("declared sparse"),
            std::string::npos);
}

}  // namespace
}  // namespace eh::harness
