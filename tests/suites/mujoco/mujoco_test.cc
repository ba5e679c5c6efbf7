// Model loading from memory and the MuJoCo error trap: bad input gives an Error, never a hang.
#include <gtest/gtest.h>
#include <mujoco/mujoco.h>
#include <sys/wait.h>

#include <cstdio>
#include <filesystem>
#include <optional>
#include <string>
#include <thread>

#include "suites/dmc/cartpole.h"
#include "suites/mujoco/error_trap.h"
#include "suites/mujoco/model.h"
#include "tests/suites/mujoco_guard.h"

namespace eh::suites::mujoco {
namespace {

constexpr const char* kTinyModel = R"(<mujoco>
  <worldbody>
    <body><joint type="hinge"/><geom type="sphere" size=".1" pos="0 0 -1"/></body>
  </worldbody>
</mujoco>)";

TEST(LoadModel, LoadsFromMemory) {
  auto model = LoadModelFromString(kTinyModel, "tiny.xml");
  ASSERT_TRUE(model) << model.error().message;
  EXPECT_EQ((*model)->nq, 1);
  auto data = MakeData(**model);
  ASSERT_TRUE(data);
  mj_step(model->get(), data->get());
  EXPECT_GT((*data)->time, 0.0);
}

TEST(LoadModel, MalformedXmlIsACleanError) {
  auto model = LoadModelFromString("<mujoco><worldbody><bodyy/></worldbody></mujoco>", "bad.xml");
  ASSERT_FALSE(model);
  EXPECT_EQ(model.error().code, ErrorCode::kSimulation);
  EXPECT_NE(model.error().message.find("bad.xml"), std::string::npos) << model.error().message;
  EXPECT_NE(model.error().message.find("bodyy"), std::string::npos) << model.error().message;
}

TEST(LoadModel, UnparsableTextIsACleanError) {
  auto model = LoadModelFromString("this is <not xml", "junk.xml");
  ASSERT_FALSE(model);
  EXPECT_EQ(model.error().code, ErrorCode::kSimulation);
}

TEST(LoadModel, CompilerRejectionIsACleanError) {
  // Well-formed XML that the compiler refuses: a material that does not exist.
  auto model = LoadModelFromString(
      "<mujoco><worldbody><geom type='sphere' size='1' material='nope'/></worldbody></mujoco>",
      "nomaterial.xml");
  ASSERT_FALSE(model);
  EXPECT_EQ(model.error().code, ErrorCode::kSimulation);
  EXPECT_NE(model.error().message.find("nope"), std::string::npos) << model.error().message;
}

TEST(LoadModel, EmptyTextIsACleanError) {
  auto model = LoadModelFromString("", "empty.xml");
  ASSERT_FALSE(model);
  EXPECT_EQ(model.error().code, ErrorCode::kSimulation);
}

TEST(LoadModel, CartpoleModelMatchesTheTaskFacts) {
  auto task = dmc::MakeCartpoleSwingup();
  auto model = LoadModelFromString(task->ModelXml(), "cartpole.xml");
  ASSERT_TRUE(model) << model.error().message;
  const mjModel& m = **model;
  EXPECT_EQ(m.nq, 2);
  EXPECT_EQ(m.nv, 2);
  EXPECT_EQ(m.nu, 1);
  EXPECT_GE(m.ncam, 1);
  EXPECT_DOUBLE_EQ(m.opt.timestep, 0.01);
  EXPECT_EQ(m.opt.integrator, mjINT_RK4);
  EXPECT_TRUE(m.opt.disableflags & mjDSBL_CONTACT);
  EXPECT_DOUBLE_EQ(m.actuator_gear[0], 10.0);
  const int cart = mj_name2id(&m, mjOBJ_BODY, "cart");
  const int pole = mj_name2id(&m, mjOBJ_BODY, "pole_1");  // dm_control's name
  ASSERT_GE(cart, 0);
  ASSERT_GE(pole, 0);
  EXPECT_NEAR(m.body_mass[cart], 1.0, 1e-12);
  EXPECT_NEAR(m.body_mass[pole], 0.1, 1e-12);
  EXPECT_NEAR(m.cam_pos[0], 0.0, 1e-12);
  EXPECT_NEAR(m.cam_pos[1], -4.0, 1e-12);
  EXPECT_NEAR(m.cam_pos[2], 1.0, 1e-12);
}

TEST(LoadModel, CopyIsIndependent) {
  auto model = LoadModelFromString(kTinyModel, "tiny.xml");
  ASSERT_TRUE(model);
  auto copy = CopyModel(**model);
  ASSERT_TRUE(copy);
  (*copy)->opt.timestep = 0.5;
  EXPECT_NE((*model)->opt.timestep, 0.5);
}

TEST(ErrorTrap, MujocoErrorReturnsAndIsRecorded) {
  testing::ExpectMujocoMessagesInThisTest();
  // Without the trap this call would print, wait for Enter and exit the process.
  ErrorScope scope;
  mju_error("deliberate test error");
  ASSERT_TRUE(TrappedError().has_value());
  EXPECT_EQ(*TrappedError(), "deliberate test error");
  const auto status = scope.Check(ErrorCode::kRender, "doing a thing");
  ASSERT_FALSE(status);
  EXPECT_EQ(status.error().code, ErrorCode::kRender);
  EXPECT_EQ(status.error().message, "doing a thing: deliberate test error");
  ClearTrappedMessages();
  EXPECT_FALSE(TrappedError().has_value());
}

TEST(ErrorTrap, WarningsAreRecordedNotPrinted) {
  testing::ExpectMujocoMessagesInThisTest();
  ErrorScope scope;
  mju_warning("deliberate test warning");
  ASSERT_TRUE(TrappedWarning().has_value());
  EXPECT_EQ(*TrappedWarning(), "deliberate test warning");
  EXPECT_TRUE(scope.Check(ErrorCode::kSimulation, "warnings are not errors"));
}

TEST(ErrorTrap, MessagesArePerThread) {
  testing::ExpectMujocoMessagesInThisTest();
  ErrorScope scope;
  mju_error("main thread");
  std::optional<std::string> seen_by_other = std::string("unset");
  std::thread([&] { seen_by_other = TrappedError(); }).join();
  EXPECT_FALSE(seen_by_other.has_value());
  EXPECT_TRUE(TrappedError().has_value());
  ClearTrappedMessages();
}

// Run only by the next test, in a child process: a warning nobody expected.
TEST(MujocoGuard, DISABLED_AnUnexpectedWarning) { mju_warning("nobody expected this"); }

TEST(MujocoGuard, ATestDuringWhichMujocoWarnedFailsTheProgram) {
  const std::string self = std::filesystem::read_symlink("/proc/self/exe").string();
  const std::string command = self +
                              " --gtest_also_run_disabled_tests"
                              " --gtest_filter=MujocoGuard.DISABLED_AnUnexpectedWarning 2>&1";
  FILE* pipe = popen(command.c_str(), "r");
  ASSERT_NE(pipe, nullptr);
  std::string out;
  char buffer[512];
  while (fgets(buffer, sizeof buffer, pipe) != nullptr) out += buffer;
  const int status = pclose(pipe);
  EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 1) << out;
  EXPECT_NE(out.find("[ MUJOCO   ] MujocoGuard.DISABLED_AnUnexpectedWarning: MuJoCo reported 1 "
                     "message(s); last warning: nobody expected this"),
            std::string::npos)
      << out;
}

}  // namespace
}  // namespace eh::suites::mujoco
