# The libtorch learners, each family in its folder (sac/, der/, dreamer/) over the shared torch
# helpers (common/): a static library (their unit tests and benches link it) and the module
# libeh_torch_agents.so over it, which the harness dlopens the first time a learner is made
# (module_entry.cc is its one exported entry point; agents/module_loader.* loads it).
add_library(eh_agents_torch STATIC common/acting_input.cc common/autocast.cc common/torch_setup.cc
                                   common/torch_state.cc
                                   sac/sac_learner.cc sac/sac_networks.cc sac/sac_losses.cc
                                   sac/sac_agent.cc
                                   der/der_learner.cc der/der_agent.cc
                                   dreamer/dreamer_learner.cc dreamer/dreamer_agent.cc)
target_link_libraries(eh_agents_torch PUBLIC eh_agents eh_agents_common ${TORCH_LIBRARIES})
# Torch's headers are third-party: SYSTEM, so our warning flags skip them.
target_include_directories(eh_agents_torch SYSTEM PUBLIC ${TORCH_INCLUDE_DIRS})
evalharness_warnings(eh_agents_torch)
# torch/torch.h costs about 40 s of a 55 s compile: parsed once per target, not once per file.
target_precompile_headers(eh_agents_torch PRIVATE <torch/torch.h>)

add_library(eh_torch_agents MODULE module_entry.cc)
target_link_libraries(eh_torch_agents PRIVATE eh_agents_torch)
target_compile_definitions(eh_torch_agents PRIVATE EVALHARNESS_BUILD_ID="${EVALHARNESS_BUILD_ID}")
# Only the entry point is exported: the module's copies of the static libraries stay its own.
target_link_options(eh_torch_agents PRIVATE -Wl,--exclude-libs,ALL)
# INSTALL_RPATH_USE_LINK_PATH: an installed module still finds a libtorch outside the system
# folders (a CUDA build given with -DCMAKE_PREFIX_PATH).
set_target_properties(eh_torch_agents PROPERTIES CXX_VISIBILITY_PRESET hidden
                                                 VISIBILITY_INLINES_HIDDEN ON
                                                 INSTALL_RPATH_USE_LINK_PATH ON)
# Beside the binary in the build tree, the first place the loader looks.
set_target_properties(eh_torch_agents PROPERTIES LIBRARY_OUTPUT_DIRECTORY
                                                 ${PROJECT_BINARY_DIR}/harness)
evalharness_warnings(eh_torch_agents)
install(TARGETS eh_torch_agents LIBRARY DESTINATION ${EVALHARNESS_INSTALL_MODULE_SUBDIR})
