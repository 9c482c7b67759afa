#!/usr/bin/env bash
# Builds tileloc (installing missing Debian packages first) and runs the whole test suite.
set -euo pipefail
src=$(cd "$(dirname "$0")/.." && pwd)
bash "$src/.ci/build.sh"
build=${TILELOC_BUILD:-$src/build}
ctest --test-dir "$build" -j"$(nproc 2>/dev/null || echo 2)" --output-on-failure "$@"
