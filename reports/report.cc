#include "reports/report.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <deque>
#include <map>
#include <set>
#include <tuple>

#include "categories/tasks.h"
#include "common/csv.h"

namespace eh::reports {
namespace {

using categories::RunProperties;

constexpr int kMinRuns = 5;   // per task, below which intervals are unreliable
constexpr int kMinTasks = 3;  // per cell
constexpr int kProfilePoints = 41;

// Tasks known only from the database's task rows (registrations removed since the run).
class StoredTasks {
 public:
  explicit StoredTasks(std::vector<db::TaskRecord> rows) : rows_(std::move(rows)) {}

  // The task as stored, or nullptr when there is no usable row.
  const categories::TaskInfo* Find(const std::string& name) {
    for (const auto& t : built_) {
      if (t.name == name) return &t;
    }
    for (const auto& r : rows_) {
      if (r.name != name) continue;
      auto at = categories::ParseActionType(r.action_type);
      auto rd = categories::ParseRewardDensity(r.reward_density);
      if (!at || !rd || !(r.norm_reference != r.norm_random)) return nullptr;
      categories::TaskInfo t;
      t.name = r.name;
      t.suite = r.suite;
      t.action_type = *at;
      t.reward_density = *rd;
      t.groups = r.groups;
      t.normalisation = {r.norm_random, r.norm_reference, r.norm_source};
      t.registered = true;
      built_.push_back(std::move(t));
      return &built_.back();
    }
    return nullptr;
  }

