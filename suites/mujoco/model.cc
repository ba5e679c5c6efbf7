#include "suites/mujoco/model.h"

#include <fmt/format.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <mutex>
#include <sstream>

#include "suites/mujoco/error_trap.h"
#include "suites/mujoco/model_facts.h"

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

// MuJoCo keeps the last parsed MJCF in process-wide state that mj_saveLastXML reads, so every
// parse here holds this lock: a save then sees the document its own load parsed, not one a
// worker thread parsed in between. Parses are rare (one per environment), so nobody waits long.
std::mutex& ParserMutex() {
  static std::mutex mutex;
  return mutex;
}

std::string TrimMessage(const char* error) {
  std::string message = error[0] != '\0' ? error : "unknown error";
  while (!message.empty() && (message.back() == '\n' || message.back() == ' ')) {
    message.pop_back();
  }
  return message;
}

Result<ModelPtr> LoadLocked(const std::string& mjcf, const std::string& name) {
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
    return Fail(ErrorCode::kSimulation,
                "model '" + name + "' rejected by MuJoCo: " + TrimMessage(error));
  }
  EH_TRY(scope.Check(ErrorCode::kSimulation, "model '" + name + "'"));
  return model;
}

Result<ModelPtr> LoadFileLocked(const std::string& path) {
  if (std::ifstream probe(path); !probe) {
    return Fail(ErrorCode::kInvalidArgument, "cannot read model file '" + path + "'");
  }
  ErrorScope scope;
  char error[1024] = {};
  ModelPtr model(mj_loadXML(path.c_str(), nullptr, error, sizeof(error)));
  if (model == nullptr) {
    return Fail(ErrorCode::kSimulation,
                "model file '" + path + "' rejected by MuJoCo: " + TrimMessage(error));
  }
  EH_TRY(scope.Check(ErrorCode::kSimulation, "model file '" + path + "'"));
  return model;
}

// MuJoCo 2.2's mj_saveLastXML copies bodies, joints, geoms and sites back from the compiled
// model but not cameras, so a camera moved after compiling (centring) would be saved where the
// document had it. The i-th <camera> element of a saved document is camera i (the writer walks
// bodies in compile order), so its pos attribute is set to the model's cam_pos here.
std::string WriteCameraPositions(const std::string& xml, const mjModel& m) {
  std::string out;
  out.reserve(xml.size() + 64 * static_cast<size_t>(m.ncam));
  size_t from = 0;
  for (int c = 0; c < m.ncam; ++c) {
    const size_t start = xml.find("<camera ", from);
    if (start == std::string::npos) break;
    const size_t end = xml.find('>', start);
    std::string tag = xml.substr(start, end - start);
    const mjtNum* p = m.cam_pos + 3 * c;
    const std::string pos = fmt::format(" pos=\"{:.12g} {:.12g} {:.12g}\"", p[0], p[1], p[2]);
    if (const size_t at = tag.find(" pos=\""); at != std::string::npos) {
      const size_t close = tag.find('"', at + 6);
      tag.replace(at, close + 1 - at, pos);
    } else {
      tag.insert(7, pos);
    }
    out.append(xml, from, start - from);
    out += tag;
    from = end;
  }
  out.append(xml, from, std::string::npos);
  return out;
}

// The bodies' total mass.
double TotalMass(const mjModel& m) {
  double total = 0;
  for (int b = 0; b < m.nbody; ++b) total += m.body_mass[b];
  return total;
}

// MuJoCo 2.2's writer also drops <compiler settotalmass>: a document saved from a model
// compiled with it reloads with its unscaled masses (cheetah: 21.18 kg, not 14). `xml` gets the
// attribute back, with the total the model was scaled to.
std::string WithTotalMass(const std::string& xml, double total) {
  const std::string attribute = fmt::format(" settotalmass=\"{:.17g}\"", total);
  std::string out = xml;
  if (const size_t at = out.find("<compiler"); at != std::string::npos) {
    out.insert(at + 9, attribute);
  } else if (const size_t root = out.find("<mujoco"); root != std::string::npos) {
    out.insert(out.find('>', root) + 1, "\n  <compiler" + attribute + "/>");
  }
  return out;
}

}  // namespace

Result<ModelPtr> LoadModelFromString(const std::string& mjcf, const std::string& name) {
  std::lock_guard<std::mutex> lock(ParserMutex());
  return LoadLocked(mjcf, name);
}

Result<ModelPtr> LoadModelFromFile(const std::string& path) {
  std::lock_guard<std::mutex> lock(ParserMutex());
  return LoadFileLocked(path);
}

Result<std::string> SaveCompiledMjcf(const MjcfSource& source,
                                     const std::function<Status(mjModel*)>& adjust) {
  std::lock_guard<std::mutex> lock(ParserMutex());
  auto model =
      source.path.empty() ? LoadLocked(source.text, source.name) : LoadFileLocked(source.path);
  EH_TRY(model);
  if (adjust) EH_TRY(adjust(model->get()));
  // mj_saveLastXML writes only to a named file: a private temporary one, read back and removed.
  char path[] = "/tmp/evalharness-model-XXXXXX";
  const int fd = mkstemp(path);
  if (fd < 0) return Fail(ErrorCode::kWrite, "cannot create a temporary file for the model");
  close(fd);
  ErrorScope scope;
  char error[1024] = {};
  const int ok = mj_saveLastXML(path, model->get(), error, sizeof(error));
  std::ifstream in(path);
  std::stringstream text;
  text << in.rdbuf();
  std::remove(path);
  const std::string what = source.path.empty() ? source.name : source.path;
  if (!ok) {
    return Fail(ErrorCode::kSimulation,
                "model '" + what + "' could not be saved by MuJoCo: " + TrimMessage(error));
  }
  EH_TRY(scope.Check(ErrorCode::kSimulation, "saving model '" + what + "'"));
  std::string saved = WriteCameraPositions(text.str(), **model);
  // The document must compile back to the cameras it was saved from; if MuJoCo's writer ever
  // orders cameras differently, this says so instead of writing a wrong model.
  auto again = LoadLocked(saved, "saved.xml");
  EH_TRY(again);
  for (int i = 0; i < 3 * (*model)->ncam; ++i) {
    if ((*again)->ncam != (*model)->ncam ||
        std::abs((*again)->cam_pos[i] - (*model)->cam_pos[i]) > 1e-9) {
      return Fail(ErrorCode::kInternal, "model '" + what +
                                            "': the saved cameras do not compile "
                                            "back to the model's");
    }
  }
  const double total = TotalMass(**model);
  if (std::abs(TotalMass(**again) - total) > 1e-9 * std::max(1.0, total)) {
    saved = WithTotalMass(saved, total);
    again = LoadLocked(saved, "saved.xml");
    EH_TRY(again);
  }
  // Whatever else the writer may drop, the document must compile to the model it was saved
  // from: masses, inertias, geometry, options (ModelFacts). The writer keeps 6 significant
  // digits, so the facts agree to about 1e-6, and a long rollout's would drift apart: it is
  // left out.
  auto saved_facts = ModelFacts(**again), model_facts = ModelFacts(**model);
  saved_facts.erase("rollout");
  model_facts.erase("rollout");
  const auto differences = CompareFacts(saved_facts, model_facts, 1e-5);
  if (!differences.empty()) {
    return Fail(ErrorCode::kInternal,
                fmt::format("model '{}': the saved document compiles to another model ({} "
                            "difference(s), the first: {})",
                            what, differences.size(), differences.front()));
  }
  return saved;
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
