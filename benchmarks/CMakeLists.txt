# Throughput of the environment hot path against bare MuJoCo loops doing the same work.
add_executable(bench_env env_throughput.cc)
target_link_libraries(bench_env PRIVATE eh_suites benchmark::benchmark mujoco::mujoco
                                        PkgConfig::OSMESA)
evalharness_warnings(bench_env)
