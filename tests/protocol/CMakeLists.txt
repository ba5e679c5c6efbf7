# The protocol codec, channel and external agents (against real Python children).
add_executable(protocol_tests codec_test.cc external_agent_test.cc external_env_test.cc
                              task_registrations_test.cc)
target_link_libraries(protocol_tests PRIVATE eh_agents_external eh_suites_external eh_harness
                                             GTest::gtest_main)
target_compile_definitions(protocol_tests PRIVATE EVALHARNESS_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
evalharness_warnings(protocol_tests)
# The Python examples import the client as a package: the source tree's copy here.
gtest_discover_tests(protocol_tests PROPERTIES TIMEOUT 120
                     ENVIRONMENT "PYTHONPATH=${PROJECT_SOURCE_DIR}/clients/python")
