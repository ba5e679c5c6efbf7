#!/usr/bin/env bash
# Installs the dependencies, builds, and runs the whole test suite: a RelWithDebInfo build (GCC),
# clang-tidy on the C++ files the last commit changed, every test, then one AddressSanitizer + UBSan
# build (clang) running, unless SKIP_SANITIZE=1, every test but those labelled `slow` (training end
# to end, Chromium, the Slurm cluster), `pipeline` (whole cells through rendering, video and the
# arcade) or `signals` (kills, stops and timeouts of whole commands), and, unless SKIP_FUZZ=1, a
# short libFuzzer run of every target. Each phase's wall time and the ten slowest tests of each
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
# The torch boundary is a folder: libtorch's headers are included in agents/learners/ (the module's
# sources) and in the tests and benchmarks of it, nowhere else, so the harness and every
# torch-free library stay free of it.
check_torch_boundary() {
  local found
  found=$(git -C "$root" grep -lE '#include <(torch|ATen|c10)/' -- '*.cc' '*.h' \
    ':!agents/learners/' ':!tests/' ':!benchmarks/' || true)
  if [ -n "$found" ]; then
    echo "test.sh: libtorch included outside agents/learners/ (and its tests and benchmarks):" >&2
    echo "$found" >&2
    return 1
  fi
}
phase "check torch boundary" check_torch_boundary
# The harness's rooms point one way (ARCHITECTURE.md): commands → {run, slurm, diagnostics},
# slurm → run, diagnostics → run; the run lifecycle includes none of the others.
check_harness_rooms() {
  local found
  found=$( (git -C "$root" grep -nE '#include "harness/(slurm|diagnostics|commands)/' -- 'harness/run/';
            git -C "$root" grep -nE '#include "harness/commands/' -- 'harness/slurm/' 'harness/diagnostics/';
            git -C "$root" grep -nE '#include "harness/slurm/' -- 'harness/diagnostics/';
            git -C "$root" grep -nE '#include "harness/diagnostics/' -- 'harness/slurm/') || true)
  if [ -n "$found" ]; then
    echo "test.sh: an include against the harness rooms' direction:" >&2
    echo "$found" >&2
    return 1
  fi
}
phase "check harness rooms" check_harness_rooms

# The release build treats warnings as errors (EVALHARNESS_WERROR): GCC's -Wall -Wextra set, as
# in cmake/EvalharnessWarnings.cmake, stays clean.
phase "build release" bash "$root/scripts/build.sh" "$root/build" "${generator[@]}" -DEVALHARNESS_BUILD_TESTS=ON \
  -DEVALHARNESS_WERROR=ON \
  "-DCMAKE_CXX_FLAGS_RELWITHDEBINFO=-O2 $debug_info -DNDEBUG" \
  "-DCMAKE_C_FLAGS_RELWITHDEBINFO=-O2 $debug_info -DNDEBUG"

