#!/usr/bin/env bash
# tilefuse on a tilesim loop (48 m at 2 m/s, wheel-radius and wheel-base errors): odometry alone
# drifts by metres, the fused trajectory stays within millimetres of the truth. The vision
# measurements are the truth plus noise of the tilecred default variances, with untrusted frames,
# failed matches and outliers that cred missed (the gate must reject them).
source "$TILELOC_SRC/tests/cli/lib.sh"
tilesim --preset loop --speed 2 --rate 0.036 --no-noise --threads 1 -q -o run
[ "$(wc -l < run/odom.jsonl)" -gt 1000 ] || fail "short odometry"

cat > synth.py <<'PY'
import json, sys, math, random
truth_path, rate, latency, seed = sys.argv[1], float(sys.argv[2]), float(sys.argv[3]), int(sys.argv[4])
sx, sy, sth = 0.003, 0.0015, math.radians(0.03)
rng = random.Random(seed)
tr = sorted({r["t"]: r for r in map(json.loads, open(truth_path))}.values(), key=lambda r: r["t"])
ts = [r["t"] for r in tr]
import bisect
def at(t):
    i = max(0, min(bisect.bisect_right(ts, t) - 1, len(tr) - 2))
    a, b = tr[i], tr[i + 1]
    f = (t - a["t"]) / (b["t"] - a["t"])
    d = math.remainder(b["theta"] - a["theta"], 2 * math.pi)
    return a["x"] + f * (b["x"] - a["x"]), a["y"] + f * (b["y"] - a["y"]), math.remainder(a["theta"] + f * d, 2 * math.pi)
t, k, out = tr[0]["t"] + 0.013, 0, 0
while t <= tr[-1]["t"]:
    x, y, th = at(t)
    rec = {"version": 1, "frame": k, "t": round(t + latency, 6), "image": "frames/%06d.pgm" % k, "pixel": "gray8"}
    u = rng.random()
    if u < 0.05:
        rec["match"] = {"ok": False, "reason": "no grid"}
    else:
        pose = {"x": x + rng.gauss(0, sx), "y": y + rng.gauss(0, sy), "theta": th + rng.gauss(0, sth)}
        trusted = [True, True, True]
        if u < 0.10: trusted = [False, False, False]; pose["x"] += 0.15   # a distracter cred caught
        elif u < 0.15: trusted = [False, True, True]
        elif u < 0.17: pose["y"] += 0.05; out += 1                        # one cred missed
        rec["match"] = {"ok": True, "pose": pose}
        var = [sx * sx, sy * sy, sth * sth]
        rec["cred"] = {a: {"rms": 0.1, "mse": 0.001, "trusted": tv, "variance": (v if tv else None)}
                       for a, tv, v in zip(["x", "y", "theta"], trusted, var)}
    print(json.dumps(rec))
    t += 1.0 / rate; k += 1
print(out, file=sys.stderr)
PY
python3 synth.py run/truth.jsonl 8 0 1 > meas.jsonl 2> outliers.txt
python3 synth.py run/truth.jsonl 8 0.1 1 > meas_late.jsonl 2>/dev/null

tilefuse --odom run/odom.jsonl meas.jsonl --truth run/truth.jsonl --report rep.json --plot loop.svg -o fused.jsonl 2> log.txt
cat log.txt
grep -q "fused: RMS" log.txt || fail "no statistics on stderr"
head -c 5 loop.svg | grep -q "<svg\|<?xml" || fail "plot is not SVG"
python3 - rep.json "$(cat outliers.txt)" <<'PY'
import json, sys
r = json.load(open(sys.argv[1])); outliers = int(sys.argv[2])
o, f, c = r["odometry"], r["fused"], r["counts"]
print("odometry final %.3f m, fused RMS %.2f mm final %.2f mm max %.2f mm, jump %.2f mm, gated %d of %d outliers"
      % (o["final"], f["rms"] * 1e3, f["final"] * 1e3, f["max"] * 1e3, r["max_jump"] * 1e3, c["gated"], outliers))
