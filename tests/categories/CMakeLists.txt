# eh_categories (categories/): task tags, the task table, category cells and their rules.
add_executable(categories_tests categories_test.cc)
target_link_libraries(categories_tests PRIVATE eh_categories eh_suites GTest::gtest_main)
evalharness_warnings(categories_tests)
gtest_discover_tests(categories_tests)
