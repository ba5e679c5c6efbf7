#include "harness/run/plan.h"

#include <gtest/gtest.h>

#include <map>

#include "agents/registry.h"
#include "suites/builtin_tasks.h"

namespace eh::harness {
namespace {

categories::CategorySet Cells() {
  return *categories::CategorySet::Builtin(suites::BuiltinTaskTable());
}

TEST(Plan, QuickC8RunsEveryAgentTaskAndSeed) {
  PlanRequest r;
  r.category = "C8";
  r.preset = "quick";
  auto plan = MakePlan(Cells(), r);
  ASSERT_TRUE(plan) << plan.error().message;
  // C8's agents (the paper's table: sac, baseline, dbc, curl, dreamer where libtorch is built
  // in) learn, and get the preset's smaller learner budget; random its own.
  size_t learners = 0;
  const auto cells = Cells();
  for (const auto& a : (*cells.Find("C8"))->agents) learners += !!agents::LookupAgent(a.agent);
  ASSERT_EQ(plan->runs.size(), 5u * 3u + learners * 5u * 1u);
  EXPECT_TRUE(plan->skipped.empty());
  int random_runs = 0;
  for (const auto& run : plan->runs) {
    const bool random = run.agent == "random";
    if (random) {
      EXPECT_EQ(run.seed, static_cast<uint64_t>(random_runs++ % 3));
    }
    EXPECT_EQ(run.budget_steps, random ? 10000 : 1000);
    EXPECT_EQ(run.env.render.name, "fast");
    EXPECT_NE(run.task, "dmc/hopper-hop");
  }
  EXPECT_EQ(random_runs, 15);
  r.tasks = {"dmc/cartpole-swingup"};
  auto one = MakePlan(Cells(), r);
  ASSERT_TRUE(one);
  ASSERT_EQ(one->runs.size(), 3u + learners);
  for (const auto& run : one->runs) {
    if (run.agent == "random") continue;
    EXPECT_EQ(run.budget_steps, 1000);
    EXPECT_EQ(run.eval_episodes, 3);
    EXPECT_EQ(run.seed, 0u);
    // The SAC family's quick batch (dreamer's is its own).
    if (run.agent != "dreamer") {
      EXPECT_EQ(run.agent_config["batch_size"], 16) << run.agent;
    }
  }
  EXPECT_EQ(one->runs[0].task, "dmc/cartpole-swingup");
}

TEST(Plan, OnlyAnAgentThatAsksForTheRelevanceMaskHasItRendered) {
  if (!agents::HasTorchAgents()) GTEST_SKIP() << "built without libtorch";
  PlanRequest r;
  r.category = "C8";
  r.tasks = {"dmc/cartpole-swingup"};
  r.agents = {"baseline-reconstruction", "baseline-relevant-reconstruction"};
  r.seeds = 1;
  auto plan = MakePlan(Cells(), r);
  ASSERT_TRUE(plan) << plan.error().message;
  ASSERT_EQ(plan->runs.size(), 2u);
  for (const auto& run : plan->runs) {
    const bool masked = run.agent == "baseline-relevant-reconstruction";
    EXPECT_EQ(run.env.mask, masked) << run.agent;
    // Part of the run's settings only where it is on, so other runs keep their keys.
    EXPECT_EQ(SettingsJson(run)["observation"].contains("mask"), masked) << run.agent;
    auto back = RunConfigFromJson(ToJson(run));
    ASSERT_TRUE(back);
    EXPECT_EQ(back->env.mask, masked);
  }
}

TEST(Plan, TheHundredKPresetIsThePapersProtocolCutAt100k) {
  EXPECT_EQ(PresetNames(), (std::vector<std::string>{"quick", "paper", "100k"}));
  auto p = LookupPreset("100k");
  ASSERT_TRUE(p);
  auto paper = LookupPreset("paper");
  ASSERT_TRUE(paper);
  EXPECT_EQ(p->steps, 100000);
  EXPECT_EQ(p->seeds, paper->seeds);
  EXPECT_EQ(p->eval_every, paper->eval_every);
  EXPECT_EQ(p->eval_episodes, paper->eval_episodes);
  EXPECT_EQ(p->render, paper->render);
  auto typo = LookupPreset("100K");
  ASSERT_FALSE(typo);
  EXPECT_NE(typo.error().message.find("did you mean '100k'"), std::string::npos)
      << typo.error().message;
}

TEST(Plan, FlagsOverrideThePreset) {
  PlanRequest r;
  r.category = "C8";
  r.tasks = {"dmc/cartpole-swingup"};
  r.preset = "paper";
  r.agents = {"random"};
  r.seeds = 2;
  r.steps = 3000;
  r.render = "fast";
  auto plan = MakePlan(Cells(), r);
  ASSERT_TRUE(plan);
  ASSERT_EQ(plan->runs.size(), 2u);
  EXPECT_EQ(plan->runs[0].budget_steps, 3000);
  EXPECT_EQ(plan->runs[0].eval_episodes, 10);  // from the paper preset
  EXPECT_EQ(plan->runs[0].env.render.name, "fast");
  EXPECT_EQ(plan->runs[0].env.render.width, 84);
}

TEST(Plan, CropCellsRender100PixelsForTheCrop) {
  PlanRequest r;
  r.category = "C5";
  r.preset = "quick";
  r.tasks = {"dmc/cartpole-swingup"};
  auto plan = MakePlan(Cells(), r);
  ASSERT_TRUE(plan) << plan.error().message;
  EXPECT_EQ(plan->runs[0].env.render.width, 100);
  EXPECT_EQ(plan->runs[0].env.render.height, 100);
  EXPECT_EQ(plan->runs[0].pipeline.augmentation, categories::Augmentation::kCrop);
  r.size = 64;
  EXPECT_EQ(MakePlan(Cells(), r)->runs[0].env.render.width, 64);
}

TEST(Plan, DiscreteLearnersJoinTheArcadeCellsOnly) {
  if (!agents::HasTorchAgents()) GTEST_SKIP() << "built without libtorch";
  PlanRequest r;
  r.category = "C1";
  r.preset = "quick";
  r.tasks = {"arcade/breakout"};
  auto plan = MakePlan(Cells(), r);
  ASSERT_TRUE(plan) << plan.error().message;
  std::vector<std::string> names;
  for (const auto& run : plan->runs) {
    names.push_back(run.agent);
    EXPECT_NE(run.agent, "sac");  // continuous only
    if (run.agent == "random") continue;
    EXPECT_EQ(run.budget_steps, 1000);
    if (run.agent != "dreamer") {
      EXPECT_EQ(run.agent_config["init_steps"], 200) << run.agent;
    }
  }
  // C1's agents: random, then the paper's table in family order.
  EXPECT_EQ(names,
            (std::vector<std::string>{"random", "random", "random", "baseline-discrete", "der",
                                      "curl-discrete", "spr-no-aug-discrete", "dreamer"}));
  r.agents = {"der"};
  r.category = "C8";
  r.tasks = {"dmc/cartpole-swingup"};
  auto refused = MakePlan(Cells(), r);
  ASSERT_FALSE(refused);
  EXPECT_NE(refused.error().message.find("cannot act in dmc/cartpole-swingup"), std::string::npos)
      << refused.error().message;
}

// The agent that stands for each family in each built-in cell: the paper's method table
// (Baseline-v0 is RAD, i.e. sac under the cell's augmentation, in C5 and C6; DrQ in C2; the
// Atari columns map to the discrete learners).
TEST(Plan, EachCellsDefaultAgentsAreThePapersMethodTable) {
  const std::map<std::string, std::map<std::string, std::string>> paper = {
      {"C1",
       {{"Baseline", "baseline-discrete"},
        {"Baseline-v0", "der"},
        {"Contrastive", "curl-discrete"},
        {"Non-contrastive", "spr-no-aug-discrete"},
        {"Reconstruction", "dreamer"}}},
      {"C2",
       {{"Baseline", "baseline-discrete"},
        {"Baseline-v0", "drq-discrete"},
        {"Contrastive", "curl-discrete"},
        {"Non-contrastive", "spr-no-aug-discrete"}}},
      {"C3",
       {{"Baseline", "baseline-discrete"},
        {"Baseline-v0", "der"},
        {"Contrastive", "curl-discrete"},
        {"Non-contrastive", "spr-discrete"},
        {"Reconstruction", "dreamer"}}},
      {"C4",
       {{"Baseline", "baseline"},
        {"Baseline-v0", "sac"},
        {"State metric", "dbc"},
        {"Contrastive", "curl"},
        {"Non-contrastive", "spr-no-aug"},
        {"Reconstruction", "tia"}}},
      {"C5", {{"Baseline", "baseline"}, {"Baseline-v0", "sac"}, {"Contrastive", "curl"}}},
      {"C6", {{"Baseline", "baseline"}, {"Baseline-v0", "sac"}}},
      {"C7",
       {{"Baseline", "baseline"},
        {"Baseline-v0", "sac"},
        {"Contrastive", "curl"},
        {"Reconstruction", "tia"}}},
      {"C8",
       {{"Baseline", "baseline"},
        {"Baseline-v0", "sac"},
        {"State metric", "dbc"},
        {"Contrastive", "curl"},
        {"Reconstruction", "dreamer"}}},
  };
  const auto cells = Cells();
  for (const auto& [id, table] : paper) {
    const auto* cell = *cells.Find(id);
    std::map<std::string, std::string> got;
    for (const auto& a : cell->agents) got[a.family] = a.agent;
    EXPECT_EQ(got, table) << id;
    const auto set = AgentSetOf(AgentSet::kPaper, *cell, cell->Tasks(suites::BuiltinTaskTable()),
                                suites::ObservationMode::kPixels, {});
    ASSERT_FALSE(set.empty());
    EXPECT_EQ(set[0].agent, "random");
    EXPECT_EQ(set[0].role, "floor");
    for (size_t i = 1; i < set.size(); ++i) {
      EXPECT_EQ(set[i].role, "paper");
      EXPECT_EQ(table.at(set[i].family), set[i].agent) << id;
      // A registered agent of the table runs; without libtorch each learner is listed, not
      // dropped, with why.
      const bool registered = static_cast<bool>(agents::LookupAgent(set[i].agent));
      EXPECT_EQ(set[i].left_out.empty(), registered) << id << " " << set[i].agent;
      if (registered) {
        // Each stands for its own family: the table and the registry agree.
        EXPECT_EQ((*agents::LookupAgent(set[i].agent))->family, set[i].family) << set[i].agent;
      } else {
        EXPECT_NE(set[i].left_out.find("not registered"), std::string::npos);
      }
    }
    EXPECT_EQ(set.size(), table.size() + 1) << id;
  }
}

TEST(Plan, AgentSetsAllAndPaperAndTheirMisuse) {
  if (!agents::HasTorchAgents()) GTEST_SKIP() << "built without libtorch";
  PlanRequest r;
  r.category = "C8";
  r.preset = "quick";
  r.seeds = 1;
  r.tasks = {"dmc/cartpole-swingup"};
  r.agents = {"all"};
  auto all = MakePlan(Cells(), r);
  ASSERT_TRUE(all) << all.error().message;
  size_t continuous = 0;
  for (const auto& a : agents::AllAgents()) {
    continuous += a.Supports(categories::ActionType::kContinuous);
  }
  EXPECT_EQ(all->runs.size(), continuous);
  r.agents = {"paper"};
  auto paper = MakePlan(Cells(), r);
  r.agents = {};
  auto by_default = MakePlan(Cells(), r);
  ASSERT_TRUE(paper && by_default);
  EXPECT_EQ(paper->runs.size(), by_default->runs.size());
  EXPECT_EQ(paper->runs.size(), 6u);  // random, baseline, sac, curl, dreamer, dbc
  r.agents = {"paper", "sac"};
  auto mixed = MakePlan(Cells(), r);
  ASSERT_FALSE(mixed);
  EXPECT_NE(mixed.error().message.find("'paper' names an agent set; give it alone"),
            std::string::npos)
      << mixed.error().message;
  // Under state observations the pixel-only agents leave the set, saying why; named, they are
  // refused at planning, not in a worker.
  r.agents = {};
  r.observation = suites::ObservationMode::kState;
  auto state = MakePlan(Cells(), r);
  ASSERT_TRUE(state) << state.error().message;
  std::map<std::string, std::string> left_out;
  for (const auto& a : state->agents) left_out[a.agent] = a.left_out;
  EXPECT_NE(left_out["curl"].find("learns from pixels only"), std::string::npos);
  EXPECT_NE(left_out["dreamer"].find("reconstructs images"), std::string::npos);
  EXPECT_EQ(left_out["dbc"], "");
  for (const auto& run : state->runs) {
    EXPECT_TRUE(run.agent != "curl" && run.agent != "dreamer") << run.agent;
  }
  r.agents = {"dreamer"};
  auto named = MakePlan(Cells(), r);
  ASSERT_FALSE(named);
  EXPECT_NE(named.error().message.find("agent 'dreamer' learns from pixels only"),
            std::string::npos)
      << named.error().message;
  EXPECT_FALSE(CheckExternalAgentName("agent name", "all"));
  EXPECT_TRUE(CheckExternalAgentName("agent name", "mine"));
}

TEST(Plan, AgentConfigReachesOnlyTheAgentsThatHaveSettings) {
  // random has none: it is planned as without --agent-config (same settings, same run key),
  // instead of failing its runs on settings meant for the learner beside it.
  PlanRequest r;
  r.category = "C8";
  r.tasks = {"dmc/cartpole-swingup"};
  r.seeds = 1;
  r.agents = {"random"};
  auto plain = MakePlan(Cells(), r);
  r.agent_config = {{"batch_size", 16}};
  auto with = MakePlan(Cells(), r);
  ASSERT_TRUE(plain && with) << (plain ? with.error().message : plain.error().message);
  EXPECT_TRUE(with->runs[0].agent_config.empty()) << with->runs[0].agent_config.dump();
  EXPECT_EQ(SettingsJson(with->runs[0]).dump(), SettingsJson(plain->runs[0]).dump());
}

TEST(Plan, AUserCellNamesItsOwnAgentsOrGetsThePlainOnes) {
  auto user = categories::CategorySet::Parse(
      R"({"categories": [
           {"id": "MINE", "where": {"tasks": ["dmc/cartpole-swingup"]},
            "agents": {"Baseline-v0": "sca", "Mine": "random"}},
           {"id": "PLAIN", "where": {"tasks": ["dmc/cartpole-swingup"]}}]})",
      "cells.json", suites::BuiltinTaskTable());
  ASSERT_TRUE(user) << user.error().message;
  auto cells = Cells();
  ASSERT_TRUE(cells.Merge(*user));
  const auto* mine = *cells.Find("MINE");
  const auto set = AgentSetOf(AgentSet::kPaper, *mine, mine->Tasks(suites::BuiltinTaskTable()),
                              suites::ObservationMode::kPixels, {});
  ASSERT_EQ(set.size(), 2u);
  // random once (the floor; its second family adds nothing), the misspelt agent listed with a
  // suggestion.
  EXPECT_EQ(set[0].agent, "random");
  EXPECT_EQ(set[1].agent, "sca");
  EXPECT_NE(set[1].left_out.find("not registered"), std::string::npos);
  if (agents::HasTorchAgents()) {
    EXPECT_NE(set[1].left_out.find("did you mean 'sac'"), std::string::npos) << set[1].left_out;
  }
  const auto* plain = *cells.Find("PLAIN");
  for (const auto& a :
       AgentSetOf(AgentSet::kPaper, *plain, plain->Tasks(suites::BuiltinTaskTable()),
                  suites::ObservationMode::kPixels, {})) {
    EXPECT_EQ(a.role, "default");
    EXPECT_TRUE((*agents::LookupAgent(a.agent))->in_default_set);
  }
  auto bad = categories::CategorySet::Parse(
      R"({"categories": [{"id": "X", "agents": {"Baseline-v0": 3}}]})", "bad.json",
      suites::BuiltinTaskTable());
  ASSERT_FALSE(bad);
  EXPECT_NE(bad.error().message.find("agents['Baseline-v0'] must be an agent's name"),
            std::string::npos)
      << bad.error().message;
}

