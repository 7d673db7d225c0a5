#!/usr/bin/env bash
# Lightmap atlas figures (docs/lightmaps.md): for the 96k-polygon cube scene
# (dirclust_make_scene 96000) and a 28k-triangle closed smooth mesh without UVs
# (dirclust_make_scene --blob 28000), each solved at default settings RUNS times: pages,
# charts, utilization, the solver's time, the export's (final gather excluded) and the
# gather's, medians; the size of lightmaps/ and of the whole output directory. With
# povray on PATH, the blob's baked scene.pov (textured with its atlas page) is rendered to
# OUT/blob-pov.png for looking at seams.
# Usage: bench/lightmaps.sh [RUNS]  (default 3). Prints Markdown.
# Environment: BUILD_DIR (default build), OUT (default a temporary directory, removed).
set -euo pipefail
cd "$(dirname "$0")/.."
RUNS="${1:-3}"
BIN="${BUILD_DIR:-build}/bin"
KEEP="${OUT:-}"
OUT="${OUT:-$(mktemp -d)}"
[ -n "$KEEP" ] || trap 'rm -rf "$OUT"' EXIT
mkdir -p "$OUT/cubes" "$OUT/blob"
median() { sort -g | awk '{a[NR]=$1} END {print a[int((NR+1)/2)]}'; }

"$BIN/dirclust_make_scene" 96000 "$OUT/cubes/scene.json" >/dev/null
"$BIN/dirclust_make_scene" --blob 28000 "$OUT/blob/scene.json" >/dev/null

echo "| scene | pages | charts | texels | utilization | solver (s) | export (s) | export / solver | final gather (s) | lightmaps/ | output dir |"
echo "|---|---|---|---|---|---|---|---|---|---|---|"
for scene in cubes blob; do
  solver=() export=() gather=()
  for run in $(seq "$RUNS"); do
    dir="$OUT/$scene/out$run"
    rm -rf "$dir"
    "$BIN/dirclust" -q solve "$OUT/$scene/scene.json" --out "$dir"
    t=$(python3 -c 'import json,sys; t=json.load(open(sys.argv[1]))["timing_s"]; print(t["solver_total"], t["export"], t["final_gather"])' "$dir/report.json")
    read -r s e g <<<"$t"
    solver+=("$s"); export+=("$e"); gather+=("$g")
  done
  r="$dir/report.json"
  ms=$(printf '%s\n' "${solver[@]}" | median)
  me=$(printf '%s\n' "${export[@]}" | median)
  mg=$(printf '%s\n' "${gather[@]}" | median)
  python3 - "$r" "$ms" "$me" "$mg" "$(du -sh "$dir/lightmaps" | cut -f1)" "$(du -sh "$dir" | cut -f1)" "$scene" <<'EOF'
import json, sys
r = json.load(open(sys.argv[1]))["lightmaps"]
ms, me, mg = (float(x) for x in sys.argv[2:5])
print(f"| {sys.argv[7]} | {r['pages']} | {r['charts']} | {r['texels']} | {r['utilization']:.2f} | {ms:.1f} | {me:.1f} | {me / ms:.0%} | {mg:.1f} | {sys.argv[5]} | {sys.argv[6]} |")
EOF
done

if command -v povray >/dev/null; then
  dir="$OUT/blob/out1"
  (cd "$dir" && povray +Iscene.pov +O"$OUT/blob-pov.png" +W512 +H384 +A0.0 +AM1 +R3 -D -V -GA >/dev/null 2>&1) &&
    echo && echo "POV-Ray render of the blob's baked scene.pov: $OUT/blob-pov.png"
fi
