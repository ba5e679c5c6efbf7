#!/usr/bin/env bash
# Installs the dependencies, builds, and runs the whole test suite: a RelWithDebInfo build (GCC)
# with every test, then one AddressSanitizer + UBSan build (clang) running, unless
# SKIP_SANITIZE=1, every test but those labelled `slow` (training end to end, Chromium, the Slurm
# cluster), `pipeline` (whole cells through rendering, video and the arcade) or `signals`
# (kills, stops and timeouts of whole commands), and, unless
# SKIP_FUZZ=1, a short libFuzzer run of every target. Each phase's wall time and the ten slowest tests of each
# ctest pass are printed, and a table of the phases at the end.
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
jobs="$(nproc)"

phases=()
# phase NAME COMMAND...: runs the command, prints and records its wall time.
phase() {
  local name="$1"
  shift
  local start end
  start="$(date +%s)"
  echo "== phase: $name"
  "$@"
  end="$(date +%s)"
  phases+=("$(printf '%-28s %6d s' "$name" $((end - start)))")
  echo "== phase: $name took $((end - start)) s"
}

# ctest_pass BUILD_DIR TIMEOUT [ctest args...]: the suite, then its ten slowest tests. CTest
# keeps CTestCostData.txt in the build folder, so reruns start the slowest tests first.
ctest_pass() {
  local build="$1" timeout="$2"
  shift 2
  local log="$build/ctest-pass.log"
  local rc=0
  ctest --test-dir "$build" --output-on-failure -j "$jobs" --timeout "$timeout" "$@" \
    2>&1 | tee "$log" || rc=$?
  echo "-- the ten slowest tests of this pass:"
  # awk takes the first ten itself: `head` would exit early and, under pipefail, fail the
  # script whenever sort was still writing (SIGPIPE, exit 141).
  sed -n 's/^ *[0-9]*\/[0-9]* Test *#[0-9]*: \([^ ]*\) .* \([0-9.]*\) sec$/\2 \1/p' "$log" |
    sort -rn | awk 'NR <= 10 {printf "   %8.1f s  %s\n", $1, $2}'
  return "$rc"
}

summary() {
  echo "== phase times"
  for p in "${phases[@]}"; do echo "   $p"; done
}
trap summary EXIT

phase "install dependencies" bash "$root/scripts/install-deps.sh"

# CI's builds keep line tables but not variables' debug info (-g1): backtraces and sanitizer
# reports still name files and lines, and compiles are about a fifth faster. The setting is cached
# in build/ and build-asan/; a folder configured by scripts/build.sh alone keeps full -g.
# CI_DEBUG_INFO=-g restores it here.
debug_info="${CI_DEBUG_INFO:--g1}"
# Ninja, when installed, for both builds: it starts a target's compiles before the libraries it
# links are archived, so both cores stay busy where Make's target-by-target order leaves one idle.
generator=()
if command -v ninja >/dev/null; then generator=(-G Ninja); fi
# Every tracked C++ file as clang-format (.clang-format: Google base, 100 columns) writes it: a
# second's check, so a formatting slip fails CI before the builds spend their minutes.
check_format() {
  command -v clang-format >/dev/null || { echo "test.sh: clang-format is not installed" >&2; return 2; }
  git -C "$root" ls-files -z '*.cc' '*.h' | (cd "$root" && xargs -0 clang-format --dry-run --Werror)
}
phase "check formatting" check_format

# The release build treats warnings as errors (EVALHARNESS_WERROR): GCC's -Wall -Wextra set, as
# in cmake/EvalharnessWarnings.cmake, stays clean.
phase "build release" bash "$root/scripts/build.sh" "$root/build" "${generator[@]}" -DEVALHARNESS_BUILD_TESTS=ON \
  -DEVALHARNESS_WERROR=ON \
  "-DCMAKE_CXX_FLAGS_RELWITHDEBINFO=-O2 $debug_info -DNDEBUG" \
  "-DCMAKE_C_FLAGS_RELWITHDEBINFO=-O2 $debug_info -DNDEBUG"
phase "ctest release (all)" ctest_pass "$root/build" 300

# One sanitized build (ASan + UBSan) serves the sanitized test pass and the fuzz targets: built
# with clang, which compiles it about 1.7x faster than GCC at -O0, with libFuzzer's coverage
# instrumentation in every library (EVALHARNESS_FUZZ). The release build above is GCC's, so both
# compilers see every change.
if [ "${SKIP_SANITIZE:-0}" != "1" ] || [ "${SKIP_FUZZ:-0}" != "1" ]; then
  command -v clang++ >/dev/null || { echo "test.sh: clang++ is not installed" >&2; exit 2; }
  phase "build sanitized (clang)" env CC=clang CXX=clang++ BUILD_TYPE=Debug \
    bash "$root/scripts/build.sh" "$root/build-asan" "${generator[@]}" \
    -DEVALHARNESS_BUILD_TESTS=ON -DEVALHARNESS_BUILD_BENCHMARKS=OFF -DEVALHARNESS_FUZZ=ON \
    "-DCMAKE_CXX_FLAGS_DEBUG=$debug_info" "-DCMAKE_C_FLAGS_DEBUG=$debug_info"
fi

if [ "${SKIP_SANITIZE:-0}" != "1" ]; then
  # Mesa's llvmpipe keeps some allocations for the process lifetime; those are suppressed by
  # name in scripts/lsan.supp, everything else (our code, MuJoCo, SQLite) is checked.
  export ASAN_OPTIONS="abort_on_error=0:detect_leaks=1"
  export LSAN_OPTIONS="suppressions=$root/scripts/lsan.supp:print_suppressions=0"
  export UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1"
  # libtorch is only mapped by the processes that train a learner (the module is dlopen'ed on
  # first use), so the sanitized pass covers every unit test (the libtorch agents' included),
  # and the protocol, store, import and reliability end-to-end tests. Left out: `slow` (end-to-
  # end training, Chromium, the Slurm cluster), `pipeline` (whole cells through rendering,
  # video and the arcade) and `signals` (kills, stops and timeouts of whole commands: process
  # timing, where the journal and resume code they reach is unit-tested under the sanitizers);
  # the release pass ran them all.
  phase "ctest sanitized" ctest_pass "$root/build-asan" 600 -LE "slow|pipeline|signals"
fi

if [ "${SKIP_FUZZ:-0}" != "1" ]; then
  # A short libFuzzer run of every target at once (FUZZ_SECONDS each, 60 by default), from the
  # sanitized build; longer runs: FUZZ_SECONDS=3600 scripts/fuzz.sh.
  phase "fuzz" bash "$root/scripts/fuzz.sh" "$root/build-asan"
fi
