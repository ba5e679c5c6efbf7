#include "reports/statistics.h"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <random>

namespace eh::reports {
namespace {

std::vector<double> TaskMeans(const ScoresByTask& s) {
  std::vector<double> m;
  m.reserve(s.size());
  for (const auto& runs : s) {
    m.push_back(std::accumulate(runs.begin(), runs.end(), 0.0) / static_cast<double>(runs.size()));
  }
  return m;
}

std::vector<double> Pooled(const ScoresByTask& s) {
  std::vector<double> all;
  for (const auto& runs : s) all.insert(all.end(), runs.begin(), runs.end());
  return all;
}

}  // namespace

double Mean(const ScoresByTask& s) {
  const auto m = TaskMeans(s);
  return std::accumulate(m.begin(), m.end(), 0.0) / static_cast<double>(m.size());
}

double Median(const ScoresByTask& s) {
  auto m = TaskMeans(s);
  std::sort(m.begin(), m.end());
  const size_t n = m.size();
  return n % 2 ? m[n / 2] : 0.5 * (m[n / 2 - 1] + m[n / 2]);
}

double TrimMean(std::vector<double> values, double proportion) {
  std::sort(values.begin(), values.end());
  const size_t cut =
      static_cast<size_t>(std::floor(proportion * static_cast<double>(values.size())));
  const auto first = values.begin() + static_cast<std::ptrdiff_t>(cut);
  const auto last = values.end() - static_cast<std::ptrdiff_t>(cut);
  return std::accumulate(first, last, 0.0) / static_cast<double>(last - first);
}

double Iqm(const ScoresByTask& s) { return TrimMean(Pooled(s), 0.25); }

double OptimalityGap(const ScoresByTask& s, double gamma) {
  const auto all = Pooled(s);
  double sum = 0.0;
  for (double x : all) sum += std::min(x, gamma);
  return gamma - sum / static_cast<double>(all.size());
}

double Percentile(std::vector<double> values, double q) {
  std::sort(values.begin(), values.end());
  const double pos = q / 100.0 * static_cast<double>(values.size() - 1);
  const size_t lo = static_cast<size_t>(std::floor(pos));
  const size_t hi = std::min(lo + 1, values.size() - 1);
  const double frac = pos - static_cast<double>(lo);
  return values[lo] + frac * (values[hi] - values[lo]);
}

AggregateIntervals BootstrapAggregates(const ScoresByTask& s, const BootstrapOptions& options) {
  AggregateIntervals out;
  out.mean.point = Mean(s);
  out.median.point = Median(s);
  out.iqm.point = Iqm(s);
  out.optimality_gap.point = OptimalityGap(s);
  const int reps = std::max(1, options.replications);
  std::vector<double> mean(static_cast<size_t>(reps)), median(mean.size()), iqm(mean.size()),
      og(mean.size());
  std::mt19937_64 rng(options.seed);
  ScoresByTask sample(s.size());
  for (size_t t = 0; t < s.size(); ++t) sample[t].resize(s[t].size());
  for (int r = 0; r < reps; ++r) {
    for (size_t t = 0; t < s.size(); ++t) {
      std::uniform_int_distribution<size_t> pick(0, s[t].size() - 1);
      for (auto& x : sample[t]) x = s[t][pick(rng)];
    }
    const auto i = static_cast<size_t>(r);
    mean[i] = Mean(sample);
    median[i] = Median(sample);
    iqm[i] = Iqm(sample);
    og[i] = OptimalityGap(sample);
  }
  const double alpha = (1.0 - options.confidence) / 2.0 * 100.0;
  auto fill = [&](Interval* iv, const std::vector<double>& dist) {
    iv->lo = Percentile(dist, alpha);
    iv->hi = Percentile(dist, 100.0 - alpha);
  };
  fill(&out.mean, mean);
  fill(&out.median, median);
  fill(&out.iqm, iqm);
  fill(&out.optimality_gap, og);
  return out;
}

}  // namespace eh::reports
