// Owning handles for MuJoCo's compiled model and simulation data, and model loading from memory.
#pragma once

#include <mujoco/mujoco.h>

#include <functional>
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

/// Compiles an MJCF file from disk (its includes resolved relative to it, as MuJoCo does), for
/// models that come from elsewhere, such as dm_control's own. kInvalidArgument if the file cannot
/// be read; kSimulation with MuJoCo's message if it does not compile.
Result<ModelPtr> LoadModelFromFile(const std::string& path);

/// Where a model's MJCF comes from: a document in memory named `name`, or a file on disk.
struct MjcfSource {
  std::string text;  ///< the document (empty when `path` is set)
  std::string name;  ///< its name in MuJoCo's messages
  std::string path;  ///< a file to compile instead of `text`
};

/// Compiles `source`, lets `adjust` change the compiled model (a camera moved for centring), and
/// returns MuJoCo's own MJCF of the result (mj_saveLastXML, which writes the compiled numbers,
/// adjusted ones included, back into the document it saves).
Result<std::string> SaveCompiledMjcf(const MjcfSource& source,
                                     const std::function<Status(mjModel*)>& adjust);

/// Deep-copies a compiled model, so the copy's options can be changed independently.
Result<ModelPtr> CopyModel(const mjModel& model);

/// Allocates simulation data for `model`.
Result<DataPtr> MakeData(const mjModel& model);

}  // namespace eh::suites::mujoco
