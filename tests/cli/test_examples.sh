#!/usr/bin/env bash
# The examples run as written (on small simulated runs) and give sane numbers.
source "$TILELOC_SRC/tests/cli/lib.sh"
ex="$TILELOC_SRC/examples"

# Quickstart: simulate, calibrate, localize, fuse; the summary must show trusted frames with
# small errors and a fused trajectory close to the truth.
QUICKSTART_FRAMES=8 bash "$ex/quickstart.sh" qs > summary.txt 2> qs.err || { cat qs.err >&2; fail "quickstart failed"; }
cat summary.txt
for f in qs/fused.jsonl qs/trajectory.svg qs/calib.json qs/measurements.jsonl; do [ -s "$f" ] || fail "quickstart did not write $f"; done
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
echo ok
