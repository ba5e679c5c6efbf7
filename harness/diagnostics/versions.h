// Versions of evalharness and its libraries, recorded with every claimed run.
#pragma once

#include <nlohmann/json.hpp>

namespace eh::harness {

/// {"evalharness", "git", "mujoco", "sqlite", "compiler", "build_type"}.
nlohmann::json Versions();

}  // namespace eh::harness
