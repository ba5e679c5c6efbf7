// dm_control's finger-spin: flick a free-spinning body with a two-link planar finger.
#pragma once

#include <memory>

#include "suites/dmc/dmc_task.h"

namespace eh::suites::dmc {

/// Registry name of the task.
inline constexpr const char* kFingerSpinName = "dmc/finger-spin";

/// A fresh, unbound finger-spin definition (one per environment, since it caches model ids).
std::unique_ptr<DmcTaskDefinition> MakeFingerSpin();

}  // namespace eh::suites::dmc
