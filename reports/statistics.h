// Aggregate metrics over a runs × tasks score matrix and their stratified-bootstrap intervals
// (the rliable semantics restated in shared/reference/statistics.md).
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

namespace eh::reports {

/// Normalised scores grouped by task: scores[t] holds task t's runs (counts may differ).
using ScoresByTask = std::vector<std::vector<double>>;

/// Mean over tasks of each task's mean over runs.
double Mean(const ScoresByTask& s);

/// Median over tasks of each task's mean over runs (even count: mean of the two middle).
double Median(const ScoresByTask& s);

/// Interquartile mean of all scores pooled: drop floor(N/4) from each end, average the rest.
double Iqm(const ScoresByTask& s);

/// Optimality gap with threshold gamma: gamma − mean(min(score, gamma)) over all scores.
double OptimalityGap(const ScoresByTask& s, double gamma = 1.0);

/// scipy.stats.trim_mean: drop floor(proportion·N) values from each end and average.
double TrimMean(std::vector<double> values, double proportion);

/// numpy-style percentile (linear interpolation) of unsorted values, q in [0, 100].
double Percentile(std::vector<double> values, double q);

/// A point estimate with a confidence interval.
struct Interval {
  double point = 0.0;
  double lo = 0.0;
  double hi = 0.0;
};

/// The four aggregates with intervals, in the order mean, median, iqm, optimality_gap.
struct AggregateIntervals {
  Interval mean, median, iqm, optimality_gap;
};

/// Bootstrap settings; the seed makes intervals reproducible.
struct BootstrapOptions {
  int replications = 50000;
  double confidence = 0.95;
  uint64_t seed = 0;
};

/// Percentile intervals from a stratified bootstrap: each replication resamples every task's
/// runs with replacement, keeping each task's run count. Tasks with no scores must be removed
/// by the caller.
AggregateIntervals BootstrapAggregates(const ScoresByTask& s, const BootstrapOptions& options);

}  // namespace eh::reports
