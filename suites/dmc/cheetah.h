// dm_control's cheetah-run: make a planar, six-jointed running robot go as fast as possible.
#pragma once

#include <memory>

#include "suites/dmc/dmc_task.h"

namespace eh::suites::dmc {

/// Registry name of the task.
inline constexpr const char* kCheetahRunName = "dmc/cheetah-run";

/// A fresh, unbound cheetah-run definition (one per environment, since it caches model ids).
std::unique_ptr<DmcTaskDefinition> MakeCheetahRun();

}  // namespace eh::suites::dmc
