// The control suite's shared appearance (lighting, skybox, floor grid, materials) as MJCF.
#pragma once

#include <string>

namespace eh::suites::dmc {

/// Wraps a task's MJCF body (everything after the assets: options, defaults, worldbody,
/// actuators) into a full document carrying the common look, so every task renders alike.
std::string WithCommonLook(const std::string& model_name, const std::string& task_body);

}  // namespace eh::suites::dmc
