#!/usr/bin/env bash
# Reliability: a bad-input suite for every record-reading tool. Each bad record (malformed JSON,
# wrong types, NaN/Inf, missing/corrupt/wrong-size/wrong-depth images, a calibration that does not
# fit, ...) is put on line 2 of an otherwise good input (line 1 blank): the tool exits 3 naming
# file and line, within a time limit (nothing hangs), and -o leaves no file. Then all of a tool's
# record-level bad inputs interleaved with its good records: with --skip-invalid every good record
# comes through (counted) and the skipped ones are counted on stderr.
source "$TILELOC_SRC/tests/cli/lib.sh"
limit=${TILELOC_BADINPUT_TIMEOUT:-120}  # seconds; generous for the sanitizer build
# The malformed-JSON lines go to every tool; under the sanitizers (a tool start costs a second or
# two there, and every tool parses with the same reader) to two of them unless told otherwise.
if [ "${TILELOC_SANITIZED:-0}" = 1 ]; then json_tools=${TILELOC_BADINPUT_JSON_TOOLS:-plan cred}
else json_tools=${TILELOC_BADINPUT_JSON_TOOLS:-plan matchc match cred fuse calib fuse_odom cap}; fi
# Likewise the bad images and calibrations (tileplan and tilematch --calib load them alike).
if [ "${TILELOC_SANITIZED:-0}" = 1 ]; then frame_tools=${TILELOC_BADINPUT_FRAME_TOOLS:-plan}
else frame_tools=${TILELOC_BADINPUT_FRAME_TOOLS:-plan matchc}; fi

tilesim --preset static --frames 3 --threads 1 -q -o st
tilesim --preset calib --snapshots 2 --threads 1 -q -o cal
cd st
tileplan -q --calib calib-exact.json --no-timing --save-plan plans frames.jsonl > planned.jsonl
tilematch -q --no-timing planned.jsonl > matched.jsonl
tilecred -q matched.jsonl > credited.jsonl
mkdir -p bad/adir
python3 - <<'PY'
import os
w, h = 640, 480
with open("bad/empty.pgm", "wb"): pass
with open("bad/text.pgm", "w") as f: f.write("hello, not an image\n")
full = b"P5\n%d %d\n255\n" % (w, h) + bytes(w * h)
with open("bad/trunc.pgm", "wb") as f: f.write(full[: len(full) // 2])
with open("bad/header.pgm", "wb") as f: f.write(b"P5\n640 480\n")
with open("bad/huge.pgm", "wb") as f: f.write(b"P5\n100000 100000\n255\n" + bytes(64))
with open("bad/negative.pgm", "wb") as f: f.write(b"P5\n-640 480\n255\n" + bytes(64))
with open("bad/maxval0.pgm", "wb") as f: f.write(b"P5\n4 4\n0\n" + bytes(16))
with open("bad/deep16.pgm", "wb") as f: f.write(b"P5\n%d %d\n65535\n" % (w, h) + bytes(2 * w * h))
with open("bad/small.pgm", "wb") as f: f.write(b"P5\n320 240\n255\n" + bytes(320 * 240))
with open("bad/tall.pgm", "wb") as f: f.write(b"P5\n480 640\n255\n" + bytes(w * h))
with open("bad/plan_small.pgm", "wb") as f: f.write(b"P5\n10 10\n255\n" + bytes(100))
os.symlink("nowhere.pgm", "bad/dangling.pgm")
# PNG: a sound 640x480 gray file, then cut in its image data, and with one data byte flipped
import struct, zlib
def chunk(t, d): return struct.pack(">I", len(d)) + t + d + struct.pack(">I", zlib.crc32(t + d))
raw = b"".join(b"\0" + bytes((x * 7 + y) & 255 for x in range(w)) for y in range(h))
png = b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, 8, 0, 0, 0, 0)) + \
      chunk(b"IDAT", zlib.compress(raw)) + chunk(b"IEND", b"")
