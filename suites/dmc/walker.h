// dm_control's walker-walk: keep a planar biped's torso high and upright while walking forward.
#pragma once

#include <memory>

#include "suites/dmc/dmc_task.h"

namespace eh::suites::dmc {

/// Registry name of the task.
inline constexpr const char* kWalkerWalkName = "dmc/walker-walk";

/// A fresh, unbound walker-walk definition (one per environment, since it caches model ids).
std::unique_ptr<DmcTaskDefinition> MakeWalkerWalk();

}  // namespace eh::suites::dmc
