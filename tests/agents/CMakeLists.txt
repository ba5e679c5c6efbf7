# eh_agents (agents/): the precision setting and its checks, and the learner families' flavour
# tables. module_loader_test.cc here (it tests agents/module_loader.cc) is compiled into
# torch_agents_tests: see learners/CMakeLists.txt.
add_executable(agents_tests precision_test.cc flavours_test.cc settings_docs_test.cc)
target_link_libraries(agents_tests PRIVATE eh_agents GTest::gtest_main)
evalharness_warnings(agents_tests)
target_compile_definitions(agents_tests PRIVATE EVALHARNESS_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
gtest_discover_tests(agents_tests)

add_subdirectory(common)
add_subdirectory(external)
if(EVALHARNESS_WITH_TORCH)
  add_subdirectory(learners)
endif()
