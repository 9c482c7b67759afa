#!/usr/bin/env bash
# Localizes one recorded run directory (frames.jsonl, odom.jsonl, a start pose) into
# OUT/fused.jsonl. Stateless per run, so batch engines (GNU parallel, Slurm) can scale it.
#   bash examples/localize-run.sh RUN_DIR CALIB_JSON OUT_DIR START_POSE
set -euo pipefail
run=$1 calib=$2 out=$3 start=$4
mkdir -p "$out"
tilematch --calib "$calib" --odom "$run/odom.jsonl" --start "$start" "$run/frames.jsonl" \
  | tilecred > "$out/measurements.jsonl"
truth=()
[ -f "$run/truth.jsonl" ] && truth=(--truth "$run/truth.jsonl" --report "$out/report.json")
tilefuse --odom "$run/odom.jsonl" --start "$start" "${truth[@]}" "$out/measurements.jsonl" > "$out/fused.jsonl"
