// dm_control's reacher-easy: move a two-link planar arm's fingertip onto a randomly placed target.
#pragma once

#include <memory>

#include "suites/dmc/dmc_task.h"

namespace eh::suites::dmc {

/// Registry name of the task.
inline constexpr const char* kReacherEasyName = "dmc/reacher-easy";

/// A fresh, unbound reacher-easy definition (one per environment, since it caches model ids).
std::unique_ptr<DmcTaskDefinition> MakeReacherEasy();

}  // namespace eh::suites::dmc
