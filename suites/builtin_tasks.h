// The one catalogue of built-in tasks: each row a task's tags and how its environment is built.
#pragma once

#include <memory>
#include <vector>

#include "categories/tasks.h"

namespace eh::suites {

namespace dmc {
class DmcTaskDefinition;
}
namespace arcade {
class Game;
}

/// One built-in task: its tags (suite, action type, reward density, groups, normalisation) and
/// its factory. A control-suite task has `make_control`, an arcade game `make_game`; an Atari
/// 100k game has neither (no emulator is built in: its results are imported, or a registration
/// attaches an environment's command to it).
struct BuiltinTask {
  categories::TaskInfo info;
  /// Builds a fresh control-suite task definition (model, timestep, action repeat, initial state).
  std::unique_ptr<dmc::DmcTaskDefinition> (*make_control)() = nullptr;
  /// Builds a fresh grid game; `ramping` is MinAtar's difficulty ramping.
  std::unique_ptr<arcade::Game> (*make_game)(bool ramping) = nullptr;
};

/// Every built-in task in a fixed order: the 7 control-suite tasks, the 26 Atari 100k games, the
/// 5 arcade games. A new task is its file plus one row here; the task table, the registry, the
/// benchmarks and the conformance tests derive from it.
const std::vector<BuiltinTask>& BuiltinTasks();

/// The built-in tasks' tags as the table categories, planning and reports take, built once.
const categories::TaskTable& BuiltinTaskTable();

}  // namespace eh::suites
