#include "suites/registry.h"

#include "common/names.h"
#include "suites/arcade/arcade_env.h"
#include "suites/builtin_tasks.h"
#include "suites/camera/centring.h"
#include "suites/dmc/dmc_task.h"
#include "suites/env_options.h"
#include "suites/mujoco/model.h"

namespace eh::suites {
namespace {

bool StartsWith(const std::string& s, const std::string& prefix) {
  return s.compare(0, prefix.size(), prefix) == 0;
}

// The catalogue row for `task` if it is one this build can run, or the error saying why not.
// The Atari games are the only rows without a factory, so every other row found can run.
Result<const BuiltinTask*> FindTask(const std::string& task) {
  if (StartsWith(task, "ale/")) {
    return Fail(ErrorCode::kUnavailable, "task '" + task +
                                             "' cannot run here: Atari: no emulator in this "
                                             "build; results can be imported");
  }
  for (const auto& row : BuiltinTasks()) {
    if (row.info.name == task) return &row;
  }
  return Fail(ErrorCode::kInvalidArgument, UnknownNameMessage("task", task, ImplementedTasks()));
}

}  // namespace

const std::vector<ControlTask>& ControlTasks() {
  static const std::vector<ControlTask> tasks = [] {
    std::vector<ControlTask> out;
    for (const auto& row : BuiltinTasks()) {
      if (row.make_control) out.push_back({row.info.name.c_str(), row.make_control});
    }
    return out;
  }();
  return tasks;
}

std::vector<std::string> ImplementedTasks() {
  std::vector<std::string> names;
  for (const auto& row : BuiltinTasks()) {
    if (row.make_control || row.make_game) names.push_back(row.info.name);
  }
  return names;
}

Status CheckRunnable(const std::string& task, const EnvOptions& options, RunnableCheck check) {
  auto entry = FindTask(task);
  EH_TRY(entry);
  if (auto status = ValidateEnvOptions(options); !status) return status;
  if (options.mask && (*entry)->make_game) {
    return Fail(ErrorCode::kInvalidArgument,
                task +
                    ": no relevance mask here (the control suite's segmentation renders one; "
                    "the grid games have no bodies to segment)");
  }
  // Grid games: no background or camera; sticky actions and ramping are their only settings.
  if ((*entry)->make_game) return arcade::CheckArcadeOptions(task, options);
  // The videos folder is checked here (listing plus one decoded frame per clip at most), so a
  // run with a bad folder fails before it starts rather than when its first worker is built.
  if (options.pipeline.distractor == categories::Distractor::kNaturalVideo) {
    if (check == RunnableCheck::kListing) {
      EH_TRY(distractor::ListClipFiles(options.distractor.videos_dir));
    } else if (auto status = distractor::CheckVideosUsable(options.distractor); !status) {
      return status;
    }
  }
  // Every centring setting is a transform of camera 0 (suites/camera/centring.h).
  // Augmentation is the agent's business (applied to sampled batches): any value runs here.
  return {};
}

namespace {

// The definition of a control-suite task, or why `task` has no MuJoCo model.
Result<std::unique_ptr<dmc::DmcTaskDefinition>> ModelDefinition(const std::string& task) {
  auto entry = FindTask(task);
  if (!entry && entry.error().code == ErrorCode::kUnavailable && StartsWith(task, "ale/")) {
    return Fail(ErrorCode::kInvalidArgument, "task '" + task + "' has no MuJoCo model (Atari)");
  }
  EH_TRY(entry);
  if (!(*entry)->make_control) {
    return Fail(ErrorCode::kInvalidArgument,
                "task '" + task + "' has no MuJoCo model (a grid game drawn by evalharness)");
  }
  return (*entry)->make_control();
}

}  // namespace

Result<mujoco::ModelPtr> CompileTaskModel(const std::string& task, categories::Centring centring,
                                          int width, int height) {
  auto definition = ModelDefinition(task);
  EH_TRY(definition);
  auto model = mujoco::LoadModelFromString((*definition)->ModelXml(), task + ".xml");
  EH_TRY(model);
  EH_TRY(camera::ApplyCentring(centring, width, height, model->get()));
  return model;
}

bool RendersWithMujoco(const std::string& task) {
  auto entry = FindTask(task);
  return entry && (*entry)->make_control != nullptr;
}

Result<std::string> TaskModelMjcf(const std::string& task, categories::Centring centring, int width,
                                  int height) {
  auto definition = ModelDefinition(task);
  EH_TRY(definition);
  return mujoco::SaveCompiledMjcf({(*definition)->ModelXml(), task + ".xml", ""}, [&](mjModel* m) {
    return camera::ApplyCentring(centring, width, height, m);
  });
}

Result<std::unique_ptr<Environment>> MakeEnvironment(const std::string& task,
                                                     const EnvOptions& options) {
  EH_TRY(CheckRunnable(task, options));
  auto entry = FindTask(task);
  EH_TRY(entry);
  if ((*entry)->make_game) {
    auto game =
        arcade::ArcadeEnv::Create((*entry)->make_game(options.arcade.difficulty_ramping), options);
    EH_TRY(game);
    return std::unique_ptr<Environment>(std::move(*game));
  }
  auto env = dmc::DmcTask::Create((*entry)->make_control(), options);
  EH_TRY(env);
  return std::unique_ptr<Environment>(std::move(*env));
}

}  // namespace eh::suites
