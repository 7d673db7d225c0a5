#!/usr/bin/env bash
# One command for a fresh machine: installs what is missing, builds, runs the whole test
# suite with ctest.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
bash scripts/build.sh
cd "${BUILD_DIR:-build}"
ctest --output-on-failure -j"$(nproc)" "$@"
