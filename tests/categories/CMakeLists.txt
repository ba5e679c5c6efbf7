# With the tests of eh_common's status, names and UTF-8 parts: its child-process and malloc-settings
# tests (tests/common).
add_executable(categories_tests categories_test.cc names_test.cc status_test.cc utf8_test.cc
                                ../common/process_test.cc ../common/allocator_test.cc
                                ../common/files_test.cc ../common/json_text_test.cc)
target_link_libraries(categories_tests PRIVATE eh_categories GTest::gtest_main)
evalharness_warnings(categories_tests)
target_compile_definitions(categories_tests PRIVATE EVALHARNESS_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
gtest_discover_tests(categories_tests)

# Every enum's names table, across the libraries that own one (eh_harness reaches them all).
add_executable(enum_names_tests enum_names_test.cc)
target_link_libraries(enum_names_tests PRIVATE eh_harness GTest::gtest_main)
evalharness_warnings(enum_names_tests)
gtest_discover_tests(enum_names_tests)
