# The runner, the worker pool and the CLI commands; `evalharness` is main.cc over eh_harness.
add_library(eh_harness STATIC
  contact_sheet.cc exit_codes.cc fault.cc model_sheet.cc plan.cc pool.cc run_config.cc runner.cc checkpoint_files.cc schedule.cc run_records.cc seeds.cc slurm.cc slurm_backend.cc stop_signal.cc table.cc
  tag_measure.cc versions.cc
  commands/list.cc commands/validate.cc commands/run.cc commands/run_cell.cc
  commands/report.cc commands/query.cc commands/render.cc commands/model.cc commands/tags.cc
  commands/agents.cc commands/tasks.cc commands/merge.cc commands/status.cc)
target_compile_definitions(eh_harness PRIVATE
  EVALHARNESS_VERSION="${PROJECT_VERSION}"
  EVALHARNESS_GIT_COMMIT="${EVALHARNESS_GIT_COMMIT}"
  EVALHARNESS_BUILD_TYPE="${CMAKE_BUILD_TYPE}")
target_link_libraries(eh_harness PUBLIC eh_agents eh_agents_external eh_suites_external eh_suites eh_categories eh_reports eh_results_db
                                        eh_common CLI11::CLI11 fmt::fmt
                                 PRIVATE mujoco::mujoco PkgConfig::SQLITE3 Threads::Threads
                                         PkgConfig::CAIRO)
evalharness_warnings(eh_harness)
target_sources(eh_harness PRIVATE commands/import.cc)

add_executable(evalharness main.cc)
target_compile_definitions(evalharness PRIVATE EVALHARNESS_VERSION="${PROJECT_VERSION}")
target_link_libraries(evalharness PRIVATE eh_harness)
evalharness_warnings(evalharness)
# Building the binary builds the modules beside it: the video decoder, and the libtorch
# learners when this build has libtorch.
add_dependencies(evalharness eh_video)
if(TARGET eh_torch_agents)
  add_dependencies(evalharness eh_torch_agents)
endif()
install(TARGETS evalharness RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
