#!/usr/bin/env python3
"""Scores one family's tilecred records against the truth (bench/families.sh), or prints the table.

score: families_score.py FAMILY ROLE TRUTH CRED CALIB_REPORT RUN_JSON  -> JSON on stdout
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


def score(family, role, truth_path, cred_path, report_path, run_path):
    truth = {r["frame"]: r for r in records(truth_path) if r.get("kind") == "frame"}
    creds = {r.get("frame"): r for r in records(cred_path)}
    # A frame tilecred skipped (an invalid match record) counts as neither right nor trusted.
    n, skipped = len(truth), len(set(truth) - set(creds))
    right = trusted = right_trusted = false_trusts = 0
    sq_pos, sq_head = [], []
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
        right += ok
        axes = {a: bool((cred.get(a) or {}).get("trusted")) for a in ("x", "y", "theta")}
        if any(axes[a] and abs(e) > b for a, e, b in (("x", dx, POS), ("y", dy, POS), ("theta", dt, HEAD))):
            false_trusts += 1
        if all(axes.values()):
            trusted += 1
            right_trusted += ok
            sq_pos.append(dx * dx + dy * dy)
            sq_head.append(dt * dt)
    rep = json.load(open(report_path)) if report_path else {}
    tr = rep.get("truth") or {}
    px = tr.get("plan_to_image_px") or tr.get("plan_px") or {}
    run = json.load(open(run_path))
    rms = lambda v: math.sqrt(sum(v) / len(v)) if v else None
    return {
        "family": family, "role": role, "frames": n, "right": right, "trusted": trusted,
        "right_trusted": right_trusted, "false_trusts": false_trusts, "skipped": skipped,
        "trusted_pos_rms_mm": None if not sq_pos else 1e3 * rms(sq_pos),
        "trusted_head_rms_deg": None if not sq_head else math.degrees(rms(sq_head)),
        "calib_px_rms": px.get("rms") if isinstance(px, dict) else None,
        "floor": run.get("floor"),
    }


def fmt(v, digits):
    return "-" if v is None else f"{v:.{digits}f}"


def table(out_dir, families):
    rows = [json.load(open(f"{out_dir}/{f}/score.json")) for f in families]
    print("| family | role | camera (f px / h m / pitch deg / k1) | tile (m) | calib px RMS | right | "
          "trusted of right | false trusts | trusted pos RMS (mm) | trusted heading RMS (deg) | skipped |")
    print("|---|---|---|---|---:|---:|---:|---:|---:|---:|---:|")
    for role in ("development", "judging", "-"):
        for s in (r for r in rows if r["role"] == role):
            fl = s["floor"] or {}
            c, g = fl.get("camera", {}), fl.get("grid", {})
            cam = f"{fl.get('mount', '?')} {c.get('focal', 0):.0f}/{c.get('height', 0):.2f}/{c.get('pitch', 0):.0f}/{c.get('k1', 0):.2f}"
            tile = f"{g.get('period_x', 0):.3f} x {g.get('period_y', 0):.3f}"
            n = max(s["frames"], 1)
            share = "-" if not s["right"] else f"{100 * s['right_trusted'] / s['right']:.0f}%"
            print(f"| {s['family']} | {role} | {cam} | {tile} | {fmt(s['calib_px_rms'], 2)} | "
                  f"{100 * s['right'] / n:.0f}% ({s['right']}/{s['frames']}) | {share} | {s['false_trusts']} | "
                  f"{fmt(s['trusted_pos_rms_mm'], 2)} | {fmt(s['trusted_head_rms_deg'], 3)} | {s['skipped']} |")


if __name__ == "__main__":
    if sys.argv[1] == "--table":
        table(sys.argv[2], sys.argv[3:])
    else:
        print(json.dumps(score(*sys.argv[1:7])))
