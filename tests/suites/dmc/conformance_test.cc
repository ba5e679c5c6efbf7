// The control-suite models against dm_control's: every task's compiled model must have the same
// facts (suites/mujoco/model_facts.h: options, names, masses and inertias, joint anchors, axes and
// limits, actuators, geoms with their collision and look, cameras, lights, materials) as
// dm_control's model compiled by the same MuJoCo. The reference facts are restated in
// dm_control_facts.json beside this file; with EVALHARNESS_DM_CONTROL set to a dm_control checkout
// the test also compiles that checkout's XML directly, so the table can be checked against source.
#include <gtest/gtest.h>

#include <cstdlib>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "categories/tasks.h"
#include "suites/builtin_tasks.h"
#include "suites/dmc/walker.h"
#include "suites/mujoco/model.h"
#include "suites/mujoco/model_facts.h"
#include "suites/registry.h"
#include "tests/suites/dmc_test_support.h"

namespace eh::suites::dmc {
namespace {

struct Case {
  std::string task;
  std::string dm_control_model;  ///< dm_control/suite/<this>.xml: the task's domain
  std::unique_ptr<DmcTaskDefinition> (*make)();
};

// Names the case in gtest's messages (instead of its bytes).
void PrintTo(const Case& c, std::ostream* os) { *os << c.task; }

// Every control-suite task of the registry's list, so a new task is checked without a row here:
// dm_control names a task's model file after its domain, "dmc/<domain>-<task>".
std::vector<Case> Cases() {
  std::vector<Case> cases;
  for (const auto& t : ControlTasks()) {
    const std::string name = t.name;
    const size_t from = name.find('/') + 1;
    cases.push_back({name, name.substr(from, name.find('-', from) - from), t.make});
  }
  return cases;
}

const nlohmann::json& Reference() {
  static const nlohmann::json reference = [] {
    std::ifstream in(EVALHARNESS_SOURCE_DIR "/tests/suites/dmc/dm_control_facts.json");
    return nlohmann::json::parse(in, nullptr, /*allow_exceptions=*/false);
  }();
  return reference;
}

// Up to 40 differences, one per line, so a failure says what to fix.
std::string Listed(const std::vector<std::string>& diffs) {
  std::string out;
  for (size_t i = 0; i < diffs.size() && i < 40; ++i) out += "  " + diffs[i] + "\n";
  if (diffs.size() > 40) out += "  ... and " + std::to_string(diffs.size() - 40) + " more\n";
  return out;
}

class Conformance : public ::testing::TestWithParam<Case> {};

TEST_P(Conformance, CompiledModelHasDmControlsFacts) {
  const Case& c = GetParam();
  ASSERT_FALSE(Reference().is_discarded()) << "dm_control_facts.json does not parse";
  ASSERT_TRUE(Reference()["tasks"].contains(c.task));
  auto env = testing::MakeTask(c.make, testing::StateOnly());
  ASSERT_NE(env, nullptr);
  const auto ours = mujoco::ModelFacts(env->model());
  const auto diffs = mujoco::CompareFacts(ours, Reference()["tasks"][c.task]);
  EXPECT_TRUE(diffs.empty()) << c.task << " differs from dm_control's " << c.dm_control_model
                             << ".xml in " << diffs.size() << " facts (ours vs dm_control):\n"
                             << Listed(diffs);
}

TEST_P(Conformance, TheRestatedTableMatchesADmControlCheckout) {
  const char* checkout = std::getenv("EVALHARNESS_DM_CONTROL");
  if (checkout == nullptr) GTEST_SKIP() << "set EVALHARNESS_DM_CONTROL to a dm_control checkout";
  const Case& c = GetParam();
  auto model = mujoco::LoadModelFromFile(std::string(checkout) + "/dm_control/suite/" +
                                         c.dm_control_model + ".xml");
  ASSERT_TRUE(model) << model.error().message;
  const auto diffs =
      mujoco::CompareFacts(mujoco::ModelFacts(**model), Reference()["tasks"][c.task], 1e-12);
  EXPECT_TRUE(diffs.empty()) << Listed(diffs);
}

INSTANTIATE_TEST_SUITE_P(ControlSuite, Conformance, ::testing::ValuesIn(Cases()),
                         [](const ::testing::TestParamInfo<Case>& param) {
                           return std::string(param.param.dm_control_model);
                         });

TEST(ModelFacts, ComparisonNamesEveryKindOfDifference) {
  const auto a = nlohmann::json::parse(R"({"x": 1.0, "v": [1, 2], "s": "a", "only_a": 1})");
  const auto b = nlohmann::json::parse(R"({"x": 1.0000001, "v": [1, 3], "s": "b", "only_b": 1})");
  const auto diffs = mujoco::CompareFacts(a, b);
  ASSERT_EQ(diffs.size(), 4u) << Listed(diffs);
  EXPECT_EQ(mujoco::CompareFacts(a, a).size(), 0u);
  EXPECT_EQ(mujoco::CompareFacts(a, b, 0.0).size(), 5u);  // 1e-7 apart counts at tolerance 0
}

TEST(ModelFacts, ASavedModelCompilesToTheSameFacts) {
  // What `evalharness model` writes compiles back to the model it came from. MuJoCo 2.2 writes
  // numbers with 6 significant digits, so the round trip holds to about 1e-6.
  const auto definition = MakeWalkerWalk();
  auto saved = mujoco::SaveCompiledMjcf({definition->ModelXml(), "walker.xml", ""}, nullptr);
  ASSERT_TRUE(saved) << saved.error().message;
  auto direct = mujoco::LoadModelFromString(definition->ModelXml(), "walker.xml");
  auto again = mujoco::LoadModelFromString(*saved, "saved.xml");
  ASSERT_TRUE(direct && again);
  // The rollout is left out: 400 steps amplify the 6-digit rounding past any fixed tolerance
  // (dm_control's own walker.xml does the same); the conformance test compares rollouts of
  // models compiled from full-precision documents.
  auto saved_facts = mujoco::ModelFacts(**again), direct_facts = mujoco::ModelFacts(**direct);
  saved_facts.erase("rollout");
  direct_facts.erase("rollout");
  const auto diffs = mujoco::CompareFacts(saved_facts, direct_facts, 1e-5);
  EXPECT_TRUE(diffs.empty()) << Listed(diffs);
}

TEST(ModelFacts, EveryTasksExportedModelCompilesToTheModelItSimulates) {
  // `evalharness model --task T --out x.xml`, reloaded (`model --file x.xml --facts`), must be
  // the model `model --task T --facts` describes: cheetah's exported file once weighed 21.18 kg
  // where the simulated model weighs 14 (the writer drops <compiler settotalmass>).
  int checked = 0;
  for (const auto& task : suites::BuiltinTaskTable().all()) {
    if (task.suite != "dmc") continue;
    auto mjcf = TaskModelMjcf(task.name, categories::Centring::kCentred, 84, 84);
    ASSERT_TRUE(mjcf) << task.name << ": " << mjcf.error().message;
    auto exported = mujoco::LoadModelFromString(*mjcf, "exported.xml");
    auto simulated = CompileTaskModel(task.name, categories::Centring::kCentred, 84, 84);
    ASSERT_TRUE(exported && simulated) << task.name;
    auto a = mujoco::ModelFacts(**exported), b = mujoco::ModelFacts(**simulated);
    a.erase("rollout");  // 6-digit numbers in the file: see ASavedModelCompilesToTheSameFacts
    b.erase("rollout");
    const auto diffs = mujoco::CompareFacts(a, b, 1e-5);
    EXPECT_TRUE(diffs.empty()) << task.name << ": " << Listed(diffs);
    double exported_mass = 0, simulated_mass = 0;
    for (int k = 0; k < (*exported)->nbody; ++k) exported_mass += (*exported)->body_mass[k];
    for (int k = 0; k < (*simulated)->nbody; ++k) simulated_mass += (*simulated)->body_mass[k];
    EXPECT_NEAR(exported_mass, simulated_mass, 1e-6 * simulated_mass) << task.name;
    ++checked;
  }
  EXPECT_EQ(checked, 7);
}

}  // namespace
}  // namespace eh::suites::dmc
