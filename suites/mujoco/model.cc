#include "suites/mujoco/model.h"

#include <cstring>

#include "suites/mujoco/error_trap.h"

namespace eh::suites::mujoco {
namespace {

// mjVFS holds fixed arrays of 2000 file names of 1000 chars (~2 MB): it lives on the heap, and
// its file buffers are released with mj_deleteVFS before the struct itself.
struct VfsDeleter {
  void operator()(mjVFS* vfs) const {
    mj_deleteVFS(vfs);
    delete vfs;
  }
};
using VfsPtr = std::unique_ptr<mjVFS, VfsDeleter>;

}  // namespace

Result<ModelPtr> LoadModelFromString(const std::string& mjcf, const std::string& name) {
  if (mjcf.empty()) return Fail(ErrorCode::kSimulation, "model '" + name + "': empty MJCF");
  if (name.empty() || name.size() >= mjMAXVFSNAME) {
    return Fail(ErrorCode::kInternal,
                "model file name must have 1.." + std::to_string(mjMAXVFSNAME - 1) + " characters");
  }
  ErrorScope scope;
  VfsPtr vfs(new mjVFS);
  mj_defaultVFS(vfs.get());
  if (mj_makeEmptyFileVFS(vfs.get(), name.c_str(), static_cast<int>(mjcf.size())) != 0) {
    return Fail(ErrorCode::kInternal, "model '" + name + "': could not add it to MuJoCo's VFS");
  }
  const int index = mj_findFileVFS(vfs.get(), name.c_str());
  if (index < 0) return Fail(ErrorCode::kInternal, "model '" + name + "': missing from VFS");
  std::memcpy(vfs->filedata[index], mjcf.data(), mjcf.size());

  // The parser and compiler report problems in this buffer and return null; they do not go
  // through mju_error.
  char error[1024] = {};
  ModelPtr model(mj_loadXML(name.c_str(), vfs.get(), error, sizeof(error)));
  if (model == nullptr) {
    std::string message = error[0] != '\0' ? error : "unknown error";
    while (!message.empty() && (message.back() == '\n' || message.back() == ' ')) {
      message.pop_back();
    }
    return Fail(ErrorCode::kSimulation, "model '" + name + "' rejected by MuJoCo: " + message);
  }
  EH_TRY(scope.Check(ErrorCode::kSimulation, "model '" + name + "'"));
  return model;
}

Result<ModelPtr> CopyModel(const mjModel& model) {
  ErrorScope scope;
  ModelPtr copy(mj_copyModel(nullptr, &model));
  EH_TRY(scope.Check(ErrorCode::kSimulation, "copying a model"));
  if (copy == nullptr) return Fail(ErrorCode::kSimulation, "copying a model failed");
  return copy;
}

Result<DataPtr> MakeData(const mjModel& model) {
  ErrorScope scope;
  DataPtr data(mj_makeData(&model));
  EH_TRY(scope.Check(ErrorCode::kSimulation, "allocating simulation data"));
  if (data == nullptr) return Fail(ErrorCode::kSimulation, "allocating simulation data failed");
  return data;
}

}  // namespace eh::suites::mujoco
