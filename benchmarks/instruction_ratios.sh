#!/usr/bin/env bash
# The pixel-pipeline targets measured in instructions rather than seconds: on a shared 2-core
# machine wall-clock ratios of two loops swing by ±30 % from run to run, while callgrind's
# instruction count is the same for the same binary and inputs whatever else the machine does.
#
# For each task and render setting it runs bench_env under callgrind twice, at N1 and N2 fixed
# iterations, so setup (model compile, GL context, shader JIT, clip decoding) cancels out of
# (Ir(N2) − Ir(N1)) / (N2 − N1): the instructions of one agent step (physics + frame) in that loop.
# Then:
#   ratio       = bare Ir/frame ÷ env Ir/frame   (env throughput as a fraction of the bare loop's,
#                 at equal instructions per cycle; target ≥ 0.9 for `fast`)
#   v ratio     = bare video Ir/frame ÷ video env Ir/frame: the natural-video env against a bare
#                 loop drawing the same floor-less, sky-less scene and compositing the same clip
#                 (both settings; target ≥ 0.8, the paper preset's C4–C7 is `dmc` over video)
#   vs env %    = video env over the same setting's env without distractor
#
#   benchmarks/instruction_ratios.sh BUILD/benchmarks/bench_env [TASK_REGEX] [SETTINGS]
#     N1=10 N2=40 by default; SETTINGS "fast dmc" by default; TASK_REGEX filters task names.
# llvmpipe rasterises on the calling thread (LP_NUM_THREADS=0) so no worker-thread spinning is
# counted. Slow (valgrind runs ~100x slower than native, setup included): about an hour for the
# full table on one core; `nice` it freely, instruction counts do not depend on scheduling.
set -euo pipefail

bench="${1:?usage: instruction_ratios.sh PATH/TO/bench_env [TASK_REGEX] [SETTINGS]}"
task_filter="${2:-.}"
settings="${3:-fast dmc}"
n1="${N1:-10}"
n2="${N2:-40}"
if ! command -v valgrind >/dev/null; then
  echo "instruction_ratios: valgrind is not installed (apt-get install valgrind)" >&2
  exit 2
fi
[ -x "$bench" ] || { echo "instruction_ratios: no executable at $bench" >&2; exit 2; }
# No shader disk cache: a cache hit would skip compilation in one run and not the other, and the
# setup would no longer cancel out.
export LP_NUM_THREADS=0 MESA_SHADER_CACHE_DISABLE=true
# Highway's RDTSCP at load time is beyond valgrind 3.19; see callgrind_shim.cc.
shim_dir="$(mktemp -d)"
trap 'rm -rf "$shim_dir"' EXIT
c++ -shared -fPIC -O2 -o "$shim_dir/libcallgrind_shim.so" "$(dirname "$0")/callgrind_shim.cc"

tasks=(cartpole-swingup cheetah-run hopper-hop walker-walk reacher-easy finger-spin
       ball_in_cup-catch)

# Instructions callgrind collected for benchmark `name` at `iterations` fixed iterations.
collected() {
  local name="$1" iterations="$2" out
  out="$(LD_PRELOAD="$shim_dir/libcallgrind_shim.so" valgrind --tool=callgrind --callgrind-out-file=/dev/null "$bench" \
           --benchmark_filter="^${name}/" --eh_iterations="$iterations" \
           --benchmark_enable_random_interleaving=false 2>&1)" || {
    echo "instruction_ratios: $name failed:" >&2
    echo "$out" | tail -5 >&2
    return 1
  }
  echo "$out" | sed -n 's/.*Collected : \([0-9]*\).*/\1/p' | tail -1
}

# Instructions per agent step of benchmark `name`.
per_step() {
  local a b
  a="$(collected "$1" "$n1")"
  b="$(collected "$1" "$n2")"
  echo $(( (b - a) / (n2 - n1) ))
}

printf '%-18s %-7s %14s %14s %7s %14s %8s %9s\n' task setting "env Ir/step" "bare Ir/step" \
  ratio "video Ir/step" "v ratio" "vs env %"
for task in "${tasks[@]}"; do
  [[ "$task" =~ $task_filter ]] || continue
  for setting in $settings; do
    env="$(per_step "EnvPixels/$task/$setting")"
    bare="$(per_step "BarePixels/$task/$setting")"
    line="$(awk -v e="$env" -v b="$bare" -v t="$task" -v s="$setting" \
              'BEGIN { printf "%-18s %-7s %14d %14d %7.3f", t, s, e, b, b / e }')"
    venv="$(per_step "EnvPixelsVideo/$task/$setting")"
    vbare="$(per_step "BarePixelsVideo/$task/$setting")"
    line+="$(awk -v v="$venv" -v vb="$vbare" -v e="$env" \
               'BEGIN { printf " %14d %8.3f %+9.1f", v, vb / v, 100 * (v / e - 1) }')"
    echo "$line"
  done
done
