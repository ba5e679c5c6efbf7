#!/usr/bin/env bash
# `cmake --install` into a temporary prefix, then the installed binary from there: it finds the
# libtorch module in <prefix>/lib/evalharness (when the build has one), and a random run works.
#   tests/e2e/install_test.sh BUILD_DIR WITH_TORCH(ON|OFF)
set -euo pipefail
build="$1"
with_torch="$2"
prefix="$(mktemp -d)"
work="$(mktemp -d)"
trap 'rm -rf "$prefix" "$work"' EXIT
cmake --install "$build" --prefix "$prefix" >/dev/null
bin="$prefix/bin/evalharness"
test -x "$bin" || { echo "install: no $bin" >&2; exit 1; }
cd "$work"
export XDG_CONFIG_HOME="$work/config"
unset EVALHARNESS_DB EVALHARNESS_AGENTS EVALHARNESS_TASKS EVALHARNESS_TORCH_MODULE
agents="$("$bin" list agents --format csv)"
if [ "$with_torch" = "ON" ]; then
  test -f "$prefix/lib/evalharness/libeh_torch_agents.so" ||
    { echo "install: the module is not in $prefix/lib/evalharness" >&2; exit 1; }
  echo "$agents" | grep -q '^sac,.*,yes,' ||
    { echo "install: sac is not available from the prefix:" >&2; echo "$agents" >&2; exit 1; }
fi
echo "$agents" | grep -q '^random,.*,yes,' || { echo "$agents" >&2; exit 1; }
"$bin" run --category C8 --agents random --tasks dmc/cartpole-swingup --seeds 1 --steps 1000 \
  --eval-episodes 1 --render fast --workers 1 --db "$work/x.db" >/dev/null
test "$("$bin" --db "$work/x.db" query --format csv "SELECT status FROM runs")" = "$(printf 'status\ndone')" ||
  { echo "install: the run did not finish" >&2; exit 1; }
echo "install: $prefix works (module: $with_torch)"
