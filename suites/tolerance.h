// dm_control's reward shaping primitive: 1 inside bounds, decaying with distance outside them.
#pragma once

#include <limits>

#include "common/status.h"

namespace eh::suites {

/// How the value decays outside the bounds; each is scaled so that it equals value_at_margin at
/// one margin's distance.
enum class Sigmoid {
  kGaussian,
  kHyperbolic,
  kLongTail,
  kReciprocal,
  kCosine,
  kLinear,
  kQuadratic,
  kTanhSquared,
};

/// Parameters of one tolerance term (dm_control's rewards.tolerance keyword arguments).
struct ToleranceParams {
  double lower = 0.0;   ///< lower bound (may be -infinity)
  double upper = 0.0;   ///< upper bound (may be +infinity), >= lower
  double margin = 0.0;  ///< distance over which the value decays; 0 gives a step function
  Sigmoid sigmoid = Sigmoid::kGaussian;
  double value_at_margin = 0.1;  ///< value at one margin outside the bounds
};

/// Plus infinity, for one-sided bounds such as (2, ∞).
inline constexpr double kInfinity = std::numeric_limits<double>::infinity();

/// OK if `p` is a valid tolerance: lower <= upper, margin >= 0, and value_at_margin in (0, 1)
/// ([0, 1) for cosine, linear and quadratic, which reach zero at a finite distance).
Status ValidateTolerance(const ToleranceParams& p);

/// The tolerance of `x`; `p` must satisfy ValidateTolerance (checked by assert only, since task
/// rewards pass constants and this runs every control step).
double Tolerance(double x, const ToleranceParams& p);

/// The sigmoid alone at normalised distance `d` (distance / margin), equal to value_at_1 at d = 1.
double SigmoidValue(double d, double value_at_1, Sigmoid sigmoid);

}  // namespace eh::suites
