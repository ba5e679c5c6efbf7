#include "harness/diagnostics/versions.h"

#include <mujoco/mujoco.h>
#include <sqlite3.h>

namespace eh::harness {

nlohmann::json Versions() {
  return {{"evalharness", EVALHARNESS_VERSION},
          {"git", EVALHARNESS_GIT_COMMIT},
          {"mujoco", mj_versionString()},
          {"sqlite", sqlite3_libversion()},
          {"compiler", __VERSION__},
          {"build_type", EVALHARNESS_BUILD_TYPE}};
}

}  // namespace eh::harness
