# Environments: MuJoCo control-suite tasks rendered offscreen through OSMesa, behind the
# Environment interface. MuJoCo and OSMesa stay PRIVATE so dependants see only the interface;
# EGL must never be linked here (MuJoCo's GL loader would pick it over OSMesa).
add_library(eh_suites STATIC
  registry.cc
  env_options.cc
  tolerance.cc
  frame_stack.cc
  mujoco/error_trap.cc
  mujoco/model.cc
  render/osmesa_context.cc
  render/gl_settings.cc
  render/renderer.cc
  dmc/common_look.cc
  dmc/dmc_task.cc
  dmc/cartpole.cc)
target_link_libraries(eh_suites
  PUBLIC eh_categories eh_common
  PRIVATE mujoco::mujoco PkgConfig::OSMESA)
evalharness_warnings(eh_suites)
