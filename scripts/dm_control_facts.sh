#!/usr/bin/env bash
# Regenerates tests/suites/dmc/dm_control_facts.json, the control-suite conformance test's reference:
# the compiled facts of dm_control's own models, as `evalharness model --file X.xml --facts`
# prints them with this build's MuJoCo.
#   [DM_CONTROL_REVISION=sha] scripts/dm_control_facts.sh DM_CONTROL_CHECKOUT [EVALHARNESS_BINARY]
# Then check the table against the checkout:
#   EVALHARNESS_DM_CONTROL=DM_CONTROL_CHECKOUT build/tests/suites/suites_tests --gtest_filter='*Conformance*'
set -euo pipefail
checkout=${1:?usage: $0 DM_CONTROL_CHECKOUT [EVALHARNESS_BINARY]}
bin=${2:-build/harness/evalharness}
root=$(cd "$(dirname "$0")/.." && pwd)
out="$root/tests/suites/dmc/dm_control_facts.json"
revision=${DM_CONTROL_REVISION:-$(git -C "$checkout" rev-parse --short HEAD 2>/dev/null || echo unknown)}
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
# Registry task name and dm_control model file, one pair per task.
pairs="cartpole-swingup:cartpole cheetah-run:cheetah walker-walk:walker hopper-hop:hopper
       finger-spin:finger reacher-easy:reacher ball_in_cup-catch:ball_in_cup"
for pair in $pairs; do
  "$bin" model --file "$checkout/dm_control/suite/${pair#*:}.xml" --facts > "$tmp/${pair%%:*}.json"
done
/usr/bin/python3 - "$tmp" "$out" "$revision" "$pairs" <<'PY'
import json, sys
tmp, out, revision, pairs = sys.argv[1], sys.argv[2], sys.argv[3], sys.argv[4].split()
table = {
    "about": "The compiled quantities of dm_control's control-suite models "
             f"(google-deepmind/dm_control at {revision}, dm_control/suite/<model>.xml with its "
             "common/ includes), as `evalharness model --file <model>.xml --facts` prints them. "
             "Regenerate with scripts/dm_control_facts.sh DM_CONTROL_CHECKOUT.",
    "tasks": {},
}
for pair in pairs:
    task = pair.split(":")[0]
    table["tasks"]["dmc/" + task] = json.load(open(f"{tmp}/{task}.json"))
open(out, "w").write(json.dumps(table, indent=1, sort_keys=True) + "\n")
print(f"wrote {out} ({len(table['tasks'])} tasks, dm_control {revision})")
PY
