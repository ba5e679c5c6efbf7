#include "suites/distractor/compositing.h"

namespace eh::suites::distractor {

int HideFloorPlanes(mjModel* model) {
  int hidden = 0;
  for (int i = 0; i < model->ngeom; ++i) {
    if (model->geom_type[i] != mjGEOM_PLANE) continue;
    model->geom_group[i] = kHiddenGeomGroup;
    ++hidden;
  }
  return hidden;
}

render::GlSettings DistractorGlSettings(render::GlSettings settings) {
  settings.skybox = false;
  return settings;
}

}  // namespace eh::suites::distractor
