#!/usr/bin/env bash
# Regenerates share/tileloc/credibility.json, the shipped credibility thresholds and variances:
# tilesim runs of every preset with seeds 2 and 3 (the benchmark's own runs use seed 1, so its
# numbers are never measured on the data the shipped file was learned from), matched with
# tilematch's defaults, labelled by their world error, then `tilecred learn`. Good = within 1/2 in
# and 0.5 deg; bad = beyond 1 in or 1 deg; in between is the marginal zone, which the thresholds
# need not separate. When it was chosen, four of 520 frames whose heading was 0.55-0.86 deg off
# had theta credibilities in the middle of the good ones, and the only threshold excluding them
# trusted 19 of 514 good frames. On today's 852 samples the strict labels (bad = beyond 1/2 in and
# 0.5 deg) trust as many good frames (833 / 837 / 842 of 843 / 847 / 849), with a tighter theta
# contrast_min (1.17 instead of 1.09); the marginal zone is kept, the filter having its own gate
# for the rare marginal measurement. Takes a few minutes on two cores.
#   bash bench/learn_shipped_credibility.sh [BUILD_DIR]      (default <src>/build-bench)
# Environment: LEARN_SCRATCH=DIR keeps the runs there (default a temporary directory).
set -euo pipefail
SRC=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
BUILD=${1:-$SRC/build-bench}
[[ -f $BUILD/CMakeCache.txt ]] || cmake -S "$SRC" -B "$BUILD" -DCMAKE_BUILD_TYPE=Release >&2
cmake --build "$BUILD" -j2 --target tilesim tilematch tilecred bench_accuracy >&2
export PATH=$BUILD/bin:$PATH TILELOC_SHARE=$SRC/share/tileloc
for c in jq; do command -v "$c" >/dev/null || { echo "learn_shipped_credibility.sh: needs $c" >&2; exit 1; }; done
if [[ -n ${LEARN_SCRATCH:-} ]]; then S=$LEARN_SCRATCH; mkdir -p "$S"; else S=$(mktemp -d); trap 'rm -rf "$S"' EXIT; fi
# shellcheck source=bench/lib.sh
source "$SRC/bench/lib.sh"
# The tracked runs (loop, straight) are matched as the benchmark matches them: with an odometry
# error model learned once, here on the seed-2 loop (tilefuse --learn-noise), so that their
# priors carry the covariance the tracked thresholds are learned under.
[[ -f $S/s2/loop/truth.jsonl ]] || render_preset loop:-1 "$S/s2/loop" 1 --seed 2 -q
tilefuse --odom "$S/s2/loop/odom.jsonl" --truth "$S/s2/loop/truth.jsonl" --learn-noise "$S/noise.json" --segment 1s -q
export TRACK_NOISE=$S/noise.json
pairs=()
for seed in 2 3; do
  for pf in "${BENCH_PRESETS[@]}"; do
    p=${pf%%:*} r=$S/s$seed/$p
    [[ -f $r/truth.jsonl ]] || render_preset "$pf" "$r" 1 --seed "$seed" -q
    tilematch_run "$r" "$r/match.jsonl" -q
    pairs+=("$r/match.jsonl" "$r/truth.jsonl")
  done
done
"$BUILD/bench/bench_accuracy" merge "$S/train.jsonl" "$S/truth.jsonl" "${pairs[@]}"
tilecred learn --world-error --bad-position 1in --bad-heading 1deg --truth "$S/truth.jsonl" -o "$SRC/share/tileloc/credibility.json" \
  --report "$S/report.json" "$S/train.jsonl"
jq -c '.axes | to_entries[] | {axis: .key, good: .value.good, bad: .value.bad, confusion: .value.confusion, notes: .value.notes}' "$S/report.json" >&2
