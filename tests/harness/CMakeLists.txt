add_executable(harness_tests schedule_test.cc runner_test.cc plan_test.cc tag_measure_test.cc
                             exit_codes_test.cc
                             contact_sheet_test.cc external_plan_test.cc slurm_test.cc)
target_link_libraries(harness_tests PRIVATE eh_harness GTest::gtest_main)
evalharness_warnings(harness_tests)
add_dependencies(harness_tests eh_video)
gtest_discover_tests(harness_tests PROPERTIES ENVIRONMENT "${EVALHARNESS_TEST_ENV}")
# cairo reads the contact sheet back (OpenCV's imgcodecs would map ~120 libraries per test).
target_link_libraries(harness_tests PRIVATE PkgConfig::CAIRO)
# The runner test edits a stored run behind the harness's back, with SQLite itself.
target_link_libraries(harness_tests PRIVATE PkgConfig::SQLITE3)
target_compile_definitions(harness_tests PRIVATE EVALHARNESS_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
