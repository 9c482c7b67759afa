#!/usr/bin/env bash
# The examples run as written (on small simulated runs) and give sane numbers.
source "$TILELOC_SRC/tests/cli/lib.sh"
ex="$TILELOC_SRC/examples"

# Quickstart: simulate, calibrate, localize, fuse; the summary must show trusted frames with
# small errors and a fused trajectory close to the truth.
QUICKSTART_FRAMES=8 bash "$ex/quickstart.sh" qs > summary.txt 2> qs.err || { cat qs.err >&2; fail "quickstart failed"; }
cat summary.txt
for f in qs/fused.jsonl qs/trajectory.svg qs/calib.json qs/measurements.jsonl qs/odometry-noise.json; do [ -s "$f" ] || fail "quickstart did not write $f"; done
# the odometry model is learned from the whole separate drive and is in every tracked prior
python3 - qs/odometry-noise.json qs/measurements.jsonl <<'PY' || fail "odometry model"
import json, sys
n = json.load(open(sys.argv[1]))
assert n["learned"]["distance"] > 40 and 0 < n["forward"] < 1e-4 and 0 < n["turn"] < 1e-3, n
recs = [json.loads(l) for l in open(sys.argv[2])]
assert all(len(r["match"]["prior"]["cov"]) == 9 for r in recs)
PY
[ "$(wc -l < qs/measurements.jsonl)" -eq 8 ] || fail "expected 8 measurement records"
python3 - qs/fuse-report.json <<'PY' || fail "fused error too large"
import json, sys
r = json.load(open(sys.argv[1]))
assert r["fused"]["n"] > 0
assert r["fused"]["rms"] < 0.02, r["fused"]
assert r["counts"]["applied"] >= 4, r["counts"]
PY
grep -Eq '^trusted \(x / y / theta\) +[0-9]+% / [0-9]+% / [0-9]+%$' summary.txt || fail "no trusted fractions in the summary"

# Per-run localization and batch processing with GNU parallel over two runs.
if command -v parallel >/dev/null; then
  for s in 1 2; do
    tilesim --preset straight --frames 4 --seed $s --out runs/r$s -q
    grep -m1 '"kind":"frame"' runs/r$s/truth.jsonl | sed -E 's/.*"x":([^,]+),"y":([^,]+),"theta":([^,}]+).*/\1,\2,\3/' > runs/r$s/start.txt
  done
  bash "$ex/batch-parallel.sh" runs/r1/calib-exact.json batch runs/r1 runs/r2 2> batch.err || { cat batch.err >&2; fail "batch failed"; }
  for s in 1 2; do [ -s batch/r$s/fused.jsonl ] || fail "batch did not localize r$s"; done
else
  echo "GNU parallel missing: batch example not run"
fi
# Live pipe on a replayed recording: one fused pose per odometry sample of the run.
start=$(grep -m1 '"kind":"frame"' qs/run/truth.jsonl | sed -E 's/.*"x":([^,]+),"y":([^,]+),"theta":([^,}]+).*/\1,\2,\3/')
bash "$ex/live-pipe.sh" qs/calib.json qs/run/odom.jsonl "$start" qs/run/frames.jsonl > live.jsonl 2> live.err || { cat live.err >&2; fail "live pipe failed"; }
[ "$(wc -l < live.jsonl)" -eq "$(wc -l < qs/run/odom.jsonl)" ] || fail "live pipe: expected one pose per odometry sample"

# Calibrating from snapshots with detected corners: the check pictures exist and the table built
# from detections is within a few pixels of the true camera.
CALIB_SNAPSHOTS=2 bash "$ex/calibrate.sh" cal 2> cal.err || { cat cal.err >&2; fail "calibrate example failed"; }
for f in cal/calib.json cal/plan-check.png cal/sd-map.png cal/error-map.png cal/residuals.jsonl; do [ -s "$f" ] || fail "calibrate did not write $f"; done
grep -Eq 'floor->pixel rms [0-4]\.[0-9]+ px' cal.err || fail "calibration from detected corners too far from the truth"
# Learning thresholds from a static test: a parameter file with all three axes, and every
# measurement scored with it.
LEARN_FRAMES=16 bash "$ex/learn-thresholds.sh" lt 2> lt.err || { cat lt.err >&2; fail "learn-thresholds failed"; }
python3 - lt/credibility.json lt/cred.jsonl <<'PY' || fail "learned thresholds unusable"
import json, sys
p = json.load(open(sys.argv[1]))
assert all(a in p and p[a]["variance"] > 0 for a in ("x", "y", "theta")), p
recs = [json.loads(l) for l in open(sys.argv[2]) if l.strip()]
assert len(recs) == 16 and all("cred" in r for r in recs)
PY
echo ok
