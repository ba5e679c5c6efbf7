#include "reports/html.h"

#include <fmt/format.h>

#include <set>

#include "reports/plots.h"

namespace eh::reports {
namespace {

std::string Escape(const std::string& s) {
  std::string out;
  for (char c : s) {
    switch (c) {
      case '&':
        out += "&amp;";
        break;
      case '<':
        out += "&lt;";
        break;
      case '>':
        out += "&gt;";
        break;
      case '"':
        out += "&quot;";
        break;
      default:
        out += c;
    }
  }
  return out;
}

std::string Iv(const Interval& i) {
  if (!i.has_ci) return fmt::format("{:.3f} <span class=ci>[—]</span>", i.point);
  return fmt::format("{:.3f} <span class=ci>[{:.3f}, {:.3f}]</span>", i.point, i.lo, i.hi);
}

Status Figure(std::string* out, const Result<std::string>& svg, const std::string& alt) {
  EH_TRY(svg);
  *out += fmt::format(
      "<figure><img class=\"figure\" alt=\"{}\" src=\"data:image/svg+xml;base64,{}\">"
      "</figure>\n",
      Escape(alt), Base64(*svg));
  return {};
}

// The page's head (title, style sheet) and its opening: what the numbers are, the report's
// warnings, and a note when no run belongs to the selected cells.
std::string PageHead(const Report& report) {
  std::string h = R"(<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8">
<meta http-equiv="Content-Security-Policy" content="default-src 'none'; img-src data:; style-src 'unsafe-inline'">
<title>evalharness report</title>
<style>
body{font-family:"DejaVu Sans",sans-serif;margin:24px;color:#222;max-width:1200px}
table{border-collapse:collapse;margin:8px 0 16px}td,th{border:1px solid #ccc;padding:3px 7px;font-size:13px}
th{background:#f2f2f2}.ci{color:#666;font-size:11px}.warn{color:#8a5a00;font-size:13px}
figure{margin:8px 0}img.figure{max-width:100%;border:1px solid #eee}.imp{color:#6a3d9a}
</style></head><body>
<h1>evalharness report</h1>
)";
  h += "<p>Normalised final scores. " + Escape(DescribeIntervals(report)) +
       " Cells are category × suite: suites are never pooled. <span class=imp>*</span> marks "
       "agents with imported runs.</p>\n";
  for (const auto& w : report.warnings) h += "<p class=warn>warning: " + Escape(w) + "</p>\n";
  if (report.categories.empty())
    h += "<p>No runs in the database belong to the selected cells.</p>\n";
  return h;
}

// The views across cells: the category × family heat-map and the table of Kendall τ between
// the cells' rankings.
Status AcrossCells(std::string* out, const Report& report) {
  std::string& h = *out;
  if (!report.categories.empty()) {
    h += "<h2>Method families across cells</h2>\n";
    EH_TRY(Figure(&h, FamilyHeatmapSvg(report), "category × family heat-map"));
  }
  if (!report.correlations.empty()) {
    h += fmt::format("<h2>Across categories</h2><p>The winner <b>{}</b> between cells.</p>\n",
                     report.winner_changes ? "changes" : "does not change");
    h += "<table><tr><th>cells</th><th>level</th><th>common</th><th>Kendall τ [95% CI]</th>"
         "<th>winners</th></tr>\n";
    for (const auto& r : report.correlations) {
      h += fmt::format(
          "<tr><td>{} vs {}</td><td>{}</td><td>{}</td><td>{}</td><td>{} / {}</td></tr>\n",
          Escape(r.a), Escape(r.b), r.level, r.common.size(), Iv(r.tau), Escape(r.winner_a),
          Escape(r.winner_b));
    }
    h += "</table>\n";
  }
  return {};
}

// A cell's heading, its table of agents (in ranking order) with their aggregates, and the
// warnings about its agents and about the cell.
void CellTable(std::string* out, const CategoryRow& c) {
  std::string& h = *out;
  h += fmt::format("<h2 id=\"{}\">{} ({}) — {}</h2>\n", Escape(c.Key()), Escape(c.id),
                   Escape(c.suite), Escape(c.description));
  h += "<table><tr><th>agent</th><th>family</th><th>steps</th><th>tasks</th><th>runs</th>"
       "<th>failed</th>"
       "<th>mean</th><th>median</th><th>IQM</th><th>optimality gap</th><th>imported</th></tr>\n";
  for (const AgentRow* row : InRankingOrder(c)) {
    const AgentRow& a = *row;
    auto iv = [&](const Interval& i) { return a.n_runs ? Iv(i) : std::string("—"); };
    h += fmt::format(
        "<tr><td>{}{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td>"
        "<td>{}</td><td>{}</td><td>{}</td><td>{}</td></tr>\n",
        Escape(a.agent), a.n_imported ? " <span class=imp>*</span>" : "", Escape(a.family),
        a.budget_steps ? std::to_string(a.budget_steps) : "mixed", a.n_tasks, a.n_runs, a.n_failed,
        iv(a.metrics.mean), iv(a.metrics.median), iv(a.metrics.iqm), iv(a.metrics.optimality_gap),
        a.n_imported ? Escape(fmt::format("{} ({})", a.n_imported, fmt::join(a.sources, "; ")))
                     : "—");
  }
  h += "</table>\n";
  for (const auto& a : c.agents) {
    for (const auto& w : a.warnings) {
      h += "<p class=warn>" + Escape(a.agent) + ": " + Escape(w) + "</p>\n";
    }
  }
  for (const auto& w : c.warnings) h += "<p class=warn>" + Escape(w) + "</p>\n";
}

// A scored cell's ranking by IQM (with P(best) and P(above next)) and its method families' best.
void RankingAndFamilies(std::string* out, const CategoryRow& c) {
  std::string& h = *out;
  if (c.ranking.entries.size() >= 2) {
    h += "<p>" + RankingLead(c.ranking, "<b>", "</b>") + ": ";
    for (size_t i = 0; i < c.ranking.entries.size(); ++i) {
      const auto& e = c.ranking.entries[i];
      h += fmt::format("{}. {} (P(best) {})", i + 1, Escape(e.agent), FormatProbability(e.p_best));
      if (i + 1 < c.ranking.entries.size())
        h += fmt::format(" &gt;<sub>{}</sub> ", FormatProbability(e.p_above_next));
    }
    h += "</p>\n";
  }
  if (!c.families.empty()) {
    h += "<p><b>Method families</b>: ";
    for (const auto& f : c.families) {
      h += fmt::format("{}: {} {}; ", Escape(f.family), Escape(f.agent), Iv(f.iqm));
    }
    h += "</p>\n";
  }
}

// A scored cell's figures: interval estimates, performance profiles, the probability of
// improvement (with two or more ranked agents) and the learning curves.
Status CellFigures(std::string* out, const CategoryRow& c) {
  const std::string key = c.Key();
  EH_TRY(Figure(out, IntervalEstimatesSvg(c), key + " interval estimates"));
  EH_TRY(Figure(out, PerformanceProfilesSvg(c), key + " performance profiles"));
  if (c.ranking.entries.size() >= 2) {
    EH_TRY(Figure(out, ProbabilityMatrixSvg(c), key + " probability of improvement"));
  }
  EH_TRY(Figure(out, LearningCurvesSvg(c), key + " learning curves"));
  return {};
}

// A scored cell task by task: with one or two tasks the aggregates are one number, and the
// results are here (a table of each row's mean return and score, then each task's curves).
Status CellPerTask(std::string* out, const CategoryRow& c) {
  std::string& h = *out;
  h += "<h3>Per task</h3><table><tr><th>task</th><th>agent</th><th>runs</th>"
       "<th>mean return [95% CI]</th><th>score [95% CI]</th></tr>\n";
  std::set<std::string> tasks;
  for (const auto& [row, t] : PerTaskLines(c)) {
    tasks.insert(t->task);
    h += fmt::format("<tr><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td></tr>\n",
                     Escape(t->task), Escape(row->agent), t->scores.size(),
                     FormatInterval(t->mean_return, 1), FormatInterval(t->mean, 3));
  }
  h += "</table>\n";
  const std::string key = c.Key();
  for (const auto& task : tasks) {
    EH_TRY(Figure(&h, TaskCurvesSvg(c, task), key + " " + task + " learning curves"));
  }
  return {};
}

// One cell's section: its table and warnings, and, when some agent has a score, its ranking,
// figures and per-task results.
Status CellSection(std::string* out, const CategoryRow& c) {
  CellTable(out, c);
  bool any_scored = false;
  for (const auto& a : c.agents) any_scored = any_scored || a.n_runs > 0;
  if (!any_scored) return {};
  RankingAndFamilies(out, c);
  EH_TRY(CellFigures(out, c));
  return CellPerTask(out, c);
}

// The closing tables: where each task's normalisation came from, and the imported results.
void Sources(std::string* out, const Report& report) {
  std::string& h = *out;
  if (!report.normalisation.empty()) {
    h += "<h2>Normalisation</h2><table><tr><th>task</th><th>random</th><th>reference</th>"
         "<th>source</th></tr>\n";
    for (const auto& n : report.normalisation) {
      h += fmt::format("<tr><td>{}</td><td>{:g}</td><td>{:g}</td><td>{}{}</td></tr>\n",
                       Escape(n.task), n.norm.random, n.norm.reference, Escape(n.norm.source),
                       n.overridden ? " (override)" : "");
    }
    h += "</table>\n";
  }
  if (!report.imports.empty()) {
    h += "<h2>Imported results</h2><table><tr><th>id</th><th>source</th><th>file</th>"
         "<th>rows</th></tr>\n";
    for (const auto& i : report.imports) {
      h += fmt::format("<tr><td>{}</td><td>{}</td><td>{}</td><td>{}</td></tr>\n", i.id,
                       Escape(i.source), Escape(i.file), i.rows);
    }
    h += "</table>\n";
  }
}

}  // namespace

std::string Base64(const std::string& bytes) {
  static const char kAlphabet[] =
      "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  out.reserve((bytes.size() + 2) / 3 * 4);
  size_t i = 0;
  for (; i + 2 < bytes.size(); i += 3) {
    const uint32_t v = (static_cast<uint8_t>(bytes[i]) << 16) |
                       (static_cast<uint8_t>(bytes[i + 1]) << 8) |
                       static_cast<uint8_t>(bytes[i + 2]);
    out += kAlphabet[(v >> 18) & 63];
    out += kAlphabet[(v >> 12) & 63];
    out += kAlphabet[(v >> 6) & 63];
    out += kAlphabet[v & 63];
  }
  if (i + 1 == bytes.size()) {
    const uint32_t v = static_cast<uint8_t>(bytes[i]) << 16;
    out += kAlphabet[(v >> 18) & 63];
    out += kAlphabet[(v >> 12) & 63];
    out += "==";
  } else if (i + 2 == bytes.size()) {
    const uint32_t v =
        (static_cast<uint8_t>(bytes[i]) << 16) | (static_cast<uint8_t>(bytes[i + 1]) << 8);
    out += kAlphabet[(v >> 18) & 63];
    out += kAlphabet[(v >> 12) & 63];
    out += kAlphabet[(v >> 6) & 63];
    out += '=';
  }
  return out;
}

Result<std::string> ToHtml(const Report& report) {
  std::string h = PageHead(report);
  EH_TRY(AcrossCells(&h, report));
  for (const auto& c : report.categories) {
    EH_TRY(CellSection(&h, c));
  }
  Sources(&h, report);
  h += "</body></html>\n";
  return h;
}

}  // namespace eh::reports