 private:
  std::vector<db::TaskRecord> rows_;
  std::deque<categories::TaskInfo> built_;  // a deque keeps handed-out pointers valid
};

Result<RunProperties> PropertiesOf(const db::RunRecord& run, const categories::TaskTable& table,
                                   StoredTasks& stored) {
  auto task = table.Find(run.spec.task);
  if (!task) {
    if (const auto* s = stored.Find(run.spec.task)) task = s;
  }
  EH_TRY(task);
  auto d = categories::ParseDistractor(run.spec.distractor);
  EH_TRY(d);
  auto c = categories::ParseCentring(run.spec.centring);
  EH_TRY(c);
  auto a = categories::ParseAugmentation(run.spec.augmentation);
  EH_TRY(a);
  RunProperties p;
  p.task = *task;
  p.pipeline = {*d, *c, *a};
  return p;
}

// Mean normalised return per evaluation point (eval_step → score), in step order.
std::map<int64_t, double> EvalScores(const std::vector<db::EpisodeRecord>& episodes,
                                     const categories::Normalisation& norm) {
  std::map<int64_t, std::pair<double, int>> acc;
  for (const auto& e : episodes) {
    if (e.phase != "eval") continue;
    auto& [sum, n] = acc[e.eval_step];
    sum += norm.Apply(e.episode_return);
    ++n;
  }
  std::map<int64_t, double> out;
  for (const auto& [step, sn] : acc) out[step] = sn.first / sn.second;
  return out;
}

bool Wanted(const std::vector<std::string>& filter, const std::string& name) {
  return filter.empty() || std::find(filter.begin(), filter.end(), name) != filter.end();
}

bool IsImported(const db::RunRecord& run) { return run.spec.source.rfind("import:", 0) == 0; }

// A distinct, reproducible stream per purpose (cell, agent, statistic) from the user's seed.
uint64_t SeedFor(uint64_t base, const std::string& what) {
  return base ^ std::stoull(db::ConfigHash(what), nullptr, 16);
}

// The learning-curve key of the evaluation at `eval_step` in `spec`'s schedule, and whether it
// is the final one. The schedule (harness/runner.h) opens block k when a train episode ends at
// or past k × eval_every, so the exact step depends on episode lengths and differs between runs;
// k × eval_every does not. The final evaluation, at or past the budget, is keyed by the budget.
std::pair<int64_t, bool> NominalStep(const db::RunSpec& spec, int64_t eval_step) {
  if (spec.eval_every <= 0 || eval_step >= spec.budget_steps) return {spec.budget_steps, true};
  return {eval_step / spec.eval_every * spec.eval_every, false};
}

// The runs' scores at one point of a learning curve.
struct CurveAcc {
  std::map<std::string, std::vector<double>> by_task;  // task -> scores
  bool all_final = true;                               // every run's final evaluation
};

// Everything collected for one agent in one cell before the statistics.
struct Acc {
  std::map<std::string, std::vector<double>> scores;  // task -> final scores
  std::map<std::string, int> imported;                // task -> imported runs among them
  std::map<int64_t, CurveAcc> curve;                  // nominal step -> scores there
  std::set<std::string> sources;
  std::set<int64_t> budgets;
  int failed = 0, unfinished = 0, invalid = 0;
};

// One warning about one agent before it is said: `shared` states what holds (the same words for
// every agent it holds for), `detail` the agent's own numbers.
struct PendingWarning {
  std::string kind;
  std::string shared;
  std::string detail;
};

std::string WithDetail(const std::string& shared, const std::string& detail) {
  return detail.empty() ? shared : fmt::format("{} ({})", shared, detail);
}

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

ScoresByTask Restrict(const AgentRow& a, const std::vector<std::string>& tasks) {
  ScoresByTask out;
  for (const auto& name : tasks) {
    for (const auto& t : a.tasks) {
      if (t.task == name) out.push_back(t.scores);
    }
  }
  return out;
}

std::set<std::string> TaskSet(const AgentRow& a) {
  std::set<std::string> s;
  for (const auto& t : a.tasks) s.insert(t.task);
  return s;
}

// Whether ScoresByTask `m` has a single run on every task: resampling its runs changes nothing.
bool OneRunEach(const ScoresByTask& m) {
  return std::all_of(m.begin(), m.end(), [](const auto& runs) { return runs.size() == 1; });
}

void CompareAgents(CategoryRow* row, const ReportOptions& options) {
  const bool tasks_resampled = options.bootstrap.task_bootstrap;
  // Nothing in the cell varies under resampling: ranking probabilities would all be 0 or 1.
  const bool fixed = !row->within_task_variation && !tasks_resampled;
  std::vector<const AgentRow*> scored;
  for (const auto& a : row->agents) {
    if (a.n_runs > 0) scored.push_back(&a);
  }
  // Probability of improvement over the tasks both agents have, never over differing sets.
  for (const auto* x : scored) {
    for (const auto* y : scored) {
      if (x == y) continue;
      std::vector<std::string> common;
      const auto tx = TaskSet(*x), ty = TaskSet(*y);
      std::set_intersection(tx.begin(), tx.end(), ty.begin(), ty.end(), std::back_inserter(common));
      if (common.empty()) continue;
      BootstrapOptions b = options.bootstrap;
      b.replications = options.comparison_replications;
      b.seed = SeedFor(options.bootstrap.seed, row->Key() + "/poi/" + x->agent + "/" + y->agent);
      const ScoresByTask mx = Restrict(*x, common), my = Restrict(*y, common);
      Interval p = BootstrapProbabilityOfImprovement(mx, my, b);
      p.has_ci = tasks_resampled || !OneRunEach(mx) || !OneRunEach(my);
      row->comparisons.push_back({x->agent, y->agent, p, static_cast<int>(common.size())});
      if (common.size() != tx.size() || common.size() != ty.size()) {
        row->ranking.same_tasks = false;
      }
    }
  }
  // Ranking by IQM.
  std::vector<double> points;
  std::vector<const std::vector<double>*> dists;
  for (const auto* a : scored) {
    points.push_back(a->metrics.iqm.point);
    dists.push_back(&a->iqm_distribution);
  }
  const auto r = RankWithBootstrap(points, dists);
  if (fixed) {
    row->ranking.p_order_holds.reset();
  } else {
    row->ranking.p_order_holds = r.p_order_holds;
  }
  for (size_t p = 0; p < r.order.size(); ++p) {
    const AgentRow* a = scored[r.order[p]];
    RankEntry e{a->agent, a->family, a->metrics.iqm, r.p_above_next[p], r.p_best[r.order[p]]};
    if (fixed) {
      e.p_above_next.reset();
      e.p_best.reset();
    }
    row->ranking.entries.push_back(std::move(e));
  }
  if (!row->ranking.same_tasks) {
    std::set<std::string> all;
    for (const auto* a : scored) {
      const auto t = TaskSet(*a);
      all.insert(t.begin(), t.end());
    }
    std::vector<std::string> partial;
    for (const auto* a : scored) {
      const size_t n = TaskSet(*a).size();
      if (n < all.size()) partial.push_back(fmt::format("{} ({} of {})", a->agent, n, all.size()));
    }
    row->warnings.push_back(fmt::format(
        "agents in this cell were scored on different task sets ({} tasks in all; partial: {}): "
        "their aggregates and the ranking compare different tasks; P(X > Y) uses only the tasks "
        "both agents have",
        all.size(), fmt::join(partial, ", ")));
  }
  // Method-family view: each family's best algorithm by IQM.
  std::map<std::string, const AgentRow*> best;
  for (const auto* a : scored) {
    const std::string fam = a->family.empty() ? "(unknown)" : a->family;
    auto& b = best[fam];
    if (!b || a->metrics.iqm.point > b->metrics.iqm.point) b = a;
  }
  std::vector<std::string> fams;
  points.clear();
  dists.clear();
  for (const auto& [fam, a] : best) {
    fams.push_back(fam);
    points.push_back(a->metrics.iqm.point);
    dists.push_back(&a->iqm_distribution);
  }
  const auto fr = RankWithBootstrap(points, dists);
  for (size_t p = 0; p < fr.order.size(); ++p) {
    const size_t i = fr.order[p];
    FamilyBest f{fams[i], best[fams[i]]->agent, best[fams[i]]->metrics.iqm, fr.p_best[i]};
    if (fixed) f.p_best.reset();
    row->families.push_back(std::move(f));
  }
}

// Kendall τ between every pair of cells over the agents (and families) both rank.
void CrossCategory(Report* report) {
  std::set<std::string> winners_agents, winners_families;
  for (const auto& c : report->categories) {
    if (c.ranking.entries.size() >= 2) winners_agents.insert(c.ranking.entries[0].agent);
    if (c.families.size() >= 2) winners_families.insert(c.families[0].family);
  }
  report->winner_changes = winners_agents.size() > 1 || winners_families.size() > 1;
  auto agent_of = [](const CategoryRow& c, const std::string& name) -> const AgentRow* {
    for (const auto& a : c.agents) {
      if (a.agent == name && a.n_runs > 0) return &a;
    }
    return nullptr;
  };
  for (size_t i = 0; i < report->categories.size(); ++i) {
    for (size_t j = i + 1; j < report->categories.size(); ++j) {
      const auto& a = report->categories[i];
      const auto& b = report->categories[j];
      for (const std::string level : {"agents", "families"}) {
        // name -> representative agent row in each cell.
        std::map<std::string, std::pair<const AgentRow*, const AgentRow*>> both;
        if (level == "agents") {
          for (const auto& e : a.ranking.entries) both[e.agent].first = agent_of(a, e.agent);
          for (const auto& e : b.ranking.entries) both[e.agent].second = agent_of(b, e.agent);
        } else {
          for (const auto& f : a.families) both[f.family].first = agent_of(a, f.agent);
          for (const auto& f : b.families) both[f.family].second = agent_of(b, f.agent);
        }
        RankCorrelation rc;
        rc.a = a.Key();
        rc.b = b.Key();
        rc.level = level;
        std::vector<double> pa, pb;
        std::vector<const std::vector<double>*> da, db;
        double best_a = -INFINITY, best_b = -INFINITY;
        for (const auto& [name, rows] : both) {
          if (!rows.first || !rows.second) continue;
          rc.common.push_back(name);
          pa.push_back(rows.first->metrics.iqm.point);
          pb.push_back(rows.second->metrics.iqm.point);
          da.push_back(&rows.first->iqm_distribution);
          db.push_back(&rows.second->iqm_distribution);
          if (pa.back() > best_a) best_a = pa.back(), rc.winner_a = name;
          if (pb.back() > best_b) best_b = pb.back(), rc.winner_b = name;
        }
        if (rc.common.size() < 2) continue;
        rc.tau = BootstrapKendallTau(pa, da, pb, db, report->bootstrap.confidence);
        // A cell without within-task variation has constant bootstrap IQMs: its replications
        // would repeat the point ranking, making τ's interval a point.
        rc.tau.has_ci = report->bootstrap.task_bootstrap ||
                        (a.within_task_variation && b.within_task_variation);
        report->correlations.push_back(std::move(rc));
      }
    }
  }
}

}  // namespace

Result<Report> BuildReport(db::Database& db, const categories::CategorySet& cells,
                           const ReportOptions& options) {
  for (const auto& id : options.categories) {
    EH_TRY(cells.Find(id));
  }
  auto runs = db.ListRuns();
  EH_TRY(runs);
  // Scores enter the bootstrap in the order they are visited: visit runs by seed and natural key,
  // not by row id, so a database merged from shards in any order reports exactly like one that
  // ran the same plan locally.
  std::sort(runs->begin(), runs->end(), [](const db::RunRecord& a, const db::RunRecord& b) {
    return std::tie(a.spec.seed, a.config_hash, a.id) < std::tie(b.spec.seed, b.config_hash, b.id);
  });
  auto agents = db.Agents();
  EH_TRY(agents);
  std::map<std::string, std::string> family_of;
  for (const auto& a : *agents) {
    if (!a.family.empty()) family_of[a.name] = a.family;
  }
  auto imports = db.Imports();
  EH_TRY(imports);
  const categories::TaskTable& table =
      options.tasks ? *options.tasks : categories::BuiltinTaskTable();
  auto task_rows = db.Tasks();
  EH_TRY(task_rows);
  StoredTasks stored(std::move(*task_rows));

  Report report;
  report.bootstrap = options.bootstrap;
  report.comparison_replications = options.comparison_replications;
  report.imports = *imports;
  // (category id, suite) -> agent -> accumulated scores.
  std::map<std::pair<std::string, std::string>, std::map<std::string, Acc>> acc;
  std::set<std::string> skipped_tasks;
  std::map<std::string, NormalisationEntry> norms;
  for (const auto& run : *runs) {
    if (!Wanted(options.agents, run.spec.agent)) continue;
    auto props = PropertiesOf(run, table, stored);
    if (!props) {
      skipped_tasks.insert(run.spec.task);
      continue;
    }
    const auto over = options.overrides.find(run.spec.task);
    const categories::Normalisation norm =
        over != options.overrides.end() ? over->second : props->task->normalisation;
    std::optional<std::map<int64_t, double>> evals;  // read once, only when needed
    for (const auto* cell : cells.CellsOf(*props)) {
      if (!Wanted(options.categories, cell->id)) continue;
      Acc& a = acc[{cell->id, props->task->suite}][run.spec.agent];
      norms[run.spec.task] = {run.spec.task, norm, over != options.overrides.end()};
      a.budgets.insert(run.spec.budget_steps);
      if (run.status == db::RunStatus::kFailed) {
        ++a.failed;
        continue;
      }
      if (run.status != db::RunStatus::kDone) {
        ++a.unfinished;
        continue;
      }
      if (!evals) {
        auto episodes = db.Episodes(run.id);
        EH_TRY(episodes);
        evals = EvalScores(*episodes, norm);
      }
      if (evals->empty()) {
        ++a.failed;  // done without an evaluation cannot be scored
        continue;
      }
      const double final_score = evals->rbegin()->second;
      if (!std::isfinite(final_score)) {
        ++a.invalid;
        continue;
      }
      a.scores[run.spec.task].push_back(final_score);
      // One point per block: a later evaluation mapped to the same block replaces an earlier.
      std::map<int64_t, std::pair<double, bool>> blocks;
      for (const auto& [step, s] : *evals) {
        const auto [nominal, is_final] = NominalStep(run.spec, step);
        blocks[nominal] = {s, is_final};
      }
      for (const auto& [nominal, point] : blocks) {
        if (!std::isfinite(point.first)) continue;
        CurveAcc& c = a.curve[nominal];
        c.by_task[run.spec.task].push_back(point.first);
        c.all_final = c.all_final && point.second;
      }
      if (IsImported(run)) {
        ++a.imported[run.spec.task];
        a.sources.insert(run.spec.source.substr(7));
      }
    }
  }
  for (const auto& t : skipped_tasks) {
    report.warnings.push_back(fmt::format("runs of unregistered task '{}' were skipped", t));
  }
  for (auto& [task, n] : norms) report.normalisation.push_back(n);

  // One row per (cell, suite), cells in definition order and suites in the cell's instance
  // order (then any other suite a user-defined cell admits, alphabetically).
  for (const auto& cell : cells.all()) {
    std::vector<decltype(acc)::iterator> rows_of_cell;
    for (const auto& suite : cell.Suites()) {
      if (auto it = acc.find({cell.id, suite}); it != acc.end()) rows_of_cell.push_back(it);
    }
    for (auto it = acc.lower_bound({cell.id, ""}); it != acc.end() && it->first.first == cell.id;
         ++it) {
      if (std::find(rows_of_cell.begin(), rows_of_cell.end(), it) == rows_of_cell.end()) {
        rows_of_cell.push_back(it);
      }
    }
    for (const auto it : rows_of_cell) {
      CategoryRow row;
      row.id = cell.id;
      row.description = cell.description;
      row.suite = it->first.second;
      double max_score = 1.0;
      for (const auto& [agent, a] : it->second) {
        for (const auto& [task, s] : a.scores) {
          for (double x : s) max_score = std::max(max_score, x);
        }
      }
      for (int k = 0; k < kProfilePoints; ++k) {
        row.taus.push_back(max_score * k / (kProfilePoints - 1));
      }
      bool any_scored = false, one_run_each = true;
      for (const auto& [agent, a] : it->second) {
        for (const auto& [task, s] : a.scores) {
          any_scored = true;
          one_run_each = one_run_each && s.size() == 1;
        }
      }
      row.within_task_variation = !(any_scored && one_run_each);
      const bool tasks_resampled = options.bootstrap.task_bootstrap;
      std::vector<std::vector<PendingWarning>> pending;
      for (const auto& [agent, a] : it->second) {
        AgentRow ar;
        ar.agent = agent;
        if (auto f = family_of.find(agent); f != family_of.end()) ar.family = f->second;
        ar.suites = {row.suite};
        ar.n_failed = a.failed;
        ar.n_unfinished = a.unfinished;
        ar.n_invalid = a.invalid;
        ar.sources.assign(a.sources.begin(), a.sources.end());
        ScoresByTask matrix;
        for (const auto& [task, scores] : a.scores) {
          const auto imp = a.imported.find(task);
          const int n_imp = imp == a.imported.end() ? 0 : imp->second;
          ar.tasks.push_back({task, scores, n_imp});
          ar.n_imported += n_imp;
          matrix.push_back(scores);
          ar.n_runs += static_cast<int>(scores.size());
          const int n = static_cast<int>(scores.size());
          ar.min_runs_per_task = ar.min_runs_per_task ? std::min(ar.min_runs_per_task, n) : n;
          ar.max_runs_per_task = std::max(ar.max_runs_per_task, n);
        }
        ar.n_tasks = static_cast<int>(matrix.size());
        // Resampling the runs of tasks that have one run redraws that run every time: the
        // spread would be zero, a certainty the data cannot support.
        const bool fixed = !tasks_resampled && ar.n_runs > 0 && ar.max_runs_per_task == 1;
        const std::string key = row.Key() + "/" + agent;
        if (!matrix.empty()) {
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
          // Learning curve at every evaluation block that all of the agent's tasks reached.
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
            c.method = IntervalMethod::kPercentile;
            p.iqm = BootstrapAggregates(m, c).iqm;
            p.iqm.has_ci = tasks_resampled || several;
            ar.curve.push_back(p);
          }
        }
        pending.push_back(AgentWarnings(ar, a.budgets, fixed && row.within_task_variation));
        row.agents.push_back(std::move(ar));
      }
      if (!row.within_task_variation) {
        row.warnings.push_back(
            tasks_resampled
                ? "one run per task for every agent (no within-task variation): every interval "
                  "and ranking probability comes from resampling tasks (--task-bootstrap), so it "
                  "describes a population of tasks, not of seeds"
                : "one run per task for every agent (no within-task variation): resampling runs "
                  "would only redraw the same run, so intervals, ranking probabilities (order "
                  "holds, P(above next), P(best)) and Kendall τ intervals are unavailable; pass "
                  "--task-bootstrap to resample tasks instead (intervals then describe a larger "
                  "population of tasks)");
      }
      SayWarnings(&row, pending);
      CompareAgents(&row, options);
      report.categories.push_back(std::move(row));
    }
  }
  CrossCategory(&report);
  return report;
}

