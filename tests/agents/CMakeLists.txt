# Augmentations and replay (no torch), then the libtorch agents when the build has them.
add_executable(agents_tests augment_test.cc replay_test.cc sum_tree_test.cc state_file_test.cc
                            loss_means_test.cc precision_test.cc)
target_link_libraries(agents_tests PRIVATE eh_agents_common eh_agents GTest::gtest_main)
evalharness_warnings(agents_tests)
gtest_discover_tests(agents_tests)

if(EVALHARNESS_WITH_TORCH)
  add_executable(torch_agents_tests sac_test.cc sac_rollout_test.cc der_test.cc dreamer_test.cc acting_input_test.cc
                                    module_loader_test.cc autocast_test.cc)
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
endif()
