#!/usr/bin/env bash
# One command for a fresh machine: installs what is missing, builds, and solves the bundled
# Cornell box, then prints a summary and where the outputs are.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
mkdir -p build
echo "building dirclust (log: build/build.log) ..."
if ! bash scripts/build.sh >build/build.log 2>&1; then
  tail -n 40 build/build.log
  echo "build failed; the full log is build/build.log" >&2
  exit 1
fi
OUT="${1:-out/cornell-box}"
./build/bin/dirclust solve examples/cornell-box/scene.json --out "$OUT" --summary
echo
echo "outputs in $OUT/:"
ls "$OUT"
