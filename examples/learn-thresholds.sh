#!/usr/bin/env bash
# Learning credibility thresholds for a new floor from a static test, as the thesis did: the
# robot stands still at a known pose while the floor is shown clean, with wood strips along x and
# along y, and under a shaken tarp; every measurement is labelled good or bad by its true error and
# thresholds are chosen so that no bad one is trusted.
#   bash examples/learn-thresholds.sh [OUT_DIR]
# Environment: LEARN_FRAMES=N frames of the static test (default: the preset's).
set -euo pipefail
out=${1:-learn-out}
mkdir -p "$out"
frames_opt=()
[ -n "${LEARN_FRAMES:-}" ] && frames_opt=(--frames "$LEARN_FRAMES")

tilesim --preset static --out "$out/static" "${frames_opt[@]}"
# Localize every frame (in-process plan + match through the calibration; priors ride in records).
tilematch --calib "$out/static/calib-exact.json" "$out/static/frames.jsonl" > "$out/matches.jsonl"
# Learn: thresholds and variances from the truth; histograms and scatter plots as SVG.
tilecred learn --truth "$out/static/truth.jsonl" --output "$out/credibility.json" \
  --plot-dir "$out/plots" --report "$out/confusion.json" "$out/matches.jsonl"
# Use them: trusted axes get the learned variances, the rest are marked for tilefuse to skip.
tilecred --params "$out/credibility.json" "$out/matches.jsonl" > "$out/cred.jsonl"
echo "thresholds: $out/credibility.json; confusion table: $out/confusion.json; plots: $out/plots/" >&2
