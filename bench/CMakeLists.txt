# Update-speed comparison of the libtorch learners against the same networks in PyTorch-Python:
# bench/compare_update_speed.py runs this binary and the Python version in one go.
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

# A learner's checkpoint at a pixel run's size against the disk's write speed (docs/checkpoints.md).
add_executable(bench_checkpoint checkpoint_bench.cc)
target_link_libraries(bench_checkpoint PRIVATE eh_agents_torch fmt::fmt)
evalharness_warnings(bench_checkpoint)
