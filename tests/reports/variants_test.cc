// Variants in reports: runs of one agent with different settings never share a row, rows are
// labelled by what differs, and pooling over a setting is the user's explicit choice.
#include "reports/variants.h"

#include <fmt/format.h>
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "categories/category.h"
#include "reports/plots.h"
#include "reports/report.h"
#include "suites/builtin_tasks.h"

namespace eh::reports {
namespace {

// One run's settings, set by chained calls: R().Seed(1).Ret(100).
struct R {
  std::string agent = "rs-linear";
  nlohmann::json agent_config = nlohmann::json::object();
  bool state = false;
  int64_t seed = 0;
  int64_t budget = 2000;
  int64_t eval_every = 1000;
  int threads = 1;
  double ret = 500;  ///< the final evaluation's return

  R& Agent(std::string a) {
    agent = std::move(a);
    return *this;
  }
  R& Config(nlohmann::json c) {
    agent_config = std::move(c);
    return *this;
  }
  R& State() {
    state = true;
    return *this;
  }
  R& Seed(int64_t s) {
    seed = s;
    return *this;
  }
  R& Budget(int64_t b) {
    budget = b;
    return *this;
  }
  R& EvalEvery(int64_t e) {
    eval_every = e;
    return *this;
  }
  R& Threads(int t) {
    threads = t;
    return *this;
  }
  R& Ret(double r) {
    ret = r;
    return *this;
  }
};

// Stores a done C8 run as the harness would: its settings JSON has the agent_config, the
// observation and render blocks, and settings that never change the method (threads).
int64_t Add(db::Database& db, const R& r) {
  db::RunSpec s;
  s.agent = r.agent;
  s.agent_version = "1";
  s.task = "dmc/cartpole-swingup";
  s.seed = r.seed;
  s.budget_steps = r.budget;
  s.eval_every = r.eval_every;
  s.eval_episodes = 1;
  const nlohmann::json j = {{"agent", r.agent},
                            {"agent_config", r.agent_config},
                            {"task", s.task},
                            {"budget_steps", r.budget},
                            {"eval_every", r.eval_every},
                            {"observation", {{"pixels", !r.state}, {"state", r.state}}},
                            {"render", "dmc"},
                            {"threads", r.threads}};
  s.config_json = j.dump();
  const int64_t id = *db.EnsureRun(s);
  EXPECT_TRUE(
      db.AppendEpisodes(id, {{id, db::Phase::kEval, 0, r.budget, r.budget, r.ret, 1000, 0.1}}));
  EXPECT_TRUE(db.FinishRun(id, db::RunStatus::kDone, ""));
  return id;
}

Result<Report> Build(db::Database& db, std::vector<std::string> group_by = {}) {
  ReportOptions o;
  o.bootstrap.replications = 200;
  o.comparison_replications = 100;
  o.group_by = std::move(group_by);
  static const auto cells = categories::CategorySet::Builtin(suites::BuiltinTaskTable());
  return BuildReport(db, suites::BuiltinTaskTable(), *cells, o);
}

const CategoryRow& C8(const Report& r) {
  for (const auto& c : r.categories) {
    if (c.id == "C8") return c;
  }
  ADD_FAILURE() << "no C8 row";
  return r.categories.at(0);
}

std::vector<std::string> Labels(const CategoryRow& c) {
  std::vector<std::string> out;
  for (const auto& a : c.agents) out.push_back(a.agent);
  return out;
}

TEST(Variants, DimsComeFromTheSpecAndTheStoredSettings) {
  db::RunRecord run;
  run.spec.agent = "sac";
  run.spec.agent_version = "4";
  run.spec.budget_steps = 100000;
  run.spec.config_json =
      R"({"agent_config":{"batch_size":128,"precision":"bf16"},"observation":{"pixels":false,)"
      R"("state":true},"render":"fast","threads":2,"eval_every":1000})";
  const VariantDims d = DimsOf(run);
  EXPECT_EQ(d, (VariantDims{{"version", "4"},
                            {"steps", "100000"},
                            {"source", "harness"},
                            {"render", "fast"},
                            {"observation", "state"},
                            {"batch_size", "128"},
                            {"precision", "bf16"}}));
  // An imported run names its origin; its settings JSON has no agent_config.
  run.spec.source = "import:drq-paper";
  run.spec.config_json = R"({"agent":"drq","steps":500000})";
  EXPECT_EQ(DimsOf(run).at("source"), "drq-paper");
  EXPECT_FALSE(DimsOf(run).count("observation"));
}

TEST(Variants, DifferentSettingsAreDifferentRowsLabelledByWhatDiffers) {
  auto db = db::Database::Open(":memory:");
  ASSERT_TRUE(db);
  for (int64_t seed : {0, 1}) {
    Add(*db, R().Seed(seed).Ret(100.0 + static_cast<double>(seed)));
    Add(*db, R().Config({{"sigma", 0.05}}).Seed(seed).Ret(800));
  }
  auto report = Build(*db);
  ASSERT_TRUE(report) << report.error().message;
  const auto& c = C8(*report);
  ASSERT_EQ(Labels(c), (std::vector<std::string>{"rs-linear", "rs-linear [sigma=0.05]"}));
  for (const auto& a : c.agents) {
    EXPECT_EQ(a.name, "rs-linear");
    EXPECT_EQ(a.n_runs, 2) << a.agent;  // never four runs with seed 0 twice
    EXPECT_EQ(a.budget_steps, 2000);
  }
  EXPECT_EQ(c.agents[1].variant.at("sigma"), "0.05");
  EXPECT_FALSE(c.agents[0].variant.count("sigma"));
  // The ranking, the family view and the JSON all speak of variants.
  EXPECT_EQ(c.ranking.entries.at(0).agent, "rs-linear [sigma=0.05]");
  const auto j = ToJson(*report);
  bool found = false;
  for (const auto& cell : j["categories"]) {
    for (const auto& a : cell["agents"]) {
      if (a["agent"] != "rs-linear [sigma=0.05]") continue;
      found = true;
      EXPECT_EQ(a["name"], "rs-linear");
      EXPECT_EQ(a["variant"]["sigma"], "0.05");
      EXPECT_EQ(a["budget_steps"], 2000);
    }
  }
  EXPECT_TRUE(found);
  EXPECT_NE(ToMarkdown(*report).find("| rs-linear [sigma=0.05] | dmc | 2000 | 1 | 2 |"),
            std::string::npos);
}

TEST(Variants, ImportedRowsSayTheirSourceAndHarnessRowsKeepTheirNames) {
  auto db = db::Database::Open(":memory:");
  ASSERT_TRUE(db);
  Add(*db, R().Agent("drq").Config({{"batch_size", 128}}));
  db::ImportedRun imported;
  imported.spec.agent = "drq";
  imported.spec.agent_version = "imported";
  imported.spec.task = "dmc/cartpole-swingup";
  imported.spec.budget_steps = 96000;
  imported.spec.eval_every = 96000;
  imported.spec.eval_episodes = 1;
  imported.spec.source = "import:DrQ's CSV";
  imported.spec.config_json = R"({"agent":"drq","steps":96000})";
  imported.score = 759;
  ASSERT_TRUE(db->ImportRuns({0, "DrQ's CSV", "drq.csv", "csv", 1, 0.0}, {imported}));
  auto report = Build(*db);
  ASSERT_TRUE(report) << report.error().message;
  EXPECT_EQ(Labels(C8(*report)), (std::vector<std::string>{"drq", "drq (imported: DrQ's CSV)"}));
}

TEST(Variants, ObservationModeIsAVariantAndALoneVariantKeepsTheBareName) {
  auto db = db::Database::Open(":memory:");
  ASSERT_TRUE(db);
  Add(*db, R().Agent("sac"));
  Add(*db, R().Agent("sac").State());
  Add(*db, R().Agent("random"));
  auto report = Build(*db);
  ASSERT_TRUE(report) << report.error().message;
  EXPECT_EQ(Labels(C8(*report)), (std::vector<std::string>{"random", "sac", "sac (state)"}));
}

TEST(Variants, GroupByPoolsDeliberatelyAndSaysSo) {
  auto db = db::Database::Open(":memory:");
  ASSERT_TRUE(db);
  for (int64_t seed : {0, 1}) {
    Add(*db, R().Config({{"precision", "fp32"}}).Seed(seed));
    Add(*db, R().Config({{"precision", "bf16"}}).Seed(seed));
  }
  auto report = Build(*db, {"precision"});
  ASSERT_TRUE(report) << report.error().message;
  const auto& c = C8(*report);
  ASSERT_EQ(Labels(c), (std::vector<std::string>{"rs-linear"}));
  EXPECT_EQ(c.agents[0].n_runs, 4);
  ASSERT_FALSE(report->warnings.empty());
  EXPECT_NE(report->warnings[0].find("pooled over precision"), std::string::npos);

  auto typo = Build(*db, {"precison"});
  ASSERT_FALSE(typo);
  EXPECT_NE(typo.error().message.find("did you mean 'precision'"), std::string::npos)
      << typo.error().message;
}

TEST(Variants, ARowCountsOneRunPerTaskAndSeed) {
  // Two runs that differ only in threads and the evaluation schedule are one variant: the
  // second is left out, and the report names it.
  auto db = db::Database::Open(":memory:");
  ASSERT_TRUE(db);
  const int64_t first = Add(*db, R().Seed(0).Threads(1).Ret(100));
  const int64_t twin = Add(*db, R().Seed(0).EvalEvery(500).Threads(2).Ret(900));
  auto report = Build(*db);
  ASSERT_TRUE(report) << report.error().message;
  const auto& c = C8(*report);
  ASSERT_EQ(c.agents.size(), 1u);
  EXPECT_EQ(c.agents[0].n_runs, 1);
  // Which one is scored follows the report's fixed visiting order (seed, settings hash): the
  // other is named.
  int named = 0;
  for (const auto& w : report->warnings) {
    for (int64_t id : {first, twin}) {
      named += w.find(fmt::format("run {} (rs-linear", id)) != std::string::npos ? 1 : 0;
    }
  }
  EXPECT_EQ(named, 1);
}

TEST(Variants, RowsAtDifferentBudgetsAreFlagged) {
  auto db = db::Database::Open(":memory:");
  ASSERT_TRUE(db);
  Add(*db, R().Agent("a").Budget(3000));
  Add(*db, R().Agent("b").Budget(500000));
  auto report = Build(*db);
  ASSERT_TRUE(report) << report.error().message;
  const auto& c = C8(*report);
  bool flagged = false;
  for (const auto& w : c.warnings) {
    flagged = flagged || (w.find("different budgets") != std::string::npos &&
                          w.find("a at 3000 env steps") != std::string::npos &&
                          w.find("b at 500000 env steps") != std::string::npos);
  }
  EXPECT_TRUE(flagged);
  // A budget that differs within one agent makes two variants.
  Add(*db, R().Agent("a").Budget(500000));
  report = Build(*db);
  ASSERT_TRUE(report);
  EXPECT_EQ(Labels(C8(*report)),
            (std::vector<std::string>{"a [steps=3000]", "a [steps=500000]", "b"}));
}

TEST(ReportAt, ScoresEveryRunAtItsLastEvaluationAtOrBelowTheStep) {
  // A 3k-step run and a 500k-step table, compared at 3k: the long run's 3k point, not its end.
  auto db = db::Database::Open(":memory:");
  ASSERT_TRUE(db);
  Add(*db, R().Agent("short").Budget(3000).Ret(300));
  const int64_t long_run = Add(*db, R().Agent("long").Budget(500000).Ret(900));
  ASSERT_TRUE(db->AppendEpisodes(
      long_run, {{long_run, db::Phase::kEval, 1, 2000, 2000, 100, 1000, 0.1},
                 {long_run, db::Phase::kEval, 2, 100000, 100000, 600, 1000, 0.1}}));
  const int64_t late =
      Add(*db, R().Agent("late").Budget(500000).Ret(50));  // evaluated at 500k only
  ReportOptions o;
  o.bootstrap.replications = 200;
  o.comparison_replications = 100;
  o.at_steps = 3000;
  auto cells = categories::CategorySet::Builtin(suites::BuiltinTaskTable());
  auto report = BuildReport(*db, suites::BuiltinTaskTable(), *cells, o);
  ASSERT_TRUE(report) << report.error().message;
  const auto& c = C8(*report);
  for (const auto& a : c.agents) {
    EXPECT_EQ(a.budget_steps, 3000) << a.agent;  // every row at the same budget: no flag
    if (a.agent == "long") {
      ASSERT_EQ(a.n_runs, 1);
      // cartpole-swingup normalises by 1000: the 2k evaluation's 100.
      EXPECT_NEAR(a.tasks.at(0).scores.at(0), 0.1, 1e-9);
      ASSERT_FALSE(a.curve.empty());
      EXPECT_LE(a.curve.back().step, 3000);
    }
    if (a.agent == "late") {
      EXPECT_EQ(a.n_runs, 0);
    }
  }
  for (const auto& w : c.warnings) EXPECT_EQ(w.find("different budgets"), std::string::npos) << w;
  bool said = false;
  for (const auto& w : report->warnings) {
    said = said || w.find(fmt::format("left out: run {}", late)) != std::string::npos;
  }
  EXPECT_TRUE(said);
}

TEST(ReportAt, IncludeUnfinishedScoresARunFromTheEvaluationsItsCheckpointSeals) {
  // A run still going (100k budget): evaluated at 1k, 2k and 3k, its newest checkpoint written
  // after the 2k evaluation. A resume would play the 3k evaluation again, so only 1k and 2k are
  // final; a run with no checkpoint has nothing final.
  auto db = db::Database::Open(":memory:");
  ASSERT_TRUE(db);
  Add(*db, R().Agent("done").Budget(3000).Ret(500));
  auto spec_of = [](const std::string& agent) {
    db::RunSpec s;
    s.agent = agent;
    s.agent_version = "1";
    s.task = "dmc/cartpole-swingup";
    s.budget_steps = 100000;
    s.eval_every = 1000;
    s.eval_episodes = 1;
    s.config_json = nlohmann::json{{"agent", agent}, {"budget_steps", 100000}}.dump();
    return s;
  };
  const int64_t going = *db->EnsureRun(spec_of("going"));
  ASSERT_TRUE(
      db->AppendEpisodes(going, {{going, db::Phase::kEval, 0, 1000, 1000, 100, 1000, 0.1},
                                 {going, db::Phase::kEval, 1, 2000, 2000, 200, 1000, 0.1},
                                 {going, db::Phase::kEval, 2, 3000, 3000, 300, 1000, 0.1}}));
  db::CheckpointRecord cp;
  cp.run_id = going;
  cp.env_steps = 2000;
  cp.path = "unused";
  cp.train_episodes = 2;
  cp.eval_episodes = 2;
  ASSERT_TRUE(db->RecordCheckpoint(cp));
  const int64_t bare = *db->EnsureRun(spec_of("bare"));  // no checkpoint
  ASSERT_TRUE(db->AppendEpisodes(bare, {{bare, db::Phase::kEval, 0, 2000, 2000, 700, 1000, 0.1}}));

  auto report_at = [&](int64_t at, bool include) {
    ReportOptions o;
    o.bootstrap.replications = 200;
    o.comparison_replications = 100;
    o.at_steps = at;
    o.include_unfinished = include;
    auto cells = categories::CategorySet::Builtin(suites::BuiltinTaskTable());
    return BuildReport(*db, suites::BuiltinTaskTable(), *cells, o);
  };
  auto row = [](const Report& r, const std::string& agent) -> const AgentRow& {
    for (const auto& a : C8(r).agents) {
      if (a.agent == agent) return a;
    }
    ADD_FAILURE() << "no row " << agent;
    return C8(r).agents.at(0);
  };
  auto said = [](const Report& r, const std::string& text) {
    for (const auto& w : r.warnings) {
      if (w.find(text) != std::string::npos) return true;
    }
    return false;
  };

  // At 2k the sealed 2k evaluation is final: scored there, and the report says so.
  auto at2k = report_at(2000, true);
  ASSERT_TRUE(at2k) << at2k.error().message;
  ASSERT_EQ(row(*at2k, "going").n_runs, 1);
  EXPECT_NEAR(row(*at2k, "going").tasks.at(0).scores.at(0), 0.2, 1e-9);
  EXPECT_EQ(row(*at2k, "going").n_unfinished, 0);
  EXPECT_EQ(row(*at2k, "bare").n_runs, 0);
  EXPECT_EQ(row(*at2k, "bare").n_unfinished, 1);
  EXPECT_TRUE(said(*at2k, fmt::format("(--include-unfinished): run {}", going)));
  EXPECT_FALSE(said(*at2k, fmt::format("run {}, run {}", going, bare)));

  // At 3k the 3k evaluation is not sealed: the score there is not known, so none is given
  // (not the 2k one, which a later 3k evaluation would replace).
  auto at3k = report_at(3000, true);
  ASSERT_TRUE(at3k) << at3k.error().message;
  EXPECT_EQ(row(*at3k, "going").n_runs, 0);
  EXPECT_EQ(row(*at3k, "going").n_unfinished, 1);
  EXPECT_EQ(row(*at3k, "done").n_runs, 1);

  // Without the flag an unfinished run is never scored; without --at the flag is refused.
  auto plain = report_at(2000, false);
  ASSERT_TRUE(plain) << plain.error().message;
  EXPECT_EQ(row(*plain, "going").n_runs, 0);
  EXPECT_EQ(row(*plain, "going").n_unfinished, 1);
  ReportOptions no_at;
  no_at.include_unfinished = true;
  auto cells = categories::CategorySet::Builtin(suites::BuiltinTaskTable());
  auto refused = BuildReport(*db, suites::BuiltinTaskTable(), *cells, no_at);
  ASSERT_FALSE(refused);
  EXPECT_EQ(refused.error().code, ErrorCode::kInvalidArgument);
  EXPECT_NE(refused.error().message.find("--at"), std::string::npos);
}

TEST(ReportText, NamesCannotBreakTheMarkdownTableOrRunInASpreadsheet) {
  auto db = db::Database::Open(":memory:");
  ASSERT_TRUE(db);
  Add(*db, R().Agent("a|b\nc"));
  Add(*db, R().Agent("=cmd()"));
  auto report = Build(*db);
  ASSERT_TRUE(report) << report.error().message;
  const std::string md = ToMarkdown(*report);
  EXPECT_NE(md.find("| a\\|b\\x0ac | dmc |"), std::string::npos) << md;
  EXPECT_EQ(md.find("\nc |"), std::string::npos) << md;              // the row was not split
  EXPECT_NE(md.find("=cmd(), a|b\\x0ac"), std::string::npos) << md;  // nor the warning
  const std::string csv = ToCsv(*report);
  EXPECT_NE(csv.find(",'=cmd(),"), std::string::npos) << csv;
}

// Curve points at these steps (values are not what the axis test checks).
std::vector<CurvePoint> PointsAt(std::initializer_list<int64_t> steps) {
  std::vector<CurvePoint> out;
  for (int64_t s : steps) {
    CurvePoint p;
    p.step = s;
    out.push_back(p);
  }
  return out;
}

TEST(ReportPlots, TheCurveAxisFitsTheRunsNotALongerImportedCurve) {
  CategoryRow cell;
  AgentRow run;
  run.agent = "drq";
  run.n_runs = 1;
  run.curve = PointsAt({8000, 16000});
  AgentRow published;
  published.agent = "drq [source=paper]";
  published.n_runs = 10;
  published.n_imported = 10;
  published.curve = PointsAt({16000, 96000, 500000});
  cell.agents = {run, published};
  EXPECT_EQ(CurveStepRange(cell), (std::pair<int64_t, int64_t>{16000, 500000}));
  cell.agents = {published};  // imported alone: the whole curve
  EXPECT_EQ(CurveStepRange(cell), (std::pair<int64_t, int64_t>{500000, 500000}));
  EXPECT_TRUE(LearningCurvesSvg(cell));
}

TEST(ReportAt, AnAgentWithNoRunSuggestsTheNearest) {
  auto db = db::Database::Open(":memory:");
  ASSERT_TRUE(db);
  Add(*db, R().Agent("random"));
  ReportOptions o;
  o.agents = {"randm"};
  auto cells = categories::CategorySet::Builtin(suites::BuiltinTaskTable());
  auto report = BuildReport(*db, suites::BuiltinTaskTable(), *cells, o);
  ASSERT_FALSE(report);
  EXPECT_NE(report.error().message.find("did you mean 'random'"), std::string::npos)
      << report.error().message;
}

}  // namespace
}  // namespace eh::reports
