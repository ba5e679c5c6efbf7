// Scoring the runs: reading them from the database, each done run's final score and learning-curve
// points at its evaluations, collected per report cell (category × suite) and agent variant, with
// the warnings about the runs left out. BuildReport (report.cc) turns what is collected into rows.
#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <optional>
#include <set>
#include <string>
#include <tuple>
#include <utility>
#include <vector>

#include "categories/tasks.h"
#include "common/names.h"
#include "reports/report_internal.h"

namespace eh::reports::internal {
namespace {

using categories::RunProperties;

// The task and pipeline of a run: its task from `table`, or from the database's task rows when
// the table no longer has it.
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

// Whether `name` passes `filter` (empty: everything does).
bool Wanted(const std::vector<std::string>& filter, const std::string& name) {
  return filter.empty() || std::find(filter.begin(), filter.end(), name) != filter.end();
}

// The learning-curve key of the evaluation at `eval_step` in `spec`'s schedule, and whether it
// is the final one. The schedule (harness/run/runner.h) opens block k when a train episode ends at
// or past k × eval_every, so the exact step depends on episode lengths and differs between runs;
// k × eval_every does not. The final evaluation, at or past the budget, is keyed by the budget.
std::pair<int64_t, bool> NominalStep(const db::RunSpec& spec, int64_t eval_step) {
  if (spec.eval_every <= 0 || eval_step >= spec.budget_steps) return {spec.budget_steps, true};
  return {eval_step / spec.eval_every * spec.eval_every, false};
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

// What AddRun did with a run: counted (scored, or counted failed or unfinished), left out as too
// short for --at, or scored while unfinished (--include-unfinished).
enum class Added { kCounted, kTooShort, kUnfinishedScored };

// The evaluation episodes of `run` that its newest checkpoint seals: a resume truncates the
// episodes after the checkpoint and plays them again, so only those before it are final.
// None when the run has no checkpoint that counts its episodes.
Result<std::vector<db::EpisodeRecord>> SealedEvaluations(db::Database& db,
                                                         const db::RunRecord& run) {
  auto cp = db.LatestCheckpoint(run.id);
  EH_TRY(cp);
  std::vector<db::EpisodeRecord> sealed;
  if (!*cp || (*cp)->eval_episodes < 0) return sealed;
  auto episodes = db.Episodes(run.id);
  EH_TRY(episodes);
  for (auto& e : *episodes) {
    if (e.phase == db::Phase::kEval && e.index < (*cp)->eval_episodes) sealed.push_back(e);
  }
  return sealed;
}

// Whether an unfinished run's sealed evaluations (`evals`) already reach the evaluation block of
// `at` or a later one: then no evaluation still to come is at or below `at`, so its score there
// is final.
bool ReachesBlock(const db::RunSpec& spec, const std::map<int64_t, double>& evals, int64_t at) {
  for (const auto& [step, score] : evals) {
    if (NominalStep(spec, step).first >= at) return true;
  }
  return false;
}

// Counts or scores one run in its agent's accumulator of one cell. The run's evaluations are
// read on first need only, into `evals`, which the run's other cells reuse.
// With --at, the run is scored at its last evaluation at or below that many env steps, or left
// out as too short when it has none there; with --include-unfinished too, a pending or running
// run is scored there from its sealed evaluations once they reach that step.
Result<Added> AddRun(db::Database& db, const db::RunRecord& run,
                     const categories::Normalisation& norm, const ReportOptions& options,
                     std::optional<std::map<int64_t, double>>& evals, Acc& a) {
  const std::optional<int64_t> at = options.at_steps;
  a.budgets.insert(at ? std::min(*at, run.spec.budget_steps) : run.spec.budget_steps);
  if (run.status == db::RunStatus::kFailed) {
    ++a.failed;
    return Added::kCounted;
  }
  const bool done = run.status == db::RunStatus::kDone;
  if (!done && !(at && options.include_unfinished)) {
    ++a.unfinished;
    return Added::kCounted;
  }
  if (!evals) {
    auto episodes = done ? db.Episodes(run.id) : SealedEvaluations(db, run);
    EH_TRY(episodes);
    evals = EvalScores(*episodes, norm);
  }
  if (!done && !ReachesBlock(run.spec, *evals, *at)) {
    ++a.unfinished;
    return Added::kCounted;
  }
  if (!at) {
    ScoreRun(a, run, *evals);
    return Added::kCounted;
  }
  std::map<int64_t, double> upto(evals->begin(), evals->upper_bound(*at));
  if (upto.empty() && !evals->empty()) return Added::kTooShort;
  ScoreRun(a, run, upto);
  return done ? Added::kCounted : Added::kUnfinishedScored;
}

// The runs of the agents `options` asks for, in visiting order; an --agents name with no run is
// a typo or a wrong database: an error, with the nearest name.
Result<std::vector<const db::RunRecord*>> WantedRuns(const ReportInputs& in,
                                                     const ReportOptions& options) {
  std::vector<const db::RunRecord*> wanted;
  std::set<std::string> stored_agents;
  for (const auto& run : in.runs) {
    stored_agents.insert(run.spec.agent);
    if (Wanted(options.agents, run.spec.agent)) wanted.push_back(&run);
  }
  for (const auto& name : options.agents) {
    if (!stored_agents.count(name)) {
      return Fail(
          ErrorCode::kInvalidArgument,
          UnknownNameMessage("agent", name,
                             std::vector<std::string>(stored_agents.begin(), stored_agents.end())) +
              " among this database's runs");
    }
  }
  return wanted;
}

// The report's warnings about the runs CollectScores left out (too short for --at, a second run
// of a (task, seed), an unplaceable task) and about --at itself.
void WarnLeftOut(const std::set<int64_t>& short_runs, std::vector<std::string> repeated,
                 const std::set<std::string>& skipped_tasks, const ReportOptions& options,
                 Report* report) {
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
}

}  // namespace

const categories::TaskInfo* StoredTasks::Find(const std::string& name) {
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

// Collects every wanted run into each wanted cell it belongs to, per suite and agent. Runs of
// tasks that cannot be placed are skipped with a report warning; the normalisation each task
// used goes into the report.
Result<Collected> CollectScores(db::Database& db, const categories::TaskTable& table,
                                const categories::CategorySet& cells, const ReportOptions& options,
                                ReportInputs& in, Report* report) {
  Collected acc;
  std::set<std::string> skipped_tasks;
  std::map<std::string, NormalisationEntry> norms;
  auto wanted = WantedRuns(in, options);
  EH_TRY(wanted);
  auto variants = VariantTable::Build(*wanted, options.group_by);
  EH_TRY(variants);
  if (variants->pooled()) {
    report->warnings.push_back(fmt::format(
        "variants pooled over {} (--group-by): a row may hold runs of different settings, and "
        "one task's seed more than once",
        fmt::join(variants->group_by(), ", ")));
  }
  std::vector<std::string> repeated;    // runs left out as a second run of a row's (task, seed)
  std::set<int64_t> short_runs;         // runs with no evaluation at or below --at
  std::set<int64_t> unfinished_scored;  // unfinished runs scored at --at (--include-unfinished)
  for (const auto* run_ptr : *wanted) {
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
      auto added = AddRun(db, run, norm, options, evals, a);
      EH_TRY(added);
      if (*added == Added::kTooShort) short_runs.insert(run.id);
      if (*added == Added::kUnfinishedScored) unfinished_scored.insert(run.id);
    }
  }
  WarnLeftOut(short_runs, std::move(repeated), skipped_tasks, options, report);
  if (!unfinished_scored.empty()) {
    report->warnings.push_back(fmt::format(
        "{} unfinished run(s) scored at {} env steps from the evaluations their newest checkpoint "
        "seals (--include-unfinished): run {}",
        unfinished_scored.size(), *options.at_steps, fmt::join(unfinished_scored, ", run ")));
  }
  for (auto& [task, n] : norms) report->normalisation.push_back(n);
  return acc;
}

// The collected rows of `cell`: suites in the cell's instance order, then any other suite a
// user-defined cell admits, alphabetically.
std::vector<Collected::const_iterator> RowsOfCell(const categories::Category& cell,
                                                  const categories::TaskTable& tasks,
                                                  const Collected& acc) {
  std::vector<Collected::const_iterator> rows;
  for (const auto& suite : cell.Suites(tasks)) {
    if (auto it = acc.find({cell.id, suite}); it != acc.end()) rows.push_back(it);
  }
  for (auto it = acc.lower_bound({cell.id, ""}); it != acc.end() && it->first.first == cell.id;
       ++it) {
    if (std::find(rows.begin(), rows.end(), it) == rows.end()) rows.push_back(it);
  }
  return rows;
}

}  // namespace eh::reports::internal
