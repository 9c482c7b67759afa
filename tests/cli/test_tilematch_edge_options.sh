#!/usr/bin/env bash
# tilematch --calib takes every edge option tileplan has, with the same meaning: point weights,
# pre-smoothing and the direction filter give the in-process path what tileplan's plan-view
# images give the other one. --weighted alone with --calib would vote with weights that are all 1:
# a usage error.
source "$TILELOC_SRC/tests/cli/lib.sh"
tilesim --preset noise --frames 6 --threads 1 -o run -q
with_truth_priors run run/prior.jsonl

# Weights: the in-process path with --weight strength against tileplan --weight strength
# through plan-view images and tilematch --weighted.
expect_exit 0 tilematch --photometric off --calib run/calib-exact.json --no-timing -o plain.jsonl run/prior.jsonl
expect_exit 0 tilematch --photometric off --calib run/calib-exact.json --weight strength --no-timing -o fastw.jsonl run/prior.jsonl
expect_exit 0 tileplan --calib run/calib-exact.json --weight strength --save-plan run/planw -o plannedw.jsonl run/prior.jsonl
expect_exit 0 tilematch --root run --weighted --no-timing -o sloww.jsonl plannedw.jsonl
cat > cmp.py <<'PY'
import json, math, sys
def poses(p):
    out = []
    for line in open(p):
        m = json.loads(line)["match"]
        assert m["ok"], m
        out.append(m["pose"])
    return out
a, b = poses(sys.argv[1]), poses(sys.argv[2])
assert len(a) == len(b) == 6, (len(a), len(b))
dp = max(math.hypot(p["x"] - q["x"], p["y"] - q["y"]) for p, q in zip(a, b)) * 1e3
dt = max(abs(math.degrees(math.remainder(p["theta"] - q["theta"], 2 * math.pi))) for p, q in zip(a, b))
print("%.4f %.5f" % (dp, dt))
PY
read -r dp dt < <(python3 cmp.py fastw.jsonl sloww.jsonl) || fail "bad records"
read -r dpw dtw < <(python3 cmp.py plain.jsonl fastw.jsonl) || fail "bad records"
# Plan-view cells keep the largest weight of their points, so the two paths differ by a few mm
# on the noisiest frames (measured 2.4 mm, 0.02 deg; 4.9 mm, 0.19 deg since the heading bins lie
# on a lattice: the last frame, read noise 12 DN, is 6-10 mm off on both paths and 32 mm
# unweighted); what the weights themselves change is several times that (9.6 mm, 0.27 deg;
# since the lattice 22 mm, 0.68 deg).
echo "weighted: in-process vs plan-view images $dp mm, $dt deg; in-process weighted vs not $dpw mm, $dtw deg"
python3 -c "import sys; a, b = map(float, sys.argv[1:]); sys.exit(0 if a < 6.0 and a < 0.5 * b else 1)" "$dp" "$dpw" \
  || fail "--weight strength in-process is not what tileplan --weight strength gives (${dp} mm off; weights change ${dpw} mm)"

expect_exit 2 tilematch --calib run/calib-exact.json --weighted run/prior.jsonl
expect_err '^tilematch: --weighted with --calib: give the points. weight with --weight'
expect_exit 2 tilematch --weight strength run/prior.jsonl
expect_err 'need --calib'

# Pre-smoothing: --edge-smooth is tileplan's --smooth; the default is 2 pixels.
expect_exit 0 tilematch --photometric off --calib run/calib-exact.json --edge-smooth 2 --no-timing -o smooth2.jsonl run/prior.jsonl
cmp plain.jsonl smooth2.jsonl || fail "the default is not --edge-smooth 2"
expect_exit 0 tilematch --photometric off --calib run/calib-exact.json --edge-smooth 1 --no-timing -o smooth1.jsonl run/prior.jsonl
cmp -s plain.jsonl smooth1.jsonl && fail "--edge-smooth 1 changed nothing"
expect_exit 0 tileplan --calib run/calib-exact.json --smooth 1 --no-timing -o p1.jsonl run/prior.jsonl
expect_exit 0 tileplan --calib run/calib-exact.json --edge-smooth 1 --no-timing -o p1b.jsonl run/prior.jsonl
cmp p1.jsonl p1b.jsonl || fail "tileplan --smooth and --edge-smooth differ"
python3 - <<'PY' || fail "tilematch --edge-smooth 1 found other edges than tileplan --smooth 1"
import json
a = [json.loads(l)["plan"]["edges"] for l in open("p1.jsonl")]
b = [json.loads(l)["plan"]["edges"] for l in open("smooth1.jsonl")]
assert a == b and a[0] > 0, (a, b)
PY

