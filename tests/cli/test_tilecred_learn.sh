#!/usr/bin/env bash
# tilecred learn: constructed measurements with a known failure mode and ground truth; the
# learned thresholds trust no bad measurement and every good one; mismatched truth is an error.
source "$TILELOC_SRC/tests/cli/lib.sh"

python3 - <<'PY'
import json, math, random
random.seed(7)
P = 0.3048
def cf(start, step, n, period, peaks, floor):
    v = [floor * random.random() for _ in range(n)]
    for c, a, w in peaks:
        for i in range(n):
            d = start + i * step - c
            if period > 0: d = (d + period / 2) % period - period / 2
            v[i] += a * math.exp(-0.5 * (d / w) ** 2)
    return {"start": start, "step": step, "period": period, "values": [round(x, 6) for x in v]}
out = open("match.jsonl", "w"); tr = open("truth.jsonl", "w")
for f in range(80):
    x, y, th = 1.0 + 0.02 * f, 0.4, 0.01
    bad_x = f % 5 == 4          # a distracter 3 in away won in x
    bad_th = f % 10 == 7        # flat heading function, heading 1 deg off
    ex = 3 * 0.0254 if bad_x else random.gauss(0, 0.002)
    ey = random.gauss(0, 0.0015)
    eth = math.radians(1.0) if bad_th else random.gauss(0, math.radians(0.03))
    thc = cf(th - 0.035, 0.00175, 41, 0, [(th + eth, 3 if bad_th else 10, 0.0015)], 2.0 if bad_th else 0.2)
    ox, oy = (-(x + ex)) % P, (-(y + ey)) % P
    xc = cf(0, P / 100, 100, P, [(ox, 10, 0.003)] + ([((ox + 3 * 0.0254) % P, 9.5, 0.003)] if bad_x else []), 0.2)
    yc = cf(0, P / 100, 100, P, [(oy, 10, 0.003)], 0.2)
    m = {"ok": True, "pose": {"x": x + ex, "y": y + ey, "theta": th + eth}, "conf": {"theta": thc, "x": xc, "y": yc}}
    out.write(json.dumps({"version": 1, "frame": f, "t": 0.05 * f, "image": "f.pgm", "match": m}) + "\n")
    tr.write(json.dumps({"version": 1, "kind": "frame", "frame": f, "t": 0.05 * f, "x": x, "y": y, "theta": th}) + "\n")
    tr.write(json.dumps({"version": 1, "kind": "odom", "t": 0.05 * f + 0.01, "x": x, "y": y, "theta": th}) + "\n")
out.write(json.dumps({"version": 1, "frame": 80, "t": 4.0, "image": "f.pgm", "match": {"ok": False, "reason": "no edges"}}) + "\n")
tr.write(json.dumps({"version": 1, "kind": "frame", "frame": 80, "t": 4.0, "x": 0, "y": 0, "theta": 0}) + "\n")
PY

expect_exit 0 tilecred learn --truth truth.jsonl -o params.json --plot-dir plots match.jsonl
mv last.out report.json
python3 - <<'PY' || fail "learned report"
import json
r = json.load(open("report.json"))
p = json.load(open("params.json"))
assert list(p.keys())[0] == "version"
assert r["samples"] == 81 and r["no_result"] == 1, r
ax = r["axes"]
assert ax["theta"]["bad"] == 8 and ax["theta"]["confusion"]["trusted_bad"] == 0, ax["theta"]
assert ax["theta"]["confusion"]["trusted_good"] == 72, ax["theta"]
assert ax["x"]["confusion"]["trusted_bad"] == 0, ax["x"]
assert ax["x"]["good"] == 64 and ax["x"]["bad"] == 16, ax["x"]
# goods with a bad theta are not trusted in x; all others are
assert ax["x"]["confusion"]["trusted_good"] >= 56, ax["x"]
assert ax["y"]["confusion"]["trusted_bad"] == 0
# learned variances near the constructed errors (x 2 mm, y 1.5 mm, theta 0.03 deg)
assert 2e-6 < p["x"]["variance"] < 8e-6, p["x"]
assert 1e-6 < p["y"]["variance"] < 5e-6, p["y"]
import math
assert math.radians(0.015)**2 < p["theta"]["variance"] < math.radians(0.06)**2, p["theta"]
PY
for f in histograms hist_x_rms hist_x_mse hist_y_rms hist_y_mse hist_theta_rms hist_theta_mse scatter_x scatter_y scatter_theta; do
  grep -q '</svg>' "plots/$f.svg" || fail "missing plots/$f.svg"
done

# applying the learned params reproduces the training confusion: no bad trusted
expect_exit 0 tilecred --params params.json match.jsonl -o applied.jsonl
[ "$(jq_py applied.jsonl 'sum(r["cred"]["x"]["trusted"] for r in recs if r["frame"] % 5 == 4)')" = 0 ] || fail "bad x trusted"
[ "$(jq_py applied.jsonl 'sum(r["cred"]["theta"]["trusted"] for r in recs if r["frame"] % 10 == 7)')" = 0 ] || fail "bad theta trusted"

