#!/usr/bin/env bash
# Quickstart: simulate a hallway run, calibrate the camera from simulated snapshots, localize
# every frame, gate by credibility, fuse with odometry, and plot the trajectory.
#   bash examples/quickstart.sh [OUT_DIR]
# Environment: QUICKSTART_FRAMES=N renders only N frames of the loop (for a quick try).
# Needs the tileloc tools on PATH (examples/demo.sh builds them and sets PATH).
set -euo pipefail
out=${1:-quickstart-out}
mkdir -p "$out"
frames_opt=()
[ -n "${QUICKSTART_FRAMES:-}" ] && frames_opt=(--frames "$QUICKSTART_FRAMES")

echo "== 1. simulate: a ~50 m hallway loop, and 10 calibration snapshots" >&2
tilesim --preset loop --out "$out/run" "${frames_opt[@]}"
tilesim --preset calib --out "$out/snapshots"

echo "== 2. calibrate: picks -> floor table (checked against the true camera)" >&2
tilecalib build --picks "$out/snapshots/picks.jsonl" --out "$out/calib.json" \
  --truth "$out/snapshots/camera.json" --report "$out/calib-report.json" --error-map "$out/calib-error.png"

echo "== 3. localize: edges -> plan view -> mod-space match -> credibility -> fusion" >&2
# The robot's start pose is known (it is where the run began); odometry carries the prior.
start=$(grep -m1 '"kind":"frame"' "$out/run/truth.jsonl" |
        sed -E 's/.*"x":([^,]+),"y":([^,]+),"theta":([^,}]+).*/\1,\2,\3/')
tileplan --calib "$out/calib.json" --save-plan "$out/plan" "$out/run/frames.jsonl" \
  | tilematch --root "$out/run" --odom "$out/run/odom.jsonl" --start "$start" --overlay "$out/overlay" \
  | tilecred \
  | tee "$out/measurements.jsonl" \
  | tilefuse --odom "$out/run/odom.jsonl" --start "$start" --truth "$out/run/truth.jsonl" \
      --plot "$out/trajectory.svg" --report "$out/fuse-report.json" > "$out/fused.jsonl"

echo "== summary"
python3 "$(dirname "$0")/summarize.py" "$out/measurements.jsonl" "$out/run/truth.jsonl" "$out/fuse-report.json"
echo "== results" >&2
echo "fused poses:      $out/fused.jsonl" >&2
echo "trajectory plot:  $out/trajectory.svg" >&2
echo "overlays:         $out/overlay/" >&2
echo "calibration:      $out/calib.json (error map $out/calib-error.png)" >&2
