#!/usr/bin/env bash
# The photometric refinement (tilematch --photometric) on the noise preset's noisiest frames,
# priors = the true poses: refined on the gray image's grout lines, every frame lands within
# 2 mm and 0.1 deg and the RMS falls well below the edge fit's. auto refines only frames whose
# grid-line contrast is below --photo-contrast or whose image noise is above --photo-noise;
# tilecred then takes the refinement's sigmas.
# Measured when written: position RMS 3.0 -> 0.7 mm, heading 0.12 -> 0.03 deg.
source "$TILELOC_SRC/tests/cli/lib.sh"
tilesim --preset noise --frames 20 --threads 1 -o run -q
with_truth_priors run run/pri.jsonl
# the last 8 frames: read noise 8 to 12 DN
tail -n 8 run/pri.jsonl > run/noisy.jsonl
expect_exit 0 tilematch --photometric off --calib run/calib-exact.json --no-timing -o off.jsonl run/noisy.jsonl
expect_exit 0 tilematch --photometric always --calib run/calib-exact.json -o always.jsonl run/noisy.jsonl
expect_exit 0 tilematch --photo-contrast 1.7 --photo-noise 0 --photo-polarity -1 --calib run/calib-exact.json --no-timing -o auto.jsonl run/noisy.jsonl
expect_exit 0 tilematch --photo-contrast 0 --photo-polarity -1 --calib run/calib-exact.json --no-timing -o auto-noise.jsonl run/pri.jsonl
cat > errors.py <<'PY'
import json, math, sys
truth = {t["frame"]: t for t in map(json.loads, open("run/truth.jsonl")) if t["kind"] == "frame"}
h, p = [], []
for rec in map(json.loads, open(sys.argv[1])):
    m = rec["match"]
    assert m["ok"], rec["frame"]
    t, q = truth[rec["frame"]], m["pose"]
    h.append(abs(math.degrees(math.remainder(q["theta"] - t["theta"], 2 * math.pi))))
    p.append(1000 * math.hypot(q["x"] - t["x"], q["y"] - t["y"]))
rms = lambda v: math.sqrt(sum(x * x for x in v) / len(v))
print("%.3f %.4f %.3f %.4f" % (rms(p), rms(h), max(p), max(h)))
PY
read -r p0 h0 _ _ < <(python3 errors.py off.jsonl) || fail "off: bad records"
read -r p1 h1 pmax hmax < <(python3 errors.py always.jsonl) || fail "always: bad records"
echo "edge fit: position RMS $p0 mm, heading $h0 deg; photometric: $p1 mm, $h1 deg (max $pmax mm, $hmax deg)"
python3 -c "import sys; p0, h0, p1, h1, pm, hm = map(float, sys.argv[1:]); sys.exit(0 if p1 < 1.5 and h1 < 0.06 and pm < 2.5 and hm < 0.12 and p1 < 0.5 * p0 and h1 < 0.6 * h0 else 1)" \
  "$p0" "$h0" "$p1" "$h1" "$pmax" "$hmax" || fail "the photometric refinement did not bring the errors down enough"
# the record: photometric object with sigmas and the shift that moved the edge fit's pose
[[ $(jq_py always.jsonl 'all(r["match"]["photometric"]["ok"] and r["match"]["photometric"]["sigma_x"] > 0 and r["match"]["photometric"]["slices_x"] >= 3 and "photometric" in r["match"]["time_ms"] for r in recs)') == True ]] \
  || fail "always: photometric objects incomplete"
[[ $(jq_py off.jsonl 'any("photometric" in r["match"] for r in recs)') == False ]] || fail "off: photometric object present"
# auto: refined exactly where a family's contrast is below the bound
[[ $(jq_py auto.jsonl 'all(("photometric" in r["match"]) == (min(r["match"]["refine"]["contrast_x"], r["match"]["refine"]["contrast_y"]) < 1.7) for r in recs)') == True ]] \
  || fail "auto: refined frames do not follow the contrast bound"
