# eh_protocol (protocol/): the frame codec. The channel is tested through its users, the external
# agents (tests/agents/external) and environments (tests/suites/external), against real children.
add_executable(protocol_tests codec_test.cc)
target_link_libraries(protocol_tests PRIVATE eh_protocol GTest::gtest_main)
evalharness_warnings(protocol_tests)
# The same properties as the external agents' and environments' tests, with which these ran in
# one binary before the tree was split by library.
gtest_discover_tests(protocol_tests PROPERTIES TIMEOUT 120
                     ENVIRONMENT "PYTHONPATH=${PROJECT_SOURCE_DIR}/clients/python")
