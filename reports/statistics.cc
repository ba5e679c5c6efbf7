#include "reports/statistics.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>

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

double MedianInPlace(double* first, size_t n) {
  double* mid = first + n / 2;
  std::nth_element(first, mid, first + n);
  if (n % 2) return *mid;
  const double upper = *mid;
  const double lower = *std::max_element(first, mid);
  return 0.5 * (lower + upper);
}

__extension__ using U128 = unsigned __int128;  // GCC/Clang builtin; only for a 64×32 multiply

// SplitMix64 (Steele et al. 2014): a counter-based generator, so replication r's stream is a
// pure function of (seed, r) and can be produced in any order.
struct SplitMix64 {
  uint64_t state;
  uint64_t Next() {
    uint64_t z = (state += 0x9e3779b97f4a7c15ULL);
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
    return z ^ (z >> 31);
  }
  // Lemire's multiply-shift: uniform in [0, n) up to a bias below n / 2^64.
  uint32_t Below(uint32_t n) {
    return static_cast<uint32_t>((static_cast<U128>(Next()) * n) >> 64);
  }
};

SplitMix64 StreamFor(uint64_t seed, uint64_t replication) {
  SplitMix64 mix{seed ^ 0x6a09e667f3bcc909ULL};
  const uint64_t base = mix.Next();
  SplitMix64 s{base + replication * 0xd1b54a32d192ed03ULL};
  s.state = s.Next();  // decorrelate neighbouring counters
  return s;
}

// The matrix laid out for resampling: task-major flat values, each value's rank in the pooled
// sort, and the pooled values in sorted order. A replication is a vector of counts per sorted
// position, so the IQM and the optimality gap need one linear walk and no sort.
class Resampler {
 public:
  explicit Resampler(const ScoresByTask& s) : tasks_(s.size()) {
    for (const auto& runs : s) {
      offset_.push_back(static_cast<uint32_t>(flat_.size()));
      size_.push_back(static_cast<uint32_t>(runs.size()));
      flat_.insert(flat_.end(), runs.begin(), runs.end());
    }
    const size_t n = flat_.size();
    std::vector<uint32_t> order(n);
    std::iota(order.begin(), order.end(), 0u);
    std::stable_sort(order.begin(), order.end(),
                     [&](uint32_t a, uint32_t b) { return flat_[a] < flat_[b]; });
    rank_.resize(n);
    sorted_.resize(n);
    for (size_t r = 0; r < n; ++r) {
      rank_[order[r]] = static_cast<uint32_t>(r);
      sorted_[r] = flat_[order[r]];
    }
    counts_.assign(n, 0);
    slot_means_.resize(tasks_);
  }

  // One replication: every slot (a task, or a resampled task) draws its task's run count.
  std::array<double, 4> Replicate(SplitMix64& rng, bool task_bootstrap, double gamma) {
    uint64_t total = 0;
    double clipped = 0.0;
    for (size_t slot = 0; slot < tasks_; ++slot) {
      const size_t t = task_bootstrap ? rng.Below(static_cast<uint32_t>(tasks_)) : slot;
      const uint32_t off = offset_[t], n = size_[t];
      double sum = 0.0;
      for (uint32_t k = 0; k < n; ++k) {
        const uint32_t i = off + rng.Below(n);
        const double v = flat_[i];
        sum += v;
        clipped += std::min(v, gamma);
        ++counts_[rank_[i]];
      }
      slot_means_[slot] = sum / n;
      total += n;
    }
    std::array<double, 4> out{};
    out[kMean] =
        std::accumulate(slot_means_.begin(), slot_means_.end(), 0.0) / static_cast<double>(tasks_);
    out[kMedian] = MedianInPlace(slot_means_.data(), tasks_);
    out[kOptimalityGap] = gamma - clipped / static_cast<double>(total);
    // Trimmed mean over ranks [cut, total − cut) of the resampled pool; zeroes counts as it goes.
    const uint64_t cut = total / 4, keep_end = total - cut;
    uint64_t cum = 0;
    double trimmed = 0.0;
    for (size_t p = 0, n = sorted_.size(); p < n; ++p) {
      const uint32_t c = counts_[p];
      if (!c) continue;
      counts_[p] = 0;
      const uint64_t lo = std::max(cum, cut), hi = std::min(cum + c, keep_end);
      if (hi > lo) trimmed += static_cast<double>(hi - lo) * sorted_[p];
      cum += c;
    }
    out[kIqm] = trimmed / static_cast<double>(keep_end - cut);
    return out;
  }

