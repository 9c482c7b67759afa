#!/usr/bin/env bash
# The whole test suite again under AddressSanitizer + UndefinedBehaviorSanitizer.
set -euo pipefail
src=$(cd "$(dirname "$0")/.." && pwd)
build=${TILELOC_ASAN_BUILD:-$src/build-asan}
cmake -S "$src" -B "$build" -DCMAKE_BUILD_TYPE=RelWithDebInfo -DTILELOC_SANITIZE=ON -DTILELOC_BUILD_BENCH=OFF >&2
cmake --build "$build" -j"$(nproc 2>/dev/null || echo 2)" >&2
export ASAN_OPTIONS=${ASAN_OPTIONS:-detect_leaks=1:abort_on_error=1:strict_string_checks=1}
export UBSAN_OPTIONS=${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1}
ctest --test-dir "$build" -j"$(nproc 2>/dev/null || echo 2)" --output-on-failure "$@"
