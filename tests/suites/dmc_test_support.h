// Helpers shared by the control-suite task tests: observation modes, a task factory that
// reports failures, and fixed action scripts.
#pragma once

#include <gtest/gtest.h>

#include <cmath>
#include <memory>

#include "suites/dmc/dmc_task.h"

namespace eh::suites::dmc::testing {

/// Low-dimensional state only (fast: no rendering); 0 keeps the task's action repeat.
inline EnvOptions StateOnly(int action_repeat = 0) {
  EnvOptions o;
  o.pixels = false;
  o.state = true;
  o.action_repeat = action_repeat;
  return o;
}

/// Pixels (the "fast" render setting) plus state, square frames of `size`.
inline EnvOptions Pixels(int size = 84) {
  EnvOptions o;
  o.pixels = true;
  o.state = true;
  o.render.name = "fast";
  o.render.width = size;
  o.render.height = size;
  return o;
}

/// Builds the task `make()` defines; a failure is a test failure and gives nullptr.
template <class Factory>
std::unique_ptr<DmcTask> MakeTask(Factory make, const EnvOptions& options) {
  auto env = DmcTask::Create(make(), options);
  EXPECT_TRUE(env) << env.error().message;
  return env ? std::move(*env) : nullptr;
}

/// A fixed, state-independent action sequence exercising every actuator both ways.
inline Action Scripted(int dim, int t) {
  Action a;
  for (int i = 0; i < dim; ++i) a.continuous.push_back(std::sin(0.3 * t + i));
  return a;
}

/// All actuators off.
inline Action Zero(int dim) {
  Action a;
  a.continuous.assign(static_cast<size_t>(dim), 0.0);
  return a;
}

}  // namespace eh::suites::dmc::testing
