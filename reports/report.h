// Turns the results database into per-category, per-agent normalised-score summaries, with
// comparisons between agents (probability of improvement, rankings), the method-family view and
// the cross-category view (does the ranking change between categories?).
#pragma once

#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "categories/category.h"
#include "common/status.h"
#include "reports/import.h"
#include "reports/statistics.h"
#include "reports/variants.h"
#include "results_db/database.h"

namespace eh::reports {

/// One task's contribution to an agent's row.
struct TaskScores {
  std::string task;
  std::vector<double> scores;    ///< normalised final eval score of each scored run
  std::vector<int64_t> run_ids;  ///< the database id of each scored run, in `scores`' order
  std::vector<int64_t> seeds;    ///< the seed of each scored run, in `scores`' order
  /// Each scored run's final mean return (the task's normalisation undone; NaN where the report
  /// has none for the task), in `scores`' order.
  std::vector<double> returns;
  int n_imported = 0;  ///< how many of them are imported runs
  /// The task's learning curve: at each evaluation block (nominal step), the mean score of the
  /// task's runs that reached it, and how many did.
  struct CurveStep {
    int64_t step = 0;
    double mean = 0.0;
    int n_runs = 0;
  };
  std::vector<CurveStep> curve;
  /// The mean of `scores` with a percentile interval over its runs (comparison replications;
  /// no interval with one run), and the same in raw returns (the task's normalisation undone).
  Interval mean;
  Interval mean_return;
};

/// One point of a learning curve: the aggregate over tasks at one evaluation block. Runs are
/// matched by block, not by the exact env step at which the block started (episodes of varying
/// length make that step differ between runs).
struct CurvePoint {
  int64_t step = 0;  ///< nominal step: block k at k × eval_every, the final evaluation at budget
  bool is_final = false;  ///< every run's evaluation here is its final one
  int n_tasks = 0;
  int n_runs = 0;
  double mean = 0.0;
  Interval iqm;  ///< IQM with a percentile interval (comparison replications)
};

/// One variant of an agent in one cell (category × suite).
struct AgentRow {
  /// The row's label: the agent's name, with what sets this variant apart from the agent's
  /// others in the report ("sac [batch_size=128, precision=bf16]"); see reports/variants.h.
  std::string agent;
  std::string name;     ///< the registered agent's name
  VariantDims variant;  ///< the variant's settings (after --group-by pooling)
  /// The runs' budget in env steps (0 when pooled runs have different budgets).
  int64_t budget_steps = 0;
  std::string family;               ///< method family from the agents table ("" if unknown)
  std::vector<std::string> suites;  ///< suites its tasks come from (one per cell)
  int n_tasks = 0;
  int n_runs = 0;        ///< runs that contribute scores
  int n_failed = 0;      ///< failed runs (or done without an evaluation), excluded and reported
  int n_unfinished = 0;  ///< pending or running runs
  int n_invalid = 0;     ///< done runs whose score is not finite, excluded and reported
  int n_imported = 0;    ///< contributing runs that were imported (see `sources`)
  std::vector<std::string> sources;  ///< import sources of imported runs
  int min_runs_per_task = 0, max_runs_per_task = 0;
  std::vector<TaskScores> tasks;
  AggregateIntervals metrics;
  std::vector<ProfilePoint> profile;     ///< performance profile over the cell's tau grid
  std::vector<CurvePoint> curve;         ///< learning curve from every stored evaluation point
  std::vector<double> iqm_distribution;  ///< bootstrap IQMs (rankings, τ); not rendered
  std::vector<std::string> warnings;
};

/// P(row > column) for one ordered pair of agents in a cell, over the tasks both have.
struct PairComparison {
  std::string x, y;
  Interval probability;
  int n_tasks = 0;  ///< common tasks the probability averages over
};

/// One place in a cell's ranking by IQM.
struct RankEntry {
  std::string agent;
  std::string family;
  Interval iqm;
  /// P(this agent's IQM beats the next one's); nullopt where the cell has nothing to resample.
  std::optional<double> p_above_next = 1.0;
  std::optional<double> p_best = 0.0;  ///< P(this agent has the highest IQM); nullopt likewise
};

/// A cell's ranking by IQM and how much to trust it.
struct CellRanking {
  std::vector<RankEntry> entries;  ///< best first
  /// Fraction of bootstrap replications with the same order; nullopt where the cell has nothing
  /// to resample (see CategoryRow::within_task_variation).
  std::optional<double> p_order_holds = 0.0;
  bool same_tasks = true;  ///< every ranked agent has the same task set
};

/// The best algorithm of one method family in one cell.
struct FamilyBest {
  std::string family;
  std::string agent;
  Interval iqm;
  /// P(this family's best has the highest IQM among the families); nullopt where the cell has
  /// nothing to resample.
  std::optional<double> p_best = 0.0;
};

/// One report cell: a category restricted to one suite (suites are never pooled).
struct CategoryRow {
  std::string id;
  std::string description;
  std::string suite;
  std::vector<double> taus;  ///< performance-profile thresholds
  std::vector<AgentRow> agents;
  std::vector<PairComparison> comparisons;  ///< every ordered pair of agents
  CellRanking ranking;
  std::vector<FamilyBest> families;  ///< best first
  /// False when every scored agent has exactly one run on each of its tasks: resampling runs
  /// then changes nothing, so unless tasks are resampled no interval or ranking probability of
  /// the cell is reported (a note says so).
  bool within_task_variation = true;
  /// Warnings about the cell, including those that hold for every agent of it (said once,
  /// naming the agents, instead of once per agent).
  std::vector<std::string> warnings;

