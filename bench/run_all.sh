#!/usr/bin/env bash
# Every benchmark in one command: builds (Release, with the benchmarks), runs the Google
# Benchmark kernels (5 repetitions, medians), the size sweep and the paper's table, and
# writes into the results directory:
#   kernels.json   Google Benchmark JSON (aggregates: mean, median, stddev, cv), machine in "context"
#   kernels.md     median real and CPU time, items/s and the spread (cv) per kernel
#   sweep.md, sweep.csv, paper_table.md, machine.txt
# Each Markdown file starts with the machine (date, nproc, CPU model, load, commit).
#
# Usage: bench/run_all.sh [--quick]
#   --quick   short kernel runs (0.05 s per repetition), the sweep to 1k polygons only, the
#             paper's table once and without cubes/none (227 s, 2.9 GiB); results go to
#             bench/results/quick/ (ignored by git) so the committed figures stay as they are.
# Environment: BUILD_DIR (default build), RESULTS_DIR (default bench/results, or
# bench/results/quick with --quick), SWEEP_MAX (default 1000000; 1000 with --quick),
# SWEEP_EPSILON (1e-3), PAPER_RUNS (3; 1 with --quick), PAPER_TABLE_SKIP (e.g. "cubes:none",
# 227 s a run), BENCH_FILTER (regex, default all).
set -euo pipefail
cd "$(dirname "$0")/.."

QUICK=0
for arg in "$@"; do
  case "$arg" in
    --quick) QUICK=1 ;;
    -h|--help) awk 'NR > 1 && !/^#/ { exit } NR > 1 { sub(/^# ?/, ""); print }' "$0"; exit 0 ;;
    *) echo "run_all.sh: unknown argument '$arg' (usage: bench/run_all.sh [--quick])" >&2; exit 1 ;;
  esac
done

export BUILD_DIR="${BUILD_DIR:-build}"
if [ "$QUICK" = 1 ]; then
  RESULTS_DIR="${RESULTS_DIR:-bench/results/quick}"
  SWEEP_MAX="${SWEEP_MAX:-1000}"
  PAPER_RUNS="${PAPER_RUNS:-1}"
  PAPER_SKIP="cubes:none"
  MIN_TIME=(--benchmark_min_time=0.05)
  MODE=quick
else
  RESULTS_DIR="${RESULTS_DIR:-bench/results}"
  SWEEP_MAX="${SWEEP_MAX:-1000000}"
  PAPER_RUNS="${PAPER_RUNS:-3}"
  PAPER_SKIP="${PAPER_TABLE_SKIP:-}"
  MIN_TIME=()
  MODE=full
fi
SWEEP_EPSILON="${SWEEP_EPSILON:-1e-3}"
mkdir -p "$RESULTS_DIR"

cpu_model() {
  local m
  m=$(grep -m1 -E '^(model name|Model|cpu model|Processor)[[:space:]]*:' /proc/cpuinfo 2>/dev/null | cut -d: -f2- | sed 's/^ *//') || true
  echo "${m:-unknown}"
}
commit() {
  if git rev-parse --short HEAD >/dev/null 2>&1; then
    local c
    c=$(git rev-parse --short HEAD)
    # Its own outputs (bench/results) do not count: a run rewrites them; nor does
    # documentation (docs/, *.md), which cannot change what is measured.
    git diff --quiet HEAD -- . ':(exclude)bench/results' ':(exclude)docs' ':(exclude)*.md' 2>/dev/null ||
      c="$c (with uncommitted changes)"
    echo "$c"
  else
    echo "unknown"
  fi
}
load() { cut -d' ' -f1-3 /proc/loadavg 2>/dev/null || echo unknown; }
# Machine block at the top of every output (Markdown list).
machine() {
  echo "- date: $(date -u +%Y-%m-%dT%H:%M:%SZ)"
  echo "- machine: $(nproc) logical CPUs (nproc), $(cpu_model), $(uname -sr)"
  echo "- load average (1/5/15 min) at start: $(load)"
  echo "- commit: $(commit); build: $BUILD_DIR (Release); mode: $MODE"
}
MACHINE=$(machine)
{ echo "# bench/run_all.sh ($MODE)"; echo; echo "$MACHINE"; } > "$RESULTS_DIR/machine.txt"
echo "== bench/run_all.sh ($MODE)"
echo "$MACHINE"
echo