# Direction filter in tracking mode: the loop's frames carry no prior, the tracker's heading is
# used (tileplan, which has no tracker, needs the record's).
tilesim --preset loop --frames 2 --threads 1 -o loop -q
start=$(python3 -c "
import json
f = [r for r in map(json.loads, open('loop/truth.jsonl')) if r['kind'] == 'frame'][0]
print('%.6f,%.6f,%.8frad' % (f['x'], f['y'], f['theta']))")
expect_exit 3 tileplan --calib loop/calib-exact.json --direction-filter 20deg loop/frames.jsonl
expect_err "loop/frames.jsonl:1: prior.theta"
expect_exit 0 tilematch --photometric off --calib loop/calib-exact.json --direction-filter 20deg --odom loop/odom.jsonl --start "$start" \
  --no-timing -o tracked.jsonl loop/frames.jsonl
python3 - <<'PY' || fail "the direction filter did not use the tracker's heading"
import json
for line in open("tracked.jsonl"):
    r = json.loads(line)
    assert "prior" not in r, r["prior"]
    m, f = r["match"], r["plan"]["direction_filter"]
    assert m["ok"], m
    assert f["tolerance"] > 0.34 and f["rejected"] > 0, f
    assert abs(f["heading"] - m["prior"]["theta"]) < 1e-12, (f, m["prior"])
PY
expect_exit 2 tilematch --calib run/calib-exact.json --direction-filter 50deg run/prior.jsonl
expect_err 'direction-filter: must be in'

# Thin edges: one point per edge crossing at its sub-pixel position, in both tools alike.
with_truth_priors loop loop/prior.jsonl
expect_exit 0 tilematch --photometric off --calib loop/calib-exact.json --thin --no-timing -o thin.jsonl loop/prior.jsonl
expect_exit 0 tilematch --photometric off --calib loop/calib-exact.json --no-timing -o band.jsonl loop/prior.jsonl
expect_exit 0 tileplan --calib loop/calib-exact.json --thin --no-timing -o thinplan.jsonl loop/prior.jsonl
python3 - <<'PY' || fail "thin edges"
import json, math
truth = {t["frame"]: t for t in map(json.loads, open("loop/truth.jsonl")) if t["kind"] == "frame"}
thin = [json.loads(l) for l in open("thin.jsonl")]
band = [json.loads(l) for l in open("band.jsonl")]
plan = [json.loads(l) for l in open("thinplan.jsonl")]
assert len(thin) == len(band) == len(plan) == 2
for t, b, p in zip(thin, band, plan):
    assert t["plan"]["thin"] is True and b["plan"]["thin"] is False, (t["plan"], b["plan"])
    assert t["plan"]["edges"] == p["plan"]["edges"], (t["plan"]["edges"], p["plan"]["edges"])
    assert t["match"]["points"] < 0.6 * b["match"]["points"], (t["match"]["points"], b["match"]["points"])
    m, g = t["match"], truth[t["frame"]]
    assert m["ok"], m
    e = math.hypot(m["pose"]["x"] - g["x"], m["pose"]["y"] - g["y"])
    et = abs(math.degrees(math.remainder(m["pose"]["theta"] - g["theta"], 2 * math.pi)))
    print("frame %d: thin %.2f mm %.3f deg, %d of %d points" % (t["frame"], e * 1e3, et, m["points"], b["match"]["points"]))
    assert e < 0.0127 and et < 0.5, (e, et)
PY
expect_exit 2 tilematch --calib loop/calib-exact.json --thin --detector canny loop/prior.jsonl
expect_err '^tilematch: --thin: the sobel detector only'
expect_exit 2 tilematch --thin loop/prior.jsonl
expect_err 'need --calib'
