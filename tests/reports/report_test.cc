#include "reports/report.h"

#include <fmt/format.h>
#include <gtest/gtest.h>

#include <algorithm>

#include "categories/tasks.h"
#include "reports/html.h"
#include "suites/builtin_tasks.h"

namespace eh::reports {
namespace {

// Stores a done run whose final evaluation has the given returns (and an earlier one that
// must be ignored).
int64_t AddRun(db::Database& db, const std::string& agent, const std::string& task, int64_t seed,
               const std::vector<double>& final_returns, const std::string& status = "done",
               const std::string& distractor = "none") {
  db::RunSpec s;
  s.agent = agent;
  s.agent_version = "1";
  s.task = task;
  s.distractor = distractor;
  s.seed = seed;
  s.budget_steps = 2000;
  s.eval_every = 1000;
  s.eval_episodes = static_cast<int64_t>(final_returns.size());
  s.config_json =
      "{\"agent\":\"" + agent + "\",\"task\":\"" + task + "\",\"d\":\"" + distractor + "\"}";
  const int64_t id = *db.EnsureRun(s);
  std::vector<db::EpisodeRecord> eps;
  for (size_t i = 0; i < final_returns.size(); ++i) {
    db::EpisodeRecord early{id, db::Phase::kEval, static_cast<int64_t>(i), 1000, 1000, 1000.0, 1000,
                            0.1};
    db::EpisodeRecord last{id,
                           db::Phase::kEval,
                           static_cast<int64_t>(i + final_returns.size()),
                           2000,
                           2000,
                           final_returns[i],
                           1000,
                           0.1};
    eps.push_back(early);
    eps.push_back(last);
  }
  EXPECT_TRUE(db.AppendEpisodes(id, eps));
  if (status == "done") {
    EXPECT_TRUE(db.FinishRun(id, db::RunStatus::kDone, ""));
  } else if (status == "failed") {
    EXPECT_TRUE(db.FinishRun(id, db::RunStatus::kFailed, "boom"));
  }
  return id;
}

// Stores a done run with one eval episode per (eval_step, return) pair, in that order.
void AddRunWithEvals(db::Database& db, const std::string& agent, const std::string& task,
                     int64_t seed, int64_t budget, int64_t eval_every,
                     const std::vector<std::pair<int64_t, double>>& evals) {
  db::RunSpec s;
  s.agent = agent;
  s.agent_version = "1";
  s.task = task;
  s.seed = seed;
  s.budget_steps = budget;
  s.eval_every = eval_every;
  s.eval_episodes = 1;
  s.config_json = "{\"agent\":\"" + agent + "\",\"task\":\"" + task + "\"}";
  const int64_t id = *db.EnsureRun(s);
  std::vector<db::EpisodeRecord> eps;
  for (size_t i = 0; i < evals.size(); ++i) {
    const auto [step, ret] = evals[i];
    eps.push_back({id, db::Phase::kEval, static_cast<int64_t>(i), step, step, ret, 100, 0.1});
  }
  EXPECT_TRUE(db.AppendEpisodes(id, eps));
  EXPECT_TRUE(db.FinishRun(id, db::RunStatus::kDone, ""));
}

int Count(const std::string& text, const std::string& what) {
  int n = 0;
  for (size_t at = text.find(what); at != std::string::npos; at = text.find(what, at + 1)) ++n;
  return n;
}

TEST(Report, ScoresFinalEvaluationsPerCategoryAndAgent) {
  auto db = db::Database::Open(":memory:");
  ASSERT_TRUE(db);
  AddRun(*db, "random", "dmc/cartpole-swingup", 0, {100, 300});  // score 0.2
  AddRun(*db, "random", "dmc/cartpole-swingup", 1, {400, 400});  // score 0.4
  AddRun(*db, "random", "dmc/cartpole-swingup", 2, {0}, "failed");
  AddRun(*db, "random", "dmc/cartpole-swingup", 3, {0}, "running");
  // A natural-video run belongs to C4, not C8.
  AddRun(*db, "random", "dmc/cartpole-swingup", 0, {900}, "done", "natural-video");
  auto cells = categories::CategorySet::Builtin(suites::BuiltinTaskTable());
  ReportOptions o;
  o.bootstrap.replications = 1000;
  auto report = BuildReport(*db, suites::BuiltinTaskTable(), *cells, o);
  ASSERT_TRUE(report) << report.error().message;
  ASSERT_EQ(report->categories.size(), 2u);
  EXPECT_EQ(report->categories[0].id, "C4");
  EXPECT_EQ(report->categories[1].id, "C8");
  const auto& c8 = report->categories[1].agents.at(0);
  EXPECT_EQ(c8.agent, "random");
  EXPECT_EQ(c8.n_tasks, 1);
  EXPECT_EQ(c8.n_runs, 2);
  EXPECT_EQ(c8.n_failed, 1);
  EXPECT_EQ(c8.n_unfinished, 1);
  EXPECT_NEAR(c8.metrics.mean.point, 0.3, 1e-12);
  EXPECT_NEAR(c8.metrics.mean.lo, 0.2, 1e-12);
  EXPECT_NEAR(c8.metrics.mean.hi, 0.4, 1e-12);
  EXPECT_NEAR(report->categories[0].agents.at(0).metrics.mean.point, 0.9, 1e-12);

  const auto j = ToJson(*report);
  const auto& a = j["categories"][1]["agents"][0];
  EXPECT_EQ(j["categories"][1]["id"], "C8");
  EXPECT_EQ(a["agent"], "random");
  EXPECT_EQ(a["n_tasks"], 1);
  EXPECT_EQ(a["n_runs"], 2);
  EXPECT_NEAR(a["metrics"]["mean"]["point"].get<double>(), 0.3, 1e-12);
  EXPECT_EQ(a["metrics"]["mean"]["ci"].size(), 2u);
  EXPECT_TRUE(a["metrics"].contains("iqm"));
  EXPECT_NE(ToMarkdown(*report).find("| random | dmc | 2000 | 1 | 2 | 0.300"), std::string::npos);
  EXPECT_NE(ToCsv(*report).find("C8,random,dmc,1,2,1,1,mean,0.3,"), std::string::npos);

  // Per task: the mean score over the task's runs and the same in raw returns, with intervals
  // over its runs, in every format.
  ASSERT_EQ(c8.tasks.size(), 1u);
  EXPECT_NEAR(c8.tasks[0].mean.point, 0.3, 1e-12);
  EXPECT_NEAR(c8.tasks[0].mean_return.point, 300.0, 1e-9);
  EXPECT_TRUE(c8.tasks[0].mean_return.has_ci);
  EXPECT_NEAR(c8.tasks[0].mean_return.lo, 200.0, 1e-9);
  EXPECT_NEAR(c8.tasks[0].mean_return.hi, 400.0, 1e-9);
  const std::string md = ToMarkdown(*report);
  EXPECT_NE(md.find("| dmc/cartpole-swingup | random | 2 | 300.0 [200.0, 400.0] | 0.300 [0.200, "
                    "0.400] |"),
            std::string::npos)
      << md;
  EXPECT_NE(
      ToCsv(*report).find("C8,random,dmc,1,2,,,task_mean_return,300,200,400,,0,percentile,2000,dmc/"
                          "cartpole-swingup\n"),
      std::string::npos)
      << ToCsv(*report);
  EXPECT_NEAR(a["tasks"][0]["mean_return"]["point"].get<double>(), 300.0, 1e-9);
  // The task's own learning curve: the mean over its runs at each block (1000: both runs'
  // early evaluations of 1000, score 1; 2000: their final ones), drawn per task in the HTML.
  ASSERT_EQ(c8.tasks[0].curve.size(), 2u);
  EXPECT_EQ(c8.tasks[0].curve[0].step, 1000);
  EXPECT_NEAR(c8.tasks[0].curve[0].mean, 1.0, 1e-12);
  EXPECT_EQ(c8.tasks[0].curve[0].n_runs, 2);
  EXPECT_NEAR(c8.tasks[0].curve[1].mean, 0.3, 1e-12);
  EXPECT_EQ(a["tasks"][0]["curve"][1]["n_runs"], 2);
  auto html = ToHtml(*report);
  ASSERT_TRUE(html) << html.error().message;
  EXPECT_NE(html->find("alt=\"C8/dmc dmc/cartpole-swingup learning curves\""), std::string::npos);
  // The task × run matrix: each scored run of the row, its id and seed, score and return.
  const std::string per_run = ToPerRunCsv(*report);
  EXPECT_NE(per_run.find("category,suite,agent,family,task,run_id,seed,score,return\n"),
            std::string::npos);
  EXPECT_NE(per_run.find("C8,dmc,random,,dmc/cartpole-swingup,1,0,0.2,200\n"), std::string::npos)
      << per_run;
  EXPECT_NE(per_run.find("C8,dmc,random,,dmc/cartpole-swingup,2,1,0.4,400\n"), std::string::npos)
      << per_run;
  // The warnings' quote block is closed before the next paragraph.
  EXPECT_NE(md.find("\n\n**Method families**"), std::string::npos) << md;

  // Runs on one of C8's five tasks: the cell says its aggregates describe that task only.
  const auto& w = report->categories[1].warnings;
  EXPECT_EQ(std::count(w.begin(), w.end(),
                       "the runs cover 1 of the cell's 5 dmc tasks (none on dmc/cheetah-run, "
                       "dmc/walker-walk, dmc/reacher-easy, dmc/finger-spin): its aggregates "
                       "describe those tasks, not the whole cell"),
            1)
      << j["categories"][1]["warnings"].dump(1);

  o.categories = {"C8"};
  auto only = BuildReport(*db, suites::BuiltinTaskTable(), *cells, o);
  ASSERT_TRUE(only);
  ASSERT_EQ(only->categories.size(), 1u);
  o.categories = {"C88"};
  EXPECT_FALSE(BuildReport(*db, suites::BuiltinTaskTable(), *cells, o));
}

TEST(Report, AtariScoresAreHumanNormalised) {
  auto db = db::Database::Open(":memory:");
  ASSERT_TRUE(db);
  AddRun(*db, "der", "ale/Pong", 0, {14.6});
  auto cells = categories::CategorySet::Builtin(suites::BuiltinTaskTable());
  ReportOptions o;
  o.bootstrap.replications = 200;
  auto report = BuildReport(*db, suites::BuiltinTaskTable(), *cells, o);
  ASSERT_TRUE(report);
  ASSERT_EQ(report->categories.size(), 1u);
  EXPECT_EQ(report->categories[0].id, "C3");
  EXPECT_NEAR(report->categories[0].agents[0].metrics.mean.point, 1.0, 1e-12);
}

// Two agents of different families on the five C8 tasks and the six C4 tasks; "good" wins C8,
// "bad" wins C4 (so the winner changes and the rank correlation is negative).
void FillTwoCells(db::Database& db) {
  ASSERT_TRUE(db.UpsertAgent({"good", "1", "Contrastive", "{}"}));
  ASSERT_TRUE(db.UpsertAgent({"bad", "1", "Reconstruction", "{}"}));
  const std::vector<std::string> c8 = {"dmc/cartpole-swingup", "dmc/cheetah-run", "dmc/walker-walk",
                                       "dmc/reacher-easy", "dmc/finger-spin"};
  for (int seed = 0; seed < 5; ++seed) {
    for (size_t t = 0; t < c8.size(); ++t) {
      const double d = 10.0 * seed + 7.0 * static_cast<double>(t);
      AddRun(db, "good", c8[t], seed, {700 + d});
      AddRun(db, "bad", c8[t], seed, {300 + d});
      AddRun(db, "good", c8[t], seed, {200 + d}, "done", "natural-video");
      AddRun(db, "bad", c8[t], seed, {600 + d}, "done", "natural-video");
    }
  }
}

TEST(Report, ComparesAgentsRanksThemAndSeesTheWinnerChange) {
  auto db = db::Database::Open(":memory:");
  ASSERT_TRUE(db);
  FillTwoCells(*db);
  AddRun(*db, "good", "dmc/cheetah-run", 9, {0}, "failed");
  auto cells = categories::CategorySet::Builtin(suites::BuiltinTaskTable());
  ReportOptions o;
  o.bootstrap.replications = 2000;
  o.comparison_replications = 300;
  auto report = BuildReport(*db, suites::BuiltinTaskTable(), *cells, o);
  ASSERT_TRUE(report) << report.error().message;
  ASSERT_EQ(report->categories.size(), 2u);
  const auto& c4 = report->categories[0];
  const auto& c8 = report->categories[1];
  EXPECT_EQ(c8.Key(), "C8/dmc");
  ASSERT_EQ(c8.ranking.entries.size(), 2u);
  EXPECT_EQ(c8.ranking.entries[0].agent, "good");
  EXPECT_EQ(c8.ranking.entries[0].family, "Contrastive");
  EXPECT_GT(c8.ranking.p_order_holds, 0.99);
  EXPECT_EQ(c4.ranking.entries[0].agent, "bad");
  ASSERT_EQ(c8.families.size(), 2u);
  EXPECT_EQ(c8.families[0].family, "Contrastive");
  EXPECT_EQ(c4.families[0].family, "Reconstruction");
  // P(good > bad) in C8 is 1 on every task.
  bool found = false;
  for (const auto& p : c8.comparisons) {
    if (p.x == "good" && p.y == "bad") {
      found = true;
      EXPECT_DOUBLE_EQ(p.probability.point, 1.0);
      EXPECT_EQ(p.n_tasks, 5);
    }
  }
  EXPECT_TRUE(found);
  EXPECT_TRUE(report->winner_changes);
  ASSERT_FALSE(report->correlations.empty());
  EXPECT_DOUBLE_EQ(report->correlations[0].tau.point, -1.0);
  EXPECT_EQ(report->correlations[0].winner_a, "bad");
  EXPECT_EQ(report->correlations[0].winner_b, "good");
  // The tables list rows in ranking order ("bad" sorts first by name, "good" ranks first in C8).
  const auto ordered = InRankingOrder(c8);
  ASSERT_EQ(ordered.size(), 2u);
  EXPECT_EQ(ordered[0]->agent, "good");
  EXPECT_EQ(c8.agents[0].agent, "bad");
  const std::string table = ToMarkdown(*report);
  const auto c8_at = table.find("## C8");
  EXPECT_LT(table.find("| good |", c8_at), table.find("| bad |", c8_at));
  // Failed runs are counted and warned about, never dropped silently.
  const auto& good8 = c8.agents[1];
  EXPECT_EQ(good8.agent, "good");
  EXPECT_EQ(good8.n_failed, 1);
  EXPECT_EQ(good8.n_runs, 25);
  EXPECT_FALSE(good8.profile.empty());
  ASSERT_EQ(good8.curve.size(), 2u);  // eval points at 1000 and 2000 steps
  EXPECT_EQ(good8.curve[1].step, 2000);

  const auto j = ToJson(*report);
  EXPECT_EQ(j["categories"][1]["suite"], "dmc");
  EXPECT_EQ(j["categories"][1]["ranking"]["order"][0]["agent"], "good");
  EXPECT_TRUE(j["cross_category"]["winner_changes"].get<bool>());
  EXPECT_EQ(j["categories"][1]["agents"][1]["profile"].size(), good8.profile.size());
  EXPECT_FALSE(j["normalisation"].empty());
  const auto md = ToMarkdown(*report);
  EXPECT_NE(md.find("Ranking by IQM"), std::string::npos);
  EXPECT_NE(md.find("The winner changes"), std::string::npos);
  auto html = ToHtml(*report);
  ASSERT_TRUE(html) << html.error().message;
  size_t figures = 0;
  for (size_t at = html->find("class=\"figure\""); at != std::string::npos;
       at = html->find("class=\"figure\"", at + 1)) {
    ++figures;
  }
  // The heat-map, 4 per cell, and a learning-curve figure per task (FillTwoCells puts five
  // tasks in each cell).
  EXPECT_EQ(figures, 1u + 2u * 4u + 2u * 5u);
  // Self-contained: nothing to fetch.
  EXPECT_EQ(html->find("http://"), std::string::npos);
  EXPECT_EQ(html->find("https://"), std::string::npos);
}

TEST(Report, ImportedRunsAreMarkedAndDifferentTaskSetsWarned) {
  auto db = db::Database::Open(":memory:");
  ASSERT_TRUE(db);
  for (int seed = 0; seed < 2; ++seed) {
    AddRun(*db, "mine", "ale/Pong", seed, {0.0});
    AddRun(*db, "mine", "ale/Boxing", seed, {10.0});
  }
  auto rows = ParseImport("agent,task,seed,score,family\nDER,ale/Pong,0,-19,Baseline-v0\n", "csv",
                          "Kaiser et al.", suites::BuiltinTaskTable());
  ASSERT_TRUE(rows) << rows.error().message;
  ASSERT_TRUE(db->ImportRuns({0, "Kaiser et al.", "t.csv", "csv", 1, 0}, *rows));
  auto cells = categories::CategorySet::Builtin(suites::BuiltinTaskTable());
  ReportOptions o;
  o.bootstrap.replications = 500;
  o.comparison_replications = 200;
  auto report = BuildReport(*db, suites::BuiltinTaskTable(), *cells, o);
  ASSERT_TRUE(report) << report.error().message;
  ASSERT_EQ(report->categories.size(), 1u);
  const auto& c3 = report->categories[0];
  EXPECT_EQ(c3.Key(), "C3/ale");
  EXPECT_FALSE(c3.ranking.same_tasks);
  EXPECT_EQ(std::count_if(c3.warnings.begin(), c3.warnings.end(),
                          [](const std::string& w) {
                            return w.find("different task sets") != std::string::npos;
                          }),
            1);
  const auto& der = c3.agents[0];
  EXPECT_EQ(der.agent, "DER");
  EXPECT_EQ(der.n_imported, 1);
  EXPECT_EQ(der.family, "Baseline-v0");
  EXPECT_EQ(der.sources, (std::vector<std::string>{"Kaiser et al."}));
  for (const auto& p : c3.comparisons) EXPECT_EQ(p.n_tasks, 1);  // Pong only
  EXPECT_EQ(report->imports.size(), 1u);
  const auto j = ToJson(*report);
  EXPECT_EQ(j["categories"][0]["agents"][0]["n_imported"], 1);
  EXPECT_EQ(j["imports"][0]["source"], "Kaiser et al.");
}

TEST(Report, CsvQuotesNamesWithCommasAndQuotes) {
  // Names from published tables can hold commas and quotes: the CSV keeps them one field each.
  auto db = db::Database::Open(":memory:");
  ASSERT_TRUE(db);
  auto rows = ParseImport(
      "agent,task,seed,score,family\n\"DER, \"\"Aug\"\"\",ale/Pong,0,-19,\"Base, v0\"\n", "csv",
      "paper", suites::BuiltinTaskTable());
  ASSERT_TRUE(rows) << rows.error().message;
  ASSERT_TRUE(db->ImportRuns({0, "paper", "t.csv", "csv", 1, 0}, *rows));
  auto cells = categories::CategorySet::Builtin(suites::BuiltinTaskTable());
  ReportOptions o;
  o.bootstrap.replications = 200;
  o.comparison_replications = 100;
  auto report = BuildReport(*db, suites::BuiltinTaskTable(), *cells, o);
  ASSERT_TRUE(report) << report.error().message;
  auto table = ParseCsv(ToCsv(*report));
  ASSERT_TRUE(table) << table.error().message;
  ASSERT_FALSE(table->rows.empty());
  for (const auto& row : table->rows) {
    ASSERT_EQ(row.size(), table->header.size());
    EXPECT_EQ(row[1], "DER, \"Aug\"");
    EXPECT_EQ(row[11], "Base, v0");
  }
}

TEST(Report, NormalisationOverridesAreAppliedAndRecorded) {
  auto db = db::Database::Open(":memory:");
  ASSERT_TRUE(db);
  AddRun(*db, "a", "dmc/cheetah-run", 0, {400});
  auto cells = categories::CategorySet::Builtin(suites::BuiltinTaskTable());
  ReportOptions o;
  o.bootstrap.replications = 200;
  o.comparison_replications = 100;
  o.overrides["dmc/cheetah-run"] = {0.0, 800.0, "test ceiling"};
  auto report = BuildReport(*db, suites::BuiltinTaskTable(), *cells, o);
  ASSERT_TRUE(report);
  EXPECT_DOUBLE_EQ(report->categories[0].agents[0].metrics.mean.point, 0.5);
  ASSERT_EQ(report->normalisation.size(), 1u);
  EXPECT_TRUE(report->normalisation[0].overridden);
  EXPECT_EQ(report->normalisation[0].norm.source, "test ceiling");
}

TEST(Report, TwoSuitesInstancesOfACellAreTwoRowsNeverPooled) {
  auto db = db::Database::Open(":memory:");
  ASSERT_TRUE(db);
  // An imported Atari Breakout result and a native arcade Breakout run, both in C3.
  AddRun(*db, "der", "ale/Breakout", 0, {30.5});  // human 30.5: score 1
  const auto* arcade = *suites::BuiltinTaskTable().Find("arcade/breakout");
  AddRun(*db, "der", "arcade/breakout", 0, {arcade->normalisation.random});  // score 0
  auto cells = categories::CategorySet::Builtin(suites::BuiltinTaskTable());
  ReportOptions o;
  o.categories = {"C3"};
  o.bootstrap.replications = 200;
  auto report = BuildReport(*db, suites::BuiltinTaskTable(), *cells, o);
  ASSERT_TRUE(report) << report.error().message;
  ASSERT_EQ(report->categories.size(), 2u);
  EXPECT_EQ(report->categories[0].suite, "arcade");  // the cell's instance order
  EXPECT_EQ(report->categories[1].suite, "ale");
  for (const auto& row : report->categories) {
    EXPECT_EQ(row.id, "C3");
    ASSERT_EQ(row.agents.size(), 1u);
    EXPECT_EQ(row.agents[0].suites, std::vector<std::string>{row.suite});
    EXPECT_EQ(row.agents[0].n_tasks, 1);
  }
  EXPECT_NEAR(report->categories[0].agents[0].metrics.mean.point, 0.0, 1e-12);
  EXPECT_NEAR(report->categories[1].agents[0].metrics.mean.point, 1.0, 1e-9);
  const std::string md = ToMarkdown(*report);
  EXPECT_NE(md.find("## C3 (arcade)"), std::string::npos) << md;
  EXPECT_NE(md.find("## C3 (ale)"), std::string::npos) << md;
  EXPECT_EQ(ToJson(*report)["categories"][1]["suite"], "ale");
}

TEST(Report, LearningCurvesMatchRunsByEvaluationBlock) {
  // Variable-length episodes: block 1 (nominal step 10 000) starts at 10 003 in one run and at
  // 10 011 in the other, the final evaluation (budget 20 000) at 20 003 and 20 011.
  auto db = db::Database::Open(":memory:");
  ASSERT_TRUE(db);
  const std::string task = "dmc/cartpole-swingup";
  AddRunWithEvals(*db, "a", task, 0, 20000, 10000, {{10003, 200}, {20003, 400}});
  AddRunWithEvals(*db, "a", task, 1, 20000, 10000, {{10011, 300}, {20011, 500}});
  auto cells = categories::CategorySet::Builtin(suites::BuiltinTaskTable());
  ReportOptions o;
  o.bootstrap.replications = 200;
  o.comparison_replications = 100;
  auto report = BuildReport(*db, suites::BuiltinTaskTable(), *cells, o);
  ASSERT_TRUE(report) << report.error().message;
  ASSERT_EQ(report->categories.size(), 1u);
  const auto& curve = report->categories[0].agents.at(0).curve;
  ASSERT_EQ(curve.size(), 2u);
  EXPECT_EQ(curve[0].step, 10000);
  EXPECT_FALSE(curve[0].is_final);
  EXPECT_EQ(curve[0].n_runs, 2);
  EXPECT_NEAR(curve[0].mean, 0.25, 1e-12);
  EXPECT_EQ(curve[1].step, 20000);
  EXPECT_TRUE(curve[1].is_final);
  EXPECT_EQ(curve[1].n_runs, 2);
  EXPECT_NEAR(curve[1].mean, 0.45, 1e-12);
  const auto j = ToJson(*report)["categories"][0]["agents"][0]["curve"];
  EXPECT_EQ(j[0]["step"], 10000);
  EXPECT_EQ(j[1]["final"], true);
}

// Every (agent, task) has one run: agents a > b > c on three C8 tasks, and the reverse order
// with a natural-video distractor (C4), so there is a cross-category τ too.
void FillOneRunPerTask(db::Database& db) {
  const std::vector<std::string> tasks = {"dmc/cartpole-swingup", "dmc/cheetah-run",
                                          "dmc/walker-walk"};
  const std::vector<std::string> agents = {"a", "b", "c"};
  for (size_t i = 0; i < agents.size(); ++i) {
    for (size_t t = 0; t < tasks.size(); ++t) {
      const double d = 30.0 * static_cast<double>(i) + 50.0 * static_cast<double>(t);
      AddRun(db, agents[i], tasks[t], 0, {800 - d});
      AddRun(db, agents[i], tasks[t], 0, {100 + d}, "done", "natural-video");
    }
  }
}

TEST(Report, OneRunPerTaskClaimsNoCertainty) {
  auto db = db::Database::Open(":memory:");
  ASSERT_TRUE(db);
  FillOneRunPerTask(*db);
  auto cells = categories::CategorySet::Builtin(suites::BuiltinTaskTable());
  ReportOptions o;
  o.bootstrap.replications = 500;
  o.comparison_replications = 200;
  auto report = BuildReport(*db, suites::BuiltinTaskTable(), *cells, o);
  ASSERT_TRUE(report) << report.error().message;
  ASSERT_EQ(report->categories.size(), 2u);
  const auto& c8 = report->categories[1];
  EXPECT_FALSE(c8.within_task_variation);
  EXPECT_FALSE(c8.agents[0].metrics.iqm.has_ci);
  EXPECT_NEAR(c8.agents[0].metrics.mean.point, 0.75, 1e-12);  // the point stays
  EXPECT_FALSE(c8.ranking.p_order_holds.has_value());
  EXPECT_FALSE(c8.ranking.entries[0].p_best.has_value());
  EXPECT_EQ(c8.ranking.entries[0].agent, "a");  // the order itself is still reported

  const auto j = ToJson(*report);
  const auto& jc = j["categories"][1];
  EXPECT_FALSE(jc["within_task_variation"].get<bool>());
  for (const auto& a : jc["agents"]) {
    for (const auto& [name, m] : a["metrics"].items()) EXPECT_TRUE(m["ci"].is_null()) << name;
    for (const auto& p : a["profile"]) EXPECT_TRUE(p["fraction"]["ci"].is_null());
    for (const auto& p : a["curve"]) EXPECT_TRUE(p["iqm"]["ci"].is_null());
    EXPECT_TRUE(a["warnings"].empty()) << a["warnings"];  // said once for the cell
  }
  for (const auto& p : jc["comparisons"]) EXPECT_TRUE(p["p_x_better"]["ci"].is_null());
  EXPECT_TRUE(jc["ranking"]["p_order_holds"].is_null());
  for (const auto& e : jc["ranking"]["order"]) {
    EXPECT_TRUE(e["p_best"].is_null());
    EXPECT_TRUE(e["p_above_next"].is_null());
    EXPECT_TRUE(e["iqm"]["ci"].is_null());
  }
  for (const auto& f : jc["families"]) EXPECT_TRUE(f["p_best"].is_null());
  ASSERT_FALSE(j["cross_category"]["kendall"].empty());
  for (const auto& k : j["cross_category"]["kendall"]) {
    EXPECT_TRUE(k["kendall_tau"]["ci"].is_null());
    EXPECT_DOUBLE_EQ(k["kendall_tau"]["point"].get<double>(), -1.0);
  }
  const std::string note = jc["warnings"][0].get<std::string>();
  EXPECT_NE(note.find("no within-task variation"), std::string::npos) << note;
  EXPECT_NE(note.find("--task-bootstrap"), std::string::npos) << note;

  const std::string md = ToMarkdown(*report);
  EXPECT_NE(md.find("| a | dmc | 2000 | 3 | 3 | 0.750 [—] |"), std::string::npos) << md;
  EXPECT_NE(md.find("how often the order holds: —"), std::string::npos) << md;
  EXPECT_NE(md.find("P(best) —"), std::string::npos) << md;
  EXPECT_EQ(md.find("% of bootstrap"), std::string::npos) << md;
  EXPECT_EQ(md.find("100%"), std::string::npos) << md;
  EXPECT_EQ(md.find("P(best) 1.00"), std::string::npos) << md;
  EXPECT_EQ(md.find("wide intervals"), std::string::npos) << md;
  EXPECT_NE(md.find("| -1.00 [—] |"), std::string::npos) << md;
  EXPECT_NE(md.find("no within-task variation"), std::string::npos) << md;
  EXPECT_NE(ToCsv(*report).find("C8,a,dmc,3,3,0,0,mean,0.75,,,"), std::string::npos);
  auto html = ToHtml(*report);
  ASSERT_TRUE(html) << html.error().message;
  EXPECT_NE(html->find("0.750 <span class=ci>[—]</span>"), std::string::npos);
  EXPECT_NE(html->find("P(best) —"), std::string::npos);

  // With --task-bootstrap the intervals come from resampling tasks, as usual.
  o.bootstrap.task_bootstrap = true;
  auto tasks = BuildReport(*db, suites::BuiltinTaskTable(), *cells, o);
  ASSERT_TRUE(tasks) << tasks.error().message;
  const auto& t8 = tasks->categories[1];
  EXPECT_FALSE(t8.within_task_variation);
  const auto& mean = t8.agents[0].metrics.mean;
  EXPECT_TRUE(mean.has_ci);
  EXPECT_LT(mean.lo, mean.hi);
  ASSERT_TRUE(t8.ranking.p_order_holds.has_value());
  EXPECT_LT(*t8.ranking.p_order_holds, 1.0);
  ASSERT_TRUE(t8.ranking.entries[0].p_best.has_value());
  EXPECT_TRUE(t8.comparisons[0].probability.has_ci);
  EXPECT_TRUE(tasks->correlations[0].tau.has_ci);
  const auto tj = ToJson(*tasks);
  EXPECT_EQ(tj["categories"][1]["agents"][0]["metrics"]["mean"]["ci"].size(), 2u);
  EXPECT_NE(tj["categories"][1]["warnings"][0].get<std::string>().find("resampling tasks"),
            std::string::npos);
}

TEST(Report, OneRunAgentBesideSeededOnesHasNoInterval) {
  auto db = db::Database::Open(":memory:");
  ASSERT_TRUE(db);
  for (const auto& task : {"dmc/cartpole-swingup", "dmc/cheetah-run", "dmc/walker-walk"}) {
    AddRun(*db, "published", task, 0, {500});
    for (int seed = 0; seed < 3; ++seed) AddRun(*db, "mine", task, seed, {400.0 + 100 * seed});
  }
  auto cells = categories::CategorySet::Builtin(suites::BuiltinTaskTable());
  ReportOptions o;
  o.bootstrap.replications = 300;
  o.comparison_replications = 100;
  auto report = BuildReport(*db, suites::BuiltinTaskTable(), *cells, o);
  ASSERT_TRUE(report) << report.error().message;
  const auto& c8 = report->categories.at(0);
  EXPECT_TRUE(c8.within_task_variation);
  const auto& mine = c8.agents[0];
  const auto& published = c8.agents[1];
  ASSERT_EQ(published.agent, "published");
  EXPECT_FALSE(published.metrics.mean.has_ci);
  EXPECT_TRUE(mine.metrics.mean.has_ci);
  EXPECT_TRUE(c8.ranking.p_order_holds.has_value());
  EXPECT_TRUE(std::any_of(published.warnings.begin(), published.warnings.end(), [](auto& w) {
    return w.find("one run on each task") != std::string::npos;
  }));
  for (const auto& p : c8.comparisons) EXPECT_TRUE(p.probability.has_ci);  // mine's runs vary
}

TEST(Report, BootstrapBlockSaysWhichIntervalsUseWhichMethod) {
  auto db = db::Database::Open(":memory:");
  ASSERT_TRUE(db);
  AddRun(*db, "a", "dmc/cheetah-run", 0, {400});
  AddRun(*db, "a", "dmc/cheetah-run", 1, {500});
  auto cells = categories::CategorySet::Builtin(suites::BuiltinTaskTable());
  ReportOptions o;
  o.bootstrap.replications = 300;
  o.bootstrap.seed = 5;
  o.bootstrap.method = IntervalMethod::kBca;
  o.bootstrap.task_bootstrap = true;
  o.comparison_replications = 120;
  auto report = BuildReport(*db, suites::BuiltinTaskTable(), *cells, o);
  ASSERT_TRUE(report) << report.error().message;
  const auto b = ToJson(*report)["bootstrap"];
  EXPECT_EQ(b["method"], "stratified bootstrap with task resampling");
  EXPECT_EQ(b["interval"], "bca");
  EXPECT_EQ(b["task_bootstrap"], true);
  EXPECT_EQ(b["resampling"], "tasks with replacement, then runs within each drawn task");
  EXPECT_EQ(b["replications"], 300);
  EXPECT_EQ(b["comparison_replications"], 120);
  EXPECT_EQ(b["seed"], 5);
  EXPECT_EQ(b["aggregates"]["interval"], "bca");
  EXPECT_EQ(b["aggregates"]["replications"], 300);
  EXPECT_NE(b["aggregates"]["acceleration"].get<std::string>().find("jackknife"),
            std::string::npos);
  for (const char* k : {"profiles", "probability_of_improvement", "learning_curves"}) {
    EXPECT_EQ(b[k]["interval"], "percentile") << k;
    EXPECT_EQ(b[k]["replications"], 120) << k;
  }
  EXPECT_EQ(b["kendall_tau"]["interval"], "percentile");
  EXPECT_EQ(b["kendall_tau"]["replications"], 300);
  EXPECT_EQ(b["ranking"]["replications"], 300);
  const std::string md = ToMarkdown(*report);
  EXPECT_NE(md.find("the aggregates (mean, median, IQM, optimality gap) use bca intervals"),
            std::string::npos)
      << md;
  EXPECT_NE(md.find("performance profiles, P(X > Y) and learning curves use percentile"),
            std::string::npos)
      << md;
  EXPECT_NE(md.find("resampling tasks with replacement"), std::string::npos) << md;

  o.bootstrap.method = IntervalMethod::kPercentile;
  o.bootstrap.task_bootstrap = false;
  auto plain = BuildReport(*db, suites::BuiltinTaskTable(), *cells, o);
  ASSERT_TRUE(plain);
  const auto p = ToJson(*plain)["bootstrap"];
  EXPECT_EQ(p["method"], "stratified bootstrap");
  EXPECT_EQ(p["resampling"], "runs within each task");
  EXPECT_TRUE(p["aggregates"]["acceleration"].is_null());
}

TEST(Report, ProfileIntervalsHonourTaskBootstrap) {
  auto db = db::Database::Open(":memory:");
  ASSERT_TRUE(db);
  // Tasks far apart, runs within a task close together.
  const std::vector<std::string> tasks = {"dmc/cartpole-swingup", "dmc/cheetah-run",
                                          "dmc/walker-walk", "dmc/reacher-easy"};
  for (size_t t = 0; t < tasks.size(); ++t) {
    for (int seed = 0; seed < 5; ++seed) {
      AddRun(*db, "a", tasks[t], seed, {50.0 + 300.0 * static_cast<double>(t) + 10.0 * seed});
    }
  }
  auto cells = categories::CategorySet::Builtin(suites::BuiltinTaskTable());
  ReportOptions o;
  o.bootstrap.replications = 200;
  o.comparison_replications = 400;
  auto width = [&](const Report& r) {
    double w = 0.0;
    for (const auto& p : r.categories.at(0).agents.at(0).profile)
      w += p.fraction.hi - p.fraction.lo;
    return w;
  };
  auto runs = BuildReport(*db, suites::BuiltinTaskTable(), *cells, o);
  ASSERT_TRUE(runs);
  o.bootstrap.task_bootstrap = true;
  auto with_tasks = BuildReport(*db, suites::BuiltinTaskTable(), *cells, o);
  ASSERT_TRUE(with_tasks);
  EXPECT_GT(width(*with_tasks), 2.0 * width(*runs));
  auto again = BuildReport(*db, suites::BuiltinTaskTable(), *cells, o);
  ASSERT_TRUE(again);
  const auto& p1 = with_tasks->categories[0].agents[0].profile;
  const auto& p2 = again->categories[0].agents[0].profile;
  ASSERT_EQ(p1.size(), p2.size());
  for (size_t k = 0; k < p1.size(); ++k) {
    EXPECT_EQ(p1[k].fraction.lo, p2[k].fraction.lo);
    EXPECT_EQ(p1[k].fraction.hi, p2[k].fraction.hi);
  }
}

TEST(Report, WarningsHoldingForEveryAgentAreSaidOncePerCell) {
  // A published table: eight agents, three Atari games, one run each.
  std::string csv = "agent,task,seed,score\n";
  std::vector<std::string> names;
  for (int i = 0; i < 8; ++i) {
    names.push_back("agent" + std::to_string(i));
    for (const char* game : {"ale/Pong", "ale/Boxing", "ale/Breakout"}) {
      csv += fmt::format("{},{},0,{}\n", names.back(), game, 3 + 2 * i);
    }
  }
  auto rows = ParseImport(csv, "csv", "Table 3", suites::BuiltinTaskTable());
  ASSERT_TRUE(rows) << rows.error().message;
  auto db = db::Database::Open(":memory:");
  ASSERT_TRUE(db);
  ASSERT_TRUE(db->ImportRuns({0, "Table 3", "t.csv", "csv", 24, 0}, *rows));
  auto cells = categories::CategorySet::Builtin(suites::BuiltinTaskTable());
  ReportOptions o;
  o.bootstrap.replications = 200;
  o.comparison_replications = 100;
  auto report = BuildReport(*db, suites::BuiltinTaskTable(), *cells, o);
  ASSERT_TRUE(report) << report.error().message;
  ASSERT_EQ(report->categories.size(), 1u);
  const std::string md = ToMarkdown(*report);
  EXPECT_EQ(Count(md, "fewer than 5 runs"), 1) << md;
  EXPECT_EQ(Count(md, "agents " + fmt::format("{}", fmt::join(names, ", ")) +
                          ": fewer than 5 runs per task"),
            1)
      << md;
  EXPECT_EQ(Count(md, "all runs are imported (Table 3)"), 1) << md;
  const auto j = ToJson(*report)["categories"][0];
  for (const auto& a : j["agents"]) EXPECT_TRUE(a["warnings"].empty()) << a["warnings"];
  int few = 0;
  for (const auto& w : j["warnings"]) few += Count(w.get<std::string>(), "fewer than 5 runs");
  EXPECT_EQ(few, 1);
}

}  // namespace
}  // namespace eh::reports
