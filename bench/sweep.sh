#!/usr/bin/env bash
# Size sweep: cubes in a room from 1k polygons up (default to 250k) at fixed ε, for
# directional, isotropic and (up to 4k polygons) no clustering. Prints Markdown and writes
# bench/results/sweep.csv.  Usage: bench/sweep.sh [MAX_POLYGONS] [EPSILON]
# Environment: BUILD_DIR (default build), SWEEP_CSV (default bench/results/sweep.csv).
set -euo pipefail
cd "$(dirname "$0")/.."
MAX="${1:-250000}"
EPS="${2:-1e-3}"
BUILD_DIR="${BUILD_DIR:-build}"
BIN="$BUILD_DIR/bin/dirclust"
GEN="$BUILD_DIR/bin/dirclust_make_scene"
CSV="${SWEEP_CSV:-bench/results/sweep.csv}"
mkdir -p "$(dirname "$CSV")"
WORK=$(mktemp -d)
echo "polygons,clustering,epsilon,links,elements,time_s,peak_rss_bytes,solver_bytes" > "$CSV"
echo "| polygons | clustering | links | links/polygon | time (s) | µs/polygon | peak RSS (MiB) |"
echo "|---|---|---|---|---|---|---|"
for n in 1000 4000 16000 64000 250000 1000000; do
  [ "$n" -gt "$MAX" ] && break
  mkdir -p "$WORK/$n"
  polys=$("$GEN" "$n" "$WORK/$n/scene.json")
  for mode in directional isotropic none; do
    if [ "$mode" = none ] && [ "$n" -gt 4000 ]; then continue; fi
    "$BIN" solve "$WORK/$n/scene.json" --out "$WORK/$n/$mode" --clustering "$mode" --epsilon "$EPS" --no-exports --quiet
    R="$WORK/$n/$mode/report.json"
    links=$(grep -o '"links": [0-9]*' "$R" | head -1 | awk '{print $2}')
    elems=$(grep -o '"elements": [0-9]*' "$R" | head -1 | awk '{print $2}')
    t=$(grep -o '"solver_total": [0-9.e+-]*' "$R" | awk '{print $2}')
    # First match: memory_bytes.peak_rss / .solver (per_polygon repeats the keys further down).
    rss=$(grep -o '"peak_rss": [0-9]*' "$R" | head -1 | awk '{print $2}')
    mem=$(grep -o '"solver": [0-9]*' "$R" | head -1 | awk '{print $2}')
    echo "$polys,$mode,$EPS,$links,$elems,$t,$rss,$mem" >> "$CSV"
    awk -v p="$polys" -v m="$mode" -v l="$links" -v t="$t" -v r="$rss" 'BEGIN{printf "| %d | %s | %d | %.1f | %.2f | %.1f | %.0f |\n", p, m, l, l/p, t, 1e6*t/p, r/1048576}'
  done
done
rm -rf "$WORK"
