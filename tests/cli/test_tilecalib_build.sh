#!/usr/bin/env bash
# tilecalib build/check on picks projected from a known camera (mounting errors, re-alignment
# jitter, pick noise, one blunder): both methods against the truth, outlier report, bad input.
source "$TILELOC_SRC/tests/cli/lib.sh"
# jdoc FILE EXPR: a value from a JSON document (d)
jdoc() { python3 -c "import json,sys; d=json.load(open(sys.argv[1])); print(eval(sys.argv[2]))" "$@"; }

python3 - <<'PY'
import json, math, random
random.seed(4)
cam = {"width": 640, "height": 480, "fx": 420.0, "fy": 420.0, "cx": 321.5, "cy": 237.0,
       "k1": -0.27, "k2": 0.066, "p1": 0.0, "p2": 0.0, "k3": 0.0,
       "mount": {"x": 0.015, "y": -0.01, "z": 0.99, "yaw": math.radians(0.5),
                 "pitch": math.radians(36.5), "roll": math.radians(-0.4)}}
json.dump(cam, open("camera.json", "w"))
def mat(a, b): return [[sum(a[i][k] * b[k][j] for k in range(3)) for j in range(3)] for i in range(3)]
m = cam["mount"]
c, s = math.cos(m["yaw"]), math.sin(m["yaw"]); Rz = [[c, -s, 0], [s, c, 0], [0, 0, 1]]
c, s = math.cos(m["pitch"]), math.sin(m["pitch"]); Ry = [[c, 0, s], [0, 1, 0], [-s, 0, c]]
c, s = math.cos(m["roll"]), math.sin(m["roll"]); Rr = [[c, -s, 0], [s, c, 0], [0, 0, 1]]
R0 = [[0, 0, 1], [-1, 0, 0], [0, -1, 0]]
R = mat(mat(mat(Rz, Ry), R0), Rr)
def project(x, y):
    d = [x - m["x"], y - m["y"], -m["z"]]
    pc = [sum(R[k][i] * d[k] for k in range(3)) for i in range(3)]
    if pc[2] <= 0: return None
    xn, yn = pc[0] / pc[2], pc[1] / pc[2]
    r2 = xn * xn + yn * yn
    if r2 > 2.0: return None
    f = 1 + cam["k1"] * r2 + cam["k2"] * r2 * r2
    u, v = cam["fx"] * xn * f + cam["cx"], cam["fy"] * yn * f + cam["cy"]
    if u < 4 or v < 4 or u > 635 or v > 475: return None
    return u, v
P = 0.3048
pgm = b"P5\n640 480\n255\n" + bytes(640 * 480)
with open("picks.jsonl", "w") as out, open("few.jsonl", "w") as few:
    for sidx in range(6):
        name = "snap%d.pgm" % sidx
        open(name, "wb").write(pgm)
        dx, dy, dt = random.gauss(0, 0.004), random.gauss(0, 0.004), random.gauss(0, math.radians(0.15))
        for i in range(1, 13):
            for j in range(-6, 7):
                x, y = i * P, j * P
                if project(x, y) is None or x > 3.6: continue
                # the robot is at (dx, dy, dt): the point's true robot-frame position
                xt = math.cos(dt) * (x - dx) + math.sin(dt) * (y - dy)
                yt = -math.sin(dt) * (x - dx) + math.cos(dt) * (y - dy)
                uv = project(xt, yt)
                if uv is None: continue
                u, v = uv[0] + random.gauss(0, 0.4), uv[1] + random.gauss(0, 0.4)
                if sidx == 3 and i == 4 and j == 1: u += 9.0  # a blunder
                out.write(json.dumps({"version": 1, "snapshot": name, "u": u, "v": v, "x": x, "y": y}) + "\n")
                if sidx == 0 and i <= 3 and j == 0: few.write(json.dumps({"version": 1, "snapshot": name, "u": u, "v": v, "x": x, "y": y}) + "\n")
open("small.pgm", "wb").write(b"P5\n320 240\n255\n" + bytes(320 * 240))
PY
[ "$(wc -l < picks.jsonl)" -gt 300 ] || fail "picks not generated"