TEST(Plan, AtariCellsRunTheirArcadeInstanceByDefault) {
  PlanRequest r;
  r.category = "C1";
  r.preset = "quick";
  r.agents = {"random"};
  auto plan = MakePlan(Cells(), r);
  ASSERT_TRUE(plan) << plan.error().message;
  EXPECT_EQ(plan->suite, "arcade");
  EXPECT_EQ(plan->runs.size(), 4u * 3u);  // four dense grid games × three seeds
  for (const auto& run : plan->runs) EXPECT_EQ(run.task.rfind("arcade/", 0), 0u) << run.task;
  EXPECT_TRUE(plan->skipped.empty()) << "the Atari instance is not planned alongside";
  EXPECT_EQ(plan->runs[0].env.arcade.sticky_action_prob, 0.1);
  EXPECT_TRUE(plan->runs[0].env.arcade.difficulty_ramping);
  r.category = "C2";
  r.arcade.sticky_action_prob = 0.25;
  r.arcade.difficulty_ramping = false;
  auto c2 = MakePlan(Cells(), r);
  ASSERT_TRUE(c2);
  EXPECT_EQ(c2->runs[0].pipeline.augmentation, categories::Augmentation::kShiftIntensity);
  EXPECT_EQ(c2->runs[0].env.arcade.sticky_action_prob, 0.25);
  EXPECT_FALSE(c2->runs[0].env.arcade.difficulty_ramping);
  // The settings are part of the run's identity (and only arcade runs carry them).
  const auto settings = SettingsJson(c2->runs[0]);
  EXPECT_EQ(settings["arcade"]["sticky_action_prob"], 0.25);
  auto back = RunConfigFromJson(ToJson(c2->runs[0]));
  ASSERT_TRUE(back);
  EXPECT_EQ(back->env.arcade.sticky_action_prob, 0.25);
  EXPECT_FALSE(back->env.arcade.difficulty_ramping);
  r.arcade = {};
  r.category = "C1";
  r.tasks = {"ale/Alien"};
  auto mixed = MakePlan(Cells(), r);
  ASSERT_FALSE(mixed);  // an Atari task asks for the ale instance, which cannot run here
  EXPECT_EQ(mixed.error().code, ErrorCode::kUnavailable);
  r.tasks = {};
  r.suite = "dmc";
  auto wrong = MakePlan(Cells(), r);
  ASSERT_FALSE(wrong);
  EXPECT_NE(wrong.error().message.find("its suites: arcade, ale"), std::string::npos);
}