namespace {

nlohmann::json IntervalJson(const Interval& i) {
  if (!i.has_ci) return {{"point", i.point}, {"ci", nullptr}};
  return {{"point", i.point}, {"ci", {i.lo, i.hi}}};
}

nlohmann::json OptionalJson(const std::optional<double>& v) {
  return v ? nlohmann::json(*v) : nlohmann::json(nullptr);
}

// Which intervals use which method and which resampling: the aggregates use the configured
// method, everything else percentile intervals; every bootstrap resamples tasks when asked.
nlohmann::json BootstrapJson(const Report& report) {
  const BootstrapOptions& b = report.bootstrap;
  const std::string resampling = b.task_bootstrap
                                     ? "tasks with replacement, then runs within each drawn task"
                                     : "runs within each task";
  nlohmann::json aggregates = {{"interval", ToString(b.method)},
                               {"replications", b.replications},
                               {"acceleration", nullptr}};
  if (b.method == IntervalMethod::kBca) {
    aggregates["acceleration"] = "jackknife leaving out each run within its task, per statistic";
  }
  const nlohmann::json comparison = {{"interval", "percentile"},
                                     {"replications", report.comparison_replications}};
  return {{"method",
           b.task_bootstrap ? "stratified bootstrap with task resampling" : "stratified bootstrap"},
          {"interval", ToString(b.method)},
          {"task_bootstrap", b.task_bootstrap},
          {"resampling", resampling},
          {"replications", b.replications},
          {"comparison_replications", report.comparison_replications},
          {"confidence", b.confidence},
          {"seed", b.seed},
          {"aggregates", aggregates},
          {"profiles", comparison},
          {"probability_of_improvement", comparison},
          {"learning_curves", comparison},
          {"ranking", {{"from", "aggregates' IQM replications"}, {"replications", b.replications}}},
          {"kendall_tau",
           {{"interval", "percentile"},
            {"from", "aggregates' IQM replications"},
            {"replications", b.replications}}}};
}

}  // namespace