 private:
  size_t tasks_;
  std::vector<double> flat_, sorted_, slot_means_;
  std::vector<uint32_t> offset_, size_, rank_, counts_;
};

// Standard normal CDF and its inverse (Acklam's rational approximation, one Halley step).
double NormCdf(double x) { return 0.5 * std::erfc(-x / std::sqrt(2.0)); }

double NormQuantile(double p) {
  if (p <= 0.0) return -std::numeric_limits<double>::infinity();
  if (p >= 1.0) return std::numeric_limits<double>::infinity();
  static const double a[] = {-3.969683028665376e+01, 2.209460984245205e+02,  -2.759285104469687e+02,
                             1.383577518672690e+02,  -3.066479806614716e+01, 2.506628277459239e+00};
  static const double b[] = {-5.447609879822406e+01, 1.615858368580409e+02, -1.556989798598866e+02,
                             6.680131188771972e+01, -1.328068155288572e+01};
  static const double c[] = {-7.784894002430293e-03, -3.223964580411365e-01, -2.400758277161838e+00,
                             -2.549732539343734e+00, 4.374664141464968e+00,  2.938163982698783e+00};
  static const double d[] = {7.784695709041462e-03, 3.224671290700398e-01, 2.445134137142996e+00,
                             3.754408661907416e+00};
  const double plow = 0.02425;
  double x;
  if (p < plow) {
    const double q = std::sqrt(-2 * std::log(p));
    x = (((((c[0] * q + c[1]) * q + c[2]) * q + c[3]) * q + c[4]) * q + c[5]) /
        ((((d[0] * q + d[1]) * q + d[2]) * q + d[3]) * q + 1);
  } else if (p > 1 - plow) {
    const double q = std::sqrt(-2 * std::log(1 - p));
    x = -(((((c[0] * q + c[1]) * q + c[2]) * q + c[3]) * q + c[4]) * q + c[5]) /
        ((((d[0] * q + d[1]) * q + d[2]) * q + d[3]) * q + 1);
  } else {
    const double q = p - 0.5, r = q * q;
    x = (((((a[0] * r + a[1]) * r + a[2]) * r + a[3]) * r + a[4]) * r + a[5]) * q /
        (((((b[0] * r + b[1]) * r + b[2]) * r + b[3]) * r + b[4]) * r + 1);
  }
  const double e = NormCdf(x) - p;
  const double u = e * std::sqrt(2 * M_PI) * std::exp(x * x / 2);
  return x - u / (1 + x * u / 2);
}

// Linear-interpolation quantile (numpy's default) that only partially orders `v`.
double QuantileInPlace(std::vector<double>& v, double q) {
  const double pos = q * static_cast<double>(v.size() - 1);
  const size_t lo = static_cast<size_t>(std::floor(pos));
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(lo), v.end());
  const double at_lo = v[lo];
  if (lo + 1 >= v.size()) return at_lo;
  const double at_hi = *std::min_element(v.begin() + static_cast<std::ptrdiff_t>(lo) + 1, v.end());
  return at_lo + (pos - static_cast<double>(lo)) * (at_hi - at_lo);
}

// One stratified resample of `s` into `sample` (same shape as `s` on entry): slot k is task k,
// or with `task_bootstrap` a task drawn with replacement, and holds as many runs, drawn with
// replacement from that task, as the task has. The draws come in Resampler::Replicate's order.
void ResampleInto(const ScoresByTask& s, bool task_bootstrap, SplitMix64& rng,
                  ScoresByTask* sample) {
  const auto tasks = static_cast<uint32_t>(s.size());
  for (size_t slot = 0; slot < s.size(); ++slot) {
    const auto& runs = s[task_bootstrap ? rng.Below(tasks) : slot];
    auto& out = (*sample)[slot];
    out.resize(runs.size());
    const auto n = static_cast<uint32_t>(runs.size());
    for (auto& x : out) x = runs[rng.Below(n)];
  }
}

std::vector<size_t> OrderBy(const std::vector<double>& values, bool lower_is_better) {
  std::vector<size_t> order(values.size());
  std::iota(order.begin(), order.end(), size_t{0});
  std::stable_sort(order.begin(), order.end(), [&](size_t a, size_t b) {
    return lower_is_better ? values[a] < values[b] : values[a] > values[b];
  });
  return order;
}

}  // namespace

