#!/usr/bin/env bash
# tilecred (apply): constructed match records get a "cred" object with the right flags; not-ok
# matches are untrusted; bad input exits 3 (or is skipped with --skip-invalid).
source "$TILELOC_SRC/tests/cli/lib.sh"

python3 - <<'PY'
import json, math
P = 0.3048
def cf(start, step, n, period, peaks, floor):
    v = [floor] * n
    for c, a, w in peaks:
        for i in range(n):
            d = start + i * step - c
            if period > 0: d = (d + period / 2) % period - period / 2
            v[i] += a * math.exp(-0.5 * (d / w) ** 2)
    return {"start": start, "step": step, "period": period, "values": v}
with open("match.jsonl", "w") as out:
    for f in range(6):
        kind = ["good", "good", "bimodal_x", "flat_theta", "not_ok", "good"][f]
        th = 0.01
        thc = cf(th - 0.035, 0.00175, 41, 0, [] if kind == "flat_theta" else [(th, 10, 0.0015)], 1.0 if kind == "flat_theta" else 0.02)
        xc = cf(0, P / 100, 100, P, [(0.1, 10, 0.003)] + ([(0.25, 10, 0.003)] if kind == "bimodal_x" else []), 0.02)
        yc = cf(0, P / 100, 100, P, [(0.2, 10, 0.003)], 0.02)
        m = {"ok": kind != "not_ok"}
        if kind == "not_ok":
            m["reason"] = "too few edge points"
        else:
            m["pose"] = {"x": 1.0, "y": 2.0, "theta": th}
            m["conf"] = {"theta": thc, "x": xc, "y": yc}
            # grid-line contrasts (tilematch's refinement); frame 5 carries none
            if f != 5: m["refine"] = {"contrast_x": 1.8 if f == 1 else 3.0, "contrast_y": 3.0}
        out.write(json.dumps({"version": 1, "frame": f, "t": 0.1 * f, "image": "f.pgm", "match": m}) + "\n")
PY

# fixed thresholds (the shipped file is tuned on tilesim and may change)
cat > fixed.json <<'J'
{"version": 1,
 "x": {"rms_max": 0.5, "mse_max": 0.002, "variance": 1e-05, "baseline": "none"},
 "y": {"rms_max": 0.5, "mse_max": 0.002, "variance": 2.25e-06, "baseline": "none"},
 "theta": {"rms_max": 0.5, "mse_max": 3e-05, "variance": 2.741556778080377e-07, "baseline": "none"}}
J
expect_exit 0 tilecred --params fixed.json match.jsonl -o out.jsonl
[ "$(jq_py out.jsonl 'len(recs)')" = 6 ] || fail "record count"
# field order: existing fields unchanged, cred appended
[ "$(jq_py out.jsonl 'list(recs[0].keys())')" = "['version', 'frame', 't', 'image', 'match', 'cred']" ] || fail "field order"
[ "$(jq_py out.jsonl '[r["cred"]["x"]["trusted"] for r in recs]')" = "[True, True, False, False, False, True]" ] || fail "x flags"
[ "$(jq_py out.jsonl '[r["cred"]["y"]["trusted"] for r in recs]')" = "[True, True, True, False, False, True]" ] || fail "y flags"
[ "$(jq_py out.jsonl '[r["cred"]["theta"]["trusted"] for r in recs]')" = "[True, True, True, False, False, True]" ] || fail "theta flags"
# thesis variances on trusted axes, null on untrusted
jq_py out.jsonl 'recs[0]["cred"]["theta"]["variance"]' | python3 -c "import sys; v=float(sys.stdin.read()); assert 1e-8 < v < 1e-5, v" || fail "theta variance"
[ "$(jq_py out.jsonl 'recs[2]["cred"]["x"]["variance"]')" = None ] || fail "untrusted variance not null"
[ "$(jq_py out.jsonl 'recs[4]["cred"]["x"]["rms"]')" = None ] || fail "not-ok rms not null"
# two equal x peaks 0.15 m apart: mse about half the squared separation
jq_py out.jsonl 'recs[2]["cred"]["x"]["mse"]' | python3 -c "import sys; v=float(sys.stdin.read()); assert 0.008 < v < 0.013, v" || fail "bimodal mse"
jq_py out.jsonl 'recs[3]["cred"]["theta"]["rms"]' | python3 -c "import sys; v=float(sys.stdin.read()); assert v > 0.95, v" || fail "flat rms"

# stdin/stdout and determinism
tilecred --params fixed.json < match.jsonl > out2.jsonl
cmp out.jsonl out2.jsonl || fail "stdin output differs"

# overrides: a huge mse threshold trusts the bimodal x
expect_exit 0 tilecred --params fixed.json --x-mse-max 1 match.jsonl -o o3.jsonl
[ "$(jq_py o3.jsonl 'recs[2]["cred"]["x"]["trusted"]')" = True ] || fail "--x-mse-max"
expect_exit 0 tilecred --params fixed.json --theta-variance 4e-6 match.jsonl -o o4.jsonl
[ "$(jq_py o4.jsonl 'recs[0]["cred"]["theta"]["variance"]')" = 4e-06 ] || fail "--theta-variance"

