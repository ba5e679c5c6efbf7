// The report as text: Markdown (ToMarkdown), CSV (ToCsv) and the interval formatting they and
// the HTML report share.
#include <fmt/format.h>

#include <algorithm>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include "common/csv.h"
#include "common/names.h"
#include "reports/report.h"

namespace eh::reports {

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

std::string RankingLead(const CellRanking& ranking, const std::string& open,
                        const std::string& close) {
  const std::string heading = open + "Ranking by IQM" + close;
  if (!ranking.p_order_holds) return heading + " (how often the order holds: —)";
  return fmt::format("{} (the whole order holds in {:.0f}% of bootstrap replications)", heading,
                     100 * *ranking.p_order_holds);
}

namespace {

// A name as one Markdown table cell: `|` escaped and line breaks as spaces, so a user's name
// (a hand-edited agents file, an imported table) cannot split or end the table.
std::string MdCell(std::string_view name) {
  std::string out;
  // Control characters are escaped first (Printable turns a newline into "\x0a", so nothing
  // breaks the row); a '|' would end the cell.
  for (char ch : Printable(name)) {
    if (ch == '|') {
      out += "\\|";
    } else {
      out += ch;
    }
  }
  return out;
}

// A cell's table of agents, then the agents' and the cell's warnings.
std::string AgentsMarkdown(const CategoryRow& c) {
  std::string out;
  out +=
      "| agent | suite | steps | tasks | runs | mean [95% CI] | median | IQM | optimality gap | "
      "family | imported |\n";
  out += "|---|---|---|---|---|---|---|---|---|---|---|\n";
  for (const AgentRow* row : InRankingOrder(c)) {
    const AgentRow& a = *row;
    auto iv = [&](const Interval& i) { return a.n_runs ? FormatInterval(i, 3) : std::string("—"); };
    out += fmt::format(
        "| {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} |\n", MdCell(a.agent),
        fmt::join(a.suites, "+"), a.budget_steps ? std::to_string(a.budget_steps) : "mixed",
        a.n_tasks, a.n_runs, iv(a.metrics.mean), iv(a.metrics.median), iv(a.metrics.iqm),
        iv(a.metrics.optimality_gap), a.family.empty() ? "—" : MdCell(a.family),
        a.n_imported ? fmt::format("{} ({})", a.n_imported, fmt::join(a.sources, "; "))
                     : std::string("—"));
  }
  for (const auto& a : c.agents) {
    for (const auto& w : a.warnings) {
      out += fmt::format("\n> {}: {}", Printable(a.agent), Printable(w));
    }
  }
  // Warnings name agents and tasks: escaped like the cells, so a name cannot end the quote.
  for (const auto& w : c.warnings) out += fmt::format("\n> {}", Printable(w));
  return out;
}

// A cell's ranking by IQM and its P(row > column) table (cells with two ranked agents or more).
std::string RankingMarkdown(const CategoryRow& c) {
  std::string out = "\n\n" + RankingLead(c.ranking, "**", "**") + ": ";
  for (size_t i = 0; i < c.ranking.entries.size(); ++i) {
    const auto& e = c.ranking.entries[i];
    out += fmt::format("{}. {} ({:.3f}, P(best) {})", i + 1, e.agent, e.iqm.point,
                       FormatProbability(e.p_best));
    if (i + 1 < c.ranking.entries.size()) {
      out += fmt::format(" >[{}] ", FormatProbability(e.p_above_next));
    }
  }
  out += "\n\n| P(row > column) |";
  for (const auto& e : c.ranking.entries) out += " " + MdCell(e.agent) + " |";
  out += "\n|---|";
  for (size_t i = 0; i < c.ranking.entries.size(); ++i) out += "---|";
  out += "\n";
  for (const auto& x : c.ranking.entries) {
    out += "| " + MdCell(x.agent) + " |";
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
  return out;
}

// A cell's task × agent table: each task's raw mean return and normalised score with their
// intervals over its runs, and the runs (with one or two tasks, the aggregates are one number
// and this is where the results are).
std::string PerTaskMarkdown(const CategoryRow& c) {
  std::string out =
      "\n**Per task** (mean over runs, 95% percentile interval over runs):\n\n"
      "| task | agent | runs | return [95% CI] | score [95% CI] |\n|---|---|---|---|---|\n";
  for (const auto& [row, t] : PerTaskLines(c)) {
    out += fmt::format("| {} | {} | {} | {} | {} |\n", MdCell(t->task), MdCell(row->agent),
                       t->scores.size(), FormatInterval(t->mean_return, 1),
                       FormatInterval(t->mean, 3));
  }
  return out;
}

// One cell's section: heading, agents, ranking and method families.
std::string CellMarkdown(const CategoryRow& c) {
  std::string out = fmt::format("## {} ({}) — {}\n\n", c.id, c.suite, c.description);
  out += AgentsMarkdown(c);
  if (c.ranking.entries.size() >= 2) out += RankingMarkdown(c);
  if (!c.families.empty()) {
    // A blank line first: the warnings' quote block would otherwise swallow the paragraph.
    out += "\n\n**Method families** (best algorithm of each, by IQM): ";
    std::vector<std::string> parts;
    for (const auto& f : c.families) {
      parts.push_back(fmt::format("{}: {} {}", f.family, f.agent, FormatInterval(f.iqm, 3)));
    }
    out += fmt::format("{}\n", fmt::join(parts, "; "));
  }
  if (std::any_of(c.agents.begin(), c.agents.end(), [](const AgentRow& a) { return a.n_runs; })) {
    out += PerTaskMarkdown(c);
  }
  out += "\n";
  return out;
}

// The section comparing rankings across cells ("" when there is nothing to compare).
std::string CrossCategoryMarkdown(const Report& report) {
  if (report.correlations.empty()) return "";
  std::string out = fmt::format("## Across categories\n\nThe winner {} between cells.\n\n",
                                report.winner_changes ? "changes" : "does not change");
  out += "| cells | level | common | Kendall τ [95% CI] | winners |\n|---|---|---|---|---|\n";
  for (const auto& r : report.correlations) {
    out += fmt::format("| {} vs {} | {} | {} | {} | {} / {} |\n", MdCell(r.a), MdCell(r.b), r.level,
                       r.common.size(), FormatInterval(r.tau, 2), MdCell(r.winner_a),
                       MdCell(r.winner_b));
  }
  out += "\n";
  return out;
}

}  // namespace

std::string ToMarkdown(const Report& report) {
  std::string out;
  if (report.categories.empty()) out += "No runs in the database belong to the selected cells.\n";
  for (const auto& c : report.categories) out += CellMarkdown(c);
  out += CrossCategoryMarkdown(report);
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
  for (const auto& w : report.warnings) out += "\nwarning: " + Printable(w) + "\n";
  return out;
}

namespace {

// "point,lo,hi", the bounds empty where there is no interval to give (as for a missing value).
std::string CsvInterval(const Interval& iv) {
  return iv.has_ci ? fmt::format("{:.6g},{:.6g},{:.6g}", iv.point, iv.lo, iv.hi)
                   : fmt::format("{:.6g},,", iv.point);
}

}  // namespace

std::string ToPerRunCsv(const Report& report) {
  std::string out = "category,suite,agent,family,task,run_id,seed,score,return\n";
  for (const auto& c : report.categories) {
    for (const auto& a : c.agents) {
      for (const auto& t : a.tasks) {
        for (size_t i = 0; i < t.scores.size(); ++i) {
          out += fmt::format("{},{},{},{},{},{},{},{:.6g},{:.6g}\n", CsvField(c.id),
                             CsvField(c.suite), CsvField(a.agent), CsvField(a.family),
                             CsvField(t.task), t.run_ids[i], t.seeds[i], t.scores[i], t.returns[i]);
        }
      }
    }
  }
  return out;
}

std::string ToCsv(const Report& report) {
  std::string out =
      "category,agent,suites,n_tasks,n_runs,n_failed,n_unfinished,metric,point,ci_lo,ci_hi,"
      "family,n_imported,interval,budget_steps,task\n";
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
        const std::string suffix = fmt::format(",{},{},{},{},\n", CsvField(a.family), a.n_imported,
                                               method, a.budget_steps);
        if (a.n_runs == 0) {
          out += prefix + ",," + suffix;
        } else {
          out += prefix + CsvInterval(iv) + suffix;
        }
      }
      // Per task: the mean score and mean return over the task's runs, the task last.
      for (const auto& t : a.tasks) {
        for (const auto& [metric, iv] :
             {std::pair<const char*, const Interval*>{"task_mean", &t.mean},
              {"task_mean_return", &t.mean_return}}) {
          out +=
              fmt::format("{},{},{},1,{},,,{},{},{},{},{},{},{}\n", CsvField(c.id),
                          CsvField(a.agent), CsvField(fmt::format("{}", fmt::join(a.suites, "+"))),
                          t.scores.size(), metric, CsvInterval(*iv), CsvField(a.family),
                          t.n_imported, method, a.budget_steps, CsvField(t.task));
        }
      }
    }
  }
  return out;
}

}  // namespace eh::reports
