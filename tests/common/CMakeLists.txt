# eh_common (common/): error values and their macros, names, UTF-8, atomic writes, JSON nesting,
# child processes and the malloc settings. Links eh_common alone.
add_executable(common_tests status_test.cc names_test.cc utf8_test.cc files_test.cc
                            json_depth_test.cc process_test.cc allocator_test.cc)
target_link_libraries(common_tests PRIVATE eh_common GTest::gtest_main)
evalharness_warnings(common_tests)
# allocator_test.cc reads benchmarks/compare_update_speed.py from the source tree.
target_compile_definitions(common_tests PRIVATE EVALHARNESS_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
gtest_discover_tests(common_tests)

# Every enum's names table (common/enum_names.h) across the libraries that own one: eh_harness
# reaches them all, so this is a binary of its own.
add_executable(enum_names_tests enum_names_test.cc)
target_link_libraries(enum_names_tests PRIVATE eh_harness GTest::gtest_main)
evalharness_warnings(enum_names_tests)
gtest_discover_tests(enum_names_tests)
