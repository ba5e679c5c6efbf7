// dm_control's ball_in_cup-catch: swing a ball tied to a moving cup into the cup (sparse reward).
#pragma once

#include <memory>

#include "suites/dmc/dmc_task.h"

namespace eh::suites::dmc {

/// Registry name of the task.
inline constexpr const char* kBallInCupCatchName = "dmc/ball_in_cup-catch";

/// A fresh, unbound ball_in_cup-catch definition (one per environment, since it caches ids).
std::unique_ptr<DmcTaskDefinition> MakeBallInCupCatch();

}  // namespace eh::suites::dmc
