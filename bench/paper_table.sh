#!/usr/bin/env bash
# The paper's table (Sillion, Drettakis, Soler 1995): polygons, time and peak memory for
# directional, isotropic and no clustering on `simple` and `cubes`, at the scene's ε.
# Usage: bench/paper_table.sh [RUNS]  (median of RUNS runs, default 3). Prints Markdown.
# Environment: BUILD_DIR (default build); PAPER_TABLE_SKIP, space-separated SCENE:MODE pairs
# not run (their row says so), e.g. "cubes:none" (227 s and 2.9 GiB on the 2-core machine).
set -euo pipefail
cd "$(dirname "$0")/.."
RUNS="${1:-3}"
BIN="${BUILD_DIR:-build}/bin/dirclust"
SKIP=" ${PAPER_TABLE_SKIP:-} "
OUT=$(mktemp -d)
source bench/report_value.sh
echo "| scene | polygons | clustering | links | time (s, median of $RUNS) | peak RSS (MiB) | solver memory (MiB) |"
echo "|---|---|---|---|---|---|---|"
for scene in simple cubes; do
  for mode in directional isotropic none; do
    if [[ "$SKIP" == *" $scene:$mode "* ]]; then
      echo "| $scene | | $mode | (skipped) | | | |"
      continue
    fi
    times=()
    for r in $(seq "$RUNS"); do
      "$BIN" solve "examples/$scene/scene.json" --out "$OUT/run" --clustering "$mode" --no-exports --quiet
      times+=("$(value solver_total "$OUT/run/report.json")")
    done
    med=$(printf '%s\n' "${times[@]}" | sort -g | awk '{a[NR]=$1} END{printf "%.2f", a[int((NR+1)/2)]}')
    polys=$(value polygons "$OUT/run/report.json")
    links=$(value links "$OUT/run/report.json")
    # First match: memory_bytes.peak_rss / .solver (per_polygon repeats the keys further down).
    rss=$(value peak_rss "$OUT/run/report.json" | awk '{printf "%.1f", $1/1048576}')
    mem=$(value solver "$OUT/run/report.json" | awk '{printf "%.1f", $1/1048576}')
    echo "| $scene | $polys | $mode | $links | $med | $rss | $mem |"
  done
done
rm -rf "$OUT"
