#!/usr/bin/env bash
# tilesim writes complete, consistent run directories; bad options and scenes fail cleanly.
source "$TILELOC_SRC/tests/cli/lib.sh"
jdoc() { python3 -c "import json,sys; d=json.load(open(sys.argv[1])); print(eval(sys.argv[2]))" "$@"; }

# A tiny static run with latency.
expect_exit 0 tilesim --preset static --frames 4 --threads 2 --latency 25ms --no-calib-exact -o st
for f in frames.jsonl odom.jsonl truth.jsonl scene.json scenes.jsonl camera.json run.json \
  frames/000000.pgm frames/000003.pgm; do
  [ -s "st/$f" ] || fail "missing st/$f"
done
[ ! -e st/calib-exact.json ] || fail "calib-exact written despite --no-calib-exact"
[ "$(jq_py st/frames.jsonl 'len(recs)')" = 4 ] || fail "expected 4 frame records"
[ "$(jq_py st/frames.jsonl 'list(recs[0].keys())[0]')" = version ] || fail "version is not the first field"
[ "$(jq_py st/frames.jsonl '[r["sim"]["variant"] for r in recs]')" = "['control', 'wood_x', 'wood_y', 'tarp']" ] \
  || fail "static variants"
[ "$(jq_py st/frames.jsonl 'abs(recs[2]["t"] - 2.025) < 1e-9')" = True ] || fail "latency not added to t"
[ "$(jq_py st/truth.jsonl '[r["t"] for r in recs if r["kind"]=="frame"][2]')" = 2.0 ] || fail "truth t is not the capture time"
# Priors within a few cm and a degree of the truth.
jq_py st/frames.jsonl 'all(abs(r["prior"]["x"]-3.21) < 0.081 and abs(r["prior"]["theta"]-0.19198621771937624) < 0.0175 for r in recs)' \
  | grep -q True || fail "priors too far from the truth"
head -c 2 st/frames/000000.pgm | grep -q P5 || fail "frames are not binary PGM"

# Same seed, same bytes.
expect_exit 0 tilesim --preset static --frames 4 --threads 1 --latency 25ms --no-calib-exact -q -o st2
for f in frames.jsonl truth.jsonl odom.jsonl frames/000003.pgm; do cmp -s "st/$f" "st2/$f" || fail "$f differs"; done

# Stations: 8 frames at 2 poses, the preset's first, each through the four variants; a robot
# carried between them has no odometry; one station is the plain static run.
expect_exit 0 tilesim --preset static --frames 8 --stations 2 --threads 2 --no-calib-exact -q -o sta
python3 - <<'EOF' || fail "static stations"
import json
f = [json.loads(l) for l in open("sta/frames.jsonl")]
t = [r for r in map(json.loads, open("sta/truth.jsonl")) if r["kind"] == "frame"]
assert [r["sim"]["station"] for r in f] == [0] * 4 + [1] * 4, [r["sim"].get("station") for r in f]
assert [r["sim"]["variant"] for r in f] == ["control", "wood_x", "wood_y", "tarp"] * 2
assert all(abs(r["x"] - 3.21) < 1e-12 and abs(r["y"] - 2.13) < 1e-12 for r in t[:4])
assert len({(r["x"], r["y"], r["theta"]) for r in t[4:]}) == 1
assert abs(t[4]["x"] - 3.21) + abs(t[4]["y"] - 2.13) > 0.1, t[4]
assert all(abs(a["prior"]["x"] - b["x"]) < 0.081 for a, b in zip(f, t))
EOF
[ ! -s sta/odom.jsonl ] || fail "odometry across stations"
expect_exit 0 tilesim --preset static --frames 4 --stations 1 --threads 1 --latency 25ms --no-calib-exact -q -o st1
for f in frames.jsonl truth.jsonl odom.jsonl frames/000003.pgm; do cmp -s "st/$f" "st1/$f" || fail "--stations 1: $f differs"; done
expect_exit 2 tilesim --preset static --stations 0 -o x
expect_err "--stations"
expect_exit 2 tilesim --preset noise --stations 2 -o x
expect_err "only for the static preset"

# Calibration snapshots with picks: pick noise ~0.3 px against the exact projections.
expect_exit 0 tilesim --preset calib --snapshots 2 --threads 2 -o cal
[ -s cal/calib-exact.json ] && [ -s cal/calib-exact.bin ] || fail "no exact calibration"
n=$(jq_py cal/picks.jsonl 'len(recs)')
[ "$n" -ge 150 ] || fail "only $n picks"
[ "$(jq_py cal/picks-truth.jsonl 'len(recs)')" = "$n" ] || fail "picks and picks-truth differ in length"
python3 - <<'EOF' || fail "pick noise"
import json, math
p = [json.loads(l) for l in open("cal/picks.jsonl")]
t = [json.loads(l) for l in open("cal/picks-truth.jsonl")]
d = [math.hypot(a["u"] - b["u"], a["v"] - b["v"]) / math.sqrt(2) for a, b in zip(p, t)]
rms = math.sqrt(sum(x * x for x in d) / len(d))
print("pick noise rms per axis", rms)
assert 0.2 < rms < 0.4, rms
assert all(a["snapshot"] == b["snapshot"] for a, b in zip(p, t))
# nominal positions are on the tile corners
assert all(abs(a["x"] / 0.3048 - round(a["x"] / 0.3048)) < 1e-9 for a in p)
EOF

# Bayer and LEDs.
expect_exit 0 tilesim --preset straight --frames 2 --bayer --leds 10 --no-calib-exact -o by
[ "$(jq_py by/frames.jsonl 'recs[0]["pixel"]')" = bayer_rggb8 ] || fail "pixel is not bayer_rggb8"
[ "$(jdoc by/leds.json 'd["count"]')" = 10 ] || fail "leds.json count"
[ "$(jdoc by/leds.json 'all(l["visible"] for l in d["leds"])')" = True ] || fail "LEDs not in view"

# A shipped scene by name.
expect_exit 0 tilesim --preset straight --scene hallway --frames 1 --no-calib-exact -o hw
[ "$(jdoc hw/scene.json 'len(d["walls"])')" = 2 ] || fail "hallway scene not used"
jq_py hw/frames.jsonl 'recs[0]["sim"]["visible"]["walls"] > 0.2' | grep -q True || fail "walls not visible"

# Errors.
expect_exit 2 tilesim --preset nosuch -o x
expect_err "unknown preset"
expect_exit 2 tilesim --preset loop
expect_err "--out"
echo '{"floor":{"grout_width":"wide"}}' > bad.json
expect_exit 3 tilesim --preset static --frames 1 --scene bad.json -o y
expect_err "bad.json: floor.grout_width"
expect_exit 4 tilesim --preset static --frames 1 --scene nosuch -o y
expect_err "nosuch"
expect_exit 0 tilesim --list-presets
grep -q "^calib" last.out || fail "calib not listed"
expect_exit 0 tilesim --preset loop --print-scene
python3 -c "import json; d=json.load(open('last.out')); assert len(d['walls']) == 8" || fail "print-scene"
echo ok
