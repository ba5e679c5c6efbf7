add_executable(reports_tests statistics_test.cc statistics_agreement_test.cc report_test.cc
                             import_test.cc variants_test.cc)
target_link_libraries(reports_tests PRIVATE eh_reports eh_suites GTest::gtest_main)
target_compile_definitions(reports_tests PRIVATE
  STATS_REFERENCE_SCRIPT="${CMAKE_CURRENT_SOURCE_DIR}/stats_reference.py")
evalharness_warnings(reports_tests)
gtest_discover_tests(reports_tests)
