#!/usr/bin/env bash
# Immediate push against stored incoming light (paper 3.3, `--gather`) on the Cornell box and
# `cubes` at their scene's ε: solver time (median of RUNS, the two modes run alternately so
# that load affects both alike), solver and cluster-SH memory, links, and the relative RMS
# error over faces against a Monte Carlo reference (`dirclust compare`).
# Usage: bench/gather_table.sh [RUNS]  (default 3). Prints Markdown.
# Environment: BUILD_DIR (default build); REFERENCE_DIR (default bench/results/references,
# ignored by git): the references are computed there once (Cornell box 262144 samples per
# polygon, ~2 s; cubes 2048, ~30 s) and reused.
set -euo pipefail
cd "$(dirname "$0")/.."
RUNS="${1:-3}"
BIN="${BUILD_DIR:-build}/bin/dirclust"
REF="${REFERENCE_DIR:-bench/results/references}"
OUT=$(mktemp -d)
trap 'rm -rf "$OUT"' EXIT
source bench/report_value.sh

declare -A SAMPLES=([cornell-box]=262144 [cubes]=2048)
for scene in cornell-box cubes; do
  if [ ! -f "$REF/$scene/faces.csv" ]; then
    echo "gather_table.sh: Monte Carlo reference for $scene (${SAMPLES[$scene]} samples per polygon) -> $REF/$scene" >&2
    "$BIN" reference "examples/$scene/scene.json" --out "$REF/$scene" --samples "${SAMPLES[$scene]}" --quiet
  fi
done

echo "| scene | gather | solver time (s, median of $RUNS) | solver memory (MiB) | cluster SH (MiB) | links | rel. RMS error |"
echo "|---|---|---|---|---|---|---|"
for scene in cornell-box cubes; do
  declare -A times=()
  for r in $(seq "$RUNS"); do
    for mode in immediate-push stored; do
      "$BIN" solve "examples/$scene/scene.json" --out "$OUT/$mode" --gather "$mode" --no-exports --quiet
      times[$mode]+="$(value solver_total "$OUT/$mode/report.json") "
    done
  done
  for mode in immediate-push stored; do
    med=$(printf '%s\n' ${times[$mode]} | sort -g | awk '{a[NR]=$1} END{printf "%.3f", a[int((NR+1)/2)]}')
    report="$OUT/$mode/report.json"
    mem=$(value solver "$report" | awk '{printf "%.1f", $1/1048576}')
    sh=$(grep -A1 '"sh": {' "$report" | grep -o '"clusters": [0-9]*' | awk '{printf "%.2f", $2/1048576}')
    links=$(value links "$report")
    err=$("$BIN" compare "$OUT/$mode" "$REF/$scene" | grep -o '"rel_rms": [0-9.e+-]*' | tail -1 | awk '{printf "%.4f", $2}')
    echo "| $scene | $mode | $med | $mem | $sh | $links | $err |"
  done
  unset times
done
