// Each report cell's agent rows: a variant's counts and per-task scores, its aggregates,
// performance profile and learning curve, the warnings about it (said once for the cell when
// they hold for every agent), the cell's own warnings, and each task row's raw returns.
#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <map>
#include <set>
#include <string>
#include <utility>
#include <vector>

#include "categories/tasks.h"
#include "reports/report_internal.h"

namespace eh::reports::internal {
namespace {

constexpr int kMinRuns = 5;   // per task, below which intervals are unreliable
constexpr int kMinTasks = 3;  // per cell
constexpr int kProfilePoints = 41;

// One warning about one agent before it is said: `shared` states what holds (the same words for
// every agent it holds for), `detail` the agent's own numbers.
struct PendingWarning {
  std::string kind;
  std::string shared;
  std::string detail;
};

// The warning's words, with the agent's own numbers in parentheses when it has any.
std::string WithDetail(const std::string& shared, const std::string& detail) {
  return detail.empty() ? shared : fmt::format("{} ({})", shared, detail);
}

// "5 per task", or "3–5 per task" when the counts differ between tasks.
std::string PerTask(int lo, int hi) {
  return lo == hi ? fmt::format("{} per task", lo) : fmt::format("{}–{} per task", lo, hi);
}

// The warnings about one agent of a cell; `one_run_note`: the agent has one run on each task
// beside agents that have more, so its own intervals are withheld.
std::vector<PendingWarning> AgentWarnings(const AgentRow& ar, const std::set<int64_t>& budgets,
                                          bool one_run_note) {
  std::vector<PendingWarning> w;
  if (budgets.size() > 1) {
    w.push_back({"budgets", "runs with different step budgets are pooled",
                 fmt::format("steps {}", fmt::join(budgets, ", "))});
  }
  if (ar.n_runs > 0 && ar.min_runs_per_task < kMinRuns) {
    // The same words whatever the counts (they are the detail), so agents share the warning.
    w.push_back({"few_runs",
                 fmt::format("fewer than {} runs {}: intervals over runs are unreliable", kMinRuns,
                             ar.max_runs_per_task < kMinRuns ? "per task" : "on some task"),
                 PerTask(ar.min_runs_per_task, ar.max_runs_per_task)});
  }
  if (one_run_note) {
    w.push_back({"one_run",
                 "one run on each task (no within-task variation): its intervals are "
                 "unavailable; --task-bootstrap resamples tasks instead",
                 ""});
  }
  if (ar.min_runs_per_task != ar.max_runs_per_task) {
    w.push_back({"unequal_runs",
                 "unequal run counts per task: each task keeps its own count in the bootstrap; "
                 "mean and median weigh tasks equally, IQM pools runs",
                 PerTask(ar.min_runs_per_task, ar.max_runs_per_task)});
  }
  if (ar.n_tasks > 0 && ar.n_tasks < kMinTasks) {
    w.push_back({"few_tasks", fmt::format("fewer than {} tasks in this cell", kMinTasks),
                 fmt::format("{} task(s)", ar.n_tasks)});
  }
  if (ar.n_failed > 0) {
    w.push_back({"failed", "failed runs excluded", fmt::format("{}", ar.n_failed)});
  }
  if (ar.n_invalid > 0) {
    w.push_back(
        {"invalid", "runs with a non-finite score excluded", fmt::format("{}", ar.n_invalid)});
  }
  if (ar.n_unfinished > 0) {
    w.push_back({"unfinished", "unfinished runs not counted", fmt::format("{}", ar.n_unfinished)});
  }
  if (ar.n_imported > 0) {
    const std::string sources = fmt::format("{}", fmt::join(ar.sources, "; "));
    if (ar.n_imported == ar.n_runs) {
      w.push_back({"imported", "all runs are imported", sources});
    } else {
      w.push_back({"imported", "some runs are imported",
                   fmt::format("{} of {}: {}", ar.n_imported, ar.n_runs, sources)});
    }
  }
  return w;
}

// Says each warning that holds for every agent of the cell (same kind, same words) once in the
// cell's warnings, naming the agents, and the others with their agent: an imported table of
// eight agents gets one "fewer than 5 runs per task", not eight.
void SayWarnings(CategoryRow* row, const std::vector<std::vector<PendingWarning>>& pending) {
  const size_t n = row->agents.size();
  std::set<std::string> merged;
  for (size_t k = 0; n >= 2 && k < pending[0].size(); ++k) {
    const PendingWarning& w = pending[0][k];
    std::vector<std::string> details;
    for (size_t i = 0; i < n; ++i) {
      auto it = std::find_if(pending[i].begin(), pending[i].end(), [&](const PendingWarning& x) {
        return x.kind == w.kind && x.shared == w.shared;
      });
      if (it == pending[i].end()) break;
      details.push_back(it->detail);
    }
    if (details.size() != n) continue;
    std::vector<std::string> names;
    for (const auto& a : row->agents) names.push_back(a.agent);
    std::string detail;
    if (std::all_of(details.begin(), details.end(),
                    [&](const auto& d) { return d == details[0]; })) {
      detail = details[0];
    } else {
      std::vector<std::string> each;
      for (size_t i = 0; i < n; ++i) each.push_back(names[i] + ": " + details[i]);
      detail = fmt::format("{}", fmt::join(each, " | "));
    }
    row->warnings.push_back(
        fmt::format("agents {}: {}", fmt::join(names, ", "), WithDetail(w.shared, detail)));
    merged.insert(w.kind);
  }
  for (size_t i = 0; i < n; ++i) {
    for (const auto& w : pending[i]) {
      if (!merged.count(w.kind)) row->agents[i].warnings.push_back(WithDetail(w.shared, w.detail));
    }
  }
}

// The cell's performance-profile thresholds: kProfilePoints from 0 to its highest score (at
// least 1).
std::vector<double> ProfileTaus(const std::map<std::string, Acc>& agents) {
  double max_score = 1.0;
  for (const auto& [agent, a] : agents) {
    for (const auto& [task, s] : a.scores) {
      for (double x : s) max_score = std::max(max_score, x);
    }
  }
  std::vector<double> taus;
  for (int k = 0; k < kProfilePoints; ++k) taus.push_back(max_score * k / (kProfilePoints - 1));
  return taus;
}

// False when every scored agent of the cell has exactly one run on each of its tasks.
bool WithinTaskVariation(const std::map<std::string, Acc>& agents) {
  bool any_scored = false, one_run_each = true;
  for (const auto& [agent, a] : agents) {
    for (const auto& [task, s] : a.scores) {
      any_scored = true;
      one_run_each = one_run_each && s.size() == 1;
    }
  }
  return !(any_scored && one_run_each);
}

// One agent's row with its counts and per-task scores (no statistics yet); `matrix` gets the
// scores by task, in task order, for the bootstrap.
AgentRow CountRuns(const std::string& agent, const Acc& a, const std::string& suite,
                   const std::map<std::string, std::string>& family_of, ScoresByTask* matrix) {
  AgentRow ar;
  ar.agent = agent;
  ar.name = a.name;
  ar.variant = a.dims;
  if (a.budgets.size() == 1) ar.budget_steps = *a.budgets.begin();
  if (auto f = family_of.find(a.name); f != family_of.end()) ar.family = f->second;
  ar.suites = {suite};
  ar.n_failed = a.failed;
  ar.n_unfinished = a.unfinished;
  ar.n_invalid = a.invalid;
  ar.sources.assign(a.sources.begin(), a.sources.end());
  for (const auto& [task, scores] : a.scores) {
    const auto imp = a.imported.find(task);
    const int n_imp = imp == a.imported.end() ? 0 : imp->second;
    TaskScores ts;
    ts.task = task;
    ts.scores = scores;
    for (const auto& [id, seed] : a.runs.at(task)) {
      ts.run_ids.push_back(id);
      ts.seeds.push_back(seed);
    }
    for (const auto& [step, point] : a.curve) {
      const auto it = point.by_task.find(task);
      if (it == point.by_task.end() || it->second.empty()) continue;
      double sum = 0;
      for (double x : it->second) sum += x;
      ts.curve.push_back({step, sum / static_cast<double>(it->second.size()),
                          static_cast<int>(it->second.size())});
    }
    ts.n_imported = n_imp;
    ar.tasks.push_back(std::move(ts));
    ar.n_imported += n_imp;
    matrix->push_back(scores);
    ar.n_runs += static_cast<int>(scores.size());
    const int n = static_cast<int>(scores.size());
    ar.min_runs_per_task = ar.min_runs_per_task ? std::min(ar.min_runs_per_task, n) : n;
    ar.max_runs_per_task = std::max(ar.max_runs_per_task, n);
  }
  ar.n_tasks = static_cast<int>(matrix->size());
  return ar;
}

// The agent's learning curve at every evaluation block that all of its tasks reached, with
// percentile intervals over `options.comparison_replications`; `key` names the agent's cell.
std::vector<CurvePoint> LearningCurve(const Acc& a, const std::string& key,
                                      const ReportOptions& options) {
  const bool tasks_resampled = options.bootstrap.task_bootstrap;
  BootstrapOptions c = options.bootstrap;
  c.replications = options.comparison_replications;
  c.method = IntervalMethod::kPercentile;
  std::vector<CurvePoint> curve;
  for (const auto& [step, point] : a.curve) {
    if (point.by_task.size() != a.scores.size()) continue;
    ScoresByTask m;
    CurvePoint p;
    p.step = step;
    p.is_final = point.all_final;
    bool several = false;
    for (const auto& [task, s] : point.by_task) {
      m.push_back(s);
      p.n_runs += static_cast<int>(s.size());
      several = several || s.size() > 1;
    }
    p.n_tasks = static_cast<int>(m.size());
    p.mean = Mean(m);
    c.seed = SeedFor(options.bootstrap.seed, key + "/curve/" + std::to_string(step));
    p.iqm = BootstrapAggregates(m, c).iqm;
    p.iqm.has_ci = tasks_resampled || several;
    curve.push_back(p);
  }
  return curve;
}

// Fills the agent's aggregates, performance profile and learning curve from its scores
// (`matrix`, not empty). `fixed`: every task has one run and tasks are not resampled, so the
// intervals would have no spread and are withheld.
void AddStatistics(AgentRow& ar, const Acc& a, const ScoresByTask& matrix, const CategoryRow& row,
                   const ReportOptions& options, bool fixed) {
  const std::string key = row.Key() + "/" + ar.agent;
  BootstrapOptions b = options.bootstrap;
  b.seed = SeedFor(options.bootstrap.seed, key);
  auto boot = BootstrapAggregatesWithDistributions(matrix, b);
  ar.metrics = boot.intervals;
  ar.iqm_distribution = std::move(boot.distributions[kIqm]);
  BootstrapOptions c = options.bootstrap;
  c.replications = options.comparison_replications;
  c.seed = SeedFor(options.bootstrap.seed, key + "/profile");
  ar.profile = PerformanceProfile(matrix, row.taus, c);
  for (int k = 0; k < 4 && fixed; ++k) ar.metrics.at(k).has_ci = false;
  for (auto& p : ar.profile) p.fraction.has_ci = !fixed;
  ar.curve = LearningCurve(a, key, options);
  // Each task alone: its runs resampled (a task cannot be resampled against itself).
  BootstrapOptions t = c;
  t.task_bootstrap = false;
  for (auto& task : ar.tasks) {
    t.seed = SeedFor(options.bootstrap.seed, key + "/task/" + task.task);
    task.mean = BootstrapAggregates({task.scores}, t).mean;
    task.mean.has_ci = task.scores.size() > 1;
  }
}

// The cell's warning when no agent has within-task variation: what its intervals still mean.
std::string NoVariationWarning(bool tasks_resampled) {
  return tasks_resampled
             ? "one run per task for every agent (no within-task variation): every interval "
               "and ranking probability comes from resampling tasks (--task-bootstrap), so it "
               "describes a population of tasks, not of seeds"
             : "one run per task for every agent (no within-task variation): resampling runs "
               "would only redraw the same run, so intervals, ranking probabilities (order "
               "holds, P(above next), P(best)) and Kendall τ intervals are unavailable; pass "
               "--task-bootstrap to resample tasks instead (intervals then describe a larger "
               "population of tasks)";
}

// The cell's warning when its scored rows trained for different budgets ("" when they agree):
// a score at 500k env steps and one at 3k are not the same measurement.
std::string BudgetsWarning(const CategoryRow& row) {
  std::map<int64_t, std::vector<std::string>> by_budget;
  for (const auto& a : row.agents) {
    if (a.n_runs > 0) by_budget[a.budget_steps].push_back(a.agent);
  }
  if (by_budget.size() < 2) return "";
  std::vector<std::string> parts;
  for (const auto& [steps, agents] : by_budget) {
    parts.push_back(fmt::format("{} at {}", fmt::join(agents, ", "),
                                steps ? fmt::format("{} env steps", steps) : "mixed budgets"));
  }
  return fmt::format("rows trained for different budgets ({}): their scores are not comparable",
                     fmt::join(parts, "; "));
}

// The cell's warning when its scored rows cover only some of its tasks of `suite` ("" when they
// cover all): a cell's aggregates then describe those tasks, not the cell.
std::string CoverageWarning(const CategoryRow& row, const categories::Category& cell,
                            const categories::TaskTable& table) {
  std::set<std::string> covered;
  for (const auto& a : row.agents) {
    if (a.n_runs == 0) continue;
    const auto t = TaskSet(a);
    covered.insert(t.begin(), t.end());
  }
  std::vector<std::string> missing;
  const auto of_suite = cell.TasksOfSuite(row.suite, table);
  for (const auto* t : of_suite) {
    if (!covered.count(t->name)) missing.push_back(t->name);
  }
  if (covered.empty() || missing.empty()) return "";
  constexpr size_t kNamed = 5;  // an Atari cell misses dozens: name a few
  const size_t named = std::min(missing.size(), kNamed);
  return fmt::format(
      "the runs cover {} of the cell's {} {} tasks (none on {}{}): its aggregates describe "
      "those tasks, not the whole cell",
      of_suite.size() - missing.size(), of_suite.size(), row.suite,
      fmt::join(missing.begin(), missing.begin() + static_cast<std::ptrdiff_t>(named), ", "),
      missing.size() > named ? fmt::format(" and {} more", missing.size() - named) : "");
}

}  // namespace

// One report cell (`cell` restricted to `suite`): every agent's row, the warnings, and the
// comparisons between its agents.
CategoryRow BuildCell(const categories::Category& cell, const std::string& suite,
                      const std::map<std::string, Acc>& agents,
                      const std::map<std::string, std::string>& family_of,
                      const categories::TaskTable& table, const ReportOptions& options) {
  CategoryRow row;
  row.id = cell.id;
  row.description = cell.description;
  row.suite = suite;
  row.taus = ProfileTaus(agents);
  row.within_task_variation = WithinTaskVariation(agents);
  const bool tasks_resampled = options.bootstrap.task_bootstrap;
  std::vector<std::vector<PendingWarning>> pending;
  for (const auto& [agent, a] : agents) {
    ScoresByTask matrix;
    AgentRow ar = CountRuns(agent, a, row.suite, family_of, &matrix);
    // Resampling the runs of tasks that have one run redraws that run every time: the
    // spread would be zero, a certainty the data cannot support.
    const bool fixed = !tasks_resampled && ar.n_runs > 0 && ar.max_runs_per_task == 1;
    if (!matrix.empty()) AddStatistics(ar, a, matrix, row, options, fixed);
    pending.push_back(AgentWarnings(ar, a.budgets, fixed && row.within_task_variation));
    row.agents.push_back(std::move(ar));
  }
  if (!row.within_task_variation) row.warnings.push_back(NoVariationWarning(tasks_resampled));
  SayWarnings(&row, pending);
  if (auto w = BudgetsWarning(row); !w.empty()) row.warnings.push_back(w);
  if (auto w = CoverageWarning(row, cell, table); !w.empty()) row.warnings.push_back(w);
  CompareAgents(&row, options);
  return row;
}

// Fills every task row's returns (each run's and the mean's, with its interval) from its
// scores and the task's normalisation.
void AddReturns(Report* report) {
  std::map<std::string, categories::Normalisation> norm;
  for (const auto& n : report->normalisation) norm[n.task] = n.norm;
  for (auto& c : report->categories) {
    for (auto& a : c.agents) {
      for (auto& t : a.tasks) {
        const auto it = norm.find(t.task);
        const double nan = std::nan("");
        const double lo = it == norm.end() ? nan : it->second.random;
        const double span = it == norm.end() ? nan : it->second.reference - it->second.random;
        const auto ret = [&](double score) { return lo + span * score; };
        t.returns.clear();
        for (double score : t.scores) t.returns.push_back(ret(score));
        t.mean_return = {ret(t.mean.point), ret(span >= 0 ? t.mean.lo : t.mean.hi),
                         ret(span >= 0 ? t.mean.hi : t.mean.lo), t.mean.has_ci && it != norm.end()};
      }
    }
  }
}

}  // namespace eh::reports::internal
