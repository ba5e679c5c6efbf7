// The named GL quality settings a run may pick, and where each knob lives in MuJoCo.
#pragma once

#include <mujoco/mujoco.h>

#include <string>
#include <vector>

#include "common/status.h"

namespace eh::suites::render {

/// One named rendering quality. MSAA is a model property (used when the GL context is made);
/// shadows, reflection and skybox are per-scene flags.
struct GlSettings {
  std::string name;
  int offsamples = 0;  ///< multisamples of MuJoCo's offscreen buffer
  bool shadow = false;
  bool reflection = false;
  bool skybox = true;
};

/// The setting names, e.g. {"dmc", "fast"}.
std::vector<std::string> GlSettingNames();

/// "dmc": the control suite's look (4× MSAA, shadows, reflection, skybox); "fast": no MSAA,
/// shadows or reflection, skybox kept. Unknown names give kInvalidArgument with a suggestion.
Result<GlSettings> LookupGlSettings(const std::string& name);

/// Writes the model-side knobs (MSAA) and an offscreen buffer of exactly width×height into `m`;
/// call before mjr_makeContext.
void ApplyToModel(const GlSettings& settings, int width, int height, mjModel* m);

/// Writes the scene-side flags into a scene made by mjv_makeScene.
void ApplyToScene(const GlSettings& settings, mjvScene* scene);

}  // namespace eh::suites::render
