#!/usr/bin/env bash
# Quickstart: simulate a hallway run, calibrate the camera from simulated snapshots and the
# odometry's error model from a separate drive with known poses, localize every frame, gate by
# credibility (and, tracked, by the prior), fuse with odometry, and plot the trajectory.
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

echo "== 3. odometry: its error model, from another drive around the loop with known poses" >&2
# (10 frames over the whole loop: only the odometry and the truth are used). Stretches of one
# frame interval of the run, the gap the model bridges between measurements.
tilesim --preset loop --seed 2 --rate 0.1 --frames 10 --out "$out/odometry-drive" -q
interval=$(python3 -c "import json,sys; print(1.0 / json.load(open(sys.argv[1]))['rate'])" "$out/run/run.json")
tilefuse --odom "$out/odometry-drive/odom.jsonl" --truth "$out/odometry-drive/truth.jsonl" \
  --learn-noise "$out/odometry-noise.json" --segment "${interval}s"

echo "== 4. localize: edges -> plan view -> mod-space match -> credibility -> fusion" >&2
# The robot's start pose is known (it is where the run began); odometry carries the prior.
start=$(grep -m1 '"kind":"frame"' "$out/run/truth.jsonl" |
        sed -E 's/.*"x":([^,]+),"y":([^,]+),"theta":([^,}]+).*/\1,\2,\3/')
tileplan --calib "$out/calib.json" --save-plan "$out/plan" "$out/run/frames.jsonl" \
  | tilematch --root "$out/run" --odom "$out/run/odom.jsonl" --start "$start" --noise "$out/odometry-noise.json" \
      --overlay "$out/overlay" \
  | tilecred \
  | tee "$out/measurements.jsonl" \
  | tilefuse --odom "$out/run/odom.jsonl" --start "$start" --noise "$out/odometry-noise.json" --truth "$out/run/truth.jsonl" \
      --plot "$out/trajectory.svg" --report "$out/fuse-report.json" > "$out/fused.jsonl"

echo "== summary"
python3 "$(dirname "$0")/summarize.py" "$out/measurements.jsonl" "$out/run/truth.jsonl" "$out/fuse-report.json"
echo "== results" >&2
echo "fused poses:      $out/fused.jsonl" >&2
echo "trajectory plot:  $out/trajectory.svg" >&2
echo "overlays:         $out/overlay/" >&2
echo "calibration:      $out/calib.json (error map $out/calib-error.png)" >&2
echo "odometry model:   $out/odometry-noise.json" >&2
