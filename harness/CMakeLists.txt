# The harness in rooms, one library: the run lifecycle (run/), the Slurm backend (slurm/),
# what inspects tasks and runs (diagnostics/), one file per CLI subcommand (commands/), and what
# all of them share (exit codes, tables); `evalharness` is main.cc over eh_harness.
add_library(eh_harness STATIC
  exit_codes.cc table.cc
  run/plan.cc run/schedule.cc run/runner.cc run/checkpoint_files.cc run/run_records.cc
  run/pool.cc run/run_config.cc run/seeds.cc run/fault.cc run/stop_signal.cc
  slurm/slurm.cc slurm/slurm_backend.cc
  diagnostics/contact_sheet.cc diagnostics/model_sheet.cc diagnostics/tag_measure.cc
  diagnostics/versions.cc
  commands/list.cc commands/validate.cc commands/run.cc commands/run_cell.cc
  commands/report.cc commands/query.cc commands/render.cc commands/model.cc commands/tags.cc
  commands/agents.cc commands/tasks.cc commands/merge.cc commands/status.cc commands/import.cc)
target_compile_definitions(eh_harness PRIVATE
  EVALHARNESS_VERSION="${PROJECT_VERSION}"
  EVALHARNESS_GIT_COMMIT="${EVALHARNESS_GIT_COMMIT}"
  EVALHARNESS_BUILD_TYPE="${CMAKE_BUILD_TYPE}")
target_link_libraries(eh_harness PUBLIC eh_agents eh_agents_external eh_suites_external eh_suites eh_categories eh_reports eh_results_db
                                        eh_common CLI11::CLI11 fmt::fmt
                                 PRIVATE mujoco::mujoco PkgConfig::SQLITE3 Threads::Threads
                                         PkgConfig::CAIRO)
evalharness_warnings(eh_harness)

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
