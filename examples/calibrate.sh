#!/usr/bin/env bash
# Calibrating a new camera from snapshots: park the robot at its nominal pose with 1 cm tape
# squares on the tile corners in view (here: simulated), pick the corners automatically (a person
# only checks them), build the floor table, and check it with residuals and a plan-view picture
# in which straight tile lines mean a good calibration.
#   bash examples/calibrate.sh [OUT_DIR]
# Environment: CALIB_SNAPSHOTS=N snapshots (default 10).
set -euo pipefail
out=${1:-calibrate-out}
mkdir -p "$out"
tilesim --preset calib --snapshots "${CALIB_SNAPSHOTS:-10}" --out "$out/snapshots"
# Detected corners (sub-pixel), compared with the exact corners the simulator knows.
tilecalib detect --frames "$out/snapshots/frames.jsonl" --points "$out/snapshots/picks.jsonl" \
  --truth "$out/snapshots/picks-truth.jsonl" --report "$out/detect-report.json" --output "$out/detected.jsonl"
# Hand picks (as a careful person would make them) and detected picks, each into a table.
tilecalib build --picks "$out/snapshots/picks.jsonl" --out "$out/calib-hand.json" \
  --sd-map "$out/sd-map.png" --report "$out/build-hand.json" --truth "$out/snapshots/camera.json"
tilecalib build --picks "$out/detected.jsonl" --out "$out/calib.json" --no-check-snapshots --image-size 640x480 \
  --report "$out/build-detected.json" --truth "$out/snapshots/camera.json" --error-map "$out/error-map.png"
# Check: residuals against the hand picks, and the first snapshot seen through the table.
first=$(ls "$out"/snapshots/frames/*.pgm | head -n 1)
tilecalib check --calib "$out/calib.json" --picks "$out/snapshots/picks.jsonl" --output "$out/residuals.jsonl" \
  --snapshot "$first" --plan-image "$out/plan-check.png" --grid
echo "calibration: $out/calib.json; check pictures: $out/plan-check.png $out/sd-map.png $out/error-map.png" >&2
