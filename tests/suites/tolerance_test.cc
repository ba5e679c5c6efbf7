// dm_control's tolerance(): bounds, margins and each sigmoid's value at one margin.
#include "suites/tolerance.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <vector>

namespace eh::suites {
namespace {

const std::vector<Sigmoid> kAllSigmoids = {
    Sigmoid::kGaussian, Sigmoid::kHyperbolic, Sigmoid::kLongTail,  Sigmoid::kReciprocal,
    Sigmoid::kCosine,   Sigmoid::kLinear,     Sigmoid::kQuadratic, Sigmoid::kTanhSquared,
};

TEST(Tolerance, InsideBoundsIsOneForEverySigmoid) {
  for (Sigmoid s : kAllSigmoids) {
    const ToleranceParams p{-1.0, 2.0, 0.5, s, 0.1};
    EXPECT_DOUBLE_EQ(Tolerance(-1.0, p), 1.0);
    EXPECT_DOUBLE_EQ(Tolerance(0.3, p), 1.0);
    EXPECT_DOUBLE_EQ(Tolerance(2.0, p), 1.0);
  }
}

TEST(Tolerance, OneMarginOutsideEqualsValueAtMargin) {
  for (Sigmoid s : kAllSigmoids) {
    for (double v : {0.1, 0.3, 0.7}) {
      const ToleranceParams p{-1.0, 2.0, 0.5, s, v};
      EXPECT_NEAR(Tolerance(2.5, p), v, 1e-12) << static_cast<int>(s) << " v=" << v;
      EXPECT_NEAR(Tolerance(-1.5, p), v, 1e-12) << static_cast<int>(s) << " v=" << v;
    }
  }
}

TEST(Tolerance, DecreasesWithDistance) {
  for (Sigmoid s : kAllSigmoids) {
    const ToleranceParams p{0.0, 0.0, 1.0, s, 0.1};
    double previous = 1.0;
    for (double x = 0.05; x < 3.0; x += 0.05) {
      const double value = Tolerance(x, p);
      EXPECT_LE(value, previous + 1e-15) << static_cast<int>(s) << " x=" << x;
      EXPECT_GE(value, 0.0);
      previous = value;
    }
  }
}

TEST(Tolerance, ZeroMarginIsAStep) {
  const ToleranceParams p{0.0, 1.0, 0.0, Sigmoid::kGaussian, 0.1};
  EXPECT_DOUBLE_EQ(Tolerance(0.5, p), 1.0);
  EXPECT_DOUBLE_EQ(Tolerance(1.0 + 1e-9, p), 0.0);
  EXPECT_DOUBLE_EQ(Tolerance(-1e-9, p), 0.0);
}

TEST(Tolerance, KnownValues) {
  // Gaussian at half a margin: 0.1^(1/4).
  EXPECT_NEAR(Tolerance(0.5, {0.0, 0.0, 1.0, Sigmoid::kGaussian, 0.1}), std::pow(0.1, 0.25), 1e-12);
  // Quadratic with value 0 at the margin (cartpole's small_control): 1 - d².
  const ToleranceParams quadratic{0.0, 0.0, 1.0, Sigmoid::kQuadratic, 0.0};
  EXPECT_NEAR(Tolerance(0.5, quadratic), 0.75, 1e-12);
  EXPECT_DOUBLE_EQ(Tolerance(1.0, quadratic), 0.0);
  EXPECT_DOUBLE_EQ(Tolerance(-3.0, quadratic), 0.0);
  // Linear reaches zero at 1/(1-v) margins.
  const ToleranceParams linear{0.0, 0.0, 1.0, Sigmoid::kLinear, 0.1};
  EXPECT_NEAR(Tolerance(0.5, linear), 0.55, 1e-12);
  EXPECT_DOUBLE_EQ(Tolerance(1.0 / 0.9 + 1e-9, linear), 0.0);
  // Cosine with v=0 is (1+cos(πd))/2 up to one margin.
  EXPECT_NEAR(Tolerance(0.5, {0.0, 0.0, 1.0, Sigmoid::kCosine, 0.0}), 0.5, 1e-12);
  // Reciprocal and long tail stay positive far away.
  EXPECT_GT(Tolerance(100.0, {0.0, 0.0, 1.0, Sigmoid::kReciprocal, 0.1}), 0.0);
  EXPECT_GT(Tolerance(100.0, {0.0, 0.0, 1.0, Sigmoid::kLongTail, 0.1}), 0.0);
  EXPECT_NEAR(Tolerance(2.0, {0.0, 0.0, 1.0, Sigmoid::kReciprocal, 0.1}), 1.0 / 19.0, 1e-12);
}

TEST(Tolerance, OneSidedBoundsLikeHopperHop) {
  // hopping = tol(v_x, (2, ∞), margin 1, linear, v=.5) = clip(v_x / 2, 0, 1).
  const ToleranceParams p{2.0, kInfinity, 1.0, Sigmoid::kLinear, 0.5};
  for (double v : {-1.0, 0.0, 0.5, 1.0, 1.5, 2.0, 3.0, 10.0}) {
    EXPECT_NEAR(Tolerance(v, p), std::clamp(v / 2.0, 0.0, 1.0), 1e-12) << v;
  }
}

TEST(Tolerance, ValidationRejectsBadParameters) {
  EXPECT_TRUE(ValidateTolerance({0.0, 1.0, 1.0, Sigmoid::kGaussian, 0.1}));
  EXPECT_FALSE(ValidateTolerance({1.0, 0.0, 1.0, Sigmoid::kGaussian, 0.1}));
  EXPECT_FALSE(ValidateTolerance({0.0, 1.0, -1.0, Sigmoid::kGaussian, 0.1}));
  EXPECT_FALSE(ValidateTolerance({0.0, 1.0, 1.0, Sigmoid::kGaussian, 1.0}));
  for (Sigmoid s : {Sigmoid::kGaussian, Sigmoid::kHyperbolic, Sigmoid::kLongTail,
                    Sigmoid::kReciprocal, Sigmoid::kTanhSquared}) {
    EXPECT_FALSE(ValidateTolerance({0.0, 0.0, 1.0, s, 0.0})) << static_cast<int>(s);
  }
  for (Sigmoid s : {Sigmoid::kCosine, Sigmoid::kLinear, Sigmoid::kQuadratic}) {
    EXPECT_TRUE(ValidateTolerance({0.0, 0.0, 1.0, s, 0.0})) << static_cast<int>(s);
    EXPECT_FALSE(ValidateTolerance({0.0, 0.0, 1.0, s, 1.0})) << static_cast<int>(s);
  }
  const auto status = ValidateTolerance({1.0, 0.0, 1.0, Sigmoid::kGaussian, 0.1});
  ASSERT_FALSE(status);
  EXPECT_EQ(status.error().code, ErrorCode::kInvalidArgument);
}

}  // namespace
}  // namespace eh::suites
