# In the folders of the rooms they test (run/, slurm/, diagnostics/), the shared parts at the top.
add_executable(harness_tests exit_codes_test.cc
                             run/schedule_test.cc run/runner_test.cc run/plan_test.cc
                             run/external_plan_test.cc run/fault_test.cc run/torch_module_plan_test.cc
                             slurm/slurm_test.cc
                             diagnostics/contact_sheet_test.cc diagnostics/tag_measure_test.cc)
target_link_libraries(harness_tests PRIVATE eh_harness GTest::gtest_main)
evalharness_warnings(harness_tests)
add_dependencies(harness_tests eh_video)
gtest_discover_tests(harness_tests PROPERTIES ENVIRONMENT "${EVALHARNESS_TEST_ENV}")
# cairo reads the contact sheet back (OpenCV's imgcodecs would map ~120 libraries per test).
target_link_libraries(harness_tests PRIVATE PkgConfig::CAIRO)
# The runner test edits a stored run behind the harness's back, with SQLite itself.
target_link_libraries(harness_tests PRIVATE PkgConfig::SQLITE3)
target_compile_definitions(harness_tests PRIVATE EVALHARNESS_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
