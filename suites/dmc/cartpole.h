// dm_control's cartpole-swingup: swing a pole hanging from a cart up and balance it.
#pragma once

#include <memory>

#include "suites/dmc/dmc_task.h"

namespace eh::suites::dmc {

/// Registry name of the task.
inline constexpr const char* kCartpoleSwingupName = "dmc/cartpole-swingup";

/// A fresh, unbound cartpole-swingup definition (one per environment).
std::unique_ptr<DmcTaskDefinition> MakeCartpoleSwingup();

}  // namespace eh::suites::dmc
