// Building the report from the database (BuildReport): collecting the runs' scores per cell and
// agent, each agent's row and statistics, the warnings, and the comparisons between agents. The
// renderers are in report_json.cc and report_text.cc.
#include "reports/report.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <deque>
#include <map>
#include <optional>
#include <set>
#include <string>
#include <tuple>
#include <utility>
#include <vector>

#include "categories/tasks.h"
#include "common/names.h"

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
    if (e.phase != db::Phase::kEval) continue;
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

// Everything collected for one variant of an agent in one cell before the statistics.
struct Acc {
  std::string name;                                   // the registered agent
  VariantDims dims;                                   // the variant's settings
  std::set<std::pair<std::string, int64_t>> seeds;    // (task and pipeline, seed) of every run
  std::map<std::string, std::vector<double>> scores;  // task -> final scores
  std::map<std::string, std::vector<std::pair<int64_t, int64_t>>> runs;  // task -> (id, seed)
  std::map<std::string, int> imported;  // task -> imported runs among them
  std::map<int64_t, CurveAcc> curve;    // nominal step -> scores there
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

// P(X > Y) for every ordered pair of scored agents, over the tasks both have, never over
// differing sets; notes in the ranking when the agents' task sets differ.
void CompareTasksInCommon(CategoryRow* row, const std::vector<const AgentRow*>& scored,
                          const ReportOptions& options) {
  const bool tasks_resampled = options.bootstrap.task_bootstrap;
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
}

// Ranks the scored agents by IQM; `fixed`: nothing varies under resampling, so no ranking
// probability is given.
void RankByIqm(CategoryRow* row, const std::vector<const AgentRow*>& scored, bool fixed) {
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
}

// The cell's warning that its agents were scored on different task sets, naming the partial ones.
std::string DifferentTaskSetsWarning(const std::vector<const AgentRow*>& scored) {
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
  return fmt::format(
      "agents in this cell were scored on different task sets ({} tasks in all; partial: {}): "
      "their aggregates and the ranking compare different tasks; P(X > Y) uses only the tasks "
      "both agents have",
      all.size(), fmt::join(partial, ", "));
}

// Method-family view: each family's best algorithm by IQM, families ranked by it.
void RankFamilies(CategoryRow* row, const std::vector<const AgentRow*>& scored, bool fixed) {
  std::map<std::string, const AgentRow*> best;
  for (const auto* a : scored) {
    const std::string fam = a->family.empty() ? "(unknown)" : a->family;
    auto& b = best[fam];
    if (!b || a->metrics.iqm.point > b->metrics.iqm.point) b = a;
  }
  std::vector<std::string> fams;
  std::vector<double> points;
  std::vector<const std::vector<double>*> dists;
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

// The comparisons between the cell's scored agents: P(X > Y), the ranking, the family view.
void CompareAgents(CategoryRow* row, const ReportOptions& options) {
  // Nothing in the cell varies under resampling: ranking probabilities would all be 0 or 1.
  const bool fixed = !row->within_task_variation && !options.bootstrap.task_bootstrap;
  std::vector<const AgentRow*> scored;
  for (const auto& a : row->agents) {
    if (a.n_runs > 0) scored.push_back(&a);
  }
  CompareTasksInCommon(row, scored, options);
  RankByIqm(row, scored, fixed);
  if (!row->ranking.same_tasks) row->warnings.push_back(DifferentTaskSetsWarning(scored));
  RankFamilies(row, scored, fixed);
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

// (category id, suite): one report cell.
using CellKey = std::pair<std::string, std::string>;
// Per report cell, per agent: what was collected.
using Collected = std::map<CellKey, std::map<std::string, Acc>>;

// What a report reads from the database besides episodes.
struct ReportInputs {
  std::vector<db::RunRecord> runs;               // in the order their scores are visited
  std::map<std::string, std::string> family_of;  // agent -> method family, where known
  std::vector<db::ImportRecord> imports;
  StoredTasks stored;
};

// Reads runs, agent families, imports and stored task rows; an unknown cell id asked for in
// `options` is an error before anything is read.
Result<ReportInputs> ReadInputs(db::Database& db, const categories::CategorySet& cells,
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
  auto task_rows = db.Tasks();
  EH_TRY(task_rows);
  return ReportInputs{std::move(*runs), std::move(family_of), std::move(*imports),
                      StoredTasks(std::move(*task_rows))};
}

// Scores a done run from its evaluation points (`evals`): its final score, one learning-curve
// point per evaluation block, and where it was imported from.
void ScoreRun(Acc& a, const db::RunRecord& run, const std::map<int64_t, double>& evals) {
  if (evals.empty()) {
    ++a.failed;  // done without an evaluation cannot be scored
    return;
  }
  const double final_score = evals.rbegin()->second;
  if (!std::isfinite(final_score)) {
    ++a.invalid;
    return;
  }
  a.scores[run.spec.task].push_back(final_score);
  a.runs[run.spec.task].emplace_back(run.id, run.spec.seed);
  // One point per block: a later evaluation mapped to the same block replaces an earlier.
  std::map<int64_t, std::pair<double, bool>> blocks;
  for (const auto& [step, s] : evals) {
    const auto [nominal, is_final] = NominalStep(run.spec, step);
    blocks[nominal] = {s, is_final};
  }
  for (const auto& [nominal, point] : blocks) {
    if (!std::isfinite(point.first)) continue;
    CurveAcc& c = a.curve[nominal];
    c.by_task[run.spec.task].push_back(point.first);
    c.all_final = c.all_final && point.second;
  }
  if (auto origin = db::ImportOrigin(run.spec)) {
    ++a.imported[run.spec.task];
    a.sources.insert(*origin);
  }
}

// Counts or scores one run in its agent's accumulator of one cell. The run's evaluations are
// read on first need only, into `evals`, which the run's other cells reuse.
// With `at` (report --at), the run is scored at its last evaluation at or below that many env
// steps, and `*too_short` says whether it has none there.
Status AddRun(db::Database& db, const db::RunRecord& run, const categories::Normalisation& norm,
              std::optional<int64_t> at, std::optional<std::map<int64_t, double>>& evals, Acc& a,
              bool* too_short) {
  a.budgets.insert(at ? std::min(*at, run.spec.budget_steps) : run.spec.budget_steps);
  if (run.status == db::RunStatus::kFailed) {
    ++a.failed;
    return {};
  }
  if (run.status != db::RunStatus::kDone) {
    ++a.unfinished;
    return {};
  }
  if (!evals) {
    auto episodes = db.Episodes(run.id);
    EH_TRY(episodes);
    evals = EvalScores(*episodes, norm);
  }
  if (!at) {
    ScoreRun(a, run, *evals);
    return {};
  }
  std::map<int64_t, double> upto(evals->begin(), evals->upper_bound(*at));
  if (upto.empty() && !evals->empty()) {
    *too_short = true;
    return {};
  }
  ScoreRun(a, run, upto);
  return {};
}

// Collects every wanted run into each wanted cell it belongs to, per suite and agent. Runs of
// tasks that cannot be placed are skipped with a report warning; the normalisation each task
// used goes into the report.
Result<Collected> CollectScores(db::Database& db, const categories::CategorySet& cells,
                                const ReportOptions& options, ReportInputs& in, Report* report) {
  const categories::TaskTable& table =
      options.tasks ? *options.tasks : categories::BuiltinTaskTable();
  Collected acc;
  std::set<std::string> skipped_tasks;
  std::map<std::string, NormalisationEntry> norms;
  std::vector<const db::RunRecord*> wanted;
  std::set<std::string> stored_agents;
  for (const auto& run : in.runs) {
    stored_agents.insert(run.spec.agent);
    if (Wanted(options.agents, run.spec.agent)) wanted.push_back(&run);
  }
  // An --agents name with no run is a typo or a wrong database: said, with the nearest name.
  for (const auto& name : options.agents) {
    if (!stored_agents.count(name)) {
      return Fail(
          ErrorCode::kInvalidArgument,
          UnknownNameMessage("agent", name,
                             std::vector<std::string>(stored_agents.begin(), stored_agents.end())) +
              " among this database's runs");
    }
  }
  auto variants = VariantTable::Build(wanted, options.group_by);
  EH_TRY(variants);
  if (variants->pooled()) {
    report->warnings.push_back(fmt::format(
        "variants pooled over {} (--group-by): a row may hold runs of different settings, and "
        "one task's seed more than once",
        fmt::join(variants->group_by(), ", ")));
  }
  std::vector<std::string> repeated;  // runs left out as a second run of a row's (task, seed)
  std::set<int64_t> short_runs;       // runs with no evaluation at or below --at
  for (const auto* run_ptr : wanted) {
    const db::RunRecord& run = *run_ptr;
    auto props = PropertiesOf(run, table, in.stored);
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
      const std::string& label = variants->LabelOf(run);
      Acc& a = acc[{cell->id, props->task->suite}][label];
      if (a.name.empty()) {
        a.name = run.spec.agent;
        a.dims = variants->DimsOfLabel(label);
      }
      // Runs that differ only in what never changes the method (threads, the evaluation
      // schedule) are one variant: a row counts one run per (task, seed), the first visited. A
      // cell that admits several pipelines keeps one run of each (as the cell's definition says).
      const std::string where = fmt::format("{}|{}|{}|{}", run.spec.task, run.spec.distractor,
                                            run.spec.centring, run.spec.augmentation);
      if (!a.seeds.insert({where, run.spec.seed}).second && !variants->pooled()) {
        repeated.push_back(
            fmt::format("run {} ({} on {}, seed {})", run.id, label, run.spec.task, run.spec.seed));
        continue;
      }
      norms[run.spec.task] = {run.spec.task, norm, over != options.overrides.end()};
      bool too_short = false;
      EH_TRY(AddRun(db, run, norm, options.at_steps, evals, a, &too_short));
      if (too_short) short_runs.insert(run.id);
    }
  }
  if (!short_runs.empty()) {
    report->warnings.push_back(fmt::format(
        "{} run(s) with no evaluation at or below {} env steps (--at) were left out: run {}",
        short_runs.size(), *options.at_steps, fmt::join(short_runs, ", run ")));
  }
  if (options.at_steps) {
    report->warnings.push_back(
        fmt::format("every run is scored at its last evaluation at or below {} env steps (--at)",
                    *options.at_steps));
  }
  if (!repeated.empty()) {
    std::sort(repeated.begin(), repeated.end());
    repeated.erase(std::unique(repeated.begin(), repeated.end()), repeated.end());
    report->warnings.push_back(fmt::format(
        "left out as a second run of a (task, seed) its variant already has, differing only in "
        "settings that do not change the method (threads, evaluation schedule, image size): {}",
        fmt::join(repeated, "; ")));
  }
  for (const auto& t : skipped_tasks) {
    report->warnings.push_back(fmt::format("runs of unregistered task '{}' were skipped", t));
  }
  for (auto& [task, n] : norms) report->normalisation.push_back(n);
  return acc;
}

// The collected rows of `cell`: suites in the cell's instance order, then any other suite a
// user-defined cell admits, alphabetically.
std::vector<Collected::const_iterator> RowsOfCell(const categories::Category& cell,
                                                  const Collected& acc) {
  std::vector<Collected::const_iterator> rows;
  for (const auto& suite : cell.Suites()) {
    if (auto it = acc.find({cell.id, suite}); it != acc.end()) rows.push_back(it);
  }
  for (auto it = acc.lower_bound({cell.id, ""}); it != acc.end() && it->first.first == cell.id;
       ++it) {
    if (std::find(rows.begin(), rows.end(), it) == rows.end()) rows.push_back(it);
  }
  return rows;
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

// One report cell (`cell` restricted to `suite`): every agent's row, the warnings, and the
// comparisons between its agents.
CategoryRow BuildCell(const categories::Category& cell, const std::string& suite,
                      const std::map<std::string, Acc>& agents,
                      const std::map<std::string, std::string>& family_of,
                      const ReportOptions& options) {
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
  const auto& table = options.tasks ? *options.tasks : categories::BuiltinTaskTable();
  if (auto w = CoverageWarning(row, cell, table); !w.empty()) row.warnings.push_back(w);
  CompareAgents(&row, options);
  return row;
}

}  // namespace

std::vector<TaskLine> PerTaskLines(const CategoryRow& cell) {
  std::set<std::string> tasks;
  for (const auto& a : cell.agents) {
    for (const auto& t : a.tasks) tasks.insert(t.task);
  }
  std::vector<TaskLine> out;
  for (const auto& task : tasks) {
    for (const auto& a : cell.agents) {
      for (const auto& t : a.tasks) {
        if (t.task == task) out.push_back({&a, &t});
      }
    }
  }
  return out;
}

std::vector<const AgentRow*> InRankingOrder(const CategoryRow& cell) {
  std::vector<const AgentRow*> out;
  for (const auto& e : cell.ranking.entries) {
    for (const auto& a : cell.agents) {
      if (a.agent == e.agent) out.push_back(&a);
    }
  }
  for (const auto& a : cell.agents) {
    if (std::find(out.begin(), out.end(), &a) == out.end()) out.push_back(&a);
  }
  return out;
}

Result<Report> BuildReport(db::Database& db, const categories::CategorySet& cells,
                           const ReportOptions& options) {
  auto inputs = ReadInputs(db, cells, options);
  EH_TRY(inputs);
  Report report;
  report.bootstrap = options.bootstrap;
  report.comparison_replications = options.comparison_replications;
  report.imports = inputs->imports;
  auto acc = CollectScores(db, cells, options, *inputs, &report);
  EH_TRY(acc);
  // One row per (cell, suite), cells in definition order.
  for (const auto& cell : cells.all()) {
    for (const auto it : RowsOfCell(cell, *acc)) {
      report.categories.push_back(
          BuildCell(cell, it->first.second, it->second, inputs->family_of, options));
    }
  }
  AddReturns(&report);
  CrossCategory(&report);
  return report;
}

}  // namespace eh::reports