# the shipped file: the clean frames are trusted, the flat heading and the not-ok frame are not,
# nor frame 5, which carries no grid-line contrast (the shipped file has a contrast bound)
expect_exit 0 tilecred match.jsonl -o shipped.jsonl
[ "$(jq_py shipped.jsonl '[r["cred"]["theta"]["trusted"] for r in recs]')" = "[True, True, True, False, False, False]" ] || fail "shipped theta flags"
[ "$(jq_py shipped.jsonl 'recs[0]["cred"]["x"]["trusted"] and recs[0]["cred"]["y"]["trusted"]')" = True ] || fail "shipped x/y"
# baseline override: min removes the floor (the mse of a clean peak drops from 6e-4 to 1e-5)
expect_exit 0 tilecred --params fixed.json --baseline min match.jsonl -o o6.jsonl
[ "$(jq_py o6.jsonl 'recs[0]["cred"]["x"]["mse"] < 1e-4')" = True ] || fail "--baseline min"
expect_exit 2 tilecred --baseline max match.jsonl

# a params file
cat > p.json <<'J'
{"version": 1, "x": {"rms_max": 0.0, "mse_max": 0.0, "variance": 1e-4}}
J
expect_exit 0 tilecred --params p.json match.jsonl -o o5.jsonl
[ "$(jq_py o5.jsonl 'sum(r["cred"]["x"]["trusted"] for r in recs)')" = 0 ] || fail "params file"
echo '{"x": {"rms_max": "a"}}' > bad.json
expect_exit 3 tilecred --params bad.json match.jsonl
expect_err 'bad.json.*x.rms_max'
expect_exit 4 tilecred --params missing.json match.jsonl

# pictures
expect_exit 0 tilecred match.jsonl -o /dev/null --plot-dir pics
for f in estimates_x estimates_y estimates_theta; do grep -q '</svg>' "pics/$f.svg" || fail "$f.svg"; done

# bad input: a record without "match" -> 3 naming the line; --skip-invalid drops it
{ head -2 match.jsonl; echo '{"version":1,"frame":9}'; tail -1 match.jsonl; } > nomatch.jsonl
expect_exit 3 tilecred nomatch.jsonl -o x.jsonl
expect_err 'nomatch.jsonl:3: match: missing'
[ ! -e x.jsonl ] || fail "output left behind after an error"
expect_exit 0 tilecred --skip-invalid nomatch.jsonl -o x.jsonl
[ "$(jq_py x.jsonl 'len(recs)')" = 3 ] || fail "skip-invalid count"
expect_err 'skipped 1 invalid'
# empty confidence arrays
python3 -c "
import json
r=json.loads(open('match.jsonl').readline()); r['match']['conf']['y']['values']=[]
print(json.dumps(r))" > empty.jsonl
expect_exit 3 tilecred empty.jsonl
expect_err 'match.conf.y.values: empty'
# the contrast bounds: x needs 2 (frame 1's 1.8 fails, frame 5 has none), theta none at first,
# then 1.5 (frame 5 without contrasts loses theta, and so x and y; the flat heading and the
# not-ok frame were untrusted anyway)
expect_exit 0 tilecred --params fixed.json --x-contrast-min 2 match.jsonl -o c.jsonl
python3 - <<'PY' || fail "contrast bounds"
import json
r = {j["frame"]: j["cred"] for j in map(json.loads, open("c.jsonl"))}
flags = lambda f: [r[f][a]["trusted"] for a in ("x", "y", "theta")]
assert flags(0) == [True, True, True], flags(0)
assert flags(1) == [False, True, True], flags(1)
assert flags(5) == [False, True, True], flags(5)
assert r[1]["x"]["contrast"] == 1.8 and r[1]["theta"]["contrast"] == 1.8 and r[5]["x"]["contrast"] is None
PY
expect_exit 0 tilecred --params fixed.json --x-contrast-min 2 --theta-contrast-min 1.5 match.jsonl -o c.jsonl
[ "$(jq_py c.jsonl '[r["cred"]["theta"]["trusted"] for r in recs]')" = "[True, True, True, False, False, False]" ] ||
  fail "theta contrast bound: $(jq_py c.jsonl '[r["cred"]["theta"]["trusted"] for r in recs]')"
for bad in '"3"' -1; do
  python3 -c "
import json,sys
r=json.loads(open('match.jsonl').readline()); r['match']['refine']['contrast_x']=json.loads(sys.argv[1])
print(json.dumps(r))" "$bad" > badc.jsonl
  expect_exit 3 tilecred badc.jsonl
  expect_err 'badc.jsonl:1: match.refine.contrast_x'
