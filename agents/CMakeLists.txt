# The Agent interface, the agent registry and the built-in agents. Depends on the suites'
# spec types only; knows nothing of the database, categories' cells or the runner.

# Augmentations, the replay buffer and checkpoint files: no torch dependency, usable by any
# agent.
add_library(eh_agents_common STATIC common/augment.cc common/replay.cc common/sum_tree.cc
                                   common/prioritized.cc common/state_file.cc)
target_link_libraries(eh_agents_common PUBLIC eh_suites eh_categories eh_common
                                              nlohmann_json::nlohmann_json fmt::fmt
                                       PRIVATE ZLIB::ZLIB)
evalharness_warnings(eh_agents_common)

# The registry (metadata, settings tables and checks of every built-in agent), the learner
# families' torch-free descriptions (sac/, der/, dreamer/: flavours, settings, presets), the random
# agent, and the loader of the libtorch module: all torch-free, so commands that never train a
# learner never map libtorch.
add_library(eh_agents STATIC registry.cc precision.cc random/random_agent.cc module_loader.cc
                             sac/sac_settings.cc sac/sac_flavours.cc der/der_settings.cc der/der_flavours.cc
                             dreamer/dreamer_settings.cc)
target_link_libraries(eh_agents PUBLIC eh_suites eh_categories eh_common nlohmann_json::nlohmann_json
                                       fmt::fmt)
evalharness_warnings(eh_agents)
add_subdirectory(external)

# The libtorch learners: everything that includes torch lives in learners/ (scripts/test.sh
# refuses a torch include anywhere else but the tests and benchmarks of it).
if(EVALHARNESS_WITH_TORCH)
  target_compile_definitions(eh_agents PRIVATE EVALHARNESS_WITH_TORCH=1)
  add_subdirectory(learners)
endif()
