#!/usr/bin/env bash
# Installs the Debian packages that are missing (when we can: root or sudo), then configures and
# builds tileloc into ${TILELOC_BUILD:-build}. Sourced or run by examples/demo.sh, tests/run.sh
# and .ci/run.
set -euo pipefail
src=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
build=${TILELOC_BUILD:-$src/build}

mapfile -t pkgs < <(grep -v '^#' "$src/.ci/packages" | grep -v '^$')
missing=()
for p in "${pkgs[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -gt 0 ]; then
  if [ "$(id -u)" -eq 0 ]; then sudo=""; elif command -v sudo >/dev/null && sudo -n true 2>/dev/null; then sudo="sudo"; else sudo=none; fi
  if [ "$sudo" = none ]; then
    echo "tileloc: missing Debian packages: ${missing[*]}" >&2
    echo "tileloc: install them with: sudo apt-get install -y ${missing[*]}" >&2
    exit 5
  fi
  echo "tileloc: installing ${missing[*]}" >&2
  $sudo apt-get update -qq >&2
  DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq "${missing[@]}" >&2
fi

jobs=$(nproc 2>/dev/null || echo 2)
cmake -S "$src" -B "$build" -DCMAKE_BUILD_TYPE=Release ${TILELOC_CMAKE_ARGS:-} >&2
cmake --build "$build" -j"$jobs" >&2
