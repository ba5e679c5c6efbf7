// The quantities of a compiled model that decide what is simulated and what is seen, as JSON keyed
// by element name: how the control-suite models are compared with dm_control's, and what
// `evalharness model --facts` prints so a user can diff two models without reading MJCF.
#pragma once

#include <mujoco/mujoco.h>

#include <nlohmann/json.hpp>
#include <string>
#include <vector>

namespace eh::suites::mujoco {

/// The facts of `model` at qpos0 (a forward pass on fresh data): options, statistic, visual,
/// bodies (mass, principal inertia, world centre of mass), joints (type, world anchor and axis,
/// limits, solver and passive parameters), geoms (type, size, friction, collision bits, world
/// position and axes, material and colour), sites, cameras, lights, actuators, materials and
/// textures; and a fixed-control rollout (qpos, qvel after 100 and 400 physics steps of sine
/// controls from qpos0), so dynamics are compared too. Elements are keyed by name; unnamed ones
/// by "<body>#<k>" (the k-th of its kind on that body).
nlohmann::json ModelFacts(const mjModel& model);

/// Each difference between two ModelFacts documents, as "path: a vs b" lines: keys present in
/// only one, different strings or integers, and numbers that differ by more than
/// `tolerance`·max(1, |a|, |b|). Empty when they agree.
std::vector<std::string> CompareFacts(const nlohmann::json& ours, const nlohmann::json& reference,
                                      double tolerance = 1e-6);

}  // namespace eh::suites::mujoco
