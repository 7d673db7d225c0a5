#!/usr/bin/env bash
# Installs the build (build/, or $BUILD_DIR) into a temporary prefix, then configures,
# builds and runs examples/embed against that prefix alone: what find_package(dirclust)
# gives a project outside this tree. Both programs must build (the core, and the
# importers, exporters and validate components) and run; the temporary tree is removed.
set -euo pipefail
cd "$(dirname "$0")/.."
BUILD_DIR="${BUILD_DIR:-build}"
tmp="$(mktemp -d "${TMPDIR:-/tmp}/dirclust-install.XXXXXX")"
trap 'rm -rf "$tmp"' EXIT
cmake --install "$BUILD_DIR" --prefix "$tmp/prefix" >"$tmp/install.log"
echo "install: $(find "$tmp/prefix" -type f | wc -l) files under the prefix"
cmake -S examples/embed -B "$tmp/embed" -DCMAKE_PREFIX_PATH="$tmp/prefix" -DCMAKE_BUILD_TYPE=Release \
  -DCMAKE_FIND_USE_PACKAGE_REGISTRY=OFF >"$tmp/configure.log" 2>&1 || { cat "$tmp/configure.log"; exit 1; }
cmake --build "$tmp/embed" -j"$(nproc)" >"$tmp/build.log" 2>&1 || { cat "$tmp/build.log"; exit 1; }
for program in embed embed_files; do
  [ -x "$tmp/embed/$program" ] || { echo "examples/embed: $program was not built" >&2; cat "$tmp/configure.log"; exit 1; }
done
"$tmp/embed/embed"
"$tmp/embed/embed_files" examples/simple/scene.json "$tmp/faces.csv"
echo "examples/embed: built and ran against the installed package"