nlohmann::json ToJson(const Report& report) {
  using nlohmann::json;
  json cats = json::array();
  for (const auto& c : report.categories) {
    json agents = json::array();
    for (const auto& a : c.agents) {
      json metrics = json::object();
      if (a.n_runs > 0) {
        for (int k = 0; k < 4; ++k) metrics[AggregateName(k)] = IntervalJson(a.metrics.at(k));
      }
      json tasks = json::array();
      for (const auto& t : a.tasks) {
        tasks.push_back({{"task", t.task}, {"scores", t.scores}, {"n_imported", t.n_imported}});
      }
      json profile = json::array();
      for (const auto& p : a.profile) {
        profile.push_back({{"tau", p.tau}, {"fraction", IntervalJson(p.fraction)}});
      }
      json curve = json::array();
      for (const auto& p : a.curve) {
        curve.push_back({{"step", p.step},
                         {"final", p.is_final},
                         {"n_tasks", p.n_tasks},
                         {"n_runs", p.n_runs},
                         {"mean", p.mean},
                         {"iqm", IntervalJson(p.iqm)}});
      }
      agents.push_back({{"agent", a.agent},
                        {"family", a.family},
                        {"suites", a.suites},
                        {"n_tasks", a.n_tasks},
                        {"n_runs", a.n_runs},
                        {"n_failed", a.n_failed},
                        {"n_unfinished", a.n_unfinished},
                        {"n_invalid", a.n_invalid},
                        {"n_imported", a.n_imported},
                        {"sources", a.sources},
                        {"runs_per_task", {a.min_runs_per_task, a.max_runs_per_task}},
                        {"metrics", metrics},
                        {"tasks", tasks},
                        {"profile", profile},
                        {"curve", curve},
                        {"warnings", a.warnings}});
    }
    json comparisons = json::array();
    for (const auto& p : c.comparisons) {
      comparisons.push_back({{"x", p.x},
                             {"y", p.y},
                             {"p_x_better", IntervalJson(p.probability)},
                             {"n_tasks", p.n_tasks}});
    }
    json ranking = json::array();
    for (const auto& e : c.ranking.entries) {
      ranking.push_back({{"agent", e.agent},
                         {"family", e.family},
                         {"iqm", IntervalJson(e.iqm)},
                         {"p_above_next", OptionalJson(e.p_above_next)},
                         {"p_best", OptionalJson(e.p_best)}});
    }
    json families = json::array();
    for (const auto& f : c.families) {
      families.push_back({{"family", f.family},
                          {"agent", f.agent},
                          {"iqm", IntervalJson(f.iqm)},
                          {"p_best", OptionalJson(f.p_best)}});
    }
    cats.push_back({{"id", c.id},
                    {"description", c.description},
                    {"suite", c.suite},
                    {"agents", agents},
                    {"comparisons", comparisons},
                    {"ranking",
                     {{"by", "iqm"},
                      {"order", ranking},
                      {"p_order_holds", OptionalJson(c.ranking.p_order_holds)},
                      {"same_tasks", c.ranking.same_tasks}}},
                    {"families", families},
                    {"within_task_variation", c.within_task_variation},
                    {"warnings", c.warnings}});
  }
  json cross = json::array();
  for (const auto& r : report.correlations) {
    cross.push_back({{"a", r.a},
                     {"b", r.b},
                     {"level", r.level},
                     {"common", r.common},
                     {"kendall_tau", IntervalJson(r.tau)},
                     {"winner_a", r.winner_a},
                     {"winner_b", r.winner_b}});
  }
  json norms = json::array();
  for (const auto& n : report.normalisation) {
    norms.push_back({{"task", n.task},
                     {"random", n.norm.random},
                     {"reference", n.norm.reference},
                     {"source", n.norm.source},
                     {"overridden", n.overridden}});
  }
  json imports = json::array();
  for (const auto& i : report.imports) {
    imports.push_back({{"id", i.id},
                       {"source", i.source},
                       {"file", i.file},
                       {"format", i.format},
                       {"rows", i.rows},
                       {"imported_at", i.imported_at}});
  }
  return {{"categories", cats},
          {"cross_category", {{"winner_changes", report.winner_changes}, {"kendall", cross}}},
          {"normalisation", norms},
          {"imports", imports},
          {"bootstrap", BootstrapJson(report)},
          {"warnings", report.warnings}};
}