# the variance model: with fit sigmas and contrasts in the records its exponents are fitted (the
# constructed x errors do not depend on sigma: p far below 2); --fixed-exponents holds 2 and 0
python3 - <<'PY'
import json
with open("msig.jsonl", "w") as o:
    for l in open("match.jsonl"):
        r = json.loads(l)
        f = r["frame"]
        if r["match"]["ok"]:
            r["match"]["refine"] = {"sigma_x": 0.0005 * (1 + f % 4), "sigma_y": 0.0004 * (1 + f % 3),
                                    "sigma_theta": 1e-4 * (1 + f % 2), "contrast_x": 1.5 + 0.5 * (f % 3),
                                    "contrast_y": 2.0 + 0.5 * (f % 4)}
        o.write(json.dumps(r) + "\n")
PY
expect_exit 0 tilecred learn --truth truth.jsonl -o pfit.json --report /dev/null msig.jsonl
expect_exit 0 tilecred learn --fixed-exponents --truth truth.jsonl -o pfix.json --report /dev/null msig.jsonl
python3 - <<'PY' || fail "variance model exponents"
import json
fit, fix = json.load(open("pfit.json")), json.load(open("pfix.json"))
for a in ("x", "y", "theta"):
    assert fix[a]["variance_sigma_exponent"] == 2 and fix[a]["variance_contrast_exponent"] == 0, fix[a]
    assert fix[a]["variance_scale"] > 0 and fit[a]["variance_scale"] > 0, (fit[a], fix[a])
assert abs(fit["x"]["variance_sigma_exponent"]) < 1, fit["x"]
assert fit["x"]["variance_contrast_exponent"] != 0, fit["x"]
PY

# report to a file keeps stdout empty; deterministic
expect_exit 0 tilecred learn --truth truth.jsonl -o params2.json --report rep2.json match.jsonl
[ ! -s last.out ] || fail "stdout not empty with --report"
cmp params.json params2.json || fail "not deterministic"

# static pose: the robot sat still at a known pose (here frame 0's), labels by that pose
head -1 match.jsonl > one.jsonl
expect_exit 0 tilecred learn --static-pose 1m,0.4m,0.01rad -o sp.json one.jsonl
expect_err 'no bad measurements'

# overlap is said
python3 - <<'PY'
import json
recs = [json.loads(l) for l in open("match.jsonl")]
# a copy of a good measurement that is labelled bad by a wrong truth: identical values, both labels
recs.append(dict(recs[0], frame=81))
open("overlap.jsonl", "w").write("".join(json.dumps(r) + "\n" for r in recs))
t = [json.loads(l) for l in open("truth.jsonl")]
t.append({"version": 1, "kind": "frame", "frame": 81, "t": 9, "x": 1.1, "y": 0.4, "theta": 0.01})
open("truth2.jsonl", "w").write("".join(json.dumps(r) + "\n" for r in t))
PY
expect_exit 0 tilecred learn --truth truth2.jsonl -o ov.json --report ov_rep.json overlap.jsonl
expect_err 'x: good and bad overlap'
[ "$(python3 -c "import json; print(json.load(open('ov_rep.json'))['axes']['x']['separable'])")" = False ] || fail "separable"

# mismatched truth: a frame that the truth file lacks -> 3 naming it; --skip-invalid drops it
grep -v '"frame": 3,' truth.jsonl > short.jsonl
expect_exit 3 tilecred learn --truth short.jsonl -o m.json match.jsonl
expect_err 'match.jsonl:4: frame: frame 3 is not in the truth file'
[ ! -e m.json ] || fail "params written after an error"
expect_exit 0 tilecred learn --skip-invalid --truth short.jsonl -o m.json --report m_rep.json match.jsonl
[ "$(python3 -c "import json; print(json.load(open('m_rep.json'))['samples'])")" = 80 ] || fail "skip count"
# not a truth file at all
expect_exit 3 tilecred learn --truth match.jsonl -o m.json match.jsonl
expect_err 'kind: missing'
# usage
expect_exit 2 tilecred learn -o m.json match.jsonl
expect_exit 2 tilecred learn --truth truth.jsonl --static-pose 0,0,0 -o m.json match.jsonl
expect_exit 2 tilecred learn --truth truth.jsonl -o m.json --margin 1 match.jsonl
expect_exit 2 tilecred learn --truth truth.jsonl -o m.json --polarity-quantile 0.5 match.jsonl

# the polarity bound's floor: with polarities in the records (x: 0.5 + 0.005 frame, none below
# among the bads) the bound is at least the goods' 0.5% quantile, their lowest here (0.5);
# --polarity-quantile 0 leaves the gap rule alone, which ends below it
python3 - <<'PY'
import json
with open("mpol.jsonl", "w") as o:
    for l in open("match.jsonl"):
        r = json.loads(l)
        if r["match"]["ok"]:
            r["match"]["refine"] = {"polarity_x": 0.5 + 0.005 * r["frame"], "polarity_y": 0.9}
        o.write(json.dumps(r) + "\n")
PY
expect_exit 0 tilecred learn --truth truth.jsonl -o pq.json mpol.jsonl
expect_exit 0 tilecred learn --truth truth.jsonl --polarity-quantile 0 -o p0.json mpol.jsonl
python3 - <<'PY' || fail "polarity quantile floor"
import json
q = json.load(open("pq.json"))["x"]["polarity_min"]
z = json.load(open("p0.json"))["x"]["polarity_min"]
assert abs(q - 0.5) < 1e-9, q
assert z < 0.5, z
PY
# records without match
echo '{"version":1,"frame":0}' > nm.jsonl
expect_exit 3 tilecred learn --truth truth.jsonl -o m.json nm.jsonl
expect_err 'nm.jsonl:1: match: missing'
