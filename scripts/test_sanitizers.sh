#!/usr/bin/env bash
# Builds dirclust with AddressSanitizer + UndefinedBehaviorSanitizer (-DDIRCLUST_SANITIZE=ON)
# in build-asan/ and runs the fast subset of the tests under it.
#
#   scripts/test_sanitizers.sh           # the fast subset (cold: ~9 min build, ~1 min tests)
#   scripts/test_sanitizers.sh --all     # the whole suite (~4 min of tests on 2 cores)
#   JOBS=1 scripts/test_sanitizers.sh    # build and test parallelism (default: 2)
#
# Embree, TBB, OpenMesh, OpenSubdiv, OpenEXR and OCIO are the system's uninstrumented
# libraries: ASan still checks every access our code makes to memory they own, but not the
# accesses inside them. tests/sanitizers/lsan.supp silences leak reports that originate
# inside those libraries (allocations they keep for the life of the process); see there.
set -euo pipefail
cd "$(dirname "$0")/.."
BUILD_DIR="${BUILD_DIR:-build-asan}"
JOBS="${JOBS:-2}"

# -O1 -g1 (line tables only): ASan's recommended optimisation level, and about 2.5x cheaper
# to compile than RelWithDebInfo's -O2 -g, which dominated the run (a cold -O2 -g build took
# 35 min on 2 shared cores); reports still carry function names, files and lines.
cmake -S . -B "$BUILD_DIR" -DCMAKE_BUILD_TYPE=RelWithDebInfo -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O1 -g1 -DNDEBUG" \
  -DDIRCLUST_SANITIZE=ON -DDIRCLUST_BUILD_BENCH=OFF -DDIRCLUST_FUZZ=OFF >/dev/null
if [ "${1:-}" = "--all" ]; then
  cmake --build "$BUILD_DIR" -j"$JOBS"
else
  # Only what the fast subset runs: the five test binaries and the CLI they drive.
  cmake --build "$BUILD_DIR" -j"$JOBS" --target core_tests importers_tests exporters_tests \
    validate_tests cli_tests dirclust_cli
fi

# exitcode=86: a sanitizer report in a dirclust child process (the CLI tests run the binary)
# must not look like exit status 1, a user error the tests expect.
export ASAN_OPTIONS="detect_leaks=1:exitcode=86:abort_on_error=0:strict_string_checks=1:detect_stack_use_after_return=1:check_initialization_order=1"
export UBSAN_OPTIONS="halt_on_error=1:print_stacktrace=1:exitcode=86"
export LSAN_OPTIONS="suppressions=$PWD/tests/sanitizers/lsan.supp:print_suppressions=0"

# The fast subset, about 60 s on 2 cores (the whole suite: about 240 s, 310 tests): the input
# readers, the bad-input matrix through the CLI, the fuzz regressions, the core math and the
# small solves (SH, BRDFs, form factors, lights, Solver, refinement, energy), the final
# gather's small closed forms and determinism, solution files and compare.
# Left to --all: validate (POV-Ray, Chromium), the Monte Carlo reference, stability sweeps,
# furnaces, determinism and interrupt runs, convert, exporters' renders.
FAST='^(SceneJson|MeshIo|Subdivision|SubdivisionErrors|UsdReader|UsdReaderErrors|UsdRoundTrip|UsdInScene|FuzzRegression|BadInput|BadInput/BadFlags|Sh|Brdf|FormFactor|Light|FacesCsv|Solver|Seeds/Refinement|EnergyTest|SolutionIo|Compare)\.|^FinalGather\.(PointLight|SquareOccluder|ResultsAre|Options)'
if [ "${1:-}" = "--all" ]; then
  ctest --test-dir "$BUILD_DIR" --output-on-failure -j"$JOBS"
else
  ctest --test-dir "$BUILD_DIR" --output-on-failure -j"$JOBS" -R "$FAST"
fi