assert o["final"] > 0.5, "odometry should drift > 0.5 m"
assert f["rms"] <= 0.005, "fused RMS above 5 mm"
assert f["final"] <= 0.01, "fused final error above 1 cm"
assert r["max_jump"] < 0.02, "a fused jump above 2 cm"
assert f["theta_rms"] < 0.003, "fused heading RMS above 0.17 deg"
assert outliers >= 3 and c["gated"] >= outliers and c["gated"] <= outliers + 3, "gate count"
assert c["untrusted"] > 10 and c["axes_applied"]["x"] < c["axes_applied"]["y"]
assert f["n"] > 1000 and r["written"] == f["n"]
PY
# The output: one fused record per odometry sample after the start, well-formed.
[ "$(jq_py fused.jsonl 'len(recs)')" -gt 1000 ] || fail "too few fused records"
[ "$(jq_py fused.jsonl 'list(recs[0].keys())')" = "['version', 't', 'x', 'y', 'theta', 'cov']" ] || fail "record fields"
[ "$(jq_py fused.jsonl 'all(len(r["cov"]) == 9 and r["cov"][0] > 0 for r in recs)')" = True ] || fail "cov"
# Deterministic.
tilefuse -q --odom run/odom.jsonl meas.jsonl -o fused2.jsonl
cmp fused.jsonl fused2.jsonl || fail "not deterministic"

# 100 ms camera latency: declared, the error barely grows; ignored, it is much worse.
tilefuse --odom run/odom.jsonl meas_late.jsonl --latency 100ms --truth run/truth.jsonl --report late.json -o late.jsonl 2> late.log
tilefuse --odom run/odom.jsonl meas_late.jsonl --truth run/truth.jsonl --report ignored.json -o ignored.jsonl 2> ignored.log
python3 - rep.json late.json ignored.json <<'PY'
import json, sys
a, b, c = (json.load(open(p)) for p in sys.argv[1:4])
print("fused RMS: on time %.2f mm, 100 ms declared %.2f mm (%d rewinds), ignored %.2f mm (%d gated)"
      % (a["fused"]["rms"] * 1e3, b["fused"]["rms"] * 1e3, b["counts"]["rewinds"], c["fused"]["rms"] * 1e3, c["counts"]["gated"]))
assert b["fused"]["rms"] < 1.2 * a["fused"]["rms"], "declared latency: error grew by 20% or more"
assert b["counts"]["rewinds"] >= b["counts"]["applied"]
assert c["fused"]["rms"] > 3 * a["fused"]["rms"], "ignoring the latency should hurt"
PY
# Per-frame output at the capture times.
tilefuse -q --odom run/odom.jsonl meas_late.jsonl --latency 0.1 --output-rate frames -o frames.jsonl --report fr.json
[ "$(jq_py frames.jsonl 'len(recs)')" -eq "$(( $(wc -l < meas.jsonl) - $(python3 -c "import json; print(json.load(open('fr.json'))['counts']['before_init'])") ))" ] \
  || fail "one record per frame after the start expected"
[ "$(jq_py frames.jsonl 'all(abs((r["t"] - 0.013) * 8 - round((r["t"] - 0.013) * 8)) < 1e-6 for r in recs)')" = True ] \
  || fail "frame time = capture time"
# Odometry alone from the true start: the drift.
tilefuse -q --odom run/odom.jsonl --start 0.5,0.7,0 --truth run/truth.jsonl --report odo.json /dev/null -o odo.jsonl
[ "$(jq_py odo.jsonl 'len(recs)')" -eq "$(wc -l < run/odom.jsonl)" ] || fail "odometry alone: a record per sample"
python3 -c "import json; r = json.load(open('odo.json')); assert r['fused']['final'] > 0.5 and abs(r['fused']['final'] - r['odometry']['final']) < 1e-6"
# Output to a device is written in place (the device node stays).
if [ -c /dev/null ]; then
  tilefuse -q --odom run/odom.jsonl --start 0.5,0.7,0 -o /dev/null /dev/null
  [ -c /dev/null ] || fail "-o /dev/null replaced the device"
fi
echo ok
