#!/usr/bin/env bash
# Bad input, round two (issue 39): inputs that crashed a tool, held it forever, took gigabytes or
# gave a silently wrong answer (exit 0). Each case asserts the documented exit code and message,
# and where it matters that nothing is left behind or that the numbers are the right ones.
source "$TILELOC_SRC/tests/cli/lib.sh"
limit=${TILELOC_BADINPUT_TIMEOUT:-120}
cases=0
ok_case() { cases=$((cases + 1)); }
no_temp() { [ -z "$(ls -A . | grep '\.tmp')" ] || fail "$1: temporary left behind: $(ls -A | grep '\.tmp')"; }

tilesim --preset static --frames 3 --threads 1 -q -o st
cd st
tileplan -q --calib calib-exact.json --no-timing --save-plan plans frames.jsonl > planned.jsonl
tilematch -q --no-timing planned.jsonl > matched.jsonl
tilecred -q matched.jsonl > credited.jsonl

# 1. 100,000 nested brackets in a field passed through: one line, exit 3, no temporary (was SIGSEGV).
python3 -c 'print("{\"version\":1,\"frame\":0,\"t\":0,\"x\":" + "[" * 100000 + "]" * 100000 + "}")' > deep.jsonl
python3 -c 'print("{\"version\":1,\"frame\":0,\"t\":0,\"x\":" + "{\"a\":" * 100000 + "1" + "}" * 100000 + "}")' > deepobj.jsonl
for d in deep deepobj; do
  for cmd in "tileplan -q --calib calib-exact.json" "tilematch -q" "tilecred -q" "tilecap -q --replay"; do
    expect_exit 3 timeout "$limit" $cmd $d.jsonl -o out.jsonl
    expect_err "^${cmd%% *}: $d.jsonl:1: malformed JSON: nested deeper than 64"
    [ ! -e out.jsonl ] || fail "$cmd left out.jsonl"
    no_temp "$cmd $d"
    ok_case
  done
done
# 64 levels are a record (brackets inside strings do not count)
python3 -c 'import json; r=json.loads(open("planned.jsonl").readline()); r["deep"]=json.loads("[" * 60 + "\"[[[[[[[[[\"" + "]" * 60); print(json.dumps(r))' > deep60.jsonl
expect_exit 0 tilematch -q --no-timing deep60.jsonl
ok_case

# 2. tilecap --replay of a record whose image is /dev/zero or a FIFO: exit 3 at once, nothing copied.
mkfifo fifo.pgm
for img in /dev/zero fifo.pgm; do
  printf '{"version":1,"frame":0,"t":0,"image":"%s"}\n' "$img" > dev.jsonl
  rm -rf copies
  expect_exit 3 timeout 20 tilecap -q --replay dev.jsonl --out-dir copies -o dev-out.jsonl
  expect_err "dev.jsonl:1: image: .*not a regular file"
  [ -z "$(ls -A copies 2>/dev/null)" ] || fail "tilecap copied from $img"
  ok_case
done
# a signal ends a copy cleanly: the output keeps the records before it, no temporary stays
dd if=/dev/zero of=big.pgm bs=1M count=1 seek=1500 status=none  # 1.5 GB, sparse
printf '{"version":1,"frame":0,"t":0,"image":"frames/000000.pgm"}\n{"version":1,"frame":1,"t":0.5,"image":"big.pgm"}\n' > bigrec.jsonl
rm -rf copies
tilecap -q --replay bigrec.jsonl --out-dir copies -o big-out.jsonl 2> sig.err &
pid=$!
# up to 60 s: the copy starts late on a loaded machine (the sanitizer build)
for _ in $(seq 1 1200); do ls -A copies 2>/dev/null | grep -q '\.tmp' && break; sleep 0.05; done
kill -TERM $pid
set +e; timeout 20 tail --pid=$pid -f /dev/null; wait $pid; rc=$?; set -e
[ "$rc" -eq 0 ] || { cat sig.err >&2; fail "tilecap stopped by SIGTERM during a copy exited $rc"; }
[ "$(grep -c . big-out.jsonl)" -eq 1 ] || fail "tilecap: the record before the signal is not kept"
[ -z "$(ls -A copies | grep '\.tmp')" ] || fail "tilecap left a partial copy: $(ls -A copies)"
ok_case

