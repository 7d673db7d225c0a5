#!/usr/bin/env bash
# Size sweep: cubes in a room (dirclust_make_scene) from 1k polygons up to
# MAX_POLYGONS (default 1M) at fixed ε, for directional clustering with immediate push and
# with stored incoming light, isotropic clustering, and (up to 4k polygons, where it is
# still affordable) no clustering. Prints Markdown and writes bench/results/sweep.csv.
#   Usage: bench/sweep.sh [MAX_POLYGONS] [EPSILON]
# Environment: BUILD_DIR (default build), SWEEP_CSV (default bench/results/sweep.csv).
# Times: `solver` is the solver's own wall time (report timing_s.solver_total), `wall` the
# whole command (load, build, solve, write). Memory: peak RSS of the process.
set -euo pipefail
cd "$(dirname "$0")/.."
MAX="${1:-1000000}"
EPS="${2:-1e-3}"
BUILD_DIR="${BUILD_DIR:-build}"
BIN="$BUILD_DIR/bin/dirclust"
GEN="$BUILD_DIR/bin/dirclust_make_scene"
CSV="${SWEEP_CSV:-bench/results/sweep.csv}"
mkdir -p "$(dirname "$CSV")"
WORK=$(mktemp -d)
trap 'rm -rf "$WORK"' EXIT

source bench/report_value.sh

echo "polygons,mode,epsilon,links,elements,solver_s,wall_s,peak_rss_bytes,solver_bytes" > "$CSV"
echo "| polygons | mode | links | links/polygon | solver (s) | wall (s) | µs/polygon (wall) | peak RSS (MiB) | bytes/polygon (RSS) |"
echo "|---|---|---|---|---|---|---|---|---|"
for n in 1000 4000 16000 64000 250000 1000000; do
  [ "$n" -gt "$MAX" ] && break
  mkdir -p "$WORK/$n"
  polys=$("$GEN" "$n" "$WORK/$n/scene.json")
  for mode in directional directional-stored isotropic none; do
    if [ "$mode" = none ] && [ "$n" -gt 4000 ]; then continue; fi
    case "$mode" in
      directional-stored) flags=(--clustering directional --gather stored) ;;
      *) flags=(--clustering "$mode") ;;
    esac
    out="$WORK/$n/$mode"
    start=$(date +%s.%N)
    "$BIN" solve "$WORK/$n/scene.json" --out "$out" "${flags[@]}" --epsilon "$EPS" --no-exports --quiet
    end=$(date +%s.%N)
    R="$out/report.json"
    links=$(value links "$R")
    elems=$(value elements "$R")
    t=$(value solver_total "$R")
    wall=$(awk -v a="$start" -v b="$end" 'BEGIN{printf "%.3f", b - a}')
    rss=$(value peak_rss "$R")
    mem=$(value solver "$R")
    echo "$polys,$mode,$EPS,$links,$elems,$t,$wall,$rss,$mem" >> "$CSV"
    awk -v p="$polys" -v m="$mode" -v l="$links" -v t="$t" -v w="$wall" -v r="$rss" \
      'BEGIN{printf "| %d | %s | %d | %.1f | %.2f | %.2f | %.1f | %.0f | %.0f |\n", p, m, l, l/p, t, w, 1e6*w/p, r/1048576, r/p}'
    rm -rf "$out"
  done
  rm -rf "$WORK/$n"
done
