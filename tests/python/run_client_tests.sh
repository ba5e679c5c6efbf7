#!/usr/bin/env bash
# The Python client as a package, end to end: makes a venv that sees Debian's packages
# (--system-site-packages), pip-installs clients/python into it offline, and runs the unittests
# of clients/python/tests with that venv's interpreter against the given evalharness binary.
#
#   bash tests/python/run_client_tests.sh [EVALHARNESS_BIN]     # or $EVALHARNESS_BIN
#
# The package is installed from a copy of clients/python, so setuptools' build/ and egg-info
# never land in the source tree, and the tests run outside the source tree, so they import the
# installed copy: a module or data file the package fails to ship fails them.
set -euo pipefail

root=$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)
bin=${1:-${EVALHARNESS_BIN:-}}
if [ -z "$bin" ]; then
  echo "usage: $0 EVALHARNESS_BIN (or set \$EVALHARNESS_BIN)" >&2
  exit 2
fi
bin=$(realpath "$bin")
if [ ! -x "$bin" ]; then
  echo "$0: $bin is not an executable" >&2
  exit 2
fi
# Debian's interpreter: the one that sees python3-numpy, -pandas and -scipy.
python=${EVALHARNESS_PYTHON:-/usr/bin/python3}

tmp=$(mktemp -d "${TMPDIR:-/tmp}/eh-pyclient.XXXXXX")
trap 'rm -rf "$tmp"' EXIT
# A source tree's own PYTHONPATH (e.g. to clients/python) would hide a broken install, and a
# pip configuration (find-links, an index) would make the install other than a fresh machine's.
unset PYTHONPATH
while read -r var; do unset "$var"; done < <(compgen -e | grep '^PIP_' || true)
export PIP_CONFIG_FILE=/dev/null

# --without-pip saves the ~5 s of copying pip into the venv: `python -m pip` then runs
# Debian's pip (the same 23.0.1 a full venv gets) and installs into the venv all the same.
"$python" -m venv --system-site-packages --without-pip "$tmp/venv"
cp -r "$root/clients/python" "$tmp/src"
rm -rf "$tmp/src/build" "$tmp/src"/*.egg-info
# Offline: no index, and setuptools and wheel are Debian's, not fetched into an isolated build
# environment.
"$tmp/venv/bin/python" -m pip install --no-build-isolation --no-index --no-cache-dir \
  --disable-pip-version-check --quiet "$tmp/src[results]"

cd "$tmp"
# The tests are imported from the source tree: leave no __pycache__ there.
export PYTHONDONTWRITEBYTECODE=1
EVALHARNESS_BIN="$bin" EVALHARNESS_SOURCE_DIR="$root" EVALHARNESS_CLIENT_INSTALLED=1 \
  "$tmp/venv/bin/python" -m unittest discover -s "$root/clients/python/tests" -p "test_*.py" -v