std::string FormatInterval(const Interval& i, int precision) {
  if (!i.has_ci) return fmt::format("{:.{}f} [—]", i.point, precision);
  return fmt::format("{:.{}f} [{:.{}f}, {:.{}f}]", i.point, precision, i.lo, precision, i.hi,
                     precision);
}

std::string FormatProbability(const std::optional<double>& p) {
  return p ? fmt::format("{:.2f}", *p) : std::string("—");
}

std::string DescribeIntervals(const Report& report) {
  const BootstrapOptions& b = report.bootstrap;
  const std::string acceleration =
      b.method == IntervalMethod::kBca
          ? ", BCa acceleration from a jackknife leaving out each run within its task"
          : "";
  return fmt::format(
      "Intervals are {:.0f}% stratified-bootstrap intervals resampling {}, seed {}: the "
      "aggregates (mean, median, IQM, optimality gap) use {} intervals{} ({} replications); "
      "performance profiles, P(X > Y) and learning curves use percentile intervals ({} "
      "replications); ranking probabilities and Kendall τ's percentile interval come from the "
      "aggregates' IQM replications.",
      b.confidence * 100,
      b.task_bootstrap ? "tasks with replacement, then the runs within each drawn task"
                       : "the runs within each task",
      b.seed, ToString(b.method), acceleration, b.replications, report.comparison_replications);
}

