# Throughput of the environment hot path against bare MuJoCo loops doing the same work.
add_executable(bench_env env_throughput.cc)
target_link_libraries(bench_env PRIVATE eh_suites benchmark::benchmark mujoco::mujoco
                                        PkgConfig::OSMESA)
target_compile_definitions(bench_env PRIVATE
  EVALHARNESS_VIDEO_MODULE_PATH="${PROJECT_BINARY_DIR}/harness/libeh_video.so")
add_dependencies(bench_env eh_video)
evalharness_warnings(bench_env)

# Stratified bootstrap of the four aggregates against a vectorised numpy version, in one run.
add_executable(bench_bootstrap bench_bootstrap.cc)
target_link_libraries(bench_bootstrap PRIVATE eh_reports fmt::fmt nlohmann_json::nlohmann_json)
target_compile_definitions(bench_bootstrap PRIVATE
  BOOTSTRAP_NUMPY_SCRIPT="${CMAKE_CURRENT_SOURCE_DIR}/bootstrap_numpy.py")
evalharness_warnings(bench_bootstrap)
# Arcade grid games: raw rule steps against Environment::Step with state and pixel observations.
add_executable(bench_arcade arcade_throughput.cc)
target_link_libraries(bench_arcade PRIVATE eh_suites benchmark::benchmark)
evalharness_warnings(bench_arcade)
# Protocol round trips: the Python random agent against the same agent in-process, and a numpy
# environment (environment role) beside an in-process arcade game.
add_executable(bench_protocol protocol_throughput.cc)
target_link_libraries(bench_protocol PRIVATE eh_agents_external eh_suites_external
                                             benchmark::benchmark)
target_compile_definitions(bench_protocol PRIVATE EVALHARNESS_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
evalharness_warnings(bench_protocol)
# The harness's per-episode cost (schedule, store, heartbeat) against the episodes' own time.
add_executable(bench_episode_overhead episode_overhead.cc)
target_link_libraries(bench_episode_overhead PRIVATE eh_harness benchmark::benchmark)
evalharness_warnings(bench_episode_overhead)

# The libtorch learners' benchmarks (one update per flavour, a checkpoint's write).
if(EVALHARNESS_WITH_TORCH)
  # Update-speed comparison of the libtorch learners against the same networks in PyTorch-Python:
  # benchmarks/compare_update_speed.py runs this binary and the Python version in one go.
  add_executable(bench_sac_update sac_update_bench.cc)
  target_link_libraries(bench_sac_update PRIVATE eh_agents_torch fmt::fmt)
  evalharness_warnings(bench_sac_update)
  # The learners' precompiled torch/torch.h (built -fPIC like the library, so GCC takes it).
  target_precompile_headers(bench_sac_update REUSE_FROM eh_agents_torch)
  set_target_properties(bench_sac_update PROPERTIES POSITION_INDEPENDENT_CODE OFF)
  target_compile_options(bench_sac_update PRIVATE -fPIC)

  # One update of each DER-family learner (der, baseline-discrete, otr, drq) at Atari-100k sizes.
  add_executable(bench_der_update der_update_bench.cc)
  target_link_libraries(bench_der_update PRIVATE eh_agents_torch fmt::fmt)
  evalharness_warnings(bench_der_update)
  target_precompile_headers(bench_der_update REUSE_FROM eh_agents_torch)
  set_target_properties(bench_der_update PROPERTIES POSITION_INDEPENDENT_CODE OFF)
  target_compile_options(bench_der_update PRIVATE -fPIC)

  # One update of each world-model learner (dreamer, tia) at danijar/dreamer's batch sizes.
  add_executable(bench_dreamer_update dreamer_update_bench.cc)
  target_link_libraries(bench_dreamer_update PRIVATE eh_agents_torch fmt::fmt)
  evalharness_warnings(bench_dreamer_update)
  target_precompile_headers(bench_dreamer_update REUSE_FROM eh_agents_torch)
  set_target_properties(bench_dreamer_update PROPERTIES POSITION_INDEPENDENT_CODE OFF)
  target_compile_options(bench_dreamer_update PRIVATE -fPIC)

  # A learner's checkpoint at a pixel run's size against the disk's write speed (docs/checkpoints.md).
  add_executable(bench_checkpoint checkpoint_bench.cc)
  target_link_libraries(bench_checkpoint PRIVATE eh_agents_torch fmt::fmt)
  evalharness_warnings(bench_checkpoint)
endif()
