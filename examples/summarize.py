#!/usr/bin/env python3
"""Accuracy/speed summary of a localized run: per-frame vision errors of trusted measurements
against the truth, trusted fractions, matcher time per frame, and the fused/odometry errors from
tilefuse's report.  usage: summarize.py MEASUREMENTS.jsonl TRUTH.jsonl FUSE_REPORT.json"""
import json, math, statistics, sys

def records(path):
    with open(path) as f:
        return [json.loads(l) for l in f if l.strip()]

meas, truth, report = records(sys.argv[1]), records(sys.argv[2]), json.load(open(sys.argv[3]))
true_pose = {r["frame"]: r for r in truth if r.get("kind") == "frame"}
n = len(meas)
trusted = {a: 0 for a in ("x", "y", "theta")}
pos_err, head_err, times, false_trust = [], [], [], 0
for m in meas:
    cred, match = m.get("cred", {}), m.get("match", {})
    for a in trusted:
        trusted[a] += bool(cred.get(a, {}).get("trusted"))
    tm = match.get("time_ms", {})
    if "total" in tm:
        times.append(tm["total"])
    t = true_pose.get(m.get("frame"))
    if t and match.get("ok") and all(cred.get(a, {}).get("trusted") for a in trusted):
        p = match["pose"]
        e = math.hypot(p["x"] - t["x"], p["y"] - t["y"])
        h = abs((p["theta"] - t["theta"] + math.pi) % (2 * math.pi) - math.pi)
        pos_err.append(e); head_err.append(h)
        false_trust += e > 0.0127 or math.degrees(h) > 0.5

rms = lambda v: math.sqrt(sum(x * x for x in v) / len(v)) if v else float("nan")
print(f"frames                       {n}")
print("trusted (x / y / theta)      " + " / ".join(f"{100 * trusted[a] / max(n, 1):.0f}%" for a in trusted))
print(f"vision, trusted frames       position RMS {1000 * rms(pos_err):.1f} mm, max {1000 * max(pos_err, default=float('nan')):.1f} mm; "
      f"heading RMS {math.degrees(rms(head_err)):.3f} deg")
print(f"false trusts (>1/2in, >0.5deg) {false_trust}")
if times:
    print(f"match time per frame         median {statistics.median(times):.2f} ms")
for k, label in (("odometry", "odometry alone"), ("fused", "fused")):
    s = report.get(k)
    if s:
        print(f"{label:<28} RMS {1000 * s['rms']:.1f} mm, max {1000 * s['max']:.1f} mm, final {1000 * s['final']:.1f} mm")
if "max_jump" in report:
    print(f"largest fused correction     {1000 * report['max_jump']:.1f} mm")