  /// "C8/dmc": how cross-category results name the cell.
  std::string Key() const { return id + "/" + suite; }
};

/// Kendall τ between two cells' rankings of what they have in common.
struct RankCorrelation {
  std::string a, b;                 ///< cell keys
  std::string level;                ///< "agents" or "families"
  std::vector<std::string> common;  ///< agents or families ranked in both
  Interval tau;
  std::string winner_a, winner_b;
};

/// Where a task's normalisation came from, recorded in the report.
struct NormalisationEntry {
  std::string task;
  categories::Normalisation norm;
  bool overridden = false;
};

/// The whole report.
struct Report {
  std::vector<CategoryRow> categories;
  BootstrapOptions bootstrap;
  int comparison_replications = 2000;
  std::vector<RankCorrelation> correlations;
  bool winner_changes = false;  ///< the top agent (or family) differs between some cells
  std::vector<NormalisationEntry> normalisation;
  std::vector<db::ImportRecord> imports;
  std::vector<std::string> warnings;
};

/// What to report on.
struct ReportOptions {
  std::vector<std::string> categories;  ///< empty = every cell that has runs
  std::vector<std::string> agents;      ///< empty = all
  /// Variant dimensions to pool over (reports/variants.h): runs that differ only there share a
  /// row, which may then hold one (task, seed) more than once; the report says so.
  std::vector<std::string> group_by;
  /// Score every run at its last evaluation at or below this many env steps (the 100k and 500k
  /// views of papers), its curve cut there too; unset: at its final evaluation.
  std::optional<int64_t> at_steps;
  /// With at_steps: also score pending and running runs there, from the evaluations their newest
  /// checkpoint seals (a resume plays the later ones again), once those reach at_steps.
  bool include_unfinished = false;
  BootstrapOptions bootstrap;          ///< aggregates (50 000 replications by default)
  int comparison_replications = 2000;  ///< profiles, P(X > Y), learning curves
  NormalisationOverrides overrides;    ///< per-task normalisation replacing the registry's
};

/// The task × run matrix as CSV (`report --format csv --per-run`): one row per scored run of
/// every cell's rows, with its database id, seed, final score and final mean return.
std::string ToPerRunCsv(const Report& report);

/// One line of a cell's per-task table: a row's scores on one task.
struct TaskLine {
  const AgentRow* row;
  const TaskScores* task;
};

/// The cell's per-task table: tasks in name order, each task's rows in the cell's order.
std::vector<TaskLine> PerTaskLines(const CategoryRow& cell);

/// The cell's rows in ranking order (best IQM first), then the rows without a score in their
/// own order: how the Markdown and HTML tables list them.
std::vector<const AgentRow*> InRankingOrder(const CategoryRow& cell);

/// Reads runs and their evaluations and aggregates them per cell (category × suite) and agent.
/// A run's score is the mean normalised return of its last evaluation point's episodes. Runs
/// are matched and normalised by `tasks` (built-ins plus registered tasks); a task in neither is
/// read from the database's task row, stored when its run was planned, so a report still places
/// runs of a registration removed since.
Result<Report> BuildReport(db::Database& db, const categories::TaskTable& tasks,
                           const categories::CategorySet& cells, const ReportOptions& options);

/// The report as JSON: {"categories":[{"id", "suite", "agents":[{"agent","n_tasks","n_runs",
/// "metrics":{"mean":{"point","ci":[lo,hi]}, ...}, "profile", "curve"}], "comparisons",
/// "ranking", "families"}], "cross_category", "normalisation", "imports", "bootstrap"} — the
/// full shape is documented in docs/reports.md.
nlohmann::json ToJson(const Report& report);

/// "0.500 [0.400, 0.600]" with `precision` decimals, or "0.500 [—]" when there is no interval.
std::string FormatInterval(const Interval& interval, int precision);

/// "0.97", or "—" when the probability is unavailable (nothing to resample).
std::string FormatProbability(const std::optional<double>& probability);

/// "Ranking by IQM (the whole order holds in 97% of bootstrap replications)", or "… (how often
/// the order holds: —)" when nothing was resampled; the heading words go between `open` and
/// `close`, each format's emphasis ("**" in Markdown, <b> in HTML).
std::string RankingLead(const CellRanking& ranking, const std::string& open,
                        const std::string& close);

/// One sentence (plain text) saying which intervals use which method, resampling, replications
/// and seed; the Markdown and HTML reports print it.
std::string DescribeIntervals(const Report& report);

/// The report as Markdown: a table per cell plus rankings, families and the cross-category view.
std::string ToMarkdown(const Report& report);

/// The report as CSV, one line per cell × agent × aggregate.
std::string ToCsv(const Report& report);

}  // namespace eh::reports
