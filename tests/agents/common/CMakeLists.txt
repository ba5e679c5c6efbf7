# eh_agents_common (agents/common/): augmentations, the replay buffer, the sum tree and
# prioritised sampling, checkpoint files and the learners' loss means. No torch.
add_executable(agents_common_tests augment_test.cc replay_test.cc sum_tree_test.cc
                                   state_file_test.cc loss_means_test.cc)
target_link_libraries(agents_common_tests PRIVATE eh_agents_common GTest::gtest_main)
evalharness_warnings(agents_common_tests)
gtest_discover_tests(agents_common_tests)
