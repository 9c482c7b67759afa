#!/usr/bin/env bash
# A short, bounded libFuzzer run of every target (clang from Debian) on the fixed seed corpus in
# tests/fuzz/corpus/<target>; new inputs go to a scratch directory, the committed corpus stays as
# it is. Longer runs: FUZZ_SECONDS=3600 bash .ci/fuzz.sh
set -euo pipefail
src=$(cd "$(dirname "$0")/.." && pwd)
build=${TILELOC_FUZZ_BUILD:-$src/build-fuzz}
seconds=${FUZZ_SECONDS:-10}
command -v clang++ >/dev/null || { echo "fuzz: clang++ missing (Debian package clang)" >&2; exit 5; }
CXX=clang++ cmake -S "$src" -B "$build" -DCMAKE_BUILD_TYPE=RelWithDebInfo -DTILELOC_FUZZ=ON \
  -DTILELOC_SANITIZE=ON -DTILELOC_BUILD_TESTS=OFF -DTILELOC_BUILD_BENCH=OFF >&2
cmake --build "$build" -j"$(nproc 2>/dev/null || echo 2)" >&2
for exe in "$build"/fuzz/fuzz_*; do
  name=$(basename "$exe"); corpus=$src/tests/fuzz/corpus/${name#fuzz_}
  scratch=$(mktemp -d); mkdir -p "$corpus"
  echo "fuzz: $name for ${seconds}s" >&2
  "$exe" -seed=1 -max_total_time="$seconds" -rss_limit_mb=2048 -artifact_prefix="$scratch/" \
    "$scratch" "$corpus" >"$scratch/log" 2>&1 || { tail -40 "$scratch/log" >&2; echo "fuzz: $name FAILED; crash input in $scratch" >&2; exit 1; }
  tail -1 "$scratch/log" >&2
  rm -rf "$scratch"
done
