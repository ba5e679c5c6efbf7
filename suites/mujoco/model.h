// Owning handles for MuJoCo's compiled model and simulation data, and model loading from memory.
#pragma once

#include <mujoco/mujoco.h>

#include <memory>
#include <string>

#include "common/status.h"

namespace eh::suites::mujoco {

/// Deletes an mjModel with mj_deleteModel.
struct ModelDeleter {
  void operator()(mjModel* m) const { mj_deleteModel(m); }
};

/// Deletes an mjData with mj_deleteData.
struct DataDeleter {
  void operator()(mjData* d) const { mj_deleteData(d); }
};

/// An owned compiled model.
using ModelPtr = std::unique_ptr<mjModel, ModelDeleter>;

/// An owned simulation state.
using DataPtr = std::unique_ptr<mjData, DataDeleter>;

/// Compiles an MJCF document held in memory (through MuJoCo's virtual file system, so nothing
/// touches the disk). `name` appears in MuJoCo's messages. A malformed document gives
/// kSimulation with MuJoCo's parser/compiler message.
Result<ModelPtr> LoadModelFromString(const std::string& mjcf, const std::string& name);

/// Deep-copies a compiled model, so the copy's options can be changed independently.
Result<ModelPtr> CopyModel(const mjModel& model);

/// Allocates simulation data for `model`.
Result<DataPtr> MakeData(const mjModel& model);

}  // namespace eh::suites::mujoco
