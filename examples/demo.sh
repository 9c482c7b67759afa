#!/usr/bin/env bash
# The main job: build tileloc (installing missing Debian packages first) and run the whole
# pipeline on a simulated hallway run: prints an accuracy/speed summary and names the pictures.
#   bash examples/demo.sh [OUT_DIR]      (default: out/demo)
set -euo pipefail
src=$(cd "$(dirname "$0")/.." && pwd)
bash "$src/.ci/build.sh"
export PATH="${TILELOC_BUILD:-$src/build}/bin:$PATH"
exec bash "$src/examples/quickstart.sh" "${1:-$src/out/demo}"
