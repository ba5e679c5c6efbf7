add_executable(harness_tests schedule_test.cc runner_test.cc plan_test.cc tags_test.cc allocator_test.cc
                             exit_codes_test.cc
                             contact_sheet_test.cc external_plan_test.cc slurm_test.cc)
target_link_libraries(harness_tests PRIVATE eh_harness GTest::gtest_main)
evalharness_warnings(harness_tests)
add_dependencies(harness_tests eh_video)
gtest_discover_tests(harness_tests PROPERTIES ENVIRONMENT "${EVALHARNESS_TEST_ENV}")
target_link_libraries(harness_tests PRIVATE opencv_core opencv_imgcodecs)
target_include_directories(harness_tests SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})
target_compile_definitions(harness_tests PRIVATE EVALHARNESS_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
