// Planning with external agents: registered agents join the built-ins, carry how to start them
// in their settings (so run ids change with the command), and are suggested on typos.
#include <gtest/gtest.h>

#include "agents/registry.h"
#include "harness/run/plan.h"
#include "harness/run/run_config.h"
#include "suites/builtin_tasks.h"

namespace eh::harness {
namespace {

categories::CategorySet Cells() {
  return *categories::CategorySet::Builtin(suites::BuiltinTaskTable());
}

agents::ExternalAgentSpec PySac(const std::string& command = "python3 sac.py") {
  agents::ExternalAgentSpec s;
  s.name = "py-sac";
  s.family = "SAC";
  s.command = command;
  s.action_types = {categories::ActionType::kContinuous};
  return s;
}

PlanRequest Request() {
  PlanRequest r;
  r.category = "C8";
  r.preset = "quick";
  r.seeds = 1;
  r.tasks = {"dmc/cartpole-swingup"};
  return r;
}

TEST(ExternalPlan, RegisteredAgentsJoinTheDefaultSelectionWithTheirSettings) {
  auto r = Request();
  r.external_agents = {PySac()};
  auto plan = MakePlan(Cells(), r);
  ASSERT_TRUE(plan) << plan.error().message;
  // random and C8's agents of the paper's table (those registered: with libtorch), then
  // py-sac.
  size_t builtin = 1;
  const auto cells = Cells();
  for (const auto& a : (*cells.Find("C8"))->agents) builtin += !!agents::LookupAgent(a.agent);
  ASSERT_EQ(plan->runs.size(), builtin + 1);
  EXPECT_EQ(plan->agents.back().role, "registered");
  EXPECT_EQ(plan->runs[0].agent, "random");
  EXPECT_TRUE(plan->runs[0].external_agent.is_null());
  EXPECT_FALSE(SettingsJson(plan->runs[0]).contains("external_agent"));
  const auto& py = plan->runs.back();
  EXPECT_EQ(py.agent, "py-sac");
  EXPECT_EQ(py.external_agent["command"], "python3 sac.py");
  EXPECT_EQ(py.external_agent["family"], "SAC");
  // The settings round-trip through plans (run-cell --plan) and the database.
  auto back = RunConfigFromJson(ToJson(py));
  ASSERT_TRUE(back) << back.error().message;
  EXPECT_EQ(back->external_agent, py.external_agent);
}

TEST(ExternalPlan, ChangingTheCommandIsADifferentRun) {
  auto r = Request();
  r.agents = {"py-sac"};
  r.external_agents = {PySac("python3 sac.py")};
  auto a = MakePlan(Cells(), r);
  r.external_agents = {PySac("python3 sac.py --lr 1e-3")};
  auto b = MakePlan(Cells(), r);
  ASSERT_TRUE(a && b);
  EXPECT_NE(SettingsJson(a->runs[0]).dump(), SettingsJson(b->runs[0]).dump());
}

TEST(ExternalPlan, UnknownNamesSuggestRegisteredAgents) {
  auto r = Request();
  r.agents = {"py-sca"};
  r.external_agents = {PySac()};
  auto plan = MakePlan(Cells(), r);
  ASSERT_FALSE(plan);
  EXPECT_NE(plan.error().message.find("py-sac"), std::string::npos) << plan.error().message;
}

TEST(ExternalPlan, ActionTypesAreChecked) {
  auto r = Request();
  auto discrete_only = PySac();
  discrete_only.action_types = {categories::ActionType::kDiscrete};
  r.agents = {"py-sac"};
  r.external_agents = {discrete_only};
  auto plan = MakePlan(Cells(), r);
  ASSERT_FALSE(plan);
  EXPECT_NE(plan.error().message.find("cannot act"), std::string::npos) << plan.error().message;
}

}  // namespace
}  // namespace eh::harness
