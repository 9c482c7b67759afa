#!/usr/bin/env bash
# tilesim --list-floors, --floor and --camera-mount: the families are listed, a family's run is
# reproducible by seed (random too), records name the family, bad names fail with a usage error.
source "$TILELOC_SRC/tests/cli/lib.sh"
jdoc() { python3 -c "import json,sys; d=json.load(open(sys.argv[1])); print(eval(sys.argv[2]))" "$@"; }

expect_exit 0 tilesim --list-floors
floors=$(awk -F'\t' '$1=="floor"{print $2}' last.out)
mounts=$(awk -F'\t' '$1=="mount"{print $2}' last.out)
[ "$(echo "$floors" | wc -l)" -ge 11 ] || fail "fewer than ten families besides random: $floors"
[ "$(echo "$mounts" | wc -l)" -ge 4 ] || fail "fewer than three camera mounts besides random: $mounts"
for f in vinyl-chip terrazzo marble wood-planks checkerboard glossy-hallway strips-thresholds random; do
  echo "$floors" | grep -qx "$f" || fail "family $f not listed"
done
# Every family of the judging split exists.
for f in $(python3 -c "import json; d=json.load(open('$TILELOC_SRC/share/tileloc/families.json')); print(' '.join(d['development'] + d['judging']))"); do
  echo "$floors" | grep -qx "$f" || fail "families.json names $f, which tilesim does not know"
done

# --floor random: the same seed gives the same bytes, another seed another floor.
expect_exit 0 tilesim --preset poses --floor random --seed 5 --frames 2 --threads 1 --no-calib-exact -q -o r5
expect_exit 0 tilesim --preset poses --floor random --seed 5 --frames 2 --threads 2 --no-calib-exact -q -o r5b
expect_exit 0 tilesim --preset poses --floor random --seed 6 --frames 2 --threads 1 --no-calib-exact -q -o r6
for f in frames.jsonl truth.jsonl scene.json run.json frames/000000.pgm frames/000001.pgm; do
  cmp -s "r5/$f" "r5b/$f" || fail "random floor, seed 5: $f differs between runs"
done
cmp -s r5/scene.json r6/scene.json && fail "random floor: seeds 5 and 6 drew the same scene"
[ "$(jdoc r5/run.json 'd["floor"]["family"]')" = random ] || fail "run.json does not name the family"
[ "$(jq_py r5/frames.jsonl 'recs[0]["sim"]["floor"]')" = random ] || fail "frame records do not name the family"
# The drawn camera lies in the ranges of the issue.
python3 - r5/run.json r6/run.json <<'PY' || fail "random camera out of range"
import json, sys
for p in sys.argv[1:]:
    c = json.load(open(p))["floor"]["camera"]
    assert 300 <= c["focal"] <= 600 and 0.5 <= c["height"] <= 1.5 and 25 <= c["pitch"] <= 50, c
    assert -0.35 <= c["k1"] <= -0.1, c
PY

# A hallway family: two walls around every pose, seen in the frames.
expect_exit 0 tilesim --preset poses --floor glossy-hallway --frames 3 --threads 2 --no-calib-exact -q -o hall
[ "$(jq_py hall/scenes.jsonl 'min(len(r["scene"]["walls"]) for r in recs)')" = 2 ] || fail "hallway frames without two walls"
jq_py hall/frames.jsonl 'all(r["sim"]["visible"].get("walls", 0) > 0.05 for r in recs)' | grep -q True \
  || fail "hallway walls not in view"

# Paths: straight gets the hallway's pair of walls along it, loop keeps its walls in the family's style.
expect_exit 0 tilesim --preset straight --floor block-hallway --frames 2 --no-calib-exact -q -o str
[ "$(jdoc str/scene.json 'len(d["walls"])')" = 2 ] || fail "straight on a hallway family: expected 2 walls"
[ "$(jdoc str/scene.json 'all(w.get("door_spacing", 0) > 0 for w in d["walls"])')" = True ] || fail "block-hallway walls without doors"
expect_exit 0 tilesim --preset loop --floor glossy-hallway --frames 2 --no-calib-exact -q -o lp
[ "$(jdoc lp/scene.json 'len(d["walls"])')" = 8 ] || fail "loop: expected its 8 walls"
[ "$(jdoc lp/scene.json 'd["floor"]["gloss"] > 0')" = True ] || fail "loop on glossy-hallway without gloss"

# --tile keeps the user's grid over the family's; --camera-mount replaces the family's camera.
expect_exit 0 tilesim --preset poses --floor marble --tile 0.5m --camera-mount high-narrow --frames 1 --no-calib-exact -q -o mt
[ "$(jdoc mt/run.json 'd["grid"]["period_x"]')" = 0.5 ] || fail "--tile not kept"
[ "$(jdoc mt/camera.json 'round(d["fx"])')" = 600 ] || fail "--camera-mount not applied"
expect_exit 0 tilesim --print-scene --floor checkerboard
grep -q checker_contrast last.out || fail "--print-scene does not show the family's floor"

# Bad names.
expect_exit 2 tilesim --preset poses --floor parquet -o bad
expect_err "unknown floor family 'parquet'"
expect_exit 2 tilesim --preset poses --camera-mount tripod -o bad
expect_err "unknown camera mount 'tripod'"
echo ok