double Mean(const ScoresByTask& s) {
  const auto m = TaskMeans(s);
  return std::accumulate(m.begin(), m.end(), 0.0) / static_cast<double>(m.size());
}

double Median(const ScoresByTask& s) {
  auto m = TaskMeans(s);
  return MedianInPlace(m.data(), m.size());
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
  return QuantileInPlace(values, q / 100.0);
}

const char* AggregateName(int aggregate) {
  static const char* kNames[] = {"mean", "median", "iqm", "optimality_gap"};
  return kNames[aggregate];
}

std::array<double, 4> Aggregates(const ScoresByTask& s) {
  return {Mean(s), Median(s), Iqm(s), OptimalityGap(s)};
}

std::string ToString(IntervalMethod m) { return kIntervalMethodNames.ToString(m); }

Result<IntervalMethod> ParseIntervalMethod(const std::string& s) {
  return kIntervalMethodNames.Parse(s);
}

const Interval& AggregateIntervals::at(int aggregate) const {
  const Interval* all[] = {&mean, &median, &iqm, &optimality_gap};
  return *all[aggregate];
}

Interval& AggregateIntervals::at(int aggregate) {
  Interval* all[] = {&mean, &median, &iqm, &optimality_gap};
  return *all[aggregate];
}

Interval IntervalFromDistribution(double point, std::vector<double> d, double confidence,
                                  IntervalMethod method, double acceleration) {
  Interval iv;
  iv.point = point;
  const double alpha = (1.0 - confidence) / 2.0;
  double q_lo = alpha, q_hi = 1.0 - alpha;
  if (method == IntervalMethod::kBca) {
    // scipy.stats.bootstrap: z0 from the share of replications below the point (ties ½).
    size_t below = 0, at_or_below = 0;
    for (double x : d) {
      below += x < point;
      at_or_below += x <= point;
    }
    const double share =
        static_cast<double>(below + at_or_below) / (2.0 * static_cast<double>(d.size()));
    const double z0 = NormQuantile(share);
    if (std::isfinite(z0)) {
      auto adjust = [&](double q) {
        const double z = z0 + NormQuantile(q);
        return NormCdf(z0 + z / (1.0 - acceleration * z));
      };
      q_lo = adjust(alpha);
      q_hi = adjust(1.0 - alpha);
    }
  }
  const double lo = QuantileInPlace(d, q_lo);
  const double hi = QuantileInPlace(d, q_hi);
  if (method == IntervalMethod::kBasic) {
    iv.lo = 2.0 * point - hi;
    iv.hi = 2.0 * point - lo;
  } else {
    iv.lo = lo;
    iv.hi = hi;
  }
  return iv;
}

std::array<double, 4> JackknifeAcceleration(const ScoresByTask& s) {
  std::array<double, 4> num{}, den{};
  ScoresByTask left_out = s;
  for (size_t t = 0; t < s.size(); ++t) {
    const size_t n = s[t].size();
    if (n < 2) continue;
    std::vector<std::array<double, 4>> theta(n);
    for (size_t i = 0; i < n; ++i) {
      left_out[t] = s[t];
      left_out[t].erase(left_out[t].begin() + static_cast<std::ptrdiff_t>(i));
      theta[i] = Aggregates(left_out);
    }
    left_out[t] = s[t];
    const double dn = static_cast<double>(n);
    for (int a = 0; a < 4; ++a) {
      double dot = 0.0;
      for (const auto& th : theta) dot += th[static_cast<size_t>(a)];
      dot /= dn;
      double u2 = 0.0, u3 = 0.0;
      for (const auto& th : theta) {
        const double u = (dn - 1.0) * (dot - th[static_cast<size_t>(a)]);
        u2 += u * u;
        u3 += u * u * u;
      }
      num[static_cast<size_t>(a)] += u3 / (dn * dn * dn);
      den[static_cast<size_t>(a)] += u2 / (dn * dn);
    }
  }
  std::array<double, 4> accel{};
  for (size_t a = 0; a < 4; ++a) {
    accel[a] = den[a] > 0.0 ? num[a] / (6.0 * std::pow(den[a], 1.5)) : 0.0;
  }
  return accel;
}