# --- build
mkdir -p "$BUILD_DIR"
echo "== building into $BUILD_DIR (log: $BUILD_DIR/bench-build.log) ..."
if ! bash scripts/build.sh -DDIRCLUST_BUILD_BENCH=ON >"$BUILD_DIR/bench-build.log" 2>&1; then
  tail -n 40 "$BUILD_DIR/bench-build.log"
  echo "run_all.sh: build failed; the full log is $BUILD_DIR/bench-build.log" >&2
  exit 1
fi
for b in dirclust dirclust_bench dirclust_make_scene; do
  [ -x "$BUILD_DIR/bin/$b" ] || { echo "run_all.sh: $BUILD_DIR/bin/$b was not built" >&2; exit 1; }
done
# Smoke test before minutes of benchmarks (a build that raced with source edits can link
# objects compiled against different headers).
SMOKE=$(mktemp -d)
if ! "$BUILD_DIR/bin/dirclust" solve examples/simple/scene.json --out "$SMOKE/out" --no-exports --quiet; then
  rm -rf "$SMOKE"
  echo "run_all.sh: $BUILD_DIR/bin/dirclust cannot solve examples/simple; rebuild ($BUILD_DIR) and retry" >&2
  exit 1
fi
rm -rf "$SMOKE"

# --- kernels
# Google Benchmark's context: cpu_model etc. (commas would split the flag's list).
ctx() { echo "$1" | tr ',=' ';:'; }
CONTEXT="cpu_model=$(ctx "$(cpu_model)"),nproc=$(nproc),commit=$(ctx "$(commit)"),mode=$MODE,load_at_start=$(ctx "$(load)")"
echo
echo "== kernels: $BUILD_DIR/bin/dirclust_bench (5 repetitions, medians) ..."
"$BUILD_DIR/bin/dirclust_bench" --benchmark_repetitions=5 --benchmark_report_aggregates_only=true \
  "${MIN_TIME[@]}" --benchmark_filter="${BENCH_FILTER:-.}" --benchmark_context="$CONTEXT" \
  --benchmark_out="$RESULTS_DIR/kernels.json" --benchmark_out_format=json

