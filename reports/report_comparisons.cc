// The comparisons between agents: within a cell, P(X > Y) over the tasks both have, the ranking
// by IQM with how often it holds, and the best of each method family; across cells, Kendall τ
// between the cells' rankings of what they have in common.
#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <iterator>
#include <map>
#include <set>
#include <string>
#include <utility>
#include <vector>

#include "reports/report_internal.h"

namespace eh::reports::internal {
namespace {

// The agent's scores on `tasks`, in that order.
ScoresByTask Restrict(const AgentRow& a, const std::vector<std::string>& tasks) {
  ScoresByTask out;
  for (const auto& name : tasks) {
    for (const auto& t : a.tasks) {
      if (t.task == name) out.push_back(t.scores);
    }
  }
  return out;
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

}  // namespace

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

}  // namespace eh::reports::internal
