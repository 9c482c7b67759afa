#!/usr/bin/env bash
# The odometry error model learned from a run with truth (tilefuse --learn-noise), carried by
# tilematch's tracking priors as match.prior.cov, and the prior gate of tilecred: a tracked
# measurement moved away from its prior loses its trust, the same record without the prior's
# covariance keeps it.
source "$TILELOC_SRC/tests/cli/lib.sh"
tilesim --preset loop --frames 12 --rate 1 --threads 1 -o run -q

# learning: positive variances far below the built-in defaults (tilesim's odometry is good),
# with the provenance; a tracking run needs the truth
expect_exit 0 tilefuse --odom run/odom.jsonl --truth run/truth.jsonl --learn-noise noise.json --segment 1s
expect_err 'stretches of 1 s'
python3 - <<'PY' || fail "learned process noise"
import json
n = json.load(open("noise.json"))
assert n["version"] == 1 and n["learned"]["segments"] >= 10 and n["learned"]["segment"] == 1.0, n
assert 0 < n["forward"] < 1e-5 and 0 < n["lateral"] < 1e-5, n
assert 0 < n["turn"] < 1e-3 and n["heading_drift"] < 1e-4, n
PY
expect_exit 2 tilefuse --odom run/odom.jsonl --learn-noise x.json
expect_err 'needs --truth'
[ ! -e x.json ] || fail "a failed --learn-noise wrote its file"
# a model given along with the one being learned is an error, not silently ignored (before, a
# bad --noise file even stopped the learning)
expect_exit 2 tilefuse --odom run/odom.jsonl --truth run/truth.jsonl --learn-noise x.json --noise noise.json
expect_err 'do not apply'
expect_exit 2 tilefuse --odom run/odom.jsonl --truth run/truth.jsonl --learn-noise x.json --noise-turn 1e-4
[ ! -e x.json ] || fail "a refused --learn-noise wrote its file"
echo '{"version":1,"forward":-1}' > neg.json
expect_exit 3 tilefuse --odom run/odom.jsonl --noise neg.json run/odom.jsonl
expect_err 'neg.json.*forward'