# 3 and 7. Size-like options have a range and no option takes NaN or an infinity: exit 2, one line,
# before any work (was 4.2 GB, bad_alloc or a hang).
for e in \
  "tilematch planned.jsonl --tile 30000m|--tile: '30000m' must be within \[0.01, 10\] m" \
  "tilematch planned.jsonl --tile 1e-300|--tile: .* must be within" \
  "tilematch planned.jsonl --tile-x 1e-300|--tile-x: .* must be within" \
  "tilematch planned.jsonl --rho-step 1e-9m|--rho-step: .* must be within \[0.0001, 0.1\] m" \
  "tilematch planned.jsonl --theta-step 1e-9deg|--theta-step: .* must be within \[0.001, 5\] deg" \
  "tilematch planned.jsonl --theta-step 0.001deg --rho-step 0.1mm|Hough cells, more than 50000000" \
  "tilematch --calib calib-exact.json frames.jsonl --photo-slice 1e-9m|--photo-slice: .* must be within" \
  "tilematch planned.jsonl --refine-iterations 1000000000|--refine-iterations" \
  "tilefuse --odom odom.jsonl --truth truth.jsonl --learn-noise n.json --segment 1e-300s|--segment: .* must be within \[0.01, 3600\] s" \
  "tilecred matched.jsonl --x-variance nan|--x-variance: 'nan' is not a finite number" \
  "tilecred matched.jsonl --x-rms-max nan|--x-rms-max: 'nan' is not a finite number" \
  "tileplan --calib calib-exact.json frames.jsonl --guard nan|--guard: 'nan' is not a finite number" \
  "tileplan --calib calib-exact.json frames.jsonl --low nan|--low: 'nan' is not a finite number" \
  "tileplan --calib calib-exact.json frames.jsonl --high inf|--high: 'inf' is not a finite number" \
  "tileplan --calib calib-exact.json frames.jsonl --smooth nan|--smooth: 'nan' is not a finite number" \
  "tilematch --calib calib-exact.json frames.jsonl --edge-smooth nan|--edge-smooth: 'nan' is not a finite number" \
  "tilematch planned.jsonl --photo-contrast nan|--photo-contrast" \
  "tilematch planned.jsonl --window infdeg|--window: .*finite" \
  "tilefuse --odom odom.jsonl credited.jsonl --gate nan|--gate: .*not a finite number" \
  "tilefuse --odom odom.jsonl credited.jsonl --start 1m,nan,0|--start: .*not a finite number" \
  "tilesim --preset static -o sim-nan --rate nan|--rate: .*not a finite number" \
  "tilesim --preset loop -o sim-nan --speed -Infinity|--speed: .*not a finite number" \
  "tilesim --preset static -o sim-nan --rate 1e999|--rate" \
  "tilecap --source test --out-dir capnan --fps nan|--fps: .*not a finite number" \
  "tilecalib detect --search nan frames/000000.pgm|--search: .*not a finite number"; do
  cmd=${e%%|*}
  expect_exit 2 timeout "$limit" $cmd
  expect_err "${e#*|}"
  [ "$(wc -l < last.err)" -eq 1 ] || { cat last.err >&2; fail "$cmd: not one line"; }
  ! grep -Eq '[0-9]{40}' last.err || fail "$cmd: a number of 40 digits in the message"
  [ ! -e sim-nan ] && [ ! -e capnan ] || fail "$cmd: made its output directory"
  ok_case
done
# the bounds themselves are accepted
expect_exit 0 tilematch -q --no-timing --tile 10m --rho-step 0.1m planned.jsonl
ok_case

# 4. A PNG whose header claims 20000x20000 (389 KB of zeros) is refused before it is decoded.
python3 - <<'PY'
import struct, zlib
w = h = 20000
def chunk(t, d): return struct.pack(">I", len(d)) + t + d + struct.pack(">I", zlib.crc32(t + d))
c = zlib.compressobj(9); row = bytes(w + 1); data = b"".join(c.compress(row) for _ in range(h)) + c.flush()
png = b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, 8, 0, 0, 0, 0)) + chunk(b"IDAT", data) + chunk(b"IEND", b"")
open("huge.png", "wb").write(png)
PY
expect_exit 3 /usr/bin/time -f '%M' -o huge.rss tilecalib detect huge.png --output huge-picks.jsonl
expect_err "huge.png: .*PNG header claims 20000x20000 pixels"
[ "$(tail -1 huge.rss)" -lt 200000 ] || fail "tilecalib detect took $(tail -1 huge.rss) KB on huge.png"
printf '{"version":1,"frame":0,"t":0,"image":"huge.png"}\n' > huge.jsonl
expect_exit 3 tileplan -q --calib calib-exact.json huge.jsonl
expect_err "huge.jsonl:1: image: .*PNG header claims"
ok_case