# Model (default).
expect_exit 0 tilecalib build --picks picks.jsonl --out model.json --truth camera.json --report model-report.json \
  --sd-map sd.png --error-map err.png
expect_err "rejected pick of \(1.219, 0.305\) in snap3.pgm"
[ -s model.bin ] && [ -s sd.png ] && [ -s err.png ] || fail "outputs missing"
jdoc model-report.json 'd["method"]' | grep -qx model || fail "default method is not model"
jdoc model-report.json 'len(d["points"]["rejected"])' | grep -qx 1 || fail "expected exactly one rejected pick"
rms_model=$(jdoc model-report.json 'd["truth"]["plan_to_image_px"]["rms"]')
mm_model=$(jdoc model-report.json 'd["truth"]["image_to_floor_mm"]["rms"]')
# Per-point s.d. in the report is the plain sample s.d. of the kept picks.
python3 - <<'PY' || fail "report s.d. does not match the picks"
import json, statistics
picks = [json.loads(l) for l in open("picks.jsonl")]
rep = json.load(open("model-report.json"))["points"]
p = [q for q in rep["points"] if abs(q["x"] - 0.9144) < 1e-6 and abs(q["y"] - 0.3048) < 1e-6][0]
us = [q["u"] for q in picks if abs(q["x"] - 0.9144) < 1e-6 and abs(q["y"] - 0.3048) < 1e-6]
assert p["n"] == len(us) == 6, (p, len(us))
assert abs(p["sd_u"] - statistics.stdev(us)) < 1e-9 and abs(p["u"] - statistics.mean(us)) < 1e-9
PY

# Bilinear (the thesis).
expect_exit 0 tilecalib build --picks picks.jsonl --out bilinear.json --method bilinear --truth camera.json \
  --report bl-report.json
rms_bl=$(jdoc bl-report.json 'd["truth"]["plan_to_image_px"]["rms"]')
echo "floor->pixel rms: model $rms_model px ($mm_model mm), bilinear $rms_bl px"
python3 -c "import sys; m,b=float(sys.argv[1]),float(sys.argv[2]); sys.exit(0 if m < 0.6 and b < 2.5 and m < b else 1)" \
  "$rms_model" "$rms_bl" || fail "table errors: model $rms_model px, bilinear $rms_bl px"

# Check: residuals against the picks, and a plan view of a snapshot.
expect_exit 0 tilecalib check --calib model.json --picks picks.jsonl --snapshot snap0.pgm --plan-image plan.png --grid
[ -s plan.png ] || fail "no plan view"
res=$(python3 -c "import json,math; r=[json.loads(l)['check'] for l in open('last.out')]; c=[x['residual'] for x in r if x['covered']]; print(math.sqrt(sum(e*e for e in c)/len(c)))")
python3 -c "import sys; sys.exit(0 if float(sys.argv[1]) < 2.0 else 1)" "$res" || fail "check residual rms $res"
expect_exit 3 tilecalib check --calib model.json --picks picks.jsonl --max-residual 0.01
expect_err "exceeds --max-residual"

# Bad input.
expect_exit 3 tilecalib check --calib model.json --snapshot small.pgm --plan-image p.png
expect_err "320x240"
expect_exit 3 tilecalib build --picks picks.jsonl --out x.json --image-size 320x240
expect_err "320x240"
expect_exit 3 tilecalib build --picks few.jsonl --out x.json --method bilinear
expect_err "too few points"
expect_exit 3 tilecalib build --picks few.jsonl --out x.json
expect_err "too few"
sed 's/snap2.pgm/missing.pgm/' picks.jsonl > missing.jsonl
expect_exit 3 tilecalib build --picks missing.jsonl --out x.json
expect_err "missing.jsonl:[0-9]+: snapshot: .*missing.pgm does not exist"
expect_exit 2 tilecalib build --picks picks.jsonl --out x.json --method spline
[ ! -e x.json ] || fail "a failed build left a calibration behind"
echo ok
