#include "suites/render/gl_settings.h"

#include <mujoco/mujoco.h>

#include "common/names.h"

namespace eh::suites::render {
namespace {

// The table of settings; a function-local constant rather than a global.
std::vector<GlSettings> AllSettings() {
  return {
      GlSettings{"dmc", 4, true, true, true},
      GlSettings{"fast", 0, false, false, true},
  };
}

}  // namespace

std::vector<std::string> GlSettingNames() {
  std::vector<std::string> names;
  for (const auto& s : AllSettings()) names.push_back(s.name);
  return names;
}

Result<GlSettings> LookupGlSettings(const std::string& name) {
  for (auto& s : AllSettings()) {
    if (s.name == name) return s;
  }
  return Fail(ErrorCode::kInvalidArgument,
              UnknownNameMessage("render setting", name, GlSettingNames()));
}

void ApplyToModel(const GlSettings& settings, int width, int height, mjModel* m) {
  m->vis.quality.offsamples = settings.offsamples;
  // Exactly the requested size: a larger buffer would only cost clearing and resolving pixels
  // that are never read.
  m->vis.global.offwidth = width;
  m->vis.global.offheight = height;
}

void ApplyToScene(const GlSettings& settings, mjvScene* scene) {
  scene->flags[mjRND_SHADOW] = settings.shadow ? 1 : 0;
  scene->flags[mjRND_REFLECTION] = settings.reflection ? 1 : 0;
  scene->flags[mjRND_SKYBOX] = settings.skybox ? 1 : 0;
}

}  // namespace eh::suites::render
