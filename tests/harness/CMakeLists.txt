add_executable(harness_tests schedule_test.cc runner_test.cc plan_test.cc)
target_link_libraries(harness_tests PRIVATE eh_harness GTest::gtest_main)
evalharness_warnings(harness_tests)
gtest_discover_tests(harness_tests)
