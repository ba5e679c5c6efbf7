#!/usr/bin/env bash
# The fault soak: one small learner run (sac on cartpole's state, 6 000 env steps, a checkpoint
# every 1 000) played again and again under a random mix of faults — SIGKILL of the command's
# whole process group, SIGTERM of the command, ENOSPC and EIO injected at a random write
# (EVALHARNESS_FAULT: checkpoint-write, journal-append, db-store) — each run restarted by the same
# command until it is done, for MINUTES. Every finished run must hold each scheduled episode
# exactly once and the returns of an uninterrupted run; the script prints the faults injected per
# kind, the runs completed and the episodes lost, and exits 1 on any mismatch. Not part of CI
# (docs/checkpoints.md): the tests inject each fault once.
#   scripts/fault_soak.sh [BUILD_DIR] [MINUTES] [SEED]     (defaults: build, 30, 1)
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
build="${1:-$root/build}"
minutes="${2:-30}"
RANDOM="${3:-1}"
bin="$build/harness/evalharness"
[ -x "$bin" ] || { echo "fault_soak: build first (scripts/build.sh $build)" >&2; exit 2; }
command -v sqlite3 >/dev/null || { echo "fault_soak: needs the sqlite3 command" >&2; exit 2; }

work="$(mktemp -d "${TMPDIR:-/tmp}/eh-fault-soak.XXXXXX")"
trap 'rm -rf "$work"' EXIT
args=(run --agents sac --category C8 --tasks dmc/cartpole-swingup --observation state
  --seeds 1 --steps 6000 --eval-every 3000 --eval-episodes 2 --checkpoint-every 1000
  --workers 1 --threads 1)
episodes_per_run=10  # six training episodes, two evaluations of two
# A run's episodes as text, one per line, to compare with the uninterrupted run's.
returns() {
  sqlite3 "$1" "SELECT phase, idx, printf('%.17g', return) FROM episodes ORDER BY phase, idx"
}
status_of() { sqlite3 "$1" "SELECT status FROM runs" 2>/dev/null || echo none; }

echo "fault_soak: the uninterrupted run"
"$bin" "${args[@]}" --db "$work/ref.db" >/dev/null 2>&1
want="$(returns "$work/ref.db")"
[ "$(echo "$want" | wc -l)" -eq "$episodes_per_run" ] || { echo "fault_soak: bad reference" >&2; exit 1; }

declare -A injected=([sigkill]=0 [sigterm]=0 [enospc]=0 [eio]=0)
runs=0 lost=0 mismatched=0 attempts_total=0
deadline=$(($(date +%s) + minutes * 60))
while [ "$(date +%s)" -lt "$deadline" ]; do
  db="$work/run-$runs.db"
  attempts=0
  while [ "$(status_of "$db")" != done ]; do
    attempts=$((attempts + 1))
    if [ "$attempts" -gt 40 ]; then
      echo "fault_soak: run $runs not done after 40 attempts" >&2
      exit 1
    fi
    # The last attempts run clean, so every run ends whatever the dice say.
    kinds=(sigkill sigterm enospc eio)
    kind=clean
    if [ "$attempts" -le 8 ]; then kind=${kinds[$((RANDOM % 4))]}; fi
    fault=""
    if [ "$kind" = enospc ] || [ "$kind" = eio ]; then
      points=(checkpoint-write journal-append db-store)
      errno=ENOSPC; [ "$kind" = eio ] && errno=EIO
      fault="${points[$((RANDOM % 3))]}:$((1 + RANDOM % 4)):$errno"
    fi
    EVALHARNESS_FAULT="$fault" setsid "$bin" "${args[@]}" --db "$db" >"$work/out" 2>&1 &
    pid=$!
    hit=0
    if [ "$kind" = sigkill ] || [ "$kind" = sigterm ]; then
      # Somewhere in the run's few seconds: in an update, an evaluation or a checkpoint.
      sleep "$((RANDOM % 2)).$((RANDOM % 10))"
      if kill -0 "$pid" 2>/dev/null; then
        hit=1
        if [ "$kind" = sigkill ]; then kill -KILL -- "-$pid" 2>/dev/null || true
        else kill -TERM "$pid" 2>/dev/null || true; fi
      fi
    fi
    wait "$pid" 2>/dev/null || true
    # An injected write error counts when the run reached its point (the message says so).
    if [ -n "$fault" ] && grep -q "injected by EVALHARNESS_FAULT" "$work/out"; then hit=1; fi
    [ "$hit" -eq 1 ] && injected[$kind]=$((injected[$kind] + 1))
  done
  attempts_total=$((attempts_total + attempts))
  got="$(returns "$db")"
  stored=$(echo "$got" | grep -c . || true)
  [ "$stored" -lt "$episodes_per_run" ] && lost=$((lost + episodes_per_run - stored))
  if [ "$got" != "$want" ]; then
    mismatched=$((mismatched + 1))
    echo "fault_soak: run $runs differs from the uninterrupted run" >&2
    diff <(echo "$want") <(echo "$got") >&2 || true
  fi
  runs=$((runs + 1))
  rm -rf "$db" "$db".*
done

echo "fault_soak: $minutes min, seed ${3:-1}"
echo "| faults that hit a run | SIGKILL | SIGTERM | ENOSPC | EIO | runs completed | attempts | episodes lost | runs differing |"
echo "|---|---|---|---|---|---|---|---|---|"
echo "| $((injected[sigkill] + injected[sigterm] + injected[enospc] + injected[eio])) | ${injected[sigkill]} | ${injected[sigterm]} | ${injected[enospc]} | ${injected[eio]} | $runs | $attempts_total | $lost | $mismatched |"
[ "$mismatched" -eq 0 ] && [ "$lost" -eq 0 ]
