# Unit and behaviour tests of the environments library, in the folders of what they test
# (mujoco/, render/, dmc/, distractor/, camera/, arcade/; the root's files at the top). Their helpers (mujoco_guard.*, dmc_test_support.h,
# arcade/arcade_test_support.h) serve these tests only and stay here; tests/support/ holds those
# of more than one folder.
add_executable(suites_tests
  pixel_stats_test.cc
  tolerance_test.cc
  frame_stack_test.cc
  mujoco/mujoco_test.cc
  render/render_test.cc
  dmc/dmc_tasks_test.cc
  registry_test.cc
  builtin_tasks_test.cc
  distractor/distractor_test.cc
  camera/centring_test.cc
  render/relevance_mask_test.cc
  dmc/conformance_test.cc
  mujoco_guard_main.cc)
target_link_libraries(suites_tests PRIVATE eh_suites GTest::gtest mujoco::mujoco
  nlohmann_json::nlohmann_json)
target_compile_definitions(suites_tests PRIVATE EVALHARNESS_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
evalharness_warnings(suites_tests)
add_dependencies(suites_tests eh_video)
gtest_discover_tests(suites_tests PROPERTIES ENVIRONMENT "${EVALHARNESS_TEST_ENV}")

# The arcade grid games and their Environment: fast, no MuJoCo or GL at run time.
add_executable(arcade_tests
  arcade/breakout_test.cc
  arcade/asterix_test.cc
  arcade/freeway_test.cc
  arcade/seaquest_test.cc
  arcade/space_invaders_test.cc
  arcade/arcade_env_test.cc
  arcade/planner_test.cc)
target_link_libraries(arcade_tests PRIVATE eh_suites GTest::gtest_main)
evalharness_warnings(arcade_tests)
gtest_discover_tests(arcade_tests)
