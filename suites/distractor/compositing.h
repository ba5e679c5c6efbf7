// What the natural-video distractor changes in an environment's own model copy and GL settings
// so that "nothing drawn" (depth at the far plane) is exactly the background to replace.
#pragma once

#include <mujoco/mujoco.h>

#include "suites/render/gl_settings.h"

namespace eh::suites::distractor {

/// Geom group the hidden floor planes are moved to. mjv_defaultOption shows groups 0–2 only, so
/// the renderer's scene never contains them; physics ignores groups (contacts use contype).
inline constexpr int kHiddenGeomGroup = 5;

/// Moves every plane geom of `model` (the floor) into kHiddenGeomGroup, so the video fills the
/// floor area too, as in DBC-style settings; with no floor there is nothing to reflect in or
/// cast shadows on. Returns the number of geoms hidden.
int HideFloorPlanes(mjModel* model);

/// `settings` with the skybox off: the video replaces the sky anyway, and without the skybox the
/// depth buffer keeps its clear value wherever no geom is drawn. Everything that lights the robot
/// (lights, shadows, MSAA) is kept, so robot pixels are those of the normal render.
render::GlSettings DistractorGlSettings(render::GlSettings settings);

}  // namespace eh::suites::distractor