AggregateBootstrap BootstrapAggregatesWithDistributions(const ScoresByTask& s,
                                                        const BootstrapOptions& options) {
  AggregateBootstrap out;
  const auto points = Aggregates(s);
  const size_t reps = static_cast<size_t>(std::max(1, options.replications));
  for (auto& d : out.distributions) d.resize(reps);
  Resampler resampler(s);
  for (size_t r = 0; r < reps; ++r) {
    SplitMix64 rng = StreamFor(options.seed, r);
    const auto v = resampler.Replicate(rng, options.task_bootstrap, 1.0);
    for (size_t a = 0; a < 4; ++a) out.distributions[a][r] = v[a];
  }
  std::array<double, 4> accel{};
  if (options.method == IntervalMethod::kBca) accel = JackknifeAcceleration(s);
  for (int a = 0; a < 4; ++a) {
    const auto i = static_cast<size_t>(a);
    out.intervals.at(a) = IntervalFromDistribution(points[i], out.distributions[i],
                                                   options.confidence, options.method, accel[i]);
  }
  return out;
}

AggregateIntervals BootstrapAggregates(const ScoresByTask& s, const BootstrapOptions& options) {
  return BootstrapAggregatesWithDistributions(s, options).intervals;
}

std::vector<ProfilePoint> PerformanceProfile(const ScoresByTask& s, const std::vector<double>& taus,
                                             const BootstrapOptions& options, bool average_score) {
  auto fractions = [&](const ScoresByTask& m, std::vector<double>* out) {
    std::vector<double> values = average_score ? TaskMeans(m) : Pooled(m);
    std::sort(values.begin(), values.end());
    for (size_t k = 0; k < taus.size(); ++k) {
      const auto above = values.end() - std::upper_bound(values.begin(), values.end(), taus[k]);
      (*out)[k] = static_cast<double>(above) / static_cast<double>(values.size());
    }
  };
  std::vector<double> point(taus.size());
  fractions(s, &point);
  const size_t reps = static_cast<size_t>(std::max(1, options.replications));
  std::vector<std::vector<double>> dist(taus.size(), std::vector<double>(reps));
  ScoresByTask sample = s;
  std::vector<double> row(taus.size());
  for (size_t r = 0; r < reps; ++r) {
    SplitMix64 rng = StreamFor(options.seed, r);
    ResampleInto(s, options.task_bootstrap, rng, &sample);
    fractions(sample, &row);
    for (size_t k = 0; k < taus.size(); ++k) dist[k][r] = row[k];
  }
  std::vector<ProfilePoint> out(taus.size());
  for (size_t k = 0; k < taus.size(); ++k) {
    out[k].tau = taus[k];
    out[k].fraction = IntervalFromDistribution(point[k], std::move(dist[k]), options.confidence,
                                               IntervalMethod::kPercentile);
  }
  return out;
}

double ProbabilityOfImprovement(const ScoresByTask& x, const ScoresByTask& y) {
  double total = 0.0;
  for (size_t t = 0; t < x.size(); ++t) {
    double u = 0.0;
    for (double a : x[t]) {
      for (double b : y[t]) u += a > b ? 1.0 : (a == b ? 0.5 : 0.0);
    }
    total += u / static_cast<double>(x[t].size() * y[t].size());
  }
  return total / static_cast<double>(x.size());
}

Interval BootstrapProbabilityOfImprovement(const ScoresByTask& x, const ScoresByTask& y,
                                           const BootstrapOptions& options) {
  // cmp[t][i·n_y + j] = 1, ½ or 0 for x_i vs y_j; a replication only re-weights it by counts.
  std::vector<std::vector<double>> cmp(x.size());
  for (size_t t = 0; t < x.size(); ++t) {
    for (double a : x[t]) {
      for (double b : y[t]) cmp[t].push_back(a > b ? 1.0 : (a == b ? 0.5 : 0.0));
    }
  }
  const size_t reps = static_cast<size_t>(std::max(1, options.replications));
  std::vector<double> dist(reps);
  std::vector<uint32_t> cx, cy;
  for (size_t r = 0; r < reps; ++r) {
    SplitMix64 rng = StreamFor(options.seed, r);
    double total = 0.0;
    for (size_t slot = 0; slot < x.size(); ++slot) {
      const size_t t = options.task_bootstrap ? rng.Below(static_cast<uint32_t>(x.size())) : slot;
      const auto nx = static_cast<uint32_t>(x[t].size()), ny = static_cast<uint32_t>(y[t].size());
      cx.assign(nx, 0);
      cy.assign(ny, 0);
      for (uint32_t k = 0; k < nx; ++k) ++cx[rng.Below(nx)];
      for (uint32_t k = 0; k < ny; ++k) ++cy[rng.Below(ny)];
      double u = 0.0;
      for (uint32_t i = 0; i < nx; ++i) {
        if (!cx[i]) continue;
        double row = 0.0;
        for (uint32_t j = 0; j < ny; ++j) row += cy[j] * cmp[t][i * ny + j];
        u += cx[i] * row;
      }
      total += u / (static_cast<double>(nx) * ny);
    }
    dist[r] = total / static_cast<double>(x.size());
  }
  return IntervalFromDistribution(ProbabilityOfImprovement(x, y), std::move(dist),
                                  options.confidence, IntervalMethod::kPercentile);
}

