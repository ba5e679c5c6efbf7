// Initial-state randomisation shared by the control-suite tasks.
#pragma once

#include <mujoco/mujoco.h>

#include <random>

namespace eh::suites::dmc {

/// dm_control's randomize_limited_and_rotational_joints for models of hinges and slides:
/// limited joints uniform in their range, unlimited hinges uniform in (-π, π), unlimited slides
/// (root positions) left where they are.
void RandomiseLimitedAndRotationalJoints(const mjModel& m, mjData* d, std::mt19937_64* rng);

}  // namespace eh::suites::dmc
