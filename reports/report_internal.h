// The steps BuildReport (report.cc) puts together, shared by the files that build a report:
// scoring the runs (report_scoring.cc), each cell's agent rows with their statistics and warnings
// (report_rows.cc), and the comparisons between agents and between cells
// (report_comparisons.cc). Not installed, not for use outside reports/.
#pragma once

#include <cstdint>
#include <deque>
#include <map>
#include <set>
#include <string>
#include <utility>
#include <vector>

#include "categories/category.h"
#include "categories/tasks.h"
#include "common/status.h"
#include "reports/report.h"
#include "results_db/database.h"

namespace eh::reports::internal {

/// Tasks known only from the database's task rows (registrations removed since the run).
class StoredTasks {
 public:
  explicit StoredTasks(std::vector<db::TaskRecord> rows) : rows_(std::move(rows)) {}

  /// The task as stored, or nullptr when there is no usable row.
  const categories::TaskInfo* Find(const std::string& name);

 private:
  std::vector<db::TaskRecord> rows_;
  std::deque<categories::TaskInfo> built_;  // a deque keeps handed-out pointers valid
};

/// The runs' scores at one point of a learning curve.
struct CurveAcc {
  std::map<std::string, std::vector<double>> by_task;  ///< task -> scores
  bool all_final = true;                               ///< every run's final evaluation
};

/// Everything collected for one variant of an agent in one cell before the statistics.
struct Acc {
  std::string name;                                   ///< the registered agent
  VariantDims dims;                                   ///< the variant's settings
  std::set<std::pair<std::string, int64_t>> seeds;    ///< (task and pipeline, seed) of every run
  std::map<std::string, std::vector<double>> scores;  ///< task -> final scores
  std::map<std::string, std::vector<std::pair<int64_t, int64_t>>> runs;  ///< task -> (id, seed)
  std::map<std::string, int> imported;  ///< task -> imported runs among them
  std::map<int64_t, CurveAcc> curve;    ///< nominal step -> scores there
  std::set<std::string> sources;
  std::set<int64_t> budgets;
  int failed = 0, unfinished = 0, invalid = 0;
};

/// (category id, suite): one report cell.
using CellKey = std::pair<std::string, std::string>;
/// Per report cell, per agent: what was collected.
using Collected = std::map<CellKey, std::map<std::string, Acc>>;

/// What a report reads from the database besides episodes.
struct ReportInputs {
  std::vector<db::RunRecord> runs;               ///< in the order their scores are visited
  std::map<std::string, std::string> family_of;  ///< agent -> method family, where known
  std::vector<db::ImportRecord> imports;
  StoredTasks stored;
};

/// A distinct, reproducible stream per purpose (cell, agent, statistic) from the user's seed.
uint64_t SeedFor(uint64_t base, const std::string& what);

/// The names of the tasks an agent's row has scores on.
std::set<std::string> TaskSet(const AgentRow& a);

// Scoring the runs (report_scoring.cc).

/// Reads runs, agent families, imports and stored task rows; an unknown cell id asked for in
/// `options` is an error before anything is read.
Result<ReportInputs> ReadInputs(db::Database& db, const categories::CategorySet& cells,
                                const ReportOptions& options);

/// Collects every wanted run into each wanted cell it belongs to, per suite and agent. Runs of
/// tasks that cannot be placed are skipped with a report warning; the normalisation each task
/// used goes into the report.
Result<Collected> CollectScores(db::Database& db, const categories::TaskTable& tasks,
                                const categories::CategorySet& cells, const ReportOptions& options,
                                ReportInputs& in, Report* report);

/// The collected rows of `cell`: suites in the cell's instance order, then any other suite a
/// user-defined cell admits, alphabetically.
std::vector<Collected::const_iterator> RowsOfCell(const categories::Category& cell,
                                                  const categories::TaskTable& tasks,
                                                  const Collected& acc);

// Each cell's agent rows (report_rows.cc).

/// One report cell (`cell` restricted to `suite`): every agent's row, the warnings, and the
/// comparisons between its agents.
CategoryRow BuildCell(const categories::Category& cell, const std::string& suite,
                      const std::map<std::string, Acc>& agents,
                      const std::map<std::string, std::string>& family_of,
                      const categories::TaskTable& tasks, const ReportOptions& options);

/// Fills every task row's returns (each run's and the mean's, with its interval) from its
/// scores and the task's normalisation.
void AddReturns(Report* report);

// The comparisons (report_comparisons.cc).

/// The comparisons between the cell's scored agents: P(X > Y), the ranking, the family view.
void CompareAgents(CategoryRow* row, const ReportOptions& options);

/// Kendall τ between every pair of cells over the agents (and families) both rank.
void CrossCategory(Report* report);

}  // namespace eh::reports::internal