double KendallTau(const std::vector<double>& a, const std::vector<double>& b) {
  double concordant = 0, discordant = 0, ties_a = 0, ties_b = 0;
  for (size_t i = 0; i < a.size(); ++i) {
    for (size_t j = i + 1; j < a.size(); ++j) {
      const double da = a[i] - a[j], db = b[i] - b[j];
      if (da == 0 && db == 0) continue;
      if (da == 0) {
        ++ties_a;
      } else if (db == 0) {
        ++ties_b;
      } else if ((da > 0) == (db > 0)) {
        ++concordant;
      } else {
        ++discordant;
      }
    }
  }
  const double denom =
      std::sqrt((concordant + discordant + ties_a) * (concordant + discordant + ties_b));
  return denom > 0 ? (concordant - discordant) / denom : 0.0;
}

Ranking RankWithBootstrap(const std::vector<double>& points,
                          const std::vector<const std::vector<double>*>& distributions,
                          bool lower_is_better) {
  Ranking out;
  out.order = OrderBy(points, lower_is_better);
  const size_t k = points.size();
  out.p_above_next.assign(k, 1.0);
  out.p_best.assign(k, 0.0);
  if (k == 0) return out;
  const size_t reps = distributions.empty() ? 0 : distributions[0]->size();
  std::vector<double> holds_pair(k, 0.0);
  size_t holds = 0;
  auto better = [&](double u, double v) { return lower_is_better ? u < v : u > v; };
  for (size_t r = 0; r < reps; ++r) {
    bool all = true;
    for (size_t p = 0; p + 1 < k; ++p) {
      const bool ok =
          better((*distributions[out.order[p]])[r], (*distributions[out.order[p + 1]])[r]);
      holds_pair[p] += ok;
      all = all && ok;
    }
    holds += all;
    size_t best = 0;
    for (size_t c = 1; c < k; ++c) {
      if (better((*distributions[c])[r], (*distributions[best])[r])) best = c;
    }
    out.p_best[best] += 1.0;
  }
  if (reps == 0) return out;
  const double dr = static_cast<double>(reps);
  out.p_order_holds = static_cast<double>(holds) / dr;
  for (size_t p = 0; p + 1 < k; ++p) out.p_above_next[p] = holds_pair[p] / dr;
  for (auto& p : out.p_best) p /= dr;
  return out;
}

Interval BootstrapKendallTau(const std::vector<double>& points_a,
                             const std::vector<const std::vector<double>*>& dist_a,
                             const std::vector<double>& points_b,
                             const std::vector<const std::vector<double>*>& dist_b,
                             double confidence) {
  const size_t reps = dist_a.empty() ? 0 : std::min(dist_a[0]->size(), dist_b[0]->size());
  std::vector<double> dist(std::max<size_t>(reps, 1), KendallTau(points_a, points_b));
  std::vector<double> a(points_a.size()), b(points_b.size());
  for (size_t r = 0; r < reps; ++r) {
    for (size_t c = 0; c < a.size(); ++c) {
      a[c] = (*dist_a[c])[r];
      b[c] = (*dist_b[c])[r];
    }
    dist[r] = KendallTau(a, b);
  }
  return IntervalFromDistribution(KendallTau(points_a, points_b), std::move(dist), confidence,
                                  IntervalMethod::kPercentile);
}

}  // namespace eh::reports