std::string ToMarkdown(const Report& report) {
  std::string out;
  if (report.categories.empty()) out += "No runs in the database belong to the selected cells.\n";
  for (const auto& c : report.categories) {
    out += fmt::format("## {} ({}) — {}\n\n", c.id, c.suite, c.description);
    out +=
        "| agent | suite | tasks | runs | mean [95% CI] | median | IQM | optimality gap | "
        "family | imported |\n";
    out += "|---|---|---|---|---|---|---|---|---|---|\n";
    for (const auto& a : c.agents) {
      auto iv = [&](const Interval& i) {
        return a.n_runs ? FormatInterval(i, 3) : std::string("—");
      };
      out += fmt::format(
          "| {} | {} | {} | {} | {} | {} | {} | {} | {} | {} |\n", a.agent,
          fmt::join(a.suites, "+"), a.n_tasks, a.n_runs, iv(a.metrics.mean), iv(a.metrics.median),
          iv(a.metrics.iqm), iv(a.metrics.optimality_gap), a.family.empty() ? "—" : a.family,
          a.n_imported ? fmt::format("{} ({})", a.n_imported, fmt::join(a.sources, "; "))
                       : std::string("—"));
    }
    for (const auto& a : c.agents) {
      for (const auto& w : a.warnings) out += fmt::format("\n> {}: {}", a.agent, w);
    }
    for (const auto& w : c.warnings) out += fmt::format("\n> {}", w);
    if (c.ranking.entries.size() >= 2) {
      out += c.ranking.p_order_holds
                 ? fmt::format(
                       "\n\n**Ranking by IQM** (the whole order holds in {:.0f}% of bootstrap "
                       "replications): ",
                       100 * *c.ranking.p_order_holds)
                 : std::string("\n\n**Ranking by IQM** (how often the order holds: —): ");
      for (size_t i = 0; i < c.ranking.entries.size(); ++i) {
        const auto& e = c.ranking.entries[i];
        out += fmt::format("{}. {} ({:.3f}, P(best) {})", i + 1, e.agent, e.iqm.point,
                           FormatProbability(e.p_best));
        if (i + 1 < c.ranking.entries.size()) {
          out += fmt::format(" >[{}] ", FormatProbability(e.p_above_next));
        }
      }
      out += "\n\n| P(row > column) |";
      for (const auto& e : c.ranking.entries) out += " " + e.agent + " |";
      out += "\n|---|";
      for (size_t i = 0; i < c.ranking.entries.size(); ++i) out += "---|";
      out += "\n";
      for (const auto& x : c.ranking.entries) {
        out += "| " + x.agent + " |";
        for (const auto& y : c.ranking.entries) {
          std::string cell = " — |";
          for (const auto& p : c.comparisons) {
            if (p.x == x.agent && p.y == y.agent) {
              cell = " " + FormatInterval(p.probability, 2) + " |";
            }
          }
          out += cell;
        }
        out += "\n";
      }
    }
    if (!c.families.empty()) {
      out += "\n**Method families** (best algorithm of each, by IQM): ";
      std::vector<std::string> parts;
      for (const auto& f : c.families) {
        parts.push_back(fmt::format("{}: {} {}", f.family, f.agent, FormatInterval(f.iqm, 3)));
      }
      out += fmt::format("{}\n", fmt::join(parts, "; "));
    }
    out += "\n";
  }
  if (!report.correlations.empty()) {
    out += fmt::format("## Across categories\n\nThe winner {} between cells.\n\n",
                       report.winner_changes ? "changes" : "does not change");
    out += "| cells | level | common | Kendall τ [95% CI] | winners |\n|---|---|---|---|---|\n";
    for (const auto& r : report.correlations) {
      out += fmt::format("| {} vs {} | {} | {} | {} | {} / {} |\n", r.a, r.b, r.level,
                         r.common.size(), FormatInterval(r.tau, 2), r.winner_a, r.winner_b);
    }
    out += "\n";
  }
  out += "Scores are normalised final evaluations (normalisation below). " +
         DescribeIntervals(report) + "\n";
  if (!report.normalisation.empty()) {
    out += "\nNormalisation: ";
    std::vector<std::string> parts;
    for (const auto& n : report.normalisation) {
      parts.push_back(fmt::format("{} (x − {:g}) / ({:g} − {:g}) [{}{}]", n.task, n.norm.random,
                                  n.norm.reference, n.norm.random, n.norm.source,
                                  n.overridden ? ", override" : ""));
    }
    out += fmt::format("{}.\n", fmt::join(parts, "; "));
  }
  for (const auto& w : report.warnings) out += "\nwarning: " + w + "\n";
  return out;
}

