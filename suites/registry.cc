#include "suites/registry.h"

#include <functional>

#include "common/names.h"
#include "suites/dmc/cartpole.h"
#include "suites/dmc/dmc_task.h"
#include "suites/env_options.h"

namespace eh::suites {
namespace {

/// One row of the explicit task table.
struct TaskEntry {
  std::string name;
  /// Builds a fresh task definition; empty for tasks registered but not implemented yet.
  std::function<std::unique_ptr<dmc::DmcTaskDefinition>()> make;
};

// The table lives in a function so there is no global; the list is tiny and rarely consulted.
std::vector<TaskEntry> TaskTable() {
  return {
      {dmc::kCartpoleSwingupName, dmc::MakeCartpoleSwingup},
      {"dmc/cheetah-run", nullptr},
      {"dmc/hopper-hop", nullptr},
      {"dmc/walker-walk", nullptr},
      {"dmc/reacher-easy", nullptr},
      {"dmc/finger-spin", nullptr},
      {"dmc/ball_in_cup-catch", nullptr},
  };
}

bool StartsWith(const std::string& s, const std::string& prefix) {
  return s.compare(0, prefix.size(), prefix) == 0;
}

// Finds the row for `task`, or the error saying why there is no runnable row.
Result<TaskEntry> FindTask(const std::string& task) {
  if (StartsWith(task, "ale/")) {
    return Fail(ErrorCode::kUnavailable, "task '" + task +
                                             "' cannot run here: Atari: no emulator in this "
                                             "build; results can be imported");
  }
  std::vector<std::string> names;
  for (auto& entry : TaskTable()) {
    if (entry.name != task) {
      names.push_back(entry.name);
      continue;
    }
    if (!entry.make) {
      return Fail(ErrorCode::kUnavailable,
                  "task '" + task +
                      "' is registered but not implemented yet (the control-suite issue adds it)");
    }
    return entry;
  }
  return Fail(ErrorCode::kInvalidArgument, UnknownNameMessage("task", task, names));
}

}  // namespace

std::vector<std::string> ImplementedTasks() {
  std::vector<std::string> names;
  for (const auto& entry : TaskTable()) {
    if (entry.make) names.push_back(entry.name);
  }
  return names;
}

Status CheckRunnable(const std::string& task, const EnvOptions& options) {
  if (auto entry = FindTask(task); !entry) return tl::unexpected(entry.error());
  if (auto status = ValidateEnvOptions(options); !status) return status;
  if (options.pipeline.distractor != categories::Distractor::kNone) {
    return Fail(ErrorCode::kUnavailable, "natural-video distractors are not implemented yet");
  }
  if (options.pipeline.centring != categories::Centring::kCentred) {
    return Fail(ErrorCode::kUnavailable, "centring '" +
                                             categories::ToString(options.pipeline.centring) +
                                             "' is not implemented yet (only 'centred' runs)");
  }
  // Augmentation is the agent's business (applied to sampled batches): any value runs here.
  return {};
}

Result<std::unique_ptr<Environment>> MakeEnvironment(const std::string& task,
                                                     const EnvOptions& options) {
  if (auto status = CheckRunnable(task, options); !status) return tl::unexpected(status.error());
  auto entry = FindTask(task);
  if (!entry) return tl::unexpected(entry.error());
  auto env = dmc::DmcTask::Create(entry->make(), options);
  if (!env) return tl::unexpected(env.error());
  return std::unique_ptr<Environment>(std::move(*env));
}

}  // namespace eh::suites
