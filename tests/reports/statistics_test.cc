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

// Fixtures from shared/reference/statistics.md (the reference library's own tests).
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

}  // namespace
}  // namespace eh::reports
