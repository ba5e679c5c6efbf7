// dm_control's hopper-hop: make a planar one-legged robot hop forward while staying tall.
#pragma once

#include <memory>

#include "suites/dmc/dmc_task.h"

namespace eh::suites::dmc {

/// Registry name of the task.
inline constexpr const char* kHopperHopName = "dmc/hopper-hop";

/// A fresh, unbound hopper-hop definition (one per environment, since it caches model ids).
std::unique_ptr<DmcTaskDefinition> MakeHopperHop();

}  // namespace eh::suites::dmc
