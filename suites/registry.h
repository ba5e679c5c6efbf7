// The explicit table of implemented tasks: builds environments by name.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "suites/environment.h"
#include "suites/mujoco/model.h"

namespace eh::suites {

namespace dmc {
class DmcTaskDefinition;
}

/// One control-suite task of the catalogue: its name and a factory for its definition (model,
/// timestep, action repeat, initial state).
struct ControlTask {
  const char* name;
  std::unique_ptr<dmc::DmcTaskDefinition> (*make)();
};

/// The control-suite tasks, in catalogue order (the `BuiltinTasks()` rows with a model), for the
/// benchmarks and per-task loops.
const std::vector<ControlTask>& ControlTasks();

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

/// Whether `task` is drawn by the MuJoCo renderer, so the render setting (EnvOptions::render)
/// means something for it: the control-suite tasks; not the arcade games nor registered ones.
bool RendersWithMujoco(const std::string& task);

/// The MJCF of a control-suite task's model as it is simulated: compiled, camera 0 moved for
/// `centring` at a width×height render, and saved by MuJoCo (mj_saveLastXML). kInvalidArgument
/// for an unknown task (with a suggestion) or one without a MuJoCo model (the arcade games).
Result<std::string> TaskModelMjcf(const std::string& task, categories::Centring centring, int width,
                                  int height);

/// A control-suite task's compiled model with camera 0 moved for `centring` at a width×height
/// render (what its environments simulate and draw); errors as TaskModelMjcf.
Result<mujoco::ModelPtr> CompileTaskModel(const std::string& task, categories::Centring centring,
                                          int width, int height);

/// Builds one environment instance.
Result<std::unique_ptr<Environment>> MakeEnvironment(const std::string& task,
                                                     const EnvOptions& options);

}  // namespace eh::suites
