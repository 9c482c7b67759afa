#!/usr/bin/env bash
# tilefuse: bad command lines, malformed and out-of-order odometry (file:line, never reordered),
# bad measurement records, --skip-invalid, and streaming through a pipe.
source "$TILELOC_SRC/tests/cli/lib.sh"
python3 - <<'PY'
import json
with open("odom.jsonl", "w") as f:
    for i in range(200):
        f.write(json.dumps({"version": 1, "t": i * 0.02, "x": i * 0.01, "y": 0.0, "theta": 0.0}) + "\n")
with open("meas.jsonl", "w") as f:
    for k in range(8):
        t = 0.011 + k * 0.5
        f.write(json.dumps({"version": 1, "frame": k, "t": t, "match": {"ok": True, "pose": {"x": 1 + t * 0.5, "y": 2.0, "theta": 0.0}},
                            "cred": {a: {"trusted": True, "variance": v} for a, v in (("x", 1e-5), ("y", 1e-5), ("theta", 1e-6))}}) + "\n")
PY
expect_exit 2 tilefuse meas.jsonl
expect_err "odom"
expect_exit 2 tilefuse --odom - -
expect_exit 2 tilefuse --odom odom.jsonl --start 1,2 meas.jsonl
expect_exit 2 tilefuse --odom odom.jsonl --output-rate sometimes meas.jsonl
expect_exit 4 tilefuse --odom missing.jsonl meas.jsonl
expect_exit 0 tilefuse --odom odom.jsonl meas.jsonl -o fused.jsonl
[ "$(wc -l < fused.jsonl)" -eq 199 ] || fail "expected 199 fused records"
[ "$(jq_py fused.jsonl 'abs(recs[-1]["x"] - (1 + 199 * 0.02 * 0.5)) < 1e-9 and abs(recs[-1]["y"] - 2) < 1e-9')" = True ] || fail "fused pose"

# Out of order at line 51: an error naming file and line; nothing after it is written.
python3 -c "
import json
L = open('odom.jsonl').read().splitlines()
L[50], L[51] = L[51], L[50]
open('bad.jsonl', 'w').write('\n'.join(L) + '\n')
L = open('odom.jsonl').read().splitlines(); L[30] = '{\"version\":1,\"t\":0.6,\"x\":0.3}'
open('bad2.jsonl', 'w').write('\n'.join(L) + '\n')
L = open('odom.jsonl').read().splitlines(); L[30] = L[29]
open('dup.jsonl', 'w').write('\n'.join(L) + '\n')"
expect_exit 3 tilefuse --odom bad.jsonl meas.jsonl -o out.jsonl
expect_err "bad.jsonl:52: t: odometry out of order"
[ ! -e out.jsonl ] || fail "no partial output file on error"
expect_exit 3 tilefuse --odom bad2.jsonl meas.jsonl
expect_err "bad2.jsonl:31: y: missing"
expect_exit 3 tilefuse --odom dup.jsonl meas.jsonl
expect_err "dup.jsonl:31: t: duplicate odometry time"
expect_exit 0 tilefuse --skip-invalid --odom bad.jsonl meas.jsonl -o out.jsonl
expect_err "skipped 1 invalid"
[ "$(wc -l < out.jsonl)" -eq 198 ] || fail "one sample dropped, not reordered"
[ "$(jq_py out.jsonl 'all(recs[i]["t"] < recs[i+1]["t"] for i in range(len(recs)-1))')" = True ] || fail "times must increase"

# Bad measurement records.
echo '{"version":1,"t":0.5,"match":{"ok":true,"pose":{"x":1,"y":2,"theta":0}}}' > nocred.jsonl
expect_exit 3 tilefuse --odom odom.jsonl nocred.jsonl
expect_err "nocred.jsonl:1: cred"
echo '{"version":1,"t":0.5,"match":{"ok":true,"pose":{"x":1,"y":2,"theta":0}},"cred":{"x":{"trusted":true,"variance":null},"y":{"trusted":false},"theta":{"trusted":false}}}' > novar.jsonl
expect_exit 3 tilefuse --odom odom.jsonl novar.jsonl
expect_err "novar.jsonl:1: cred.x.variance"
# error correlations: each in (-1, 1), and the three together those of a covariance matrix
for c in '{"xy":1.5,"xtheta":0,"ytheta":0}' '{"xy":0.9,"xtheta":0.9,"ytheta":-0.9}' '"high"'; do
  echo '{"version":1,"t":0.5,"match":{"ok":true,"pose":{"x":1,"y":2,"theta":0}},"cred":{"x":{"trusted":true,"variance":1e-6},"y":{"trusted":true,"variance":1e-6},"theta":{"trusted":true,"variance":1e-6},"correlation":'"$c"'}}' > corr.jsonl
  expect_exit 3 tilefuse --odom odom.jsonl corr.jsonl
  expect_err "corr.jsonl:1: cred.correlation"
done
expect_exit 0 tilefuse --odom odom.jsonl --skip-invalid --start 1,2,0 novar.jsonl -o o.jsonl
[ "$(wc -l < o.jsonl)" -eq 200 ] || fail "odometry alone after the skipped record"

# Streaming: measurements from a pipe that stays open; fused records come out before it closes
# (the third frame waits for the next measurement record: the streams are merged by time).
mkfifo mfifo
tilefuse -q --odom odom.jsonl --output-rate frames mfifo > live.jsonl &
pid=$!
exec 3> mfifo
head -n 3 meas.jsonl >&3
for i in $(seq 100); do [ "$(wc -l < live.jsonl)" -ge 2 ] && break; sleep 0.1; done
[ "$(wc -l < live.jsonl)" -ge 2 ] || { kill $pid; fail "no streaming output while the input is open"; }
tail -n +4 meas.jsonl >&3
exec 3>&-
wait $pid
[ "$(wc -l < live.jsonl)" -eq 8 ] || fail "8 frame records expected"
echo ok
