#include "reports/statistics.h"

#include <gtest/gtest.h>

#include <numeric>

namespace eh::reports {
namespace {

// Builds the by-task layout from a runs × tasks matrix given row by row.
ScoresByTask FromRows(const std::vector<std::vector<double>>& rows) {
  ScoresByTask s(rows[0].size());
  for (const auto& r : rows) {
    for (size_t t = 0; t < r.size(); ++t) s[t].push_back(r[t]);
  }
  return s;
}

// Small fixtures whose values follow from rliable's definitions by hand (docs/reports.md).
TEST(Statistics, ReferenceFixtures) {
  const auto x = FromRows({{1, 2}, {2, 2}, {1, 1}, {2, 1}});
  EXPECT_DOUBLE_EQ(Median(x), 1.5);
  EXPECT_DOUBLE_EQ(Mean(x), 1.5);
  EXPECT_DOUBLE_EQ(Iqm(x), 1.5);
  const auto y = FromRows({{1, 1}, {2, 2}, {3, 3}});
  EXPECT_DOUBLE_EQ(Median(y), 2.0);
  EXPECT_DOUBLE_EQ(Mean(y), 2.0);
  EXPECT_DOUBLE_EQ(Iqm(y), 2.0);
  std::vector<double> v(20);
  std::iota(v.begin(), v.end(), 0.0);
  EXPECT_DOUBLE_EQ(TrimMean(v, 0.1), 9.5);
}

TEST(Statistics, IqmPoolsScoresRatherThanAveragingPerTaskIqms) {
  // 8 pooled scores: drop 2 from each end, average the middle 4.
  const ScoresByTask s = {{0, 1, 2, 3}, {10, 11, 12, 100}};
  EXPECT_DOUBLE_EQ(Iqm(s), (2 + 3 + 10 + 11) / 4.0);
}

TEST(Statistics, OptimalityGapClipsAtGamma) {
  const ScoresByTask s = {{0.5, 1.5}, {0.0, 1.0}};
  EXPECT_DOUBLE_EQ(OptimalityGap(s), 1.0 - (0.5 + 1.0 + 0.0 + 1.0) / 4.0);
}

TEST(Statistics, PercentileInterpolatesLinearly) {
  EXPECT_DOUBLE_EQ(Percentile({4, 1, 3, 2}, 50), 2.5);
  EXPECT_DOUBLE_EQ(Percentile({1, 2, 3, 4, 5}, 25), 2.0);
  EXPECT_DOUBLE_EQ(Percentile({1, 2}, 100), 2.0);
}

TEST(Statistics, BootstrapIntervalsBracketThePointAndAreReproducible) {
  // arange(80) reshaped 5 × 16: lower < point < upper for every aggregate.
  std::vector<std::vector<double>> rows(5, std::vector<double>(16));
  for (int i = 0; i < 80; ++i) rows[static_cast<size_t>(i / 16)][static_cast<size_t>(i % 16)] = i;
  const auto s = FromRows(rows);
  BootstrapOptions o;
  o.replications = 2000;
  o.seed = 7;
  const auto a = BootstrapAggregates(s, o);
  for (const Interval* iv : {&a.mean, &a.median, &a.iqm, &a.optimality_gap}) {
    EXPECT_LT(iv->lo, iv->point);
    EXPECT_LT(iv->point, iv->hi);
  }
  const auto b = BootstrapAggregates(s, o);
  EXPECT_EQ(a.mean.lo, b.mean.lo);
  EXPECT_EQ(a.iqm.hi, b.iqm.hi);
  o.seed = 8;
  const auto c = BootstrapAggregates(s, o);
  EXPECT_NE(a.mean.lo, c.mean.lo);
}

TEST(Statistics, UnequalRunCountsPerTaskAreKept) {
  const ScoresByTask s = {{0.1, 0.2, 0.3}, {0.9}};
  EXPECT_DOUBLE_EQ(Mean(s), (0.2 + 0.9) / 2);
  BootstrapOptions o;
  o.replications = 500;
  const auto a = BootstrapAggregates(s, o);
  // The single-run task is always resampled to itself: the mean's spread comes from task 0.
  EXPECT_NEAR(a.mean.lo, (0.1 + 0.9) / 2, 0.05 + 1e-12);
  EXPECT_LE(a.mean.hi, (0.3 + 0.9) / 2 + 1e-12);
}

TEST(Statistics, ProbabilityOfImprovementFixture) {
  const auto x = FromRows({{1, 2}, {2, 2}, {1, 1}, {2, 1}});
  const auto y = FromRows({{1, 1}, {2, 2}, {3, 3}});
  EXPECT_NEAR(ProbabilityOfImprovement(x, y), 1.0 / 3.0, 1e-12);
  EXPECT_NEAR(ProbabilityOfImprovement(y, x), 2.0 / 3.0, 1e-12);
  EXPECT_DOUBLE_EQ(ProbabilityOfImprovement(x, x), 0.5);
  BootstrapOptions o;
  o.replications = 2000;
  const auto iv = BootstrapProbabilityOfImprovement(x, y, o);
  EXPECT_NEAR(iv.point, 1.0 / 3.0, 1e-12);
  EXPECT_LT(iv.lo, iv.point);
  EXPECT_GT(iv.hi, iv.point);
  EXPECT_GE(iv.lo, 0.0);
  EXPECT_LE(iv.hi, 1.0);
}

TEST(Statistics, EveryIntervalMethodBracketsThePointOnArange) {
  std::vector<std::vector<double>> rows(5, std::vector<double>(16));
  for (int i = 0; i < 80; ++i) rows[static_cast<size_t>(i / 16)][static_cast<size_t>(i % 16)] = i;
  const auto s = FromRows(rows);
  BootstrapOptions o;
  o.replications = 2000;
  for (auto m : {IntervalMethod::kPercentile, IntervalMethod::kBasic, IntervalMethod::kBca}) {
    o.method = m;
    const auto a = BootstrapAggregates(s, o);
    for (int k = 0; k < 4; ++k) {
      EXPECT_LT(a.at(k).lo, a.at(k).point) << AggregateName(k) << " " << ToString(m);
      EXPECT_LT(a.at(k).point, a.at(k).hi) << AggregateName(k) << " " << ToString(m);
    }
  }
  EXPECT_TRUE(ParseIntervalMethod("bca"));
  EXPECT_FALSE(ParseIntervalMethod("bcaa"));
}

TEST(Statistics, BasicIntervalReflectsThePercentileOne) {
  const ScoresByTask s = {{0.1, 0.2, 0.9, 0.4}, {0.3, 0.5, 0.6}};
  BootstrapOptions o;
  o.replications = 3000;
  const auto p = BootstrapAggregates(s, o);
  o.method = IntervalMethod::kBasic;
  const auto b = BootstrapAggregates(s, o);
  EXPECT_NEAR(b.mean.lo, 2 * p.mean.point - p.mean.hi, 1e-12);
  EXPECT_NEAR(b.mean.hi, 2 * p.mean.point - p.mean.lo, 1e-12);
}

TEST(Statistics, SeedFixesResultsIndependentlyOfReplicationCount) {
  // Replication r's stream depends on (seed, r) only: the first 1000 replications of a
  // 2000-replication run are those of a 1000-replication run.
  const ScoresByTask s = {{0.1, 0.2, 0.9, 0.4, 0.5}, {0.3, 0.5, 0.6}, {0.7, 0.8}};
  BootstrapOptions o;
  o.replications = 1000;
  o.seed = 42;
  const auto a = BootstrapAggregatesWithDistributions(s, o);
  o.replications = 2000;
  const auto b = BootstrapAggregatesWithDistributions(s, o);
  for (size_t k = 0; k < 4; ++k) {
    EXPECT_TRUE(std::equal(a.distributions[k].begin(), a.distributions[k].end(),
                           b.distributions[k].begin()));
  }
}

TEST(Statistics, ResampledIqmMatchesADirectRecomputation) {
  // The counting walk must equal trim_mean of the pooled resample; with one run per task the
  // resample is the data itself.
  const ScoresByTask s = {{0.3}, {0.1}, {0.9}, {0.5}, {0.7}, {0.2}, {0.8}};
  BootstrapOptions o;
  o.replications = 10;
  const auto a = BootstrapAggregatesWithDistributions(s, o);
  for (double v : a.distributions[kIqm]) EXPECT_DOUBLE_EQ(v, Iqm(s));
  for (double v : a.distributions[kMedian]) EXPECT_DOUBLE_EQ(v, Median(s));
  o.task_bootstrap = true;
  const auto t = BootstrapAggregates(s, o);
  EXPECT_LE(t.mean.lo, t.mean.hi);
  EXPECT_LT(t.mean.lo, t.mean.hi);  // resampling tasks now moves the mean
}

TEST(Statistics, PerformanceProfileIsStrictAndMonotone) {
  const ScoresByTask s = {{0.0, 0.5, 1.0}, {0.5, 0.5, 2.0}};
  BootstrapOptions o;
  o.replications = 500;
  const auto p = PerformanceProfile(s, {-1.0, 0.0, 0.5, 1.0, 3.0}, o);
  EXPECT_DOUBLE_EQ(p[0].fraction.point, 1.0);
  EXPECT_DOUBLE_EQ(p[1].fraction.point, 5.0 / 6.0);
  EXPECT_DOUBLE_EQ(p[2].fraction.point, 2.0 / 6.0);
  EXPECT_DOUBLE_EQ(p[3].fraction.point, 1.0 / 6.0);
  EXPECT_DOUBLE_EQ(p[4].fraction.point, 0.0);
  for (const auto& q : p) {
    EXPECT_LE(q.fraction.lo, q.fraction.point);
    EXPECT_GE(q.fraction.hi, q.fraction.point);
  }
  const auto avg = PerformanceProfile(s, {0.5}, o, /*average_score=*/true);
  EXPECT_DOUBLE_EQ(avg[0].fraction.point, 0.5);  // task means 0.5 and 1.0
}

TEST(Statistics, PerformanceProfileResamplesTasksWithTaskBootstrap) {
  // Four tasks far apart: runs within a task all lie on one side of τ = 0.5, so resampling runs
  // alone cannot move the fraction above it; resampling tasks can.
  const ScoresByTask s = {{0.00, 0.02, 0.04, 0.06, 0.08},
                          {0.30, 0.32, 0.34, 0.36, 0.38},
                          {0.60, 0.62, 0.64, 0.66, 0.68},
                          {0.90, 0.92, 0.94, 0.96, 0.98}};
  BootstrapOptions o;
  o.replications = 1000;
  o.seed = 11;
  const auto runs_only = PerformanceProfile(s, {0.5}, o);
  EXPECT_DOUBLE_EQ(runs_only[0].fraction.point, 0.5);
  EXPECT_DOUBLE_EQ(runs_only[0].fraction.lo, 0.5);
  EXPECT_DOUBLE_EQ(runs_only[0].fraction.hi, 0.5);
  o.task_bootstrap = true;
  const auto tasks = PerformanceProfile(s, {0.5}, o);
  EXPECT_DOUBLE_EQ(tasks[0].fraction.point, 0.5);  // the point does not depend on resampling
  EXPECT_LE(tasks[0].fraction.lo, 0.25);
  EXPECT_GE(tasks[0].fraction.hi, 0.75);
  // The seed fixes the resample: the same call gives the same interval; another seed may not.
  const auto again = PerformanceProfile(s, {0.5}, o);
  EXPECT_EQ(again[0].fraction.lo, tasks[0].fraction.lo);
  EXPECT_EQ(again[0].fraction.hi, tasks[0].fraction.hi);
  const auto averaged = PerformanceProfile(s, {0.5}, o, /*average_score=*/true);
  EXPECT_LT(averaged[0].fraction.lo, averaged[0].fraction.hi);
}

TEST(Statistics, ProbabilityOfImprovementResamplesTasksWithTaskBootstrap) {
  // One run per task: resampling runs redraws the same comparison every time.
  const ScoresByTask x = {{0.9}, {0.1}, {0.8}, {0.7}}, y = {{0.5}, {0.5}, {0.5}, {0.5}};
  BootstrapOptions o;
  o.replications = 1000;
  const auto runs_only = BootstrapProbabilityOfImprovement(x, y, o);
  EXPECT_DOUBLE_EQ(runs_only.point, 0.75);
  EXPECT_DOUBLE_EQ(runs_only.lo, runs_only.hi);
  o.task_bootstrap = true;
  const auto tasks = BootstrapProbabilityOfImprovement(x, y, o);
  EXPECT_DOUBLE_EQ(tasks.point, 0.75);
  EXPECT_LT(tasks.lo, tasks.point);
  EXPECT_DOUBLE_EQ(tasks.hi, 1.0);
}

TEST(Statistics, KendallTauHandlesTies) {
  EXPECT_DOUBLE_EQ(KendallTau({1, 2, 3}, {1, 2, 3}), 1.0);
  EXPECT_DOUBLE_EQ(KendallTau({1, 2, 3}, {3, 2, 1}), -1.0);
  // scipy.stats.kendalltau([1,2,2,3],[1,3,2,4]) = 0.9128709291752769 (τ-b).
  EXPECT_NEAR(KendallTau({1, 2, 2, 3}, {1, 3, 2, 4}), 0.9128709291752769, 1e-12);
  EXPECT_DOUBLE_EQ(KendallTau({1, 1}, {1, 2}), 0.0);
}

TEST(Statistics, RankingReportsHowOftenTheOrderHolds) {
  const std::vector<double> points = {0.2, 0.8, 0.5};
  const std::vector<double> d0 = {0.2, 0.2, 0.6, 0.2}, d1 = {0.8, 0.8, 0.8, 0.4},
                            d2 = {0.5, 0.5, 0.5, 0.5};
  const auto r = RankWithBootstrap(points, {&d0, &d1, &d2});
  ASSERT_EQ(r.order, (std::vector<size_t>{1, 2, 0}));
  EXPECT_DOUBLE_EQ(r.p_order_holds, 0.5);  // replication 2: 0 beats 2; replication 3: 2 beats 1
  EXPECT_DOUBLE_EQ(r.p_above_next[0], 0.75);
  EXPECT_DOUBLE_EQ(r.p_above_next[1], 0.75);
  EXPECT_DOUBLE_EQ(r.p_above_next[2], 1.0);
  EXPECT_DOUBLE_EQ(r.p_best[1], 0.75);
  EXPECT_DOUBLE_EQ(r.p_best[2], 0.25);
  const auto g = RankWithBootstrap(points, {&d0, &d1, &d2}, /*lower_is_better=*/true);
  EXPECT_EQ(g.order, (std::vector<size_t>{0, 2, 1}));
  const auto tau = BootstrapKendallTau(points, {&d0, &d1, &d2}, points, {&d0, &d1, &d2}, 0.95);
  EXPECT_DOUBLE_EQ(tau.point, 1.0);
  EXPECT_DOUBLE_EQ(tau.lo, 1.0);
}

}  // namespace
}  // namespace eh::reports
