#include "suites/builtin_tasks.h"

#include <sstream>
#include <string>
#include <utility>

#include "suites/arcade/asterix.h"
#include "suites/arcade/breakout.h"
#include "suites/arcade/freeway.h"
#include "suites/arcade/seaquest.h"
#include "suites/arcade/space_invaders.h"
#include "suites/dmc/ball_in_cup.h"
#include "suites/dmc/cartpole.h"
#include "suites/dmc/cheetah.h"
#include "suites/dmc/dmc_task.h"
#include "suites/dmc/finger.h"
#include "suites/dmc/hopper.h"
#include "suites/dmc/reacher.h"
#include "suites/dmc/walker.h"

namespace eh::embedded {
extern const char kAtariNormalisationCsv[];
}

namespace eh::suites {
namespace {

using categories::ActionType;
using categories::BuiltinSuite;
using categories::RewardDensity;
using categories::TaskInfo;

// A task of built-in suite `suite` with its full name `name` ("dmc/cartpole-swingup").
TaskInfo InSuite(BuiltinSuite suite, std::string name) {
  TaskInfo t;
  t.suite = categories::kBuiltinSuiteNames.ToString(suite);
  t.name = std::move(name);
  return t;
}

BuiltinTask Control(const char* name, std::unique_ptr<dmc::DmcTaskDefinition> (*make)(),
                    RewardDensity density) {
  BuiltinTask row{InSuite(BuiltinSuite::kDmc, name), make, nullptr};
  row.info.action_type = ActionType::kContinuous;
  row.info.reward_density = density;
  row.info.normalisation = {0.0, 1000.0,
                            "DMC: return / 1000 (1000 steps, per-step reward in [0, 1])"};
  return row;
}

// The arcade suite: grid games on MinAtar's rules (docs/arcade.md). Groups carry the reward
// density a random policy sees ("dense", "sparse") plus the Atari taxonomy group of the game's
// Atari namesake where the paper lists one, which is what C3's arcade instance selects on.
// Space Invaders is not among the paper's 26 games, so it has no taxonomy group.
BuiltinTask Arcade(const char* name, std::unique_ptr<arcade::Game> (*make)(bool),
                   RewardDensity density, std::vector<std::string> groups, double random,
                   double reference) {
  BuiltinTask row{InSuite(BuiltinSuite::kArcade, name), nullptr, make};
  row.info.action_type = ActionType::kDiscrete;
  row.info.reward_density = density;
  row.info.groups = std::move(groups);
  row.info.normalisation = {
      random, reference,
      "arcade: (score - random) / (reference - random); random = mean return of "
      "uniform-random minimal-set play (tags --measure, 10000 episodes, seed 0, "
      "sticky 0.1); reference = mean return of the harness's rollout planner "
      "(64 random sequences x 30 frames per action, loss penalty 1; tags --measure "
      "--planner-episodes 20, seed 0); both measured by evalharness, see "
      "docs/arcade.md"};
  return row;
}

// Atari 100k game groups from the paper's taxonomy (Bellemare et al. 2016). Gopher is one of the
// 26 games but the paper lists it in no group, so it belongs to no built-in cell.
const char* AtariGroup(const std::string& game) {
  static const std::vector<std::pair<const char*, std::vector<std::string>>> kGroups = {
      {"dense", {"Alien", "Amidar", "BankHeist", "Frostbite", "Hero", "MsPacman", "Qbert"}},
      {"human-optimal",
       {"Assault", "Asterix", "BattleZone", "Boxing", "Breakout", "ChopperCommand", "CrazyClimber",
        "DemonAttack", "Jamesbond", "Pong"}},
      {"score-exploit", {"Kangaroo", "Krull", "KungFuMaster", "RoadRunner", "Seaquest", "UpNDown"}},
      {"sparse", {"Freeway", "PrivateEye"}},
  };
  for (const auto& [group, games] : kGroups) {
    for (const auto& g : games) {
      if (g == game) return group;
    }
  }
  return "unclassified";
}

RewardDensity DensityOfGroup(const std::string& group) {
  if (group == "dense") return RewardDensity::kDense;
  if (group == "sparse") return RewardDensity::kSparse;
  return RewardDensity::kDensePlus;
}

// The 26 Atari 100k games, one per line of the embedded random/human score table.
std::vector<BuiltinTask> AtariGames() {
  std::vector<BuiltinTask> rows;
  std::istringstream csv(embedded::kAtariNormalisationCsv);
  std::string line;
  std::getline(csv, line);  // header: game,random,human
  while (std::getline(csv, line)) {
    if (line.empty()) continue;
    std::istringstream row(line);
    std::string game, random, human;
    std::getline(row, game, ',');
    std::getline(row, random, ',');
    std::getline(row, human, ',');
    BuiltinTask task{InSuite(BuiltinSuite::kAle, "ale/" + game)};
    task.info.action_type = ActionType::kDiscrete;
    const std::string group = AtariGroup(game);
    task.info.groups = {group};
    task.info.reward_density = DensityOfGroup(group);
    task.info.normalisation = {std::stod(random), std::stod(human),
                               "Atari 100k human-normalised: (score - random) / (human - random), "
                               "atari100k_random_human.csv"};
    rows.push_back(std::move(task));
  }
  return rows;
}

std::vector<BuiltinTask> BuildCatalogue() {
  std::vector<BuiltinTask> rows = {
      Control(dmc::kCartpoleSwingupName, &dmc::MakeCartpoleSwingup, RewardDensity::kDense),
      Control(dmc::kCheetahRunName, &dmc::MakeCheetahRun, RewardDensity::kDense),
      Control(dmc::kHopperHopName, &dmc::MakeHopperHop, RewardDensity::kDense),
      Control(dmc::kWalkerWalkName, &dmc::MakeWalkerWalk, RewardDensity::kDense),
      Control(dmc::kReacherEasyName, &dmc::MakeReacherEasy, RewardDensity::kDense),
      Control(dmc::kFingerSpinName, &dmc::MakeFingerSpin, RewardDensity::kDense),
      Control(dmc::kBallInCupCatchName, &dmc::MakeBallInCupCatch, RewardDensity::kSparse),
  };
  for (auto& game : AtariGames()) rows.push_back(std::move(game));
  // Random and reference scores: `evalharness tags --measure --task arcade/... --episodes 10000
  // --planner-episodes 20` (seed 0), the "random_return" and "planner_return" tags.
  rows.push_back(Arcade(arcade::kAsterixName, &arcade::MakeAsterix, RewardDensity::kDense,
                        {"dense", "human-optimal"}, 0.5087, 9.90));
  rows.push_back(Arcade(arcade::kBreakoutName, &arcade::MakeBreakout, RewardDensity::kDense,
                        {"dense", "human-optimal"}, 0.3829, 19.70));
  rows.push_back(Arcade(arcade::kFreewayName, &arcade::MakeFreeway, RewardDensity::kSparse,
                        {"sparse"}, 0.3971, 28.60));
  rows.push_back(Arcade(arcade::kSeaquestName, &arcade::MakeSeaquest, RewardDensity::kDense,
                        {"dense", "score-exploit"}, 0.1029, 76.80));
  rows.push_back(Arcade(arcade::kSpaceInvadersName, &arcade::MakeSpaceInvaders,
                        RewardDensity::kDense, {"dense"}, 4.0513, 1796.35));
  return rows;
}

}  // namespace

const std::vector<BuiltinTask>& BuiltinTasks() {
  static const std::vector<BuiltinTask> kRows = BuildCatalogue();
  return kRows;
}

const categories::TaskTable& BuiltinTaskTable() {
  static const categories::TaskTable kTable = [] {
    std::vector<TaskInfo> tags;
    for (const auto& row : BuiltinTasks()) tags.push_back(row.info);
    return categories::TaskTable::OfBuiltins(std::move(tags));
  }();
  return kTable;
}

}  // namespace eh::suites
