# eh_suites_external (suites/external/): environments in a Python child over the protocol
# (tests/e2e/envs/point_reach_env.py) and the task registrations file. eh_harness for the
# runner's episode loop (external_env_test.cc) and planning with registered tasks
# (task_registrations_test.cc).
add_executable(suites_external_tests external_env_test.cc task_registrations_test.cc)
target_link_libraries(suites_external_tests PRIVATE eh_suites_external eh_harness
                                                    GTest::gtest_main)
target_compile_definitions(suites_external_tests PRIVATE
  EVALHARNESS_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
evalharness_warnings(suites_external_tests)
# The environments' Python side imports the client as a package: the source tree's copy here.
gtest_discover_tests(suites_external_tests PROPERTIES TIMEOUT 120
                     ENVIRONMENT "PYTHONPATH=${PROJECT_SOURCE_DIR}/clients/python")
