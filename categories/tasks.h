// The task table one command knows: built-in tasks (given by `suites`) plus registered ones.
#pragma once

#include <string>
#include <vector>

#include "categories/properties.h"

namespace eh::categories {

/// The suites whose tasks are built in: registered tasks may not add to them (an `ale/`
/// registration only attaches a command to one of the 26 games).
enum class BuiltinSuite {
  kDmc,     ///< the control suite (MuJoCo)
  kAle,     ///< the Atari 100k games (results imported, or an attached environment)
  kArcade,  ///< the grid games on MinAtar's rules
};

/// Each built-in suite's name: a task's `suite` and the prefix of its name.
inline constexpr auto kBuiltinSuiteNames = MakeEnumNames<BuiltinSuite>(
    "suite",
    {{BuiltinSuite::kDmc, "dmc"}, {BuiltinSuite::kAle, "ale"}, {BuiltinSuite::kArcade, "arcade"}});

/// Whether `task` belongs to the built-in suite `suite`.
inline bool InSuite(const TaskInfo& task, BuiltinSuite suite) {
  return task.suite == kBuiltinSuiteNames.ToString(suite);
}

/// Checks a task a user registers: name `suite/task` (letters, digits, '-', '_', '.'; at most
/// 96 characters), a suite that is not built in, a normalisation with reference != random.
Status ValidateRegisteredTask(const TaskInfo& task);

/// The tasks one command knows: the built-in tasks plus registered ones. Passed explicitly to
/// planning, matching and reports (no global list of tasks here: the built-in rows are the
/// suites' catalogue, `suites::BuiltinTaskTable()`). Pointers into it stay valid while the table
/// lives; it is move-only so they cannot silently dangle into a copy.
class TaskTable {
 public:
  /// A table of built-in tasks, in the given order (the suites' catalogue builds the one table).
  static TaskTable OfBuiltins(std::vector<TaskInfo> builtins);

  /// This table's tasks followed by `registered` (each validated, none repeating a known name).
  Result<TaskTable> WithRegistered(std::vector<TaskInfo> registered) const;

  /// Moving keeps the tasks' addresses (the vector's buffer moves); copying is not allowed.
  TaskTable(TaskTable&&) = default;
  TaskTable& operator=(TaskTable&&) = default;
  TaskTable(const TaskTable&) = delete;
  TaskTable& operator=(const TaskTable&) = delete;

  /// Every task, built-ins first, in a fixed order.
  const std::vector<TaskInfo>& all() const { return tasks_; }

  /// The task called `name`, or kInvalidArgument with a "did you mean" suggestion.
  Result<const TaskInfo*> Find(const std::string& name) const;

  /// All task names, for suggestions and listings.
  std::vector<std::string> Names() const;

 private:
  TaskTable() = default;
  std::vector<TaskInfo> tasks_;
};

}  // namespace eh::categories