# 5. Two records with the same frame: tilecap --out-dir and tileplan --save-plan would write both
# to one file (tilematch then matched the wrong image); a frame number may not come twice there.
# (Without saved files, tileplan is a per-record stage: any order, test_reliability_order.sh.)
{ sed -n 1p frames.jsonl; sed -n 2p frames.jsonl | sed 's/"frame":1,/"frame":0,/'; } > dup.jsonl
grep -q '"frame":0,.*"frame":0,' <(tr '\n' ' ' < dup.jsonl) || fail "dup.jsonl has no duplicate frame"
expect_exit 0 tileplan -q --calib calib-exact.json dup.jsonl -o dup-out.jsonl
rm dup-out.jsonl
expect_exit 3 tileplan -q --calib calib-exact.json --save-plan dupplans dup.jsonl -o dup-out.jsonl
expect_err "dup.jsonl:2: frame: frame 0 appears twice \(first at line 1\)"
[ ! -e dup-out.jsonl ] || fail "tileplan wrote output"
rm -rf dupcopies
expect_exit 3 tilecap -q --replay dup.jsonl --out-dir dupcopies -o dup-out.jsonl
expect_err "dup.jsonl:2: frame: frame 0 appears twice"
ok_case

# 6. Odometry: a measurement with t far beyond the odometry does not make the next ones "too old"
# (6 of 19 were applied); a sample at x = 1e300 is refused (it gave cov full of null).
python3 - <<'PY'
import json
o = json.loads(open("odom.jsonl").readline())
open("odom_long.jsonl", "w").write("".join(json.dumps(dict(o, t=round(k * 0.02, 2))) + "\n" for k in range(501)))
r = json.loads(open("credited.jsonl").readline())
out = []
for i in range(20):
    out.append(dict(r, frame=i, t=0.25 + i * 0.5))
    if i == 4: out.append(dict(r, frame=100, t=1e6))
open("meas_far.jsonl", "w").write("".join(json.dumps(q) + "\n" for q in out))
recs = [json.loads(l) for l in open("odom.jsonl")]
for name, field, v in (("odom_x.jsonl", "x", 1e300), ("odom_jump.jsonl", "y", 1000.0)):
    bad = [dict(q) for q in recs]; bad[50][field] = v
    open(name, "w").write("".join(json.dumps(q) + "\n" for q in bad))
PY
expect_exit 0 tilefuse --odom odom_long.jsonl --start 3.21,2.13,11deg meas_far.jsonl --report far.json -o far-out.jsonl
python3 -c "import json; c=json.load(open('far.json'))['counts']; assert c['applied'] == 20 and c['too_old'] == 0, c" ||
  fail "a far-future measurement made others too old: $(cat far.json)"
! grep -q null far-out.jsonl || fail "null in fused records"
expect_exit 3 tilefuse -q --odom odom_x.jsonl --start 3.21,2.13,11deg credited.jsonl -o x-out.jsonl
expect_err "odom_x.jsonl:51: x: 1e\+300 m is beyond the odometry bound of 1000000 m"
expect_exit 3 tilefuse -q --odom odom_jump.jsonl --start 3.21,2.13,11deg credited.jsonl -o x-out.jsonl
expect_err "odom_jump.jsonl:51: x: odometry moves at .* m/s since the previous sample, beyond the bound of 50 m/s"
[ ! -e x-out.jsonl ] || fail "tilefuse wrote output"
ok_case

