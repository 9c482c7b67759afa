#!/usr/bin/env bash
# Capture to fused pose in one pipe. With a camera: tilecap reads it (IEEE-1394 by default, or
# SOURCE=v4l2); without one, the same pipe runs on a replayed recording (as a live camera would,
# paced with --realtime when REALTIME=1).
#   bash examples/live-pipe.sh CALIB_JSON ODOM_JSONL START_POSE [RECORDED_FRAMES_JSONL] > fused.jsonl
set -euo pipefail
calib=$1 odom=$2 start=$3 recorded=${4:-}
work=$(mktemp -d); trap 'rm -rf "$work"' EXIT
if [ -n "$recorded" ]; then
  src=(--replay "$recorded"); [ "${REALTIME:-0}" = 1 ] && src+=(--realtime)
else
  src=(--source "${SOURCE:-dc1394}" --out-dir "$work/frames")
fi
tilecap "${src[@]}" \
  | tileplan --calib "$calib" --save-plan "$work/plan" \
  | tilematch --odom "$odom" --start "$start" \
  | tilecred \
  | tilefuse --odom "$odom" --start "$start"
