#!/usr/bin/env bash
# A short, bounded libFuzzer run of every target (clang from Debian) on the fixed seed corpus in
# tests/fuzz/corpus/<target>; new inputs go to a scratch directory, the committed corpus stays as
# it is. Uses the sanitizer build of .ci/sanitize.sh (built here if missing).
#   FUZZ_SECONDS   seconds per target (default 12: about a minute for the five)
#   Longer runs:   FUZZ_SECONDS=3600 bash .ci/fuzz.sh   (or one target by hand:
#                  build-asan/fuzz/fuzz_picks -max_total_time=3600 tests/fuzz/corpus/picks)
set -euo pipefail
src=$(cd "$(dirname "$0")/.." && pwd)
build=${TILELOC_ASAN_BUILD:-$src/build-asan}
seconds=${FUZZ_SECONDS:-12}
command -v clang++ >/dev/null || { echo "fuzz: clang++ missing (Debian packages clang, libclang-rt-14-dev)" >&2; exit 5; }
TILELOC_SANITIZE_BUILD_ONLY=1 bash "$src/.ci/sanitize.sh"
shopt -s nullglob
targets=("$build"/fuzz/fuzz_*)
[ ${#targets[@]} -gt 0 ] || { echo "fuzz: no targets built in $build/fuzz" >&2; exit 1; }
for exe in "${targets[@]}"; do
  name=$(basename "$exe"); corpus=$src/tests/fuzz/corpus/${name#fuzz_}
  [ -d "$corpus" ] || { echo "fuzz: no seed corpus $corpus" >&2; exit 1; }
  scratch=$(mktemp -d)
  echo "fuzz: $name for ${seconds}s" >&2
  ASAN_OPTIONS=detect_leaks=1 "$exe" -seed=1 -max_total_time="$seconds" -timeout=10 -rss_limit_mb=2048 \
    -malloc_limit_mb=1024 -artifact_prefix="$scratch/" "$scratch" "$corpus" >"$scratch/log" 2>&1 \
    || { tail -40 "$scratch/log" >&2; echo "fuzz: $name FAILED; crash input in $scratch" >&2; exit 1; }
  grep -E "^Done [0-9]+ runs" "$scratch/log" | tail -n 1 >&2 || true
  rm -rf "$scratch"
done
