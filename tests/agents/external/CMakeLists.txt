# eh_agents_external (agents/external/): protocol agents against real Python children
# (restore_peer.py here, the client's examples in clients/python), and the registrations file.
add_executable(agents_external_tests external_agent_test.cc)
target_link_libraries(agents_external_tests PRIVATE eh_agents_external GTest::gtest_main)
target_compile_definitions(agents_external_tests PRIVATE
  EVALHARNESS_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
evalharness_warnings(agents_external_tests)
# The Python examples import the client as a package: the source tree's copy here.
gtest_discover_tests(agents_external_tests PROPERTIES TIMEOUT 120
                     ENVIRONMENT "PYTHONPATH=${PROJECT_SOURCE_DIR}/clients/python")