# tracking with the learned model: every prior carries a 3x3 covariance that is wider than the
# anchor's own variance and grows while no measurement anchors
start=$(python3 -c "
import json
f = [json.loads(l) for l in open('run/truth.jsonl')]
f = [r for r in f if r['kind'] == 'frame'][0]
print('%.6f,%.6f,%.8frad' % (f['x'], f['y'], f['theta']))")
expect_exit 0 tilematch --calib run/calib-exact.json --odom run/odom.jsonl --start "$start" --noise noise.json \
  --no-timing -o m.jsonl run/frames.jsonl
python3 - <<'PY' || fail "prior covariance in tracking records"
import json
recs = [json.loads(l) for l in open("m.jsonl")]
assert len(recs) == 12
for r in recs:
    c = r["match"]["prior"]["cov"]
    assert len(c) == 9 and all(c[i] > 0 for i in (0, 4, 8)), c
    assert abs(c[1] - c[3]) < 1e-15 and abs(c[2] - c[6]) < 1e-15, c  # symmetric
# the first prior is the --start covariance (5 cm, 2 deg), later ones are anchored on
# measurements (a few mm)
assert abs(recs[0]["match"]["prior"]["cov"][0] - 0.05 ** 2) < 1e-4
assert max(r["match"]["prior"]["cov"][0] for r in recs[2:]) < 1e-4
PY
expect_exit 0 tilecred -o c.jsonl m.jsonl
python3 - <<'PY' || fail "innovations of tracked frames"
import json
recs = [json.loads(l) for l in open("c.jsonl")]
d = [r["cred"]["prior_distance"] for r in recs if r["cred"]["prior_distance"] is not None]
assert len(d) >= 10 and sorted(d)[len(d) // 2] < 3, d  # consistent with their priors
trusted = sum(r["cred"]["x"]["trusted"] for r in recs)
assert trusted >= 10, trusted
PY

# a trusted measurement moved 3 cm from its prior: gated (all axes), reported on stderr; with
# --prior-gate 0 or without the covariance it stays trusted
python3 - <<'PY'
import json
recs = [json.loads(l) for l in open("c.jsonl")]
k = next(i for i, r in enumerate(recs) if i > 2 and r["cred"]["x"]["trusted"] and r["cred"]["theta"]["trusted"])
r = recs[k]
del r["cred"]
r["match"]["pose"]["x"] += 0.03
json.dump(r, open("moved.jsonl", "w")); open("moved.jsonl", "a").write("\n")
del r["match"]["prior"]["cov"]
json.dump(r, open("nocov.jsonl", "w")); open("nocov.jsonl", "a").write("\n")
PY
expect_exit 0 tilecred -o g.jsonl moved.jsonl
expect_err '1 gated by their prior'
[ "$(jq_py g.jsonl '[recs[0]["cred"][a]["trusted"] for a in ("x", "y", "theta")]')" = "[False, False, False]" ] \
  || fail "the moved measurement was not gated"
[ "$(jq_py g.jsonl 'recs[0]["cred"]["prior_distance"] > 4')" = True ] || fail "prior_distance of the moved measurement"
expect_exit 0 tilecred --prior-gate 0 -o g0.jsonl moved.jsonl
[ "$(jq_py g0.jsonl 'recs[0]["cred"]["x"]["trusted"]')" = True ] || fail "--prior-gate 0 still gated"
expect_exit 0 tilecred -o gn.jsonl nocov.jsonl
[ "$(jq_py gn.jsonl 'recs[0]["cred"]["prior_distance"] is None and recs[0]["cred"]["x"]["trusted"]')" = True ] \
  || fail "a prior without covariance was tested"
expect_exit 2 tilecred --prior-gate -1 moved.jsonl
# the gate counts an assigned variance as at most --gate-variance-cap times the constant one:
# 2 assigned standard deviations off a prior of 0.1 mm pass with the frame's own variance and are
# gated when the bound is a hundredth of the constant variance
python3 - <<'PY'
import json
recs = [json.loads(l) for l in open("c.jsonl")]
k = next(i for i, r in enumerate(recs) if i > 2 and r["cred"]["x"]["trusted"] and r["cred"]["theta"]["trusted"])
r = recs[k]
v = r["cred"]["x"]["variance"]
del r["cred"]
r["match"]["prior"]["cov"] = [1e-8, 0, 0, 0, 1e-8, 0, 0, 0, 1e-10]
r["match"]["prior"]["x"], r["match"]["prior"]["y"], r["match"]["prior"]["theta"] = (
    r["match"]["pose"]["x"] - 2 * v ** 0.5, r["match"]["pose"]["y"], r["match"]["pose"]["theta"])
json.dump(r, open("weak.jsonl", "w")); open("weak.jsonl", "a").write("\n")
PY
expect_exit 0 tilecred --gate-variance-cap 0 -o w0.jsonl weak.jsonl
[ "$(jq_py w0.jsonl 'recs[0]["cred"]["x"]["trusted"] and 1.9 < recs[0]["cred"]["x"]["innovation"] < 2.01')" = True ] \
  || fail "--gate-variance-cap 0: not the frame's own variance"
expect_exit 0 tilecred --gate-variance-cap 0.01 -o w1.jsonl weak.jsonl
[ "$(jq_py w1.jsonl 'recs[0]["cred"]["x"]["trusted"] or recs[0]["cred"]["prior_distance"] < 4')" = False ] \
  || fail "--gate-variance-cap 0.01 did not gate"
expect_exit 2 tilecred --gate-variance-cap -1 weak.jsonl
expect_exit 2 tilematch --calib run/calib-exact.json --odom run/odom.jsonl --start "$start" --gate-reset-time -1s \
  run/frames.jsonl
sed 's/"cov": *\[/"cov": ["a", /' moved.jsonl > badcov.jsonl
expect_exit 3 tilecred badcov.jsonl
expect_err 'badcov.jsonl:1.*match.prior.cov'

# tracked thresholds: learned on the tracked measurements alone (here about 10: --min-tracked 8), in
# the file and the summary; --no-tracked learns one set; applied to tracked records only, and an
# explicit threshold option holds for both sets
expect_exit 0 tilecred learn --world-error --truth run/truth.jsonl --min-tracked 8 -o lt.json --report lr.json m.jsonl
expect_err 'tracked thresholds, learned on the [0-9]+ tracked measurements'
python3 - <<'PY' || fail "tracked thresholds in the learned file and the report"
import json
p, r = json.load(open("lt.json")), json.load(open("lr.json"))
# the tracked samples: the priors tight enough for the gate to reject a bad (1/2 in, 0.5 deg)
# error; the first one (the --start covariance, 5 cm) is not
t = p["tracked"]
assert sorted(k for k in t if k in ("x", "y", "theta")) == ["theta", "x", "y"], t
assert abs(t["position_std_max"] - 0.0127 / 4) < 1e-9 and abs(t["heading_std_max"] - 0.5 / 57.29577951 / 4) < 1e-9, t
covs = [json.loads(l)["match"]["prior"]["cov"] for l in open("m.jsonl")]
tight = sum(c[0] ** .5 <= t["position_std_max"] and c[4] ** .5 <= t["position_std_max"]
            and c[8] ** .5 <= t["heading_std_max"] for c in covs)
assert covs[0][0] ** .5 > t["position_std_max"] and 8 <= tight <= 11, tight
assert p["learned"]["tracked"]["samples"] == tight, (p["learned"], tight)
assert r["tracked"]["learned"] and r["tracked"]["axes"]["x"]["confusion"]["trusted_bad"] == 0, r["tracked"]
PY
expect_exit 0 tilecred learn --world-error --truth run/truth.jsonl --min-tracked 8 --no-tracked -o l1.json --report /dev/null m.jsonl
python3 -c 'import json; assert "tracked" not in json.load(open("l1.json"))' || fail "--no-tracked wrote tracked thresholds"
expect_exit 2 tilecred learn --truth run/truth.jsonl --min-tracked 0 -o l0.json m.jsonl
python3 - <<'PY'
import json
p = json.load(open("lt.json"))
p["x"]["rms_max"] = 0.0          # the untracked records: x never trusted
p["tracked"]["x"]["rms_max"] = 1.0
p["tracked"]["x"]["mse_max"] = 1.0
json.dump(p, open("split.json", "w"))
PY
python3 - <<'PY'
import json
r = json.loads(open("moved.jsonl").readline())
r["match"]["pose"]["x"] -= 0.03  # back at its prior
json.dump(r, open("back.jsonl", "w")); open("back.jsonl", "a").write("\n")
del r["match"]["prior"]["cov"]
json.dump(r, open("backnocov.jsonl", "w")); open("backnocov.jsonl", "a").write("\n")
PY
expect_exit 0 tilecred --params split.json -o s1.jsonl back.jsonl
expect_err '1 tested with the tracked thresholds'
[ "$(jq_py s1.jsonl 'recs[0]["cred"]["x"]["trusted"]')" = True ] || fail "a tracked record was not tested with the tracked thresholds"
expect_exit 0 tilecred --params split.json -o s2.jsonl backnocov.jsonl
[ "$(jq_py s2.jsonl 'recs[0]["cred"]["x"]["trusted"]')" = False ] || fail "an untracked record got the tracked thresholds"
expect_exit 0 tilecred --params split.json --x-rms-max 0 -o s3.jsonl back.jsonl
[ "$(jq_py s3.jsonl 'recs[0]["cred"]["x"]["trusted"]')" = False ] || fail "--x-rms-max did not hold for a tracked record"

# the tracking-only options outside tracking mode
expect_exit 2 tilematch --calib run/calib-exact.json --noise noise.json run/frames.jsonl
expect_exit 2 tilematch --calib run/calib-exact.json --noise-forward 1e-6 run/frames.jsonl
echo ok
