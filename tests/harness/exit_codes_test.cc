#include "harness/exit_codes.h"

#include <gtest/gtest.h>

#include <cerrno>
#include <fstream>
#include <sstream>
#include <stdexcept>

#include "agents/der/der_settings.h"
#include "agents/dreamer/dreamer_settings.h"
#include "agents/module_loader.h"
#include "agents/registry.h"
#include "agents/sac/sac_settings.h"
#include "common/files.h"
#include "harness/run/fault.h"
#include "harness/run/plan.h"

namespace eh::harness {
namespace {

TEST(ExitCodes, AnEscapedExceptionIsAnInternalErrorNotAnAbort) {
  testing::internal::CaptureStderr();
  EXPECT_EQ(RunGuarded([]() -> int { throw std::runtime_error("boom"); }), kExitInternal);
  const std::string err = testing::internal::GetCapturedStderr();
  EXPECT_NE(err.find("evalharness: error: unexpected exception: boom"), std::string::npos) << err;
  EXPECT_EQ(RunGuarded([]() -> int { throw 42; }), kExitInternal);
  EXPECT_EQ(RunGuarded([] { return kExitBusy; }), kExitBusy);
}

TEST(ExitCodes, AFailedWriteHasItsOwnCode) {
  // /proc takes no new folders, whoever runs the test (root included).
  auto st = WriteFileAtomically("/proc/evalharness-no-such-dir/report.md", "x");
  ASSERT_FALSE(st);
  EXPECT_EQ(st.error().code, ErrorCode::kWrite);
  EXPECT_NE(st.error().message.find("/proc/evalharness-no-such-dir/report.md"), std::string::npos);
  EXPECT_EQ(ExitCodeFor(st.error()), kExitWrite);
  EXPECT_NE(ExitCodeFor(st.error()), kExitUsage);
}

TEST(FaultPlan, NamesAPointAHitAndOptionallyTheErrorAWriteFailsWith) {
  FaultPlan kill = FaultPlan::Parse("checkpoint-write:2");
  EXPECT_FALSE(kill.Hit(FaultPoint::kCheckpointWrite));
  EXPECT_FALSE(kill.Hit(FaultPoint::kEvalStep));  // another point does not count
  EXPECT_TRUE(kill.Hit(FaultPoint::kCheckpointWrite));
  EXPECT_EQ(kill.error(), 0);
  FaultPlan full = FaultPlan::Parse("journal-append:1:ENOSPC");
  EXPECT_TRUE(full.Hit(FaultPoint::kJournalAppend));
  EXPECT_EQ(full.error(), ENOSPC);
  EXPECT_EQ(FaultPlan::Parse("db-store:3:EIO").error(), EIO);
  FaultPlan log = FaultPlan::Parse("loss-log-append:1:ENOSPC");
  EXPECT_FALSE(log.Hit(FaultPoint::kJournalAppend));
  EXPECT_TRUE(log.Hit(FaultPoint::kLossLogAppend));
  EXPECT_EQ(FaultPlan::Parse("report-write:1:ENOSPC").WriteFault(FaultPoint::kReportWrite), ENOSPC);
  FaultPlan merge = FaultPlan::Parse("merge-store:2:EIO");
  EXPECT_EQ(merge.WriteFault(FaultPoint::kMergeStore), 0);
  EXPECT_EQ(merge.WriteFault(FaultPoint::kMergeStore), EIO);
  // Anything malformed is no fault at all.
  for (const char* bad : {"", "db-store", "db-store:0", "db-store:1:EPERM", "nowhere:1",
                          "db-store:x", "db-store:1:"}) {
    FaultPlan none = FaultPlan::Parse(bad);
    for (int i = 0; i < 3; ++i) EXPECT_FALSE(none.Hit(FaultPoint::kDatabaseStore)) << bad;
  }
}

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
  auto plan = MakePlan(*categories::CategorySet::Builtin(), r);
  ASSERT_FALSE(plan);
  EXPECT_EQ(plan.error().code, ErrorCode::kInvalidArgument);
  EXPECT_NE(plan.error().message.find("batch_size"), std::string::npos) << plan.error().message;
  r.agent_config = {{"tau", 2.0}};
  plan = MakePlan(*categories::CategorySet::Builtin(), r);
  ASSERT_FALSE(plan);
  EXPECT_NE(plan.error().message.find("out of range (0, 1]"), std::string::npos)
      << plan.error().message;
  r.agent_config = {{"batch_size", 8.5}};
  EXPECT_FALSE(MakePlan(*categories::CategorySet::Builtin(), r));
  r.agent_config = {{"batch_size", 8}};
  EXPECT_TRUE(MakePlan(*categories::CategorySet::Builtin(), r));
  EXPECT_FALSE(agents::LibtorchMapped());
}

TEST(SettingsTables, EverySettingIsDocumented) {
  // docs/agents.md's hyperparameter tables name every key of every family's settings tables,
  // so a new row cannot land undocumented.
  std::ifstream in(std::string(EVALHARNESS_SOURCE_DIR) + "/docs/agents.md");
  ASSERT_TRUE(in);
  std::stringstream doc;
  doc << in.rdbuf();
  for (const auto& s : agents::sac::Settings()) {
    EXPECT_NE(doc.str().find(std::string("`") + s.key + "`"), std::string::npos) << s.key;
  }
  for (const auto& s : agents::der::Settings()) {
    EXPECT_NE(doc.str().find(std::string("`") + s.key + "`"), std::string::npos) << s.key;
  }
  for (const auto& s : agents::dreamer::Settings()) {
    EXPECT_NE(doc.str().find(std::string("`") + s.key + "`"), std::string::npos) << s.key;
  }
}

}  // namespace
}  // namespace eh::harness
