// The explicit table of implemented tasks: builds environments by name.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "suites/environment.h"

namespace eh::suites {

/// Names of the tasks this build can run, e.g. {"dmc/cartpole-swingup"}.
std::vector<std::string> ImplementedTasks();

/// How far CheckRunnable looks at a natural-video folder: kFull decodes one frame of a clip
/// (run, validate, render); kListing only lists the folder's clips, so listings never load the
/// video decoder and its ~200 libraries.
enum class RunnableCheck { kFull, kListing };

/// OK if `task` can run with `options` here; otherwise kUnavailable with the reason (task not
/// implemented yet, pipeline property not supported yet) or kInvalidArgument for bad options.
Status CheckRunnable(const std::string& task, const EnvOptions& options,
                     RunnableCheck check = RunnableCheck::kFull);

/// Builds one environment instance.
Result<std::unique_ptr<Environment>> MakeEnvironment(const std::string& task,
                                                     const EnvOptions& options);

}  // namespace eh::suites
