// Aggregate metrics over a runs × tasks score matrix, their stratified-bootstrap intervals,
// performance profiles, probability of improvement, rankings and rank correlation (rliable's
// semantics, restated in docs/reports.md, with its known faults fixed: the seed really fixes the
// results, BCa acceleration is per statistic, unequal run counts are kept).
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "common/enum_names.h"
#include "common/status.h"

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

/// The four aggregates, indexable in this order everywhere (distributions, JSON).
enum Aggregate { kMean = 0, kMedian = 1, kIqm = 2, kOptimalityGap = 3 };

/// Stable names of the aggregates ("mean", "median", "iqm", "optimality_gap").
const char* AggregateName(int aggregate);

/// All four aggregates of one matrix, in Aggregate order.
std::array<double, 4> Aggregates(const ScoresByTask& s);

/// How a bootstrap distribution becomes an interval.
enum class IntervalMethod {
  kPercentile,  ///< quantiles of the bootstrap distribution (rliable's default)
  kBasic,       ///< reflected quantiles: [2θ − q_hi, 2θ − q_lo]
  kBca,         ///< bias-corrected and accelerated (scipy's default), jackknife per statistic
};

/// The methods' names, as `--interval` and the JSON report spell them.
inline constexpr auto kIntervalMethodNames =
    MakeEnumNames<IntervalMethod>("interval method",
                                  {{IntervalMethod::kPercentile, "percentile"},
                                   {IntervalMethod::kBasic, "basic"},
                                   {IntervalMethod::kBca, "bca"}},
                                  "percentile");

/// "percentile", "basic" or "bca".
std::string ToString(IntervalMethod m);

/// Parses the text form; unknown values get a "did you mean" error.
Result<IntervalMethod> ParseIntervalMethod(const std::string& s);

/// A point estimate with a confidence interval.
struct Interval {
  double point = 0.0;
  double lo = 0.0;
  double hi = 0.0;
  /// False where the data has nothing to resample (one run per task, tasks not resampled): only
  /// the point is known, and lo/hi (equal to it) must not be shown as an interval.
  bool has_ci = true;
};

/// The four aggregates with intervals.
struct AggregateIntervals {
  Interval mean, median, iqm, optimality_gap;

  /// The interval of one aggregate by Aggregate index.
  const Interval& at(int aggregate) const;
  /// Mutable access by Aggregate index.
  Interval& at(int aggregate);
};

/// Bootstrap settings; the seed alone fixes every resample (one counter-based stream per
/// replication, so results do not depend on evaluation order or thread count).
struct BootstrapOptions {
  int replications = 50000;
  double confidence = 0.95;
  uint64_t seed = 0;
  IntervalMethod method = IntervalMethod::kPercentile;
  bool task_bootstrap = false;  ///< also resample tasks with replacement
};

/// Intervals plus the bootstrap distributions they came from (for rankings and τ intervals).
struct AggregateBootstrap {
  AggregateIntervals intervals;
  std::array<std::vector<double>, 4> distributions;  ///< replications values per Aggregate
};

/// Stratified bootstrap of the four aggregates: each replication resamples every task's runs
/// with replacement, keeping each task's run count. Every task must have at least one score.
AggregateBootstrap BootstrapAggregatesWithDistributions(const ScoresByTask& s,
                                                        const BootstrapOptions& options);

/// BootstrapAggregatesWithDistributions without the distributions.
AggregateIntervals BootstrapAggregates(const ScoresByTask& s, const BootstrapOptions& options);

/// An interval from a bootstrap distribution by `method`; `acceleration` is used by BCa only.
/// BCa falls back to percentile where its bias correction is infinite (degenerate data).
Interval IntervalFromDistribution(double point, std::vector<double> distribution, double confidence,
                                  IntervalMethod method, double acceleration = 0.0);

/// BCa's jackknife acceleration for each aggregate: every run left out in turn within its task
/// (tasks with one run contribute nothing), combined over tasks as scipy does for k samples.
std::array<double, 4> JackknifeAcceleration(const ScoresByTask& s);

/// One point of a performance profile.
struct ProfilePoint {
  double tau = 0.0;
  Interval fraction;  ///< fraction of scores > tau, with a percentile interval
};

/// Performance profile: fraction of all run scores > tau (strict) at each tau, or with
/// `average_score` the fraction of per-task run means > tau; percentile intervals from the same
/// stratified bootstrap as the aggregates (runs within tasks, and tasks too with
/// `options.task_bootstrap`). `options.method` is ignored.
std::vector<ProfilePoint> PerformanceProfile(const ScoresByTask& s, const std::vector<double>& taus,
                                             const BootstrapOptions& options,
                                             bool average_score = false);

/// P(X > Y): per task U/(n_x·n_y) (Mann–Whitney, ties count ½), averaged over tasks.
/// x and y must list the same tasks in the same order.
double ProbabilityOfImprovement(const ScoresByTask& x, const ScoresByTask& y);

/// P(X > Y) with a percentile interval from resampling each task's runs of x and y independently;
/// with `options.task_bootstrap` each replication first draws the tasks with replacement (the
/// same draws for x and y, whose tasks are paired). `options.method` is ignored.
Interval BootstrapProbabilityOfImprovement(const ScoresByTask& x, const ScoresByTask& y,
                                           const BootstrapOptions& options);

/// Kendall τ-b between two paired score lists (ties handled as scipy.stats.kendalltau); 0 when
/// either list is constant.
double KendallTau(const std::vector<double>& a, const std::vector<double>& b);

/// An ordering of candidates by a point estimate, with how often the bootstrap agrees.
struct Ranking {
  std::vector<size_t> order;         ///< candidate indices, best first
  double p_order_holds = 0.0;        ///< fraction of replications with exactly this order
  std::vector<double> p_above_next;  ///< per position: P(rank k beats rank k+1); last is 1
  std::vector<double> p_best;        ///< per candidate (input order): P(it is first)
};

/// Ranks candidates by `points` (higher first unless `lower_is_better`), using replication r of
/// every distribution together (they must have equal length; independent per candidate).
Ranking RankWithBootstrap(const std::vector<double>& points,
                          const std::vector<const std::vector<double>*>& distributions,
                          bool lower_is_better = false);

/// Kendall τ between two candidates' rankings in two cells with a percentile interval: the point
/// uses the point estimates, replication r uses replication r of every distribution.
Interval BootstrapKendallTau(const std::vector<double>& points_a,
                             const std::vector<const std::vector<double>*>& dist_a,
                             const std::vector<double>& points_b,
                             const std::vector<const std::vector<double>*>& dist_b,
                             double confidence);

}  // namespace eh::reports
