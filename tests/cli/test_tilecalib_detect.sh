#!/usr/bin/env bash
# tilecalib detect on cameras it has never seen (issue 40): three tilesim mounts/lenses, the labels
# seeded by 4 hand picks or by a rough camera (height and pitch 15% off); the table built from the
# detections vs the truth; a camera 30% off, swapped hand picks and a table slid by a tile refused.
source "$TILELOC_SRC/tests/cli/lib.sh"
jdoc() { python3 -c "import json,sys; d=json.load(open(sys.argv[1])); print(eval(sys.argv[2]))" "$@"; }
below() { python3 -c "import sys; sys.exit(0 if float(sys.argv[1]) < float(sys.argv[2]) else 1)" "$1" "$2"; }

# scene NAME FOCAL HEIGHT PITCH_DEG K1 K2 [X YAW_DEG ROLL_DEG CX CY]: the calib scene with this camera
tilesim --print-scene --preset calib > base.json
scene() {
  python3 - "$@" <<'PY'
import json, math, sys
a = sys.argv[1:]
s = json.load(open("base.json"))
c = s["camera"]
c["fx"] = c["fy"] = float(a[1]); c["k1"] = float(a[4]); c["k2"] = float(a[5])
m = c["mount"]; m["z"] = float(a[2]); m["pitch"] = math.radians(float(a[3]))
if len(a) > 6:
    m["x"] = float(a[6]); m["yaw"] = math.radians(float(a[7])); m["roll"] = math.radians(float(a[8]))
    c["cx"] = float(a[9]); c["cy"] = float(a[10])
json.dump(s, open(a[0] + ".json", "w"))
PY
}
# init PICKS OUT [swap]: 4 hand picks of the first snapshot (tilesim's noisy picks, nominal labels):
# the corners of the tile left of the centre line in the second row of corners; "swap" gives two
# of them each other's floor point.
init() {
  python3 - "$@" <<'PY'
import json, sys
recs = [json.loads(l) for l in open(sys.argv[1])]
snap = recs[0]["snapshot"]
r = [p for p in recs if p["snapshot"] == snap]
xs = sorted({round(p["x"], 4) for p in r})
x0, x1 = xs[1], xs[2]
ys = sorted({round(p["y"], 4) for p in r if round(p["x"], 4) == x0}, key=abs)
y0 = ys[0]
y1 = [y for y in ys if abs(abs(y - y0) - 0.3048) < 0.01][0]
sel = [p for p in r if round(p["x"], 4) in (x0, x1) and round(p["y"], 4) in (y0, y1)]
assert len(sel) == 4
if len(sys.argv) > 3:
    sel[0]["x"], sel[0]["y"], sel[1]["x"], sel[1]["y"] = sel[1]["x"], sel[1]["y"], sel[0]["x"], sel[0]["y"]
with open(sys.argv[2], "w") as f:
    for p in sel:
        f.write(json.dumps(p) + "\n")
PY
}
# rough CAMERA OUT FZ FP: the camera with its height and pitch scaled
rough() {
  python3 -c "
import json, sys
c = json.load(open(sys.argv[1])); c['mount']['z'] *= float(sys.argv[3]); c['mount']['pitch'] *= float(sys.argv[4])
json.dump(c, open(sys.argv[2], 'w'))" "$@"
}

