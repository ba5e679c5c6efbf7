# libFuzzer targets (clang only): configure with CC=clang CXX=clang++ -DEVALHARNESS_FUZZ=ON.
# Every library is then built with coverage instrumentation and ASan+UBSan; these executables
# link libFuzzer's main. scripts/fuzz.sh builds and runs them; seeds live in corpus/<target>.
function(evalharness_fuzz_target name source)
  add_executable(${name} ${source})
  target_link_libraries(${name} PRIVATE ${ARGN})
  target_link_options(${name} PRIVATE -fsanitize=fuzzer)
endfunction()

evalharness_fuzz_target(fuzz_categories fuzz_categories.cc eh_categories eh_suites)
evalharness_fuzz_target(fuzz_import fuzz_import.cc eh_reports eh_suites)
evalharness_fuzz_target(fuzz_protocol fuzz_protocol.cc eh_protocol)