with open("bad/sound.png", "wb") as f: f.write(png)
with open("bad/trunc.png", "wb") as f: f.write(png[: len(png) // 2])
flip = bytearray(png); flip[60] ^= 0x10
with open("bad/crc.png", "wb") as f: f.write(bytes(flip))
PY

declare -A tried
total=0
# one TOOL CODE REGEX LINE -- CMD...: LINE on line 2 of a copy of the tool's good input (case.jsonl),
# CMD run with the case file as its last argument (@ = where the case file goes, default last).
one() {
  local tool=$1 code=$2 regex=$3 line=$4; shift 5
  { echo; printf '%s\n' "$line"; cat "${good[$tool]}"; } > case.jsonl
  local args=() placed=0
  for a in "$@"; do if [ "$a" = @ ]; then args+=(case.jsonl); placed=1; else args+=("$a"); fi; done
  [ $placed = 1 ] || args+=(case.jsonl)
  local out=case-out.jsonl
  rm -f case-out.jsonl c.json
  if [ "$tool" = calib ]; then out=c.json; else args+=(-o case-out.jsonl); fi
  set +e
  timeout "$limit" "${args[@]}" >last.out 2>last.err
  local got=$?
  set -e
  [ "$got" -ne 124 ] || fail "$tool hangs on: $line"
  [ "$got" -eq "$code" ] || { cat last.err >&2; fail "$tool exited $got (expected $code) on: $line"; }
  grep -Eq -- "$regex" last.err || { cat last.err >&2; fail "$tool on '$line': stderr does not match /$regex/"; }
  [ ! -e "$out" ] || fail "$tool left an output file after failing on: $line"
  ! grep -q "AddressSanitizer\|runtime error" last.err || fail "$tool: sanitizer report on: $line"
  tried[$tool]=$(( ${tried[$tool]:-0} + 1 )); total=$(( total + 1 ))
}
# rec TOOL REGEX LINE -- CMD...: a record-level bad input (exit 3, file:line named), remembered for
# the --skip-invalid run of TOOL.
declare -A badlines
rec() {
  local tool=$1 regex=$2 line=$3; shift 4
  one "$tool" 3 "case.jsonl:2: .*$regex" "$line" -- "$@"
  badlines[$tool]+="$line"$'\n'
}
# skip_all TOOL CMD...: good records interleaved with every remembered bad line; all good ones out.
skip_all() {
  local tool=$1; shift
  printf '%s' "${badlines[$tool]}" > bad.txt
  python3 - "${good[$tool]}" <<'PY' > mixed.jsonl
import sys
good = [l for l in open(sys.argv[1], "rb").read().decode("utf-8", "surrogateescape").splitlines() if l.strip()]
bad = open("bad.txt", "rb").read().decode("utf-8", "surrogateescape").split("\n")[:-1]
out, g = [], 0
for i, b in enumerate(bad):
    if i % max(1, len(bad) // len(good)) == 0 and g < len(good): out.append(good[g]); g += 1
    out.append(b)
out += good[g:]
sys.stdout.buffer.write(("\n".join(out) + "\n").encode("utf-8", "surrogateescape"))
PY
  local n_good n_bad
  n_good=$(grep -c . "${good[$tool]}"); n_bad=$(printf '%s' "${badlines[$tool]}" | grep -c '')
  expect_exit 0 timeout "$limit" "$@" mixed.jsonl --skip-invalid -o mixed-out.jsonl
  expect_err "skipped $n_bad invalid"
  local n_out
  n_out=$(grep -c . mixed-out.jsonl || true)
  [ "$n_out" -eq "$n_good" ] || fail "$tool --skip-invalid: $n_out of $n_good good records came through"
  echo "$tool: $n_bad bad records skipped, $n_out of $n_good good records through"
}

# Malformed lines every record reader must reject (the same parser everywhere).
json_bad=(
  '{"version":1,"frame":5,"t":0.'
  '{"version":1,"frame":5}}'
  '[1,2,3]'
  '"just a string"'
  '42'
  'null'
  '{"version":1,"frame":5,"t":NaN}'
  '{"version":1,"frame":5,"t":Infinity}'
  '{"version":1,"frame":5,"t":-inf}'
  '{"version":1,"frame":5,"t":1e999}'
  '{"version":2,"frame":5,"t":1}'
  '{"version":"1","frame":5,"t":1}'
  '{"version":1.5,"frame":5,"t":1}'
  $'{"version":1,"frame":5,"t":1,"image":"\xff\xfe.pgm"}'
  $'\xef\xbb\xbf\x00\x01garbage'
  "$(python3 -c 'print("[" * 20000 + "]" * 20000)')"
  "{\"version\":1,\"x\":\"$(head -c 300000 /dev/zero | tr '\0' a)\""
)
# Frame-record fields (tileplan, tilematch --calib).
frame_bad=(
  'frame|{"version":1,"frame":"7","t":0.5,"image":"frames/000000.pgm","pixel":"gray8"}'
  'frame|{"version":1,"frame":7.5,"t":0.5,"image":"frames/000000.pgm","pixel":"gray8"}'
  'frame|{"version":1,"frame":1e30,"t":0.5,"image":"frames/000000.pgm","pixel":"gray8"}'
  'image|{"version":1,"frame":7,"t":0.5,"pixel":"gray8"}'
  'image|{"version":1,"frame":7,"t":0.5,"image":17,"pixel":"gray8"}'
  'image|{"version":1,"frame":7,"t":0.5,"image":null,"pixel":"gray8"}'
  'pixel|{"version":1,"frame":7,"t":0.5,"image":"frames/000000.pgm","pixel":"rgb48"}'
  'pixel|{"version":1,"frame":7,"t":0.5,"image":"frames/000000.pgm","pixel":3}'
  'not found|{"version":1,"frame":7,"t":0.5,"image":"frames/missing.pgm","pixel":"gray8"}'
  'not an image file \(a directory\)|{"version":1,"frame":7,"t":0.5,"image":"bad/adir","pixel":"gray8"}'
  'not found|{"version":1,"frame":7,"t":0.5,"image":"bad/dangling.pgm","pixel":"gray8"}'
  'corrupt|{"version":1,"frame":7,"t":0.5,"image":"bad/empty.pgm","pixel":"gray8"}'
  'corrupt|{"version":1,"frame":7,"t":0.5,"image":"bad/text.pgm","pixel":"gray8"}'
  'corrupt|{"version":1,"frame":7,"t":0.5,"image":"bad/trunc.pgm","pixel":"gray8"}'
  'corrupt|{"version":1,"frame":7,"t":0.5,"image":"bad/header.pgm","pixel":"gray8"}'
  'corrupt|{"version":1,"frame":7,"t":0.5,"image":"bad/huge.pgm","pixel":"gray8"}'
  'corrupt|{"version":1,"frame":7,"t":0.5,"image":"bad/negative.pgm","pixel":"gray8"}'
  'corrupt image \(PNG truncated in chunk 1 \(IDAT\)\)|{"version":1,"frame":7,"t":0.5,"image":"bad/trunc.png","pixel":"gray8"}'
  'corrupt image \(PNG CRC error in chunk 1 \(IDAT\)\)|{"version":1,"frame":7,"t":0.5,"image":"bad/crc.png","pixel":"gray8"}'
  '.|{"version":1,"frame":7,"t":0.5,"image":"bad/maxval0.pgm","pixel":"gray8"}'
  '8-bit|{"version":1,"frame":7,"t":0.5,"image":"bad/deep16.pgm","pixel":"gray8"}'
  'is for 640x480|{"version":1,"frame":7,"t":0.5,"image":"bad/small.pgm","pixel":"gray8"}'
  'is for 640x480|{"version":1,"frame":7,"t":0.5,"image":"bad/tall.pgm","pixel":"gray8"}'
  'is for 640x480|{"version":1,"frame":7,"t":0.5,"image":"bad/small.pgm","pixel":"bayer_rggb8"}'
)

declare -A good
good[plan]=frames.jsonl
good[matchc]=frames.jsonl
good[match]=planned.jsonl
good[cred]=matched.jsonl
good[fuse]=credited.jsonl
good[calib]=../cal/picks.jsonl
good[cap]=frames.jsonl

plan=(tileplan -q --calib calib-exact.json --no-timing)
matchc=(tilematch -q --calib calib-exact.json --no-timing)
match=(tilematch -q --no-timing)
cred=(tilecred -q)
fuse=(tilefuse -q --odom odom.jsonl --start 3.21,2.13,11deg)
calib=(tilecalib build --no-check-snapshots --image-size 640x480 --out c.json --picks @)
fuse_odom=(tilefuse -q --start 3.21,2.13,11deg credited.jsonl --odom @)
cap=(tilecap -q --replay @)

for tool in $json_tools; do
  [ "$tool" = fuse_odom ] && continue  # below, once its good input is set
  eval "cmd=(\"\${${tool}[@]}\")"
  for l in "${json_bad[@]}"; do rec "$tool" "" "$l" -- "${cmd[@]}"; done
done
for tool in $frame_tools; do
  eval "cmd=(\"\${${tool}[@]}\")"
  # with a prior, so that tilematch gets as far as the image
  withprior='{"version":1,"prior":{"x":3.2,"y":2.15,"theta":0.2},'
  for e in "${frame_bad[@]}"; do
    l=${e#*|}
    rec "$tool" "${e%%|*}" "${l/'{"version":1,'/$withprior}" -- "${cmd[@]}"
  done
done

# A damaged PNG or PGM is one line on stderr, the tool's (libpng and OpenCV's PNM reader, which
# would print their own, are never reached); the sound file they were cut from is read.
for f in trunc.png crc.png trunc.pgm header.pgm huge.pgm negative.pgm text.pgm; do
  printf '{"version":1,"frame":7,"t":0.5,"image":"bad/%s","pixel":"gray8"}\n' "$f" > png.jsonl
  expect_exit 3 "${plan[@]}" png.jsonl
  [ "$(wc -l < last.err)" -eq 1 ] || { cat last.err >&2; fail "bad/$f: not exactly one line on stderr"; }
  [ "$f" != trunc.pgm ] || expect_err 'bad/trunc.pgm: unreadable or corrupt image \(PGM truncated raster \(153592 of 307200 bytes'
done

printf '{"version":1,"frame":7,"t":0.5,"image":"bad/sound.png","pixel":"gray8"}\n' > png.jsonl
expect_exit 0 "${plan[@]}" png.jsonl

# tilematch on tileplan's records: the plan object and the prior.
p0=$(head -n 1 planned.jsonl)
mk() { python3 -c "import json,sys; r=json.loads(sys.argv[1]); exec(sys.argv[2]); print(json.dumps(r))" "$p0" "$1"; }
for e in \
  'plan|del r["plan"]' \
  'plan.image|r["plan"]["image"]="plans/missing.pgm"' \
  'plan.image|r["plan"]["image"]=5' \
  'plan.image|r["plan"]["image"]="bad/plan_small.pgm"' \
  'plan.image|r["plan"]["image"]="bad/deep16.pgm"' \
  'plan.image|r["plan"]["image"]="bad/trunc.pgm"' \
  'plan.geometry|del r["plan"]["geometry"]' \
  'plan.geometry.cell|r["plan"]["geometry"]["cell"]="0.003"' \
  'plan.geometry|r["plan"]["geometry"]["cell"]=-0.003' \
  'plan.geometry|r["plan"]["geometry"]["x_max"]=0.1' \
  'prior|del r["prior"]' \
  'prior.theta|r["prior"]["theta"]="0.2"' \
  'prior.x|r["prior"]["x"]=None' \
  'prior|r["prior"]=[1,2,3]'; do
  rec match "${e%%|*}" "$(mk "${e#*|}")" -- "${match[@]}"
done

# tilecred on tilematch's records: the match object and its confidence functions.
p0=$(head -n 1 matched.jsonl)
for e in \
  'match|del r["match"]' \
  'match|r["match"]=7' \
  'match.ok|r["match"]["ok"]="yes"' \
  'match.ok|del r["match"]["ok"]' \
  'match.conf|del r["match"]["conf"]' \
  'match.conf.x|del r["match"]["conf"]["x"]' \
  'match.conf.x.values|r["match"]["conf"]["x"]["values"]=[]' \
  'match.conf.x.values|r["match"]["conf"]["x"]["values"][3]="1"' \
  'match.conf.x.values|r["match"]["conf"]["x"]["values"]=None' \
  'match.conf.x.step|r["match"]["conf"]["x"]["step"]=0' \
  'match.conf.x.step|r["match"]["conf"]["x"]["step"]=-0.001' \
  'match.conf.x.period|r["match"]["conf"]["x"]["period"]=-1' \
  'match.conf.theta.start|r["match"]["conf"]["theta"]["start"]="a"' \
  'match.conf.y|r["match"]["conf"]["y"]={}'; do
  rec cred "${e%%|*}" "$(mk "${e#*|}")" -- "${cred[@]}"
done

# tilefuse on tilecred's records (measurements) and on odometry.
p0=$(head -n 1 credited.jsonl)
for e in \
  'cred|del r["cred"]' \
  'cred.x.trusted|r["cred"]["x"]["trusted"]=1' \
  'cred.x.variance|r["cred"]["x"]["variance"]=None' \
  'cred.x.variance|r["cred"]["x"]["variance"]=-1e-4' \
  'cred.theta.variance|r["cred"]["theta"]["variance"]="small"' \
  'match.pose.x|r["match"]["pose"]["x"]="3"' \
  'match.pose|del r["match"]["pose"]' \
  't|del r["t"]' \
  't|r["t"]=None'; do
  rec fuse "${e%%|*}" "$(mk "${e#*|}")" -- "${fuse[@]}"
done
good[fuse_odom]=odom.jsonl
# Odometry at line 2 (before the good samples start at t = 0): fields and types; order is below.
for e in \
  't|{"version":1,"x":0,"y":0,"theta":0}' \
  't|{"version":1,"t":"0","x":0,"y":0,"theta":0}' \
  'x|{"version":1,"t":-1,"y":0,"theta":0}' \
  'y|{"version":1,"t":-1,"x":0,"y":[0],"theta":0}' \
  'theta|{"version":1,"t":-1,"x":0,"y":0,"theta":true}' \
  'theta|{"version":1,"t":-1,"x":0,"y":0}'; do
  rec fuse_odom "${e%%|*}" "${e#*|}" -- "${fuse_odom[@]}"
done
case " $json_tools " in *" fuse_odom "*) for l in "${json_bad[@]}"; do rec fuse_odom "" "$l" -- "${fuse_odom[@]}"; done ;; esac

# tilecalib build on picks.
for e in \
  'snapshot|{"version":1,"u":1,"v":2,"x":0.6,"y":0}' \
  'snapshot|{"version":1,"snapshot":7,"u":1,"v":2,"x":0.6,"y":0}' \
  'u|{"version":1,"snapshot":"a.pgm","u":"1","v":2,"x":0.6,"y":0}' \
  'v|{"version":1,"snapshot":"a.pgm","u":1,"x":0.6,"y":0}' \
  'x|{"version":1,"snapshot":"a.pgm","u":1,"v":2,"x":null,"y":0}' \
  'y|{"version":1,"snapshot":"a.pgm","u":1,"v":2,"x":0.6,"y":{}}'; do
  rec calib "${e%%|*}" "${e#*|}" -- "${calib[@]}"
done
# Snapshots that do not exist (checked by default).
one calib 3 "does not exist" '{"version":1,"snapshot":"frames/nowhere.pgm","u":1,"v":2,"x":0.6,"y":0}' -- \
  tilecalib build --out c.json --picks @

# tilecap replays: a frame record with a bad version or pixel format stops the replay at its line.
for e in \
  'version|{"version":3,"frame":0,"t":0,"image":"frames/000000.pgm"}' \
  'pixel|{"version":1,"frame":0,"t":0,"image":"frames/000000.pgm","pixel":"yuv"}' \
  't|{"version":1,"frame":0,"t":"0","image":"frames/000000.pgm"}'; do
  rec cap "${e%%|*}" "${e#*|}" -- "${cap[@]}"
done
# tilecap replays of bad images pass them on without decoding (or copy them with --out-dir);
# it never reports them as an I/O error (an empty image was "write failed (disk full?)", exit 4),
# and the next stage names each bad image at its record's line.
for f in empty text trunc header huge negative deep16 small; do
  rm -rf copies
  expect_exit 0 timeout "$limit" tilecap -q --replay "bad/$f.pgm" --out-dir copies -o cap-$f.jsonl
  [ "$(grep -c . cap-$f.jsonl)" -eq 1 ] || fail "tilecap: one record for bad/$f.pgm"
  cmp -s "bad/$f.pgm" copies/000000.pgm || fail "tilecap: bad/$f.pgm copied changed"
  expect_exit 3 timeout "$limit" "${plan[@]}" cap-$f.jsonl
  expect_err "cap-$f.jsonl:1: image"
  tried[cap]=$(( ${tried[cap]:-0} + 1 )); total=$(( total + 1 ))
done

# --skip-invalid: every good record comes through.
for tool in plan matchc match cred fuse calib fuse_odom cap; do
  [ -n "${badlines[$tool]:-}" ] || continue  # (a tool left out under the sanitizers)
  eval "cmd=(\"\${${tool}[@]}\")"
  args=()
  for a in "${cmd[@]}"; do [ "$a" = @ ] || [ "$a" = -q ] || args+=("$a"); done  # -q would hide the count
  [ "$tool" = fuse ] && args+=(--output-rate frames)  # a pose per measurement record
  if [ "$tool" = calib ]; then
    # tilecalib writes a calibration, not records: all good picks are used.
    { printf '%s' "${badlines[$tool]}"; cat "${good[$tool]}"; } > mixed.jsonl
    n_bad=$(printf '%s' "${badlines[$tool]}" | grep -c '')
    expect_exit 0 timeout "$limit" "${args[@]}" mixed.jsonl --report rep.json --skip-invalid
    expect_err "$n_bad invalid pick record"
    n_good=$(grep -c . "${good[$tool]}")
    expect_err "^tilecalib: $n_good picks"
    echo "calib: $n_bad bad records skipped, $n_good good picks used"
    continue
  fi
  if [ "$tool" = fuse_odom ]; then
    { printf '%s' "${badlines[$tool]}"; cat "${good[$tool]}"; } > mixed.jsonl
    n_bad=$(printf '%s' "${badlines[$tool]}" | grep -c '')
    expect_exit 0 timeout "$limit" "${args[@]}" mixed.jsonl --skip-invalid -o mixed-out.jsonl
    expect_err "skipped $n_bad invalid"
    [ "$(grep -c . mixed-out.jsonl)" -eq "$(grep -c . odom.jsonl)" ] || fail "fuse: a pose per good odometry sample"
    echo "fuse_odom: $n_bad bad odometry records skipped, every good sample through"
    continue
  fi
  skip_all "$tool" "${args[@]}"
done

# A calibration that is not one, or is broken: exit 3 (bad input) or 4 (unreadable), never a crash.
cp calib-exact.json other.json
python3 -c "
import json; d=json.load(open('calib-exact.json'))
d['image']['width']=320; json.dump(d, open('wrongsize.json','w'))
d=json.load(open('calib-exact.json')); d['table']='missing.bin'; json.dump(d, open('nobin.json','w'))
d=json.load(open('calib-exact.json')); d['format']='something'; json.dump(d, open('notcalib.json','w'))
d=json.load(open('calib-exact.json')); d['version']=9; json.dump(d, open('v9.json','w'))
d=json.load(open('calib-exact.json')); d['table']='short.bin'; json.dump(d, open('short.json','w'))
d=json.load(open('calib-exact.json')); d['table']='frames/000000.pgm'; json.dump(d, open('magic.json','w'))
d=json.load(open('calib-exact.json')); d['plan']['cell']=0; json.dump(d, open('cell0.json','w'))
d=json.load(open('calib-exact.json')); d['image']['height']=10**12; json.dump(d, open('hugeimg.json','w'))
b=open('calib-exact.bin','rb').read(); open('short.bin','wb').write(b[:len(b)//3])
open('garbage.json','w').write('{\"format\": \"tileloc-calib\", ')
"
for c in wrongsize.json nobin.json notcalib.json v9.json short.json magic.json cell0.json hugeimg.json garbage.json \
  missing.json bad/adir; do
  for t in $frame_tools; do
    set +e
    if [ $t = plan ]; then timeout "$limit" tileplan -q --calib "$c" frames.jsonl > /dev/null 2> last.err
    else timeout "$limit" tilematch -q --calib "$c" frames.jsonl > /dev/null 2> last.err; fi
    got=$?
    set -e
    [ "$got" -eq 3 ] || [ "$got" -eq 4 ] || { cat last.err >&2; fail "$t --calib $c exited $got"; }
    # the message names the calibration file or the sidecar table it points to
    grep -Eq -- "$c|[a-z0-9]+\.bin|frames/000000\.pgm" last.err || { cat last.err >&2; fail "$t --calib $c: error does not name the file"; }
    ! grep -q "internal error\|AddressSanitizer\|runtime error" last.err || { cat last.err >&2; fail "$t --calib $c"; }
    tried[$t]=$(( ${tried[$t]} + 1 )); total=$(( total + 1 ))
  done
done

for t in plan matchc match cred fuse fuse_odom calib cap; do echo "bad inputs tried: $t ${tried[$t]:-0}"; done
echo "bad inputs tried: total $total"
echo ok
