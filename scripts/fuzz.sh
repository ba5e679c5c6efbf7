#!/usr/bin/env bash
# Builds the libFuzzer targets with clang (ASan + UBSan + coverage) and runs each for
# FUZZ_SECONDS (default 60), all at once. Fails on any crash, leak, timeout or sanitizer report; prints the
# executions each target ran. Seeds come from tests/fuzz/corpus/<target>; new inputs go to a
# scratch copy, so the checked-in corpus only changes when someone adds to it on purpose.
#   scripts/fuzz.sh [BUILD_DIR] [TARGET...]      e.g. FUZZ_SECONDS=3600 scripts/fuzz.sh
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
build="${1:-$root/build-fuzz}"
shift || true
seconds="${FUZZ_SECONDS:-60}"
targets=("$@")
if [ ${#targets[@]} -eq 0 ]; then
  targets=()
  for src in "$root"/tests/fuzz/fuzz_*.cc; do targets+=("$(basename "$src" .cc)"); done
fi
command -v clang++ >/dev/null || { echo "fuzz: clang++ is not installed" >&2; exit 2; }

# A folder already configured with EVALHARNESS_FUZZ (CI's sanitized build, which also holds the
# tests) is used as it is; any other is configured for the fuzz targets alone.
if ! grep -q '^EVALHARNESS_FUZZ:BOOL=ON' "$build/CMakeCache.txt" 2>/dev/null; then
  CC=clang CXX=clang++ cmake -S "$root" -B "$build" -DCMAKE_BUILD_TYPE=RelWithDebInfo \
    -DEVALHARNESS_FUZZ=ON -DEVALHARNESS_BUILD_TESTS=OFF -DEVALHARNESS_BUILD_BENCHMARKS=OFF \
    -DEVALHARNESS_WITH_TORCH=OFF >/dev/null
fi
cmake --build "$build" -j "$(nproc)" --target "${targets[@]}"

export ASAN_OPTIONS="detect_leaks=1:abort_on_error=1"
export UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1"
scratch="$(mktemp -d)"
trap 'rm -rf "$scratch"' EXIT
# The targets run side by side, each for FUZZ_SECONDS of wall time: on a 2-core machine three
# targets then share the cores (fewer executions each, printed below) and the phase takes one
# FUZZ_SECONDS instead of one per target.
pids=()
for t in "${targets[@]}"; do
  mkdir -p "$scratch/$t"
  seeds="$root/tests/fuzz/corpus/$t"
  [ -d "$seeds" ] || seeds=""
  "$build/tests/fuzz/$t" -max_total_time="$seconds" -timeout=10 -rss_limit_mb=2048 \
    -max_len=65536 -artifact_prefix="$scratch/$t-" "$scratch/$t" $seeds >"$scratch/$t.log" 2>&1 &
  pids+=("$!")
done
status=0
for i in "${!targets[@]}"; do
  t="${targets[$i]}"
  log="$scratch/$t.log"
  rc=0
  wait "${pids[$i]}" || rc=$?
  if [ "$rc" = "0" ]; then
    runs="$(sed -n 's/^Done \([0-9]*\) runs.*/\1/p' "$log" | tail -1)"
    echo "fuzz: $t: ${runs:-?} executions in ${seconds} s, no crash, leak or sanitizer report"
  else
    echo "fuzz: $t FAILED; the log's end and the crashing input:" >&2
    tail -40 "$log" >&2
    for a in "$scratch/$t"-*; do [ -f "$a" ] && { echo "--- $a (base64)"; base64 "$a"; } >&2; done
    status=1
  fi
done
exit $status
