#include "suites/registry.h"

#include <functional>

#include "common/names.h"
#include "suites/arcade/arcade_env.h"
#include "suites/arcade/asterix.h"
#include "suites/arcade/breakout.h"
#include "suites/arcade/freeway.h"
#include "suites/arcade/seaquest.h"
#include "suites/arcade/space_invaders.h"
#include "suites/camera/centring.h"
#include "suites/dmc/ball_in_cup.h"
#include "suites/dmc/cartpole.h"
#include "suites/dmc/cheetah.h"
#include "suites/dmc/dmc_task.h"
#include "suites/dmc/finger.h"
#include "suites/dmc/hopper.h"
#include "suites/dmc/reacher.h"
#include "suites/dmc/walker.h"
#include "suites/env_options.h"
#include "suites/mujoco/model.h"

namespace eh::suites {
namespace {

/// One row of the explicit task table: a control-suite task or an arcade game.
struct CatalogueRow {
  std::string name;
  /// Builds a fresh task definition; empty for tasks registered but not implemented yet.
  std::function<std::unique_ptr<dmc::DmcTaskDefinition>()> make;
  /// Builds a fresh arcade game (arcade/ rows only; `make` is then empty).
  std::function<std::unique_ptr<arcade::Game>(bool ramping)> make_game = nullptr;
};

// The table lives in a function so there is no global; the list is tiny and rarely consulted.
std::vector<CatalogueRow> Catalogue() {
  std::vector<CatalogueRow> rows;
  for (const auto& t : ControlTasks()) rows.push_back({t.name, t.make});
  for (const auto& [name, make] :
       std::vector<std::pair<const char*, std::unique_ptr<arcade::Game> (*)(bool)>>{
           {arcade::kAsterixName, arcade::MakeAsterix},
           {arcade::kBreakoutName, arcade::MakeBreakout},
           {arcade::kFreewayName, arcade::MakeFreeway},
           {arcade::kSeaquestName, arcade::MakeSeaquest},
           {arcade::kSpaceInvadersName, arcade::MakeSpaceInvaders}}) {
    rows.push_back({name, nullptr, make});
  }
  return rows;
}

bool StartsWith(const std::string& s, const std::string& prefix) {
  return s.compare(0, prefix.size(), prefix) == 0;
}

// Finds the row for `task`, or the error saying why there is no runnable row.
Result<CatalogueRow> FindTask(const std::string& task) {
  if (StartsWith(task, "ale/")) {
    return Fail(ErrorCode::kUnavailable, "task '" + task +
                                             "' cannot run here: Atari: no emulator in this "
                                             "build; results can be imported");
  }
  std::vector<std::string> names;
  for (auto& entry : Catalogue()) {
    if (entry.name != task) {
      names.push_back(entry.name);
      continue;
    }
    if (!entry.make && !entry.make_game) {
      return Fail(ErrorCode::kUnavailable,
                  "task '" + task + "' is registered but has no implementation in this build");
    }
    return entry;
  }
  return Fail(ErrorCode::kInvalidArgument, UnknownNameMessage("task", task, names));
}

}  // namespace

const std::vector<ControlTask>& ControlTasks() {
  static const std::vector<ControlTask> tasks = {
      {dmc::kCartpoleSwingupName, &dmc::MakeCartpoleSwingup},
      {dmc::kCheetahRunName, &dmc::MakeCheetahRun},
      {dmc::kHopperHopName, &dmc::MakeHopperHop},
      {dmc::kWalkerWalkName, &dmc::MakeWalkerWalk},
      {dmc::kReacherEasyName, &dmc::MakeReacherEasy},
      {dmc::kFingerSpinName, &dmc::MakeFingerSpin},
      {dmc::kBallInCupCatchName, &dmc::MakeBallInCupCatch},
  };
  return tasks;
}

std::vector<std::string> ImplementedTasks() {
  std::vector<std::string> names;
  for (const auto& entry : Catalogue()) {
    if (entry.make || entry.make_game) names.push_back(entry.name);
  }
  return names;
}

Status CheckRunnable(const std::string& task, const EnvOptions& options, RunnableCheck check) {
  auto entry = FindTask(task);
  EH_TRY(entry);
  if (auto status = ValidateEnvOptions(options); !status) return status;
  if (options.mask && entry->make_game) {
    return Fail(ErrorCode::kInvalidArgument,
                task +
                    ": no relevance mask here (the control suite's segmentation renders one; "
                    "the grid games have no bodies to segment)");
  }
  // Grid games: no background or camera; sticky actions and ramping are their only settings.
  if (entry->make_game) return arcade::CheckArcadeOptions(task, options);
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
  if (!entry->make) {
    return Fail(ErrorCode::kInvalidArgument,
                "task '" + task + "' has no MuJoCo model (a grid game drawn by evalharness)");
  }
  return entry->make();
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
  return entry && entry->make != nullptr;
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
  if (entry->make_game) {
    auto game =
        arcade::ArcadeEnv::Create(entry->make_game(options.arcade.difficulty_ramping), options);
    EH_TRY(game);
    return std::unique_ptr<Environment>(std::move(*game));
  }
  auto env = dmc::DmcTask::Create(entry->make(), options);
  EH_TRY(env);
  return std::unique_ptr<Environment>(std::move(*env));
}

}  // namespace eh::suites
