#!/usr/bin/env python3
"""score_matches.py RUN_DIR RECORDS: one line "frames right trusted rms_mm rms_deg edges" for
tilecred records of a tilesim run: right = matched within 1/2 in and 0.5 deg of the truth,
trusted = all three axes trusted, the RMS of the position (mm) and heading (deg) errors over the
trusted frames (nan when none), edges = mean plan-view edge points per frame."""
import json
import math
import sys

run, recs = sys.argv[1], sys.argv[2]
truth = {t["frame"]: t for t in map(json.loads, open(run + "/truth.jsonl")) if t["kind"] == "frame"}
n = right = trusted = 0
se_pos = se_theta = 0.0
edges = 0
for line in open(recs):
    r = json.loads(line)
    n += 1
    edges += r.get("plan", {}).get("edges", 0)
    m = r["match"]
    if not m["ok"]:
        continue
    g = truth[r["frame"]]
    dp = math.hypot(m["pose"]["x"] - g["x"], m["pose"]["y"] - g["y"])
    dt = math.degrees(abs(math.remainder(m["pose"]["theta"] - g["theta"], 2 * math.pi)))
    right += dp <= 0.0127 and dt <= 0.5
    c = r.get("cred", {})
    if all(c.get(a, {}).get("trusted") for a in ("x", "y", "theta")):
        trusted += 1
        se_pos += dp * dp
        se_theta += dt * dt
rms_p = 1e3 * math.sqrt(se_pos / trusted) if trusted else float("nan")
rms_t = math.sqrt(se_theta / trusted) if trusted else float("nan")
print(n, right, trusted, "%.2f" % rms_p, "%.3f" % rms_t, round(edges / max(n, 1)))
