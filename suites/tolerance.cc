#include "suites/tolerance.h"

#include <cassert>
#include <cmath>

namespace eh::suites {
namespace {

constexpr double kPi = 3.14159265358979323846;

bool ReachesZero(Sigmoid s) {
  return s == Sigmoid::kCosine || s == Sigmoid::kLinear || s == Sigmoid::kQuadratic;
}

}  // namespace

Status ValidateTolerance(const ToleranceParams& p) {
  if (std::isnan(p.lower) || std::isnan(p.upper) || p.lower > p.upper) {
    return Fail(ErrorCode::kInvalidArgument, "tolerance: lower bound must be <= upper bound");
  }
  if (!(p.margin >= 0.0) || std::isinf(p.margin)) {
    return Fail(ErrorCode::kInvalidArgument, "tolerance: margin must be finite and >= 0");
  }
  const double v = p.value_at_margin;
  if (ReachesZero(p.sigmoid)) {
    if (!(v >= 0.0 && v < 1.0)) {
      return Fail(ErrorCode::kInvalidArgument, "tolerance: value_at_margin must be in [0, 1)");
    }
  } else if (!(v > 0.0 && v < 1.0)) {
    return Fail(ErrorCode::kInvalidArgument, "tolerance: value_at_margin must be in (0, 1)");
  }
  return {};
}

double SigmoidValue(double d, double value_at_1, Sigmoid sigmoid) {
  const double v = value_at_1;
  switch (sigmoid) {
    case Sigmoid::kGaussian: {
      const double scale = std::sqrt(-2.0 * std::log(v));
      const double x = d * scale;
      return std::exp(-0.5 * x * x);
    }
    case Sigmoid::kHyperbolic: {
      const double scale = std::acosh(1.0 / v);
      return 1.0 / std::cosh(d * scale);
    }
    case Sigmoid::kLongTail: {
      const double scale = std::sqrt(1.0 / v - 1.0);
      const double x = d * scale;
      return 1.0 / (x * x + 1.0);
    }
    case Sigmoid::kReciprocal: {
      const double scale = 1.0 / v - 1.0;
      return 1.0 / (std::abs(d) * scale + 1.0);
    }
    case Sigmoid::kCosine: {
      const double scale = std::acos(2.0 * v - 1.0) / kPi;
      const double x = d * scale;
      return std::abs(x) < 1.0 ? (1.0 + std::cos(kPi * x)) / 2.0 : 0.0;
    }
    case Sigmoid::kLinear: {
      const double scale = 1.0 - v;
      const double x = d * scale;
      return std::abs(x) < 1.0 ? 1.0 - x : 0.0;
    }
    case Sigmoid::kQuadratic: {
      const double scale = std::sqrt(1.0 - v);
      const double x = d * scale;
      return std::abs(x) < 1.0 ? 1.0 - x * x : 0.0;
    }
    case Sigmoid::kTanhSquared: {
      const double scale = std::atanh(std::sqrt(1.0 - v));
      const double t = std::tanh(d * scale);
      return 1.0 - t * t;
    }
  }
  return 0.0;
}

double Tolerance(double x, const ToleranceParams& p) {
  assert(ValidateTolerance(p).has_value());
  if (p.lower <= x && x <= p.upper) return 1.0;
  if (p.margin == 0.0) return 0.0;
  const double distance = x < p.lower ? p.lower - x : x - p.upper;
  return SigmoidValue(distance / p.margin, p.value_at_margin, p.sigmoid);
}

}  // namespace eh::suites
