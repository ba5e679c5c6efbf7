#include "categories/tasks.h"

#include <fmt/format.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <sstream>

#include "common/names.h"

namespace eh::embedded {
extern const char kAtariNormalisationCsv[];
}

namespace eh::categories {
namespace {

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

// A task of built-in suite `suite` called `name` there: its suite and its full name.
TaskInfo InBuiltinSuite(BuiltinSuite suite, const std::string& name) {
  TaskInfo t;
  t.suite = kBuiltinSuiteNames.ToString(suite);
  t.name = t.suite + "/" + name;
  return t;
}

TaskInfo Dmc(const std::string& name, RewardDensity density) {
  TaskInfo t = InBuiltinSuite(BuiltinSuite::kDmc, name);
  t.action_type = ActionType::kContinuous;
  t.reward_density = density;
  t.normalisation = {0.0, 1000.0, "DMC: return / 1000 (1000 steps, per-step reward in [0, 1])"};
  return t;
}

// The arcade suite: grid games on MinAtar's rules (docs/arcade.md). Groups carry the reward
// density a random policy sees ("dense", "sparse") plus the Atari taxonomy group of the game's
// Atari namesake where the paper lists one, which is what C3's arcade instance selects on.
// Space Invaders is not among the paper's 26 games, so it has no taxonomy group.
TaskInfo Arcade(const std::string& name, RewardDensity density, std::vector<std::string> groups,
                double random, double reference) {
  TaskInfo t = InBuiltinSuite(BuiltinSuite::kArcade, name);
  t.action_type = ActionType::kDiscrete;
  t.reward_density = density;
  t.groups = std::move(groups);
  t.normalisation = {random, reference,
                     "arcade: (score - random) / (reference - random); random = mean return of "
                     "uniform-random minimal-set play (tags --measure, 10000 episodes, seed 0, "
                     "sticky 0.1); reference = mean return of the harness's rollout planner "
                     "(64 random sequences x 30 frames per action, loss penalty 1; tags --measure "
                     "--planner-episodes 20, seed 0); both measured by evalharness, see "
                     "docs/arcade.md"};
  return t;
}

std::vector<TaskInfo> BuildTable() {
  std::vector<TaskInfo> tasks = {
      Dmc("cartpole-swingup", RewardDensity::kDense),   Dmc("cheetah-run", RewardDensity::kDense),
      Dmc("hopper-hop", RewardDensity::kDense),         Dmc("walker-walk", RewardDensity::kDense),
      Dmc("reacher-easy", RewardDensity::kDense),       Dmc("finger-spin", RewardDensity::kDense),
      Dmc("ball_in_cup-catch", RewardDensity::kSparse),
  };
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
    TaskInfo t = InBuiltinSuite(BuiltinSuite::kAle, game);
    t.action_type = ActionType::kDiscrete;
    const std::string group = AtariGroup(game);
    t.groups = {group};
    t.reward_density = DensityOfGroup(group);
    t.normalisation = {std::stod(random), std::stod(human),
                       "Atari 100k human-normalised: (score - random) / (human - random), "
                       "atari100k_random_human.csv"};
    tasks.push_back(std::move(t));
  }
  // Random and reference scores: `evalharness tags --measure --task arcade/... --episodes 10000
  // --planner-episodes 20` (seed 0), the "random_return" and "planner_return" tags.
  tasks.push_back(
      Arcade("asterix", RewardDensity::kDense, {"dense", "human-optimal"}, 0.5087, 9.90));
  tasks.push_back(
      Arcade("breakout", RewardDensity::kDense, {"dense", "human-optimal"}, 0.3829, 19.70));
  tasks.push_back(Arcade("freeway", RewardDensity::kSparse, {"sparse"}, 0.3971, 28.60));
  tasks.push_back(
      Arcade("seaquest", RewardDensity::kDense, {"dense", "score-exploit"}, 0.1029, 76.80));
  tasks.push_back(Arcade("space-invaders", RewardDensity::kDense, {"dense"}, 4.0513, 1796.35));
  return tasks;
}

}  // namespace

const std::vector<TaskInfo>& AllTasks() { return BuiltinTaskTable().all(); }

std::vector<std::string> TaskNames() {
  std::vector<std::string> names;
  for (const auto& t : AllTasks()) names.push_back(t.name);
  return names;
}

Status ValidateRegisteredTask(const TaskInfo& t) {
  const auto slash = t.name.find('/');
  const bool plain = std::all_of(t.name.begin(), t.name.end(), [](char c) {
    return std::isalnum(static_cast<unsigned char>(c)) || c == '-' || c == '_' || c == '.' ||
           c == '/';
  });
  if (t.name.size() > 96 || !plain || slash == std::string::npos || slash == 0 ||
      slash + 1 == t.name.size() || t.name.find('/', slash + 1) != std::string::npos) {
    return Fail(ErrorCode::kInvalidArgument,
                fmt::format("task name '{}': expected SUITE/TASK (letters, digits, '-', '_', '.'; "
                            "at most 96 characters), e.g. ext/{}",
                            t.name, slash == std::string::npos ? t.name : "my-task"));
  }
  const std::string prefix = t.name.substr(0, slash);
  if (t.suite != prefix) {
    return Fail(ErrorCode::kInvalidArgument,
                fmt::format("task '{}' is named for suite '{}' but registered in suite '{}'",
                            t.name, prefix, t.suite));
  }
  if (kBuiltinSuiteNames.Find(t.suite)) {
    return Fail(ErrorCode::kInvalidArgument,
                fmt::format("suite '{}' is built in and takes no new tasks; name the task in "
                            "your own suite, e.g. ext/{}",
                            t.suite, t.name.substr(slash + 1)));
  }
  if (!(t.normalisation.reference != t.normalisation.random) ||
      !std::isfinite(t.normalisation.random) || !std::isfinite(t.normalisation.reference)) {
    return Fail(ErrorCode::kInvalidArgument,
                fmt::format("task '{}': the normalisation needs finite random and reference "
                            "scores that differ (got {} and {})",
                            t.name, t.normalisation.random, t.normalisation.reference));
  }
  return {};
}

TaskTable TaskTable::Builtin() {
  TaskTable t;
  t.tasks_ = BuildTable();
  return t;
}

Result<TaskTable> TaskTable::WithRegistered(std::vector<TaskInfo> registered) {
  TaskTable table = Builtin();
  for (auto& r : registered) {
    EH_TRY(ValidateRegisteredTask(r));
    if (table.Find(r.name)) {
      return Fail(ErrorCode::kInvalidArgument,
                  fmt::format("task '{}' is registered twice", r.name));
    }
    r.registered = true;
    table.tasks_.push_back(std::move(r));
  }
  return table;
}

Result<const TaskInfo*> TaskTable::Find(const std::string& name) const {
  for (const auto& t : tasks_) {
    if (t.name == name) return &t;
  }
  return Fail(ErrorCode::kInvalidArgument, UnknownNameMessage("task", name, Names()));
}

std::vector<std::string> TaskTable::Names() const {
  std::vector<std::string> names;
  for (const auto& t : tasks_) names.push_back(t.name);
  return names;
}

const TaskTable& BuiltinTaskTable() {
  static const TaskTable kTable = TaskTable::Builtin();
  return kTable;
}

Result<const TaskInfo*> LookupTask(const std::string& name) {
  for (const auto& t : AllTasks()) {
    if (t.name == name) return &t;
  }
  return Fail(ErrorCode::kInvalidArgument, UnknownNameMessage("task", name, TaskNames()));
}

}  // namespace eh::categories