[[ $(jq_py auto.jsonl 'any("image_noise" in r["match"] for r in recs)') == False ]] || fail "auto, --photo-noise 0: noise measured"
# auto with the noise trigger alone: refined exactly where the image noise is above 1.6, which
# the noisiest frames (read noise 8 to 12 DN) all are and the first ones (0.5 to 2 DN) are not
[[ $(jq_py auto-noise.jsonl 'all(("photometric" in r["match"]) == (r["match"]["image_noise"] > 1.6) for r in recs)') == True ]] \
  || fail "auto: refined frames do not follow the noise bound"
[[ $(jq_py auto-noise.jsonl '[("photometric" in r["match"]) for r in recs[-8:]] == [True] * 8 and not any("photometric" in r["match"] for r in recs[:4])') == True ]] \
  || fail "auto: the noise bound did not pick the noisy frames"
expect_exit 2 tilematch --photo-noise -1 --calib run/calib-exact.json run/noisy.jsonl
# tilecred takes the refinement's sigmas: its variances follow them, not the edge fit's
expect_exit 0 tilecred always.jsonl -o cred.jsonl
[[ $(jq_py cred.jsonl 'sum(1 for r in recs if r["cred"]["x"]["trusted"])') -ge 4 ]] || fail "too few trusted frames"
# the grout depth: tilecred compares the refinement's depths (theta: the deeper family) with
# depth_min; a bound deeper than any grout untrusts every axis, 0 turns it off
[[ $(jq_py cred.jsonl 'all(r["cred"]["x"]["depth"] == r["match"]["photometric"]["depth_x"] and r["cred"]["theta"]["depth"] == max(r["match"]["photometric"]["depth_x"], r["match"]["photometric"]["depth_y"]) for r in recs)') == True ]] \
  || fail "cred depths are not the refinement's"
expect_exit 0 tilecred --depth-min 1000 always.jsonl -o deep.jsonl
[[ $(jq_py deep.jsonl 'any(r["cred"][a]["trusted"] for r in recs for a in ("x", "y", "theta"))') == False ]] \
  || fail "--depth-min 1000: an axis still trusted"
expect_exit 0 tilecred --depth-min 0 --depth-balance-min 0 always.jsonl -o nodepth.jsonl
[[ $(jq_py nodepth.jsonl 'sum(1 for r in recs if r["cred"]["theta"]["trusted"])') -ge 4 ]] || fail "--depth-min 0: too few trusted"
expect_exit 2 tilecred --depth-min -1 always.jsonl
# tilecred learn: depth_min is 0.65 of the good measurements' median depth (all 20 frames refined:
# 40 family depths, every one good with the true poses as priors)
expect_exit 0 tilematch --photometric always --calib run/calib-exact.json --no-timing -o always-all.jsonl run/pri.jsonl
expect_exit 0 tilecred learn --truth run/truth.jsonl -o learned.json --report learned-report.json always-all.jsonl
python3 - <<'PY' || fail "learned depth_min is not 0.65 of the median good depth"
import json, statistics
d = [r["match"]["photometric"][k] for r in map(json.loads, open("always-all.jsonl")) for k in ("depth_x", "depth_y")]
p, rep = json.load(open("learned.json")), json.load(open("learned-report.json"))
assert rep["depth"]["learned"] and rep["depth"]["good_samples"] == 40, rep["depth"]
assert abs(p["depth_min"] - 0.65 * statistics.median(d)) < 1e-9 * p["depth_min"], (p["depth_min"], statistics.median(d))
assert rep["depth"]["good_below"] == 0
PY
expect_exit 0 tilecred learn --truth run/truth.jsonl --depth-fraction 0 -o kept.json always-all.jsonl
[[ $(jq -r .depth_min kept.json) == "$(jq -r '.depth_min // 0' "$TILELOC_SRC/share/tileloc/credibility.json")" ]] \
  || fail "--depth-fraction 0: depth_min not the base file's"
expect_exit 2 tilecred learn --truth run/truth.jsonl --depth-fraction 1.5 -o bad.json always-all.jsonl
# usage errors: a photometric option without --calib, a bad mode
expect_exit 2 tilematch --photometric always off.jsonl
expect_err "need --calib"
expect_exit 2 tilematch --photometric sometimes --calib run/calib-exact.json run/noisy.jsonl
expect_exit 2 tilematch --grout-width 0 --calib run/calib-exact.json run/noisy.jsonl
echo PASS