# clang-tidy (the checks in .clang-tidy, every finding an error) on the C++ files changed in
# CLANG_TIDY_RANGE, any `git diff` range (`origin/main...HEAD`, `HEAD~3`; default `HEAD~1`, i.e.
# the last commit plus any uncommitted edits; nothing where HEAD has no parent, as in a shallow
# clone), with the release build's compile_commands.json (CMAKE_EXPORT_COMPILE_COMMANDS). A
# changed header is checked through its own .cc, or the first .cc that includes it; findings in
# the project's headers those files include count too. At most CLANG_TIDY_MAX_FILES files (16,
# 8-11 s of CPU each; the rest are named), so the phase stays under about two minutes on two
# cores.
# CLANG_TIDY_BUILD=DIR takes another build folder's compile_commands.json.
check_tidy() {
  command -v clang-tidy >/dev/null || { echo "test.sh: clang-tidy is not installed" >&2; return 2; }
  local build="${CLANG_TIDY_BUILD:-$root/build}" range="${CLANG_TIDY_RANGE:-}"
  local db="$build/compile_commands.json"
  [ -f "$db" ] || { echo "test.sh: $db is missing (the release build writes it)" >&2; return 2; }
  if [ -z "$range" ]; then
    if ! git -C "$root" rev-parse -q --verify 'HEAD~1^{commit}' >/dev/null; then
      echo "clang-tidy: HEAD has no parent here (a shallow clone?); nothing to check"
      return 0
    fi
    range="HEAD~1"
  fi
  local changed=() files=() torch=() f cc entry
  # shellcheck disable=SC2086 # the range may be two arguments' worth ("A B") on purpose
  mapfile -t changed < <(git -C "$root" diff --name-only --diff-filter=d $range -- '*.cc' '*.h')
  for f in "${changed[@]}"; do
    case "$f" in
      *.cc) cc="$f" ;;
      *.h)
        cc="${f%.h}.cc"
        if [ ! -f "$root/$cc" ]; then
          # Included by its path from the root, or by its name from beside it.
          cc="$({ git -C "$root" grep -l -F "#include \"$f\"" -- '*.cc'
            git -C "$root" grep -l -F "#include \"${f##*/}\"" -- "${f%/*}/*.cc"; } |
            sort | head -n 1 || true)"
        fi ;;
    esac
    # Only what the release build compiles (not the fuzz targets, which need clang's libFuzzer).
    [ -n "$cc" ] || continue
    entry="$(grep -B 1 -F "\"file\": \"$root/$cc\"" "$db" || true)"
    [ -n "$entry" ] || continue
    # A libtorch translation unit costs clang-tidy about 90 s of CPU (the torch headers), the
    # phase's whole budget: those only with CLANG_TIDY_TORCH=1.
    if [ "${CLANG_TIDY_TORCH:-0}" != "1" ] && [[ "$entry" == *torch/csrc/api/include* ]]; then
      torch+=("$cc")
      continue
    fi
    files+=("$cc")
  done
  if [ ${#torch[@]} -gt 0 ]; then
    echo "clang-tidy: not checking libtorch files (CLANG_TIDY_TORCH=1 does): $(printf '%s\n' "${torch[@]}" | sort -u | tr '\n' ' ')"
  fi
  if [ ${#files[@]} -eq 0 ]; then
    echo "clang-tidy: no compiled C++ file changed in $range"
    return 0
  fi
  mapfile -t files < <(printf '%s\n' "${files[@]}" | sort -u)
  local max="${CLANG_TIDY_MAX_FILES:-16}"
  if [ ${#files[@]} -gt "$max" ]; then
    echo "clang-tidy: ${#files[@]} files changed; checking the first $max, not: ${files[*]:$max}"
    files=("${files[@]:0:$max}")
  fi
  echo "clang-tidy: ${#files[@]} file(s) changed in $range: ${files[*]}"
  (cd "$root" && printf '%s\0' "${files[@]}" |
    xargs -0 -n 1 -P "$jobs" clang-tidy -p "$build" --quiet --warnings-as-errors='*')
}
phase "clang-tidy (changed files)" check_tidy
phase "ctest release (all)" ctest_pass "$root/build" 300

# One sanitized build (ASan + UBSan) serves the sanitized test pass and the fuzz targets: built
# with clang, which compiles it about 1.7x faster than GCC at -O0, with libFuzzer's coverage
# instrumentation in every library (EVALHARNESS_FUZZ). The release build above is GCC's, so both
# compilers see every change, and both treat warnings as errors (EVALHARNESS_WERROR: clang's
# take on the same -Wall -Wextra set stays clean too).
if [ "${SKIP_SANITIZE:-0}" != "1" ] || [ "${SKIP_FUZZ:-0}" != "1" ]; then
  command -v clang++ >/dev/null || { echo "test.sh: clang++ is not installed" >&2; exit 2; }
  phase "build sanitized (clang)" env CC=clang CXX=clang++ BUILD_TYPE=Debug \
    bash "$root/scripts/build.sh" "$root/build-asan" "${generator[@]}" \
    -DEVALHARNESS_BUILD_TESTS=ON -DEVALHARNESS_BUILD_BENCHMARKS=OFF -DEVALHARNESS_FUZZ=ON \
    -DEVALHARNESS_WERROR=ON \
    "-DCMAKE_CXX_FLAGS_DEBUG=$debug_info" "-DCMAKE_C_FLAGS_DEBUG=$debug_info"
fi

if [ "${SKIP_SANITIZE:-0}" != "1" ]; then
  # Mesa's llvmpipe keeps some allocations for the process lifetime; those are suppressed by
  # name in scripts/lsan.supp, everything else (our code, MuJoCo, SQLite) is checked.
  # intercept_tls_get_addr=0: LeakSanitizer's exit scan otherwise reads a dlopen'ed module's
  # dynamic TLS from a bogus range it recorded (a worker running the example plugin died with
  # "Tracer caught signal 11" at DTLS 0x1fd8); dynamic TLS is then left out of the scan.
  export ASAN_OPTIONS="abort_on_error=0:detect_leaks=1:intercept_tls_get_addr=0"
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
