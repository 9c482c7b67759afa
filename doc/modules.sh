#!/usr/bin/env bash
# Draws the library's stage graph (doc/modules.svg) from CMake's own view of the targets:
#   bash doc/modules.sh BUILD_DIR      (needs Graphviz's dot)
set -euo pipefail
src=$(cd "$(dirname "$0")/.." && pwd)
build=${1:?usage: modules.sh BUILD_DIR}
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
cp "$src/doc/CMakeGraphVizOptions.cmake" "$build/CMakeGraphVizOptions.cmake"
cmake --graphviz="$tmp/modules.dot" "$build" >/dev/null
# the legend explains shapes that the graph does not use
python3 - "$tmp/modules.dot" <<'PY'
import re, sys
p = sys.argv[1]; s = open(p).read()
s = re.sub(r'subgraph clusterLegend \{.*?\n\}\n', '', s, flags=re.S)
s = s.replace('digraph "tileloc" {', 'digraph "tileloc" {\n  rankdir = "BT";', 1)
open(p, 'w').write(s)
PY
# tred: only the edges that no longer path implies, so that the layers show
tred "$tmp/modules.dot" | dot -Tsvg -o "$src/doc/modules.svg"
echo "wrote $src/doc/modules.svg" >&2