# kernels.json → Markdown. Google Benchmark writes one "key": value per line, one object per
# run; the aggregates of a kernel share its run_name.
kernels_md() {
  awk '
    function fmt_rate(v) {
      if (v == "") return "";
      if (v >= 1e9) return sprintf("%.2f G/s", v / 1e9);
      if (v >= 1e6) return sprintf("%.2f M/s", v / 1e6);
      if (v >= 1e3) return sprintf("%.2f k/s", v / 1e3);
      return sprintf("%.2f /s", v);
    }
    function fmt_count(v) { return (v == int(v) && v < 1e12 && v > -1e12) ? sprintf("%d", v) : sprintf("%.4g", v); }
    function fmt_time(v, u) { return (v == "" ? "" : sprintf("%.4g %s", v, u)); }
    function str(line) { sub(/^[^:]*:[ ]*"/, "", line); sub(/",?[ ]*$/, "", line); gsub(/\\"/, "\"", line); return line; }
    function num(line) { sub(/^[^:]*:[ ]*/, "", line); sub(/,?[ ]*$/, "", line); return line + 0; }
    function flush() {
      if (name == "") return;
      if (!(run in seen)) { seen[run] = 1; order[++n] = run; }
      if (error != "") err[run] = error;
      if (agg == "median" || (agg == "" && !(run in rt))) {
        rt[run] = real; ct[run] = cpu; tu[run] = unit; ips[run] = items;
        note[run] = label (label != "" && counters != "" ? "; " : "") counters;
      }
      if (agg == "cv") cv[run] = real;
      name = ""; run = ""; agg = ""; real = ""; cpu = ""; unit = ""; items = ""; label = ""; error = ""; counters = "";
    }
    /"benchmarks": \[/ { inside = 1; next }
    !inside { next }
    /^[ ]*"name":/ { flush(); name = str($0); run = name }
    /^[ ]*"run_name":/ { run = str($0) }
    /^[ ]*"aggregate_name":/ { agg = str($0) }
    /^[ ]*"real_time":/ { real = num($0) }
    /^[ ]*"cpu_time":/ { cpu = num($0) }
    /^[ ]*"time_unit":/ { unit = str($0) }
    /^[ ]*"items_per_second":/ { items = num($0) }
    /^[ ]*"label":/ { label = str($0) }
    /^[ ]*"error_message":/ { error = str($0) }
    # The kernels own counters (rays_per_link, blocked_fraction, leaves, ...) go to the note.
    /^[ ]*"[a-z_]+": -?[0-9.]+(e[-+]?[0-9]+)?,?[ ]*$/ {
      key = $0; sub(/^[ ]*"/, "", key); sub(/".*$/, "", key);
      if (key !~ /^(family_index|per_family_instance_index|repetitions|repetition_index|threads|iterations|real_time|cpu_time|items_per_second|bytes_per_second)$/)
        counters = counters (counters != "" ? ", " : "") key "=" fmt_count(num($0));
    }
    END {
      flush();
      print "| kernel | median time | median CPU time | items/s (median) | cv of time | note |";
      print "|---|---|---|---|---|---|";
      for (i = 1; i <= n; ++i) {
        r = order[i];
        if (r in err) { printf "| `%s` | | | | | not run: %s |\n", r, err[r]; continue; }
        printf "| `%s` | %s | %s | %s | %s | %s |\n", r, fmt_time(rt[r], tu[r]), fmt_time(ct[r], tu[r]),
               fmt_rate(ips[r]), (r in cv ? sprintf("%.1f%%", 100 * cv[r]) : ""), note[r];
        if (r ~ /^BM_EmbreeOccluded/ && ips[r] > ceiling) { ceiling = ips[r]; best = r; }
      }
      if (ceiling > 0) {
        printf "\nRay throughput against the Embree ceiling (best: `%s`, %s, single thread, same segments):\n\n", best, fmt_rate(ceiling);
        for (i = 1; i <= n; ++i)
          if (order[i] ~ /^BM_VisibilityOccluded/ && ips[order[i]] > 0)
            printf "- `%s`: %s = %.0f%% of the ceiling\n", order[i], fmt_rate(ips[order[i]]), 100 * ips[order[i]] / ceiling;
      }
    }' "$1"
}
{
  echo "# Kernels (bench/kernels_bench.cpp, $MODE)"
  echo
  echo "$MACHINE"
  echo "- load average after the kernels: $(load)"
  echo
  echo "Medians of 5 repetitions. items/s is per CPU second for single-threaded kernels and per"
  echo "wall-clock second for \`BM_PushPull\` (a TBB loop); the items are directions, evaluations,"
  echo "links, leaf elements, triangles (build) or rays. Scene: examples/cubes/scene.json."
  echo "(\"library_build_type\": \"debug\" in kernels.json is Debian's libbenchmark, not dirclust.)"
  echo
  kernels_md "$RESULTS_DIR/kernels.json"
} > "$RESULTS_DIR/kernels.md"

# --- size sweep
echo
echo "== size sweep: bench/sweep.sh $SWEEP_MAX $SWEEP_EPSILON ..."
SWEEP_TABLE=$(SWEEP_CSV="$RESULTS_DIR/sweep.csv" bash bench/sweep.sh "$SWEEP_MAX" "$SWEEP_EPSILON")
{
  echo "# Size sweep (bench/sweep.sh $SWEEP_MAX $SWEEP_EPSILON, $MODE)"
  echo
  machine
  echo
  echo "$SWEEP_TABLE"
} > "$RESULTS_DIR/sweep.md"
echo "$SWEEP_TABLE"

# --- the paper's table
echo
echo "== paper's table: bench/paper_table.sh $PAPER_RUNS${PAPER_SKIP:+ (skipping $PAPER_SKIP)} ..."
PAPER_TABLE=$(PAPER_TABLE_SKIP="$PAPER_SKIP" bash bench/paper_table.sh "$PAPER_RUNS")
{
  echo "# The paper's table (bench/paper_table.sh $PAPER_RUNS, $MODE)"
  echo
  machine
  echo
  echo "$PAPER_TABLE"
} > "$RESULTS_DIR/paper_table.md"
echo "$PAPER_TABLE"

echo
echo "== kernels"
tail -n +$(($(grep -n '^| kernel ' "$RESULTS_DIR/kernels.md" | cut -d: -f1))) "$RESULTS_DIR/kernels.md"
echo
echo "== results in $RESULTS_DIR/:"
for f in machine.txt kernels.json kernels.md sweep.md sweep.csv paper_table.md; do
  echo "  $RESULTS_DIR/$f"
done
echo "load average at the end: $(load)"