# 8. A huge fit sigma is not trusted (it got the variance of sigma 0); a calibration table of 1e30
# or inf puts no edge anywhere (every edge went to plan cell (0,0)).
python3 - <<'PY'
import json
r = json.loads(open("matched.jsonl").readline())
r["match"]["refine"]["sigma_x"] = 1e215
open("sigma.jsonl", "w").write(json.dumps(r) + "\n")
PY
expect_exit 0 tilecred -q sigma.jsonl -o sigma-out.jsonl
python3 -c "
import json; r = json.loads(open('sigma-out.jsonl').readline())['cred']
assert r['x']['trusted'] is False and r['x'].get('variance') is None, r['x']
assert r['theta']['trusted'] is True, r['theta']" || fail "sigma_x 1e215 trusted"
python3 - <<'PY'
import json, struct
d = json.load(open("calib-exact.json")); b = bytearray(open("calib-exact.bin", "rb").read())
hdr = len(b) - 8 * (d["plan"]["cols"] * d["plan"]["rows"] + d["image"]["width"] * d["image"]["height"])
pl = 8 * d["plan"]["cols"] * d["plan"]["rows"]
for name, v in (("huge", 1e30), ("inf", float("inf"))):
    c = bytearray(b); f = struct.pack("<ff", v, v)
    for k in range(hdr + pl, len(c), 8): c[k:k + 8] = f  # every image_to_floor entry
    open(name + ".bin", "wb").write(c); d["table"] = name + ".bin"; json.dump(d, open(name + ".json", "w"))
PY
for c in huge inf; do
  expect_exit 0 tileplan --calib $c.json --no-timing frames.jsonl -o $c-planned.jsonl
  python3 -c "import json,sys; e=[json.loads(l)['plan']['edges'] for l in open(sys.argv[1])]; assert e == [0, 0, 0], e" $c-planned.jsonl ||
    fail "$c table: edges mapped"
  expect_err "entries not finite or out of bounds"
done
ok_case

# 9. An image path with \u0000 (it was cut at the NUL and opened another file).
printf '{"version":1,"frame":0,"t":0,"image":"frames/000000.pgm\\u0000.png"}\n' > nul.jsonl
expect_exit 3 tileplan -q --calib calib-exact.json nul.jsonl
expect_err "nul.jsonl:1: image: contains a NUL character"
expect_exit 3 tilecap -q --replay nul.jsonl -o nul-out.jsonl
expect_err "nul.jsonl:1: image: contains a NUL character"
ok_case

# 10. frame and t are checked where they are read (tileplan, tilematch with priors, tilecred);
# the calibration's plan.cols/rows are checked.
p0=$(head -n 1 planned.jsonl); m0=$(head -n 1 matched.jsonl); f0=$(head -n 1 frames.jsonl)
mk() { python3 -c "import json,sys; r=json.loads(sys.argv[1]); exec(sys.argv[2]); print(json.dumps(r))" "$1" "$2"; }
for e in 'frame|del r["frame"]' 't|del r["t"]' 't|r["t"]="0.0"' 't|r["t"]=True' 'frame|r["frame"]=-1'; do
  field=${e%%|*}; code=${e#*|}
  mk "$f0" "$code" > ft.jsonl
  expect_exit 3 tileplan -q --calib calib-exact.json ft.jsonl; expect_err "ft.jsonl:1: $field:"
  mk "$p0" "$code" > ft.jsonl
  expect_exit 3 tilematch -q ft.jsonl; expect_err "ft.jsonl:1: $field:"
  mk "$m0" "$code" > ft.jsonl
  expect_exit 3 tilecred -q ft.jsonl; expect_err "ft.jsonl:1: $field:"
  ok_case
done
for v in '"1000"' -1000 0 1000.5 7; do
  python3 -c "import json; d=json.load(open('calib-exact.json')); d['plan']['cols']=json.loads('$v'); json.dump(d, open('cols.json','w'))"
  expect_exit 3 tileplan -q --calib cols.json frames.jsonl
  expect_err "cols.json: plan.cols:"
  ok_case
done

# 12. A signal leaves no temporary beside -o; tilecap keeps an existing -o on bad input; an -o in
# a missing directory is refused by every tool (DIR options make their directory).
python3 -c "
import sys
lines = open('frames.jsonl').read()
sys.stdout.write(lines * 400)" | awk '{sub(/"frame":[0-9]+/, "\"frame\":" NR-1); print}' > many.jsonl
for sig in INT TERM HUP; do
  # (a background job of a script starts with SIGINT ignored: give it the default action back)
  env --default-signal=INT tileplan -q --calib calib-exact.json --no-timing many.jsonl -o sig.jsonl 2>/dev/null &
  pid=$!
  for _ in $(seq 1 200); do ls -A | grep -q '^\.sig\.jsonl\.tmp' && break; sleep 0.05; done
  sleep 0.3
  kill -$sig $pid
  set +e; wait $pid; rc=$?; set -e
  [ $rc -gt 128 ] || fail "tileplan after SIG$sig exited $rc"
  [ ! -e sig.jsonl ] || fail "SIG$sig: sig.jsonl exists"
  no_temp "tileplan SIG$sig"
  ok_case