std::string ToCsv(const Report& report) {
  std::string out =
      "category,agent,suites,n_tasks,n_runs,n_failed,n_unfinished,metric,point,ci_lo,ci_hi,"
      "family,n_imported,interval\n";
  const std::string method = ToString(report.bootstrap.method);
  for (const auto& c : report.categories) {
    for (const auto& a : c.agents) {
      for (int k = 0; k < 4; ++k) {
        const char* name = AggregateName(k);
        const Interval& iv = a.metrics.at(k);
        // Names come from users and published tables ("DrQ, ε-greedy"): quoted as RFC 4180 says.
        std::string prefix =
            fmt::format("{},{},{},{},{},{},{},{},", CsvField(c.id), CsvField(a.agent),
                        CsvField(fmt::format("{}", fmt::join(a.suites, "+"))), a.n_tasks, a.n_runs,
                        a.n_failed, a.n_unfinished, name);
        const std::string suffix =
            fmt::format(",{},{},{}\n", CsvField(a.family), a.n_imported, method);
        if (a.n_runs == 0) {
          out += prefix + ",," + suffix;
        } else if (!iv.has_ci) {  // no interval to give: empty bounds, as for a missing value
          out += prefix + fmt::format("{:.6g},,", iv.point) + suffix;
        } else {
          out += prefix + fmt::format("{:.6g},{:.6g},{:.6g}", iv.point, iv.lo, iv.hi) + suffix;
        }
      }
    }
  }
  return out;
}

}  // namespace eh::reports
