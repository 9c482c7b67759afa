#!/usr/bin/env bash
# The whole test suite again under AddressSanitizer + UndefinedBehaviorSanitizer (LeakSanitizer
# included). One build serves this and the fuzz run (.ci/fuzz.sh): clang when present (then the
# libFuzzer targets are built too), else the default compiler without them.
# Every sanitizer report goes to a log file as well, so a report from a tool whose exit status a
# test does not look at (a pipe, a background job) still fails this step.
#   TILELOC_ASAN_BUILD  build directory (default build-asan)
#   TILELOC_JOBS        parallel compile and test jobs (default: the number of cores, at most 2)
# Extra arguments go to ctest (e.g. -R tilefuse).
set -euo pipefail
src=$(cd "$(dirname "$0")/.." && pwd)
build=${TILELOC_ASAN_BUILD:-$src/build-asan}
cores=$(nproc 2>/dev/null || echo 2)
jobs=${TILELOC_JOBS:-$(( cores < 2 ? cores : 2 ))}
if command -v clang++ >/dev/null; then
  export CXX=clang++
  fuzz=ON
else
  fuzz=OFF
fi
cmake -S "$src" -B "$build" -DCMAKE_BUILD_TYPE=RelWithDebInfo -DTILELOC_SANITIZE=ON -DTILELOC_FUZZ=$fuzz \
  -DTILELOC_BUILD_TESTS=ON -DTILELOC_BUILD_BENCH=OFF >&2
cmake --build "$build" -j"$jobs" >&2
[ "${TILELOC_SANITIZE_BUILD_ONLY:-0}" = 1 ] && exit 0

logs=$build/sanitizer-logs
rm -rf "$logs"
mkdir -p "$logs"
export ASAN_OPTIONS=${ASAN_OPTIONS:-detect_leaks=1:abort_on_error=1:strict_string_checks=1:log_path=$logs/asan}
export UBSAN_OPTIONS=${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1:log_path=$logs/ubsan}
# Tests that size their data by this (the million-record stream) use a smaller one: the point
# under the sanitizers is memory errors, not volume.
export TILELOC_SANITIZED=1
start=$(date +%s)
status=0
ctest --test-dir "$build" -j"$jobs" --output-on-failure "$@" || status=$?
echo "sanitize: ctest took $(( $(date +%s) - start )) s" >&2
if compgen -G "$logs/*" >/dev/null; then
  for f in "$logs"/*; do echo "== $f" >&2; head -60 "$f" >&2; done
  echo "sanitize: sanitizer reports in $logs" >&2
  exit 1
fi
exit "$status"