done
echo old > keep.jsonl
printf '%s\n{"version":1,"frame":9,"t":"x","image":"frames/000000.pgm"}\n' "$f0" > badcap.jsonl
expect_exit 3 tilecap -q --replay badcap.jsonl -o keep.jsonl
[ "$(cat keep.jsonl)" = old ] || fail "tilecap replaced keep.jsonl with a partial stream"
for cmd in "tilecap -q --replay frames.jsonl" "tileplan -q --calib calib-exact.json frames.jsonl" "tilecred -q matched.jsonl"; do
  expect_exit 4 $cmd -o nodir/out.jsonl
  expect_err "nodir/out.jsonl"
  [ ! -e nodir ] || fail "$cmd made nodir"
done
ok_case

# 14. Messages: no libpng warning, invalid bytes escaped, a directory is not "not found", plain PGM.
python3 - <<'PY'
import struct, zlib
def chunk(t, d): return struct.pack(">I", len(d)) + t + d + struct.pack(">I", zlib.crc32(t + d))
w, h = 640, 480
raw = b"".join(b"\0" + bytes((x + y) & 255 for x in range(w)) for y in range(h))
png = b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, 8, 0, 0, 0, 0)) + \
      chunk(b"iCCP", b"bad\0\0" + zlib.compress(b"not a profile")) + chunk(b"tEXt", b"\x01\x02bad keyword") + \
      chunk(b"gAMA", struct.pack(">I", 0)) + chunk(b"IDAT", zlib.compress(raw)) + chunk(b"IEND", b"")
open("warn.png", "wb").write(png)
open("plain.pgm", "w").write("P2\n2 2\n255\n0 1 2 3\n")
PY
printf '{"version":1,"frame":0,"t":0,"image":"warn.png"}\n' > warn.jsonl
expect_exit 0 tileplan --calib calib-exact.json warn.jsonl -o warn-out.jsonl
! grep -qi "libpng" last.err || { cat last.err >&2; fail "libpng's warnings on stderr"; }
printf '{"version":1,"frame":0,"t":0,"image":"\\u001b[31mred\\u0007.pgm"}\n' > raw.jsonl
expect_exit 3 tileplan -q --calib calib-exact.json raw.jsonl
expect_err 'raw.jsonl:1: image: .*\\x1b\[31mred\\x07\.pgm: image not found'
! grep -q $'\x1b' last.err || fail "a raw escape character on stderr"
expect_exit 4 tileplan -q --calib $'\xff\xfe.json' frames.jsonl
expect_err '\\xff\\xfe\.json: cannot open'
! grep -q $'\xff' last.err || fail "a raw invalid byte on stderr"
mkdir -p adir
printf '{"version":1,"frame":0,"t":0,"image":"adir"}\n{"version":1,"frame":1,"t":0,"image":"fifo.pgm"}\n{"version":1,"frame":2,"t":0,"image":"plain.pgm"}\n' > kinds.jsonl
expect_exit 0 tileplan --calib calib-exact.json kinds.jsonl --skip-invalid -o kinds-out.jsonl
expect_err "kinds.jsonl:1: image: .*adir: not an image file \(a directory\)"
expect_err "kinds.jsonl:2: image: .*fifo.pgm: not an image file \(not a regular file"
expect_err "kinds.jsonl:3: image: .*plain.pgm: unreadable image \(plain PNM P2 is not supported"
expect_exit 2 tilematch planned.jsonl --tile 1e300
expect_err "must be within \[0.01, 10\] m"
! grep -Eq '[0-9]{40}' last.err || fail "a 300-digit number in the message"
ok_case

echo "bad inputs tried: round two $cases"
echo ok
