#!/usr/bin/env bash
# Pins what a refactoring must not change: a varied run (every learner family on both suites,
# tiny budgets, one thread) and every report format over it. Run it with the binary from before a
# change and from after, then compare the two folders:
#
#   bash scripts/behaviour_pin.sh build-before/harness/evalharness /tmp/pin-before
#   bash scripts/behaviour_pin.sh build/harness/evalharness /tmp/pin-after
#   diff -r -x 'pin.db*' /tmp/pin-before /tmp/pin-after
#
# Same seeds and thread counts give the same returns, so any difference in episodes.csv or in a
# report is a behaviour change. The runs' logs (run-*.txt) also hold timed progress lines
# ("...% of the training steps"), which differ from run to run. Each binary needs the modules it
# was built with beside it (libeh_torch_agents.so, libeh_video.so): another build's are refused.
set -euo pipefail
eh=$(realpath "$1")
out=$2
rm -rf "$out"
mkdir -p "$out"
out=$(realpath "$out")
# The database by a relative name, so the commands' output does not depend on the folder.
cd "$out"
db=pin.db
common=(--seeds 2 --eval-every 0 --eval-episodes 1 --render fast --workers 1 --threads 1 --db "$db")

# The continuous pixel learners on cartpole (C8): 125 agent steps, 25 narrow updates each.
"$eh" run --category C8 --tasks dmc/cartpole-swingup --steps 1000 "${common[@]}" \
  --agents random,sac,baseline,drq,curl,sac-ae,dbc,spr,baseline-reconstruction,baseline-value-aware \
  --agent-config '{"batch_size": 8, "init_steps": 100, "hidden": 32, "conv_filters": 8}' \
  >"$out/run-continuous.txt" 2>&1
# The world models, both suites.
small='{"cnn_depth": 4, "deter": 16, "stoch": 4, "hidden": 16, "units": 32, "batch_size": 4,
        "batch_length": 8, "prefill": 300, "train_every": 200, "train_steps": 2, "pretrain": 2,
        "horizon": 4, "disen_cnn_depth": 4, "disen_deter": 16, "disen_stoch": 4,
        "num_reward_opt_iters": 2}'
"$eh" run --category C8 --tasks dmc/cartpole-swingup --steps 1000 "${common[@]}" \
  --agents dreamer,tia --agent-config "$small" >"$out/run-world-models.txt" 2>&1
# The discrete learners on breakout (C1, C2).
narrow='{"batch_size": 8, "init_steps": 100, "hidden": 32, "conv1_filters": 8,
         "conv2_filters": 16, "target_update_period": 50, "updates_per_step": 1,
         "epsilon_decay_steps": 100, "jumps": 2}'
"$eh" run --category C1 --tasks arcade/breakout --steps 300 "${common[@]}" \
  --agents random,der,baseline-discrete --agent-config "$narrow" >"$out/run-c1.txt" 2>&1
"$eh" run --category C2 --tasks arcade/breakout --steps 300 "${common[@]}" \
  --agents otr,drq-discrete,curl-discrete,spr-discrete --agent-config "$narrow" \
  >"$out/run-c2.txt" 2>&1

"$eh" query --format csv --db "$db" \
  "SELECT r.agent, r.task, r.augmentation, r.seed, e.phase, e.idx, e.env_steps, e.return, e.length
     FROM episodes e JOIN runs r ON r.id = e.run_id
    ORDER BY r.augmentation, r.agent, r.task, r.seed, e.phase, e.idx" >"$out/episodes.csv"
for format in md json csv html; do
  "$eh" report --db "$db" --format "$format" --reps 200 --comparison-reps 200 \
    --out "$out/report.$format"
done
"$eh" report --db "$db" --format csv --per-run --out "$out/per-run.csv"
"$eh" status --db "$db" >"$out/status.txt"
echo "behaviour_pin: wrote $out ($(wc -l <"$out/episodes.csv") episode rows)"
