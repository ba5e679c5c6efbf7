// The explicit table of implemented tasks: builds environments by name.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "suites/environment.h"

namespace eh::suites {

/// Names of the tasks this build can run, e.g. {"dmc/cartpole-swingup"}.
std::vector<std::string> ImplementedTasks();

/// OK if `task` can run with `options` here; otherwise kUnavailable with the reason (task not
/// implemented yet, pipeline property not supported yet) or kInvalidArgument for bad options.
Status CheckRunnable(const std::string& task, const EnvOptions& options);

/// Builds one environment instance.
Result<std::unique_ptr<Environment>> MakeEnvironment(const std::string& task,
                                                     const EnvOptions& options);

}  // namespace eh::suites
