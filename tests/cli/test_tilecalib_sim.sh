#!/usr/bin/env bash
# tilecalib on tilesim output: detect the tape squares of a calib snapshot (vs the exact picks),
# build from the detections, render the plan view; latency from the LED counter.
source "$TILELOC_SRC/tests/cli/lib.sh"
jdoc() { python3 -c "import json,sys; d=json.load(open(sys.argv[1])); print(eval(sys.argv[2]))" "$@"; }
below() { python3 -c "import sys; sys.exit(0 if float(sys.argv[1]) < float(sys.argv[2]) else 1)" "$1" "$2"; }

expect_exit 0 tilesim --preset calib --snapshots 1 --park-error 0 --park-angle-error 0 --threads 2 --out run
expect_exit 0 tilecalib detect --frames run/frames.jsonl --truth run/picks-truth.jsonl --report det.json --output auto.jsonl
found=$(jdoc det.json 'd["found"]')
rms=$(jdoc det.json 'd["truth_px"]["rms"]')
echo "detect: $found found, $rms px rms from the truth"
[ "$found" -ge 80 ] || fail "detect found only $found points"
# The faint far squares (found since the growth from a seed) are noisier than the near ones.
below "$rms" 0.4 || fail "detect error $rms px"
expect_exit 0 tilecalib build --picks auto.jsonl --out calib.json --truth run/camera.json --report rep.json
err=$(jdoc rep.json 'd["truth"]["plan_to_image_px"]["rms"]')
echo "table from detections: $err px rms"
below "$err" 1.5 || fail "table error $err px"
expect_exit 0 tilecalib check --calib calib.json --snapshot run/frames/000000.pgm --plan-image plan.png
[ -s plan.png ] || fail "no plan view"

expect_exit 0 tilesim --preset static --frames 4 --rate 7 --leds 12 --latency 30ms --threads 2 --out lat
expect_exit 0 tilecalib latency --frames lat/frames.jsonl --leds lat/leds.json --report lat.json --plot lat.svg \
  --output decoded.jsonl
used=$(jdoc lat.json 'd["used"]')
mean=$(jdoc lat.json 'd["mean"]')
echo "latency: $used frames, mean $mean s"
[ "$used" -ge 3 ] || fail "only $used frames decoded"
below "$(python3 -c "print(abs($mean - 0.030))")" 0.0035 || fail "latency $mean s, simulated 0.030 s"
grep -q "<svg" lat.svg || fail "no plot"
expect_exit 2 tilecalib latency --frames lat/frames.jsonl
expect_err "LED"
echo ok