done
# the rival peak: the bimodal x (two equal peaks 150 mm apart) has a rival of 1; a huge mse
# threshold trusts it, a rival bound of 0.5 does not, and leaves the single-peaked ones alone
expect_exit 0 tilecred --params fixed.json --x-mse-max 1 --x-rival-max 0.5 match.jsonl -o q.jsonl
python3 - <<'PY' || fail "rival bound"
import json
r = [json.loads(l)["cred"] for l in open("q.jsonl")]
assert [c["x"]["trusted"] for c in r] == [True, True, False, False, False, True], [c["x"]["trusted"] for c in r]
assert abs(r[2]["x"]["rival"] - 1.0) < 0.02 and r[0]["x"]["rival"] < 0.01 and r[0]["theta"]["rival"] is None
PY
# per-frame variances: with a variance scale, a trusted axis gets scale * sigma^2 from the
# match's fit sigmas; a frame without sigmas keeps the constant variance
python3 - <<'PY'
import json
with open("sig.jsonl", "w") as o:
    for i, l in enumerate(open("match.jsonl")):
        r = json.loads(l)
        if i != 1: r["match"].setdefault("refine", {}).update(sigma_x=0.001 * (i + 1), sigma_y=0.0005, sigma_theta=2e-4,
                                                          corr_xy=0.05, corr_xtheta=-0.1, corr_ytheta=-0.8)
        o.write(json.dumps(r) + "\n")
PY
expect_exit 0 tilecred --params fixed.json --x-variance-scale 4 --x-variance 3e-6 sig.jsonl -o v.jsonl
python3 - <<'PY' || fail "variance scale"
import json
r = [json.loads(l)["cred"]["x"] for l in open("v.jsonl")]
assert r[0]["trusted"] and abs(r[0]["variance"] - 4e-6) < 1e-12, r[0]
assert r[1]["trusted"] and abs(r[1]["variance"] - 3e-6) < 1e-12, r[1]
assert all(c["variance"] is None for c in r if not c["trusted"])
c = [json.loads(l)["cred"]["correlation"] for l in open("v.jsonl")]
assert c[0] == {"xy": 0.05, "xtheta": -0.1, "ytheta": -0.8} and c[1] is None, c[:2]
PY
# the variance model's exponents from the parameter file: scale * sigma^1 * contrast^-1
python3 - <<'PY'
import json
p = json.load(open("fixed.json"))
p["x"].update(variance_scale=0.02, variance_sigma_exponent=1, variance_contrast_exponent=-1)
json.dump(p, open("expo.json", "w"))
with open("sigc.jsonl", "w") as o:
    for i, l in enumerate(open("sig.jsonl")):
        r = json.loads(l)
        if i == 0: r["match"]["refine"].update(contrast_x=2.5, contrast_y=3.0)
        o.write(json.dumps(r) + "\n")
PY
expect_exit 0 tilecred --params expo.json sigc.jsonl -o ve.jsonl
python3 - <<'PY' || fail "variance exponents"
import json
r = [json.loads(l)["cred"]["x"] for l in open("ve.jsonl")]
assert r[0]["trusted"] and abs(r[0]["variance"] - 0.02 * 0.001 / 2.5) < 1e-12, r[0]
assert r[1]["trusted"] and abs(r[1]["variance"] - 1e-5) < 1e-12, r[1]  # no sigma, no contrast: the constant
PY
python3 -c "
import json
p=json.load(open('expo.json')); p['x']['variance_contrast_exponent']=9
print(json.dumps(p))" > badexp.json
expect_exit 3 tilecred --params badexp.json sigc.jsonl
expect_err 'badexp.json: x.variance_contrast_exponent: must be a number in \[-8, 8\]'
expect_exit 0 tilecred --params fixed.json sig.jsonl -o v0.jsonl
[ "$(jq_py v0.jsonl 'recs[0]["cred"]["x"]["variance"]')" = 1e-05 ] || fail "no variance scale: constant variance"
python3 -c "
import json
r=json.loads(open('sig.jsonl').readline()); r['match']['refine']['sigma_theta']='a'
print(json.dumps(r))" > bads.jsonl
expect_exit 3 tilecred bads.jsonl
expect_err 'bads.jsonl:1: match.refine.sigma_theta'
python3 -c "
import json
r=json.loads(open('sig.jsonl').readline()); r['match']['refine']['corr_ytheta']=1.5
print(json.dumps(r))" > badr.jsonl
expect_exit 3 tilecred badr.jsonl
expect_err 'badr.jsonl:1: match.refine.corr_ytheta'
expect_exit 2 tilecred --y-variance-scale -1 match.jsonl
expect_exit 2 tilecred --x-rival-max 1.5 match.jsonl
expect_exit 2 tilecred --theta-rival-max 0.5 match.jsonl
expect_exit 2 tilecred --theta-contrast-min -1 match.jsonl
expect_exit 2 tilecred --x-rms-max -1 match.jsonl
expect_exit 2 tilecred --bogus
