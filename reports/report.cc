// Building the report from the database (BuildReport): its steps are the scoring of the runs
// (report_scoring.cc), each cell's agent rows (report_rows.cc) and the comparisons
// (report_comparisons.cc), declared in report_internal.h. Also the orders in which the renderers
// (report_json.cc, report_text.cc, html.cc) list a cell's rows.
#include "reports/report.h"

#include <algorithm>
#include <set>
#include <string>
#include <vector>

#include "reports/report_internal.h"

namespace eh::reports {
namespace internal {

// A distinct, reproducible stream per purpose (cell, agent, statistic) from the user's seed.
uint64_t SeedFor(uint64_t base, const std::string& what) {
  return base ^ std::stoull(db::ConfigHash(what), nullptr, 16);
}

// The names of the tasks an agent's row has scores on.
std::set<std::string> TaskSet(const AgentRow& a) {
  std::set<std::string> s;
  for (const auto& t : a.tasks) s.insert(t.task);
  return s;
}

}  // namespace internal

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

Result<Report> BuildReport(db::Database& db, const categories::TaskTable& tasks,
                           const categories::CategorySet& cells, const ReportOptions& options) {
  if (options.include_unfinished && !options.at_steps) {
    // An unfinished run's final score is not known yet; its score at a step it has passed is.
    return Fail(ErrorCode::kInvalidArgument,
                "--include-unfinished scores unfinished runs at a step they have passed: give "
                "--at too");
  }
  auto inputs = internal::ReadInputs(db, cells, options);
  EH_TRY(inputs);
  Report report;
  report.bootstrap = options.bootstrap;
  report.comparison_replications = options.comparison_replications;
  report.imports = inputs->imports;
  auto acc = internal::CollectScores(db, tasks, cells, options, *inputs, &report);
  EH_TRY(acc);
  // One row per (cell, suite), cells in definition order.
  for (const auto& cell : cells.all()) {
    for (const auto it : internal::RowsOfCell(cell, tasks, *acc)) {
      report.categories.push_back(internal::BuildCell(cell, it->first.second, it->second,
                                                      inputs->family_of, tasks, options));
    }
  }
  internal::AddReturns(&report);
  internal::CrossCategory(&report);
  return report;
}

}  // namespace eh::reports