# Camera: wide and low (A), long and high (B), offset with yaw, roll and a moved centre (C).
scene A 320 0.6 45 -0.33 0.08
scene B 560 1.4 28 -0.12 0.02
scene C 450 0.9 40 -0.22 0.05 0.1 2 -1 325 236
# Least fraction of the visible corners found, per camera: the far tape squares of the wide, low
# camera are below a pixel (A finds 0.45, B 0.98, C 0.83 of them).
declare -A MIN_FOUND=([A]=0.40 [B]=0.90 [C]=0.75)
for cam in A B C; do
  expect_exit 0 tilesim --preset calib --scene $cam.json --snapshots 2 --park-error 0 --park-angle-error 0 \
    --threads 2 --out $cam
  init $cam/picks.jsonl $cam-init.jsonl
  expect_exit 0 tilecalib detect --frames $cam/frames.jsonl --init $cam-init.jsonl --truth $cam/picks-truth.jsonl \
    --report $cam-det.json --output $cam-auto.jsonl
  vis=$(jdoc $cam-det.json 'd["truth"]["visible"]')
  found=$(jdoc $cam-det.json 'd["truth"]["found"]')
  mis=$(jdoc $cam-det.json 'd["truth"]["mislabelled"]')
  expect_exit 0 tilecalib build --picks $cam-auto.jsonl --out $cam-calib.json --truth $cam/camera.json --report $cam-rep.json
  err=$(jdoc $cam-rep.json 'd["truth"]["plan_to_image_px"]["rms"]')
  echo "camera $cam, 4 init picks: $found of $vis visible corners, $mis mislabelled; table $err px RMS from the truth"
  [ "$mis" -eq 0 ] || fail "camera $cam: $mis mislabelled points"
  below "${MIN_FOUND[$cam]}" "$(python3 -c "print($found / $vis)")" || fail "camera $cam: found only $found of $vis"
  below "$err" 0.5 || fail "camera $cam: table $err px from the truth"
  # Held-out picks: the hand picks of both snapshots (the 4 init picks among them).
  expect_exit 0 tilecalib check --calib $cam-calib.json --picks $cam/picks.jsonl --output $cam-check.jsonl
  expect_err "tile-slide test"

  # A rough camera, height 15% low and pitch 15% high, and the other way round.
  for f in "0.85 1.15" "1.15 0.85"; do
    rough $cam/camera.json rough.json $f
    expect_exit 0 tilecalib detect --frames $cam/frames.jsonl --camera rough.json --truth $cam/picks-truth.jsonl \
      --report $cam-cdet.json --output $cam-cauto.jsonl
    mis=$(jdoc $cam-cdet.json 'd["truth"]["mislabelled"]')
    expect_exit 0 tilecalib build --picks $cam-cauto.jsonl --out $cam-ccalib.json --truth $cam/camera.json --report $cam-crep.json
    err=$(jdoc $cam-crep.json 'd["truth"]["plan_to_image_px"]["rms"]')
    echo "camera $cam, --camera scaled $f: $mis mislabelled; table $err px RMS from the truth"
    [ "$mis" -eq 0 ] || fail "camera $cam: $mis mislabelled points from --camera"
    below "$err" 0.5 || fail "camera $cam: table $err px from the truth (from --camera)"
  done
  # 30% off: refused, nothing written.
  for f in "1.3 1.3" "0.7 0.7" "1.0 1.3"; do
    rough $cam/camera.json wrong.json $f
    rm -f refused.jsonl
    expect_exit 7 tilecalib detect --frames $cam/frames.jsonl --camera wrong.json --output refused.jsonl
    expect_err "fix --camera"
    [ ! -e refused.jsonl ] || fail "a refused detection wrote its output"
  done
  # Two hand picks with each other's floor points: refused.
  init $cam/picks.jsonl bad.jsonl swap
  expect_exit 7 tilecalib detect --frames $cam/frames.jsonl --init bad.jsonl --output refused.jsonl
  expect_err "init|seed picks|agree"
done

# The thesis camera (the default --camera) on camera A's floor: refused, not a table a tile off.
expect_exit 7 tilecalib detect --frames A/frames.jsonl --output refused.jsonl
# Parked with the default errors (8 mm, 0.25 deg): the labels still right in every snapshot.
expect_exit 0 tilesim --preset calib --scene C.json --snapshots 3 --threads 2 --out Cp
init Cp/picks.jsonl Cp-init.jsonl
expect_exit 0 tilecalib detect --frames Cp/frames.jsonl --init Cp-init.jsonl --truth Cp/picks-truth.jsonl --report Cp-det.json \
  --output Cp-auto.jsonl
[ "$(jdoc Cp-det.json 'd["truth"]["mislabelled"]')" -eq 0 ] || fail "mislabelled points with parking errors"

# A table whose labels slid by a tile: tilecalib check's tile-slide test refuses it.
python3 -c "
import json
with open('slid.jsonl', 'w') as f:
    for l in open('B-auto.jsonl'):
        p = json.loads(l); p['x'] += 0.3048; f.write(json.dumps(p) + '\n')"
expect_exit 0 tilecalib build --picks slid.jsonl --out slid.json
expect_exit 7 tilecalib check --calib slid.json --picks B/picks.jsonl --output slid-check.jsonl
expect_err "off by a tile"
echo ok
