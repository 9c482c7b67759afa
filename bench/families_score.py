#!/usr/bin/env python3
"""Scores one family's tilecred records against the truth (bench/families.sh), or prints the table.

score: families_score.py FAMILY ROLE DIR...  -> JSON on stdout (DIR: run/, cred.jsonl, calib-report.json)
table: families_score.py --table DIR FAMILY...                          -> markdown on stdout
Right: position error <= 1/2 in and heading error <= 0.5 deg. Trusted: x, y and theta trusted.
False trust: a trusted axis whose error exceeds its bound (x, y: 1/2 in each; theta: 0.5 deg).
"""
import json
import math
import sys

POS, HEAD = 0.0127, math.radians(0.5)


def records(path):
    with open(path) as f:
        return [json.loads(line) for line in f if line.strip()]


def score_dir(d, acc):
    truth = {r["frame"]: r for r in records(f"{d}/run/truth.jsonl") if r.get("kind") == "frame"}
    creds = {r.get("frame"): r for r in records(f"{d}/cred.jsonl")}
    # A frame tilecred skipped (an invalid match record) counts as neither right nor trusted.
    acc["frames"] += len(truth)
    acc["skipped"] += len(set(truth) - set(creds))
    for frame, t in sorted(truth.items()):
        r = creds.get(frame)
        if r is None:
            continue
        m = r.get("match") or {}
        cred = r.get("cred") or {}
        if not m.get("ok") or "pose" not in m:
            continue
        p = m["pose"]
        dx, dy = p["x"] - t["x"], p["y"] - t["y"]
        dt = math.remainder(p["theta"] - t["theta"], 2 * math.pi)
        ok = math.hypot(dx, dy) <= POS and abs(dt) <= HEAD
        acc["right"] += ok
        axes = {a: bool((cred.get(a) or {}).get("trusted")) for a in ("x", "y", "theta")}
        if any(axes[a] and abs(e) > b for a, e, b in (("x", dx, POS), ("y", dy, POS), ("theta", dt, HEAD))):
            acc["false_trusts"] += 1
        if all(axes.values()):
            acc["trusted"] += 1
            acc["right_trusted"] += ok
            acc["sq_pos"].append(dx * dx + dy * dy)
            acc["sq_head"].append(dt * dt)
    rep = json.load(open(f"{d}/calib-report.json"))
    px = (rep.get("truth") or {}).get("plan_to_image_px") or {}
    if isinstance(px, dict) and px.get("rms") is not None:
        acc["calib_px"].append(px["rms"])
    acc["floors"].append(json.load(open(f"{d}/run/run.json")).get("floor"))


def score(family, role, *dirs):
    acc = {"frames": 0, "skipped": 0, "right": 0, "trusted": 0, "right_trusted": 0, "false_trusts": 0,
           "sq_pos": [], "sq_head": [], "calib_px": [], "floors": []}
    for d in dirs:
        score_dir(d, acc)
    rms = lambda v: math.sqrt(sum(v) / len(v)) if v else None
    out = {k: acc[k] for k in ("frames", "skipped", "right", "trusted", "right_trusted", "false_trusts")}
    out.update({
        "family": family, "role": role,
        "trusted_pos_rms_mm": None if not acc["sq_pos"] else 1e3 * rms(acc["sq_pos"]),
        "trusted_head_rms_deg": None if not acc["sq_head"] else math.degrees(rms(acc["sq_head"])),
        "calib_px_rms": max(acc["calib_px"]) if acc["calib_px"] else None,
        "floors": acc["floors"],
    })
    return out


def fmt(v, digits):
    return "-" if v is None else f"{v:.{digits}f}"


def table(out_dir, families):
    rows = [json.load(open(f"{out_dir}/{f}/score.json")) for f in families]
    print("| family | role | camera (f px / h m / pitch deg / k1) | tile (m) | calib plan->px RMS | right | "
          "trusted of right | false trusts | trusted pos RMS (mm) | trusted heading RMS (deg) | skipped |")
    print("|---|---|---|---|---:|---:|---:|---:|---:|---:|---:|")
    for role in ("development", "judging", "-"):
        for s in (r for r in rows if r["role"] == role):
            fls = s["floors"]
            if len(fls) == 1:
                fl = fls[0] or {}
                c, g = fl.get("camera", {}), fl.get("grid", {})
                cam = f"{fl.get('mount', '?')} {c.get('focal', 0):.0f}/{c.get('height', 0):.2f}/{c.get('pitch', 0):.0f}/{c.get('k1', 0):.2f}"
                tile = f"{g.get('period_x', 0):.3f} x {g.get('period_y', 0):.3f}"
            else:
                cam, tile = f"{len(fls)} draws", f"{len(fls)} draws"
            n = max(s["frames"], 1)
            share = "-" if not s["right"] else f"{100 * s['right_trusted'] / s['right']:.0f}%"
            print(f"| {s['family']} | {role} | {cam} | {tile} | {fmt(s['calib_px_rms'], 2)} | "
                  f"{100 * s['right'] / n:.0f}% ({s['right']}/{s['frames']}) | {share} | {s['false_trusts']} | "
                  f"{fmt(s['trusted_pos_rms_mm'], 2)} | {fmt(s['trusted_head_rms_deg'], 3)} | {s['skipped']} |")


    for s in rows:
        if len(s["floors"]) > 1:
            print(f"\n{s['family']}: the draws (focal px/height m/pitch deg/k1, tile m, grout width and contrast: + darker, - lighter, hall width m):")
            for fl in s["floors"]:
                c, g, gr = fl["camera"], fl["grid"], fl["grout"]
                hall = f", hallway {fl['hall_width']:.2f}" if "hall_width" in fl else ""
                print(f"- {c['focal']:.0f}/{c['height']:.2f}/{c['pitch']:.0f}/{c['k1']:.2f}, {g['period_x']:.3f} x "
                      f"{g['period_y']:.3f}, grout {1e3 * gr['width']:.1f} mm {100 * gr['contrast']:+.0f}%{hall}")


if __name__ == "__main__":
    if sys.argv[1] == "--table":
        table(sys.argv[2], sys.argv[3:])
    else:
        print(json.dumps(score(*sys.argv[1:])))
