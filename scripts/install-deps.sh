#!/usr/bin/env bash
# Installs every build and test dependency from Debian 12 packages (run as root or with sudo).
# Idempotent: packages already present are left alone, and apt is only asked when one is missing.
set -euo pipefail

PACKAGES=(
  build-essential cmake pkg-config git
  ninja-build                         # CI's builds (scripts/test.sh); scripts/build.sh uses Make
  ccache                              # compiler cache, used by CMake when present
  libmujoco-dev libqhull-dev          # MuJoCo 2.2.2 (its CMake config needs qhull)
  libosmesa6-dev                      # offscreen GL without a display
  libopencv-dev opencv-doc            # video frames and images; opencv-doc ships real videos (distractors)
  libeigen3-dev
  libsqlite3-dev sqlite3 libsqlitecpp-dev
  zlib1g-dev                          # CRC-32 of the learners' checkpoint files
  nlohmann-json3-dev libcli11-dev libfmt-dev libexpected-dev
  libgtest-dev libgmock-dev libbenchmark-dev
  clang libclang-rt-14-dev            # libFuzzer targets (scripts/fuzz.sh)
  clang-format                        # CI's formatting check (.clang-format, Google base)
  clang-tidy                          # CI's lint of changed files (.clang-tidy)
  libcairo2-dev                       # report figures (SVG via cairo)
  python3-numpy python3-scipy         # statistics agreement test and the bootstrap benchmark's numpy side
  chromium                            # the HTML report's end-to-end test (headless)
  python3 python3-torch               # protocol client, its examples and tests (/usr/bin/python3)
  python3-venv python3-pip            # the client as a package: pip install into a venv (tests/python)
  python3-setuptools python3-wheel    # its build backend, offline (pip --no-build-isolation)
  python3-pandas                      # the client's results module (DataFrames)
  libtorch-dev python3-torch          # learning agents (libtorch 1.13, CPU); PyTorch for benchmarks/
  libopenblas0-openmp                 # BLAS for libtorch: Debian's default libblas3 is the reference
                                      # BLAS, 4x slower per update; the OpenMP build follows torch's
                                      # thread count (docs/agents.md)
  slurm-wlm munge                     # the Slurm backend's end-to-end test (a one-node cluster)
)

missing=()
for p in "${PACKAGES[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -eq 0 ]; then
  echo "install-deps: all ${#PACKAGES[@]} packages present"
  exit 0
fi
SUDO=""
if [ "$(id -u)" -ne 0 ]; then SUDO="sudo"; fi
echo "install-deps: installing ${missing[*]}"
$SUDO apt-get update -q
DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -q --no-install-recommends "${missing[@]}"