TEST(Plan, BadRequestsGetClearErrors) {
  PlanRequest r;
  r.category = "C1";
  r.suite = "ale";
  r.preset = "quick";
  auto atari = MakePlan(Cells(), r);
  ASSERT_FALSE(atari);
  EXPECT_EQ(atari.error().code, ErrorCode::kUnavailable);
  EXPECT_NE(atari.error().message.find("no emulator"), std::string::npos);

  r.suite = "";
  r.category = "C8";
  r.agents = {"randm"};
  auto agent = MakePlan(Cells(), r);
  ASSERT_FALSE(agent);
  EXPECT_NE(agent.error().message.find("did you mean 'random'"), std::string::npos);

  r.agents = {};
  r.tasks = {"cartpole-swingup"};
  auto task = MakePlan(Cells(), r);
  ASSERT_FALSE(task);
  EXPECT_NE(task.error().message.find("dmc/cartpole-swingup"), std::string::npos);

  r.tasks = {"dmc/hopper-hop"};
  auto outside = MakePlan(Cells(), r);
  ASSERT_FALSE(outside);
  EXPECT_NE(outside.error().message.find("not in category C8"), std::string::npos);

  r.tasks = {};
  r.preset = "quik";
  auto preset = MakePlan(Cells(), r);
  ASSERT_FALSE(preset);
  EXPECT_NE(preset.error().message.find("did you mean 'quick'"), std::string::npos);

  r.preset = "quick";
  r.eval_episodes = 0;
  EXPECT_FALSE(MakePlan(Cells(), r));
}

}  // namespace
}  // namespace eh::harness
