# eh_agents_torch (agents/learners/): the libtorch learners; only when EVALHARNESS_WITH_TORCH.
# Also module_loader_test.cc, which tests agents/module_loader.cc (eh_agents, tests/agents/) but
# loads the built module libeh_torch_agents.so: its path (EVALHARNESS_TORCH_MODULE_PATH) and the
# dependency that builds it exist only in a torch build, so it runs in this binary.
add_executable(torch_agents_tests sac_test.cc sac_rollout_test.cc der_test.cc dreamer_test.cc
                                  acting_input_test.cc ../module_loader_test.cc autocast_test.cc)
target_link_libraries(torch_agents_tests PRIVATE eh_agents eh_agents_torch GTest::gtest_main)
target_compile_definitions(torch_agents_tests PRIVATE
  EVALHARNESS_TORCH_MODULE_PATH="$<TARGET_FILE:eh_torch_agents>")
add_dependencies(torch_agents_tests eh_torch_agents)
# The learners' precompiled torch/torch.h; GCC takes it only from objects built the same way,
# so these are compiled -fPIC like the library instead of -fPIE.
target_precompile_headers(torch_agents_tests REUSE_FROM eh_agents_torch)
set_target_properties(torch_agents_tests PROPERTIES POSITION_INDEPENDENT_CODE OFF)
target_compile_options(torch_agents_tests PRIVATE -fPIC)
evalharness_warnings(torch_agents_tests)
gtest_discover_tests(torch_agents_tests DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 300)
