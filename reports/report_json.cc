// The report as JSON (ToJson): the shape docs/reports.md documents.
#include <nlohmann/json.hpp>
#include <optional>
#include <string>

#include "reports/report.h"

namespace eh::reports {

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

namespace {

// One agent's row of a cell: counts, per-task scores, aggregates, profile and learning curve.
nlohmann::json AgentJson(const AgentRow& a) {
  using nlohmann::json;
  json metrics = json::object();
  if (a.n_runs > 0) {
    for (int k = 0; k < 4; ++k) metrics[AggregateName(k)] = IntervalJson(a.metrics.at(k));
  }
  json tasks = json::array();
  for (const auto& t : a.tasks) {
    json curve = json::array();
    for (const auto& p : t.curve) {
      curve.push_back({{"step", p.step}, {"mean", p.mean}, {"n_runs", p.n_runs}});
    }
    tasks.push_back({{"task", t.task},
                     {"curve", curve},
                     {"scores", t.scores},
                     {"n_imported", t.n_imported},
                     {"mean", IntervalJson(t.mean)},
                     {"mean_return", IntervalJson(t.mean_return)}});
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
  return {{"agent", a.agent},         {"name", a.name},
          {"variant", a.variant},     {"budget_steps", a.budget_steps},
          {"family", a.family},       {"suites", a.suites},
          {"n_tasks", a.n_tasks},     {"n_runs", a.n_runs},
          {"n_failed", a.n_failed},   {"n_unfinished", a.n_unfinished},
          {"n_invalid", a.n_invalid}, {"n_imported", a.n_imported},
          {"sources", a.sources},     {"runs_per_task", {a.min_runs_per_task, a.max_runs_per_task}},
          {"metrics", metrics},       {"tasks", tasks},
          {"profile", profile},       {"curve", curve},
          {"warnings", a.warnings}};
}

// One report cell: its agents, the comparisons between them, the ranking and the families.
nlohmann::json CellJson(const CategoryRow& c) {
  using nlohmann::json;
  json agents = json::array();
  for (const auto& a : c.agents) agents.push_back(AgentJson(a));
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
  return {{"id", c.id},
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
          {"warnings", c.warnings}};
}

}  // namespace

nlohmann::json ToJson(const Report& report) {
  using nlohmann::json;
  json cats = json::array();
  for (const auto& c : report.categories) cats.push_back(CellJson(c));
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

}  // namespace eh::reports
