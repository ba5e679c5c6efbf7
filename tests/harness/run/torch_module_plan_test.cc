// Planning learners without the libtorch module, and their settings checked at planning: both
// without loading libtorch.
#include <gtest/gtest.h>

#include <cstdlib>

#include "agents/module_loader.h"
#include "agents/registry.h"
#include "harness/run/plan.h"
#include "suites/builtin_tasks.h"

namespace eh::harness {
namespace {

TEST(TorchModule, AMissingModuleIsAClearErrorForThatAgentOnly) {
  if (!agents::HasTorchAgents()) GTEST_SKIP() << "built without libtorch";
  // This test binary has no module beside it; point the last place looked at nothing.
  setenv(agents::kTorchModuleVariable, "/nonexistent/libeh_torch_agents.so", 1);
  auto found = agents::FindTorchModule();
  if (found) GTEST_SKIP() << "a module is installed at " << *found;
  EXPECT_NE(found.error().message.find("/nonexistent/libeh_torch_agents.so"), std::string::npos);
  auto sac = agents::LookupAgent("sac");
  ASSERT_TRUE(sac);
  EXPECT_EQ(agents::Availability(**sac).rfind("no: ", 0), 0u);
  EXPECT_EQ(agents::Availability(**agents::LookupAgent("random")), "yes");
  agents::AgentContext ctx;
  auto made = (*sac)->make(ctx);
  ASSERT_FALSE(made);
  EXPECT_EQ(made.error().code, ErrorCode::kUnavailable);
  EXPECT_EQ(made.error().message.rfind("agent sac needs libeh_torch_agents.so: ", 0), 0u)
      << made.error().message;
  EXPECT_FALSE(agents::LibtorchMapped());
}

TEST(TorchModule, SettingsTyposFailThePlanWithASuggestion) {
  if (!agents::HasTorchAgents()) GTEST_SKIP() << "built without libtorch";
  PlanRequest r;
  r.category = "C8";
  r.agents = {"sac"};
  r.tasks = {"dmc/cartpole-swingup"};
  r.agent_config = {{"bach_size", 8}};
  auto plan = MakePlan(*categories::CategorySet::Builtin(suites::BuiltinTaskTable()), r);
  ASSERT_FALSE(plan);
  EXPECT_EQ(plan.error().code, ErrorCode::kInvalidArgument);
  EXPECT_NE(plan.error().message.find("batch_size"), std::string::npos) << plan.error().message;
  r.agent_config = {{"tau", 2.0}};
  plan = MakePlan(*categories::CategorySet::Builtin(suites::BuiltinTaskTable()), r);
  ASSERT_FALSE(plan);
  EXPECT_NE(plan.error().message.find("out of range (0, 1]"), std::string::npos)
      << plan.error().message;
  r.agent_config = {{"batch_size", 8.5}};
  EXPECT_FALSE(MakePlan(*categories::CategorySet::Builtin(suites::BuiltinTaskTable()), r));
  r.agent_config = {{"batch_size", 8}};
  EXPECT_TRUE(MakePlan(*categories::CategorySet::Builtin(suites::BuiltinTaskTable()), r));
  EXPECT_FALSE(agents::LibtorchMapped());
}

}  // namespace
}  // namespace eh::harness
