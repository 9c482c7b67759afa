#!/usr/bin/env bash
# Bad bags and bad bag options: one line on stderr naming the bag (and the topic and message where
# there is one) and the documented exit code (2 usage, 3 bad input, 4 I/O); no output file left.
source "$TILELOC_SRC/tests/cli/lib.sh"
source "$TILELOC_SRC/tests/cli/rosbag_lib.sh"
tilesim --preset loop --frames 6 --threads 1 -q -o run
to_bag run good.bag
to_bag run bz2.bag --compression bz2 --no-odom
to_bag run mono16.bag --encoding mono16
to_bag run yuv.bag --encoding yuv422 --png

# err CODE REGEX tilecap-args...: exit code, one line matching REGEX, no records file
err() {
  local code=$1 re=$2; shift 2
  rm -f out.jsonl
  expect_exit "$code" tilecap --out-dir img -o out.jsonl "$@"
  [ "$(wc -l < last.err)" -eq 1 ] || { cat last.err; fail "'$*': expected one line on stderr"; }
  expect_err "$re"
  [ ! -e out.jsonl ] || fail "'$*' left out.jsonl"
}
python3 -c "d = open('good.bag', 'rb').read(); open('cut.bag', 'wb').write(d[:len(d) * 2 // 3])"
err 3 '^tilecap: cut.bag: truncated: .*rosbag reindex' --replay cut.bag
echo "not a bag" > text.bag
err 3 '^tilecap: text.bag: not a readable ROS bag' --replay text.bag
err 4 '^tilecap: missing.bag: no such bag file' --replay missing.bag
chmod 000 text.bag
if [ "$(id -u)" -ne 0 ]; then err 4 'text.bag: cannot open for reading' --replay text.bag; fi
err 2 '^tilecap: --image-topic /cam: no such topic in good.bag; its image topics: /camera/image_raw \(sensor_msgs/Image\)$' \
  --replay good.bag --image-topic /cam
err 2 '^tilecap: --image-topic /odom: good.bag has it as nav_msgs/Odometry' --replay good.bag --image-topic /odom
err 2 '^tilecap: --odom-topic /camera/image_raw: good.bag has it as sensor_msgs/Image' \
  --replay good.bag --odom-out o.jsonl --odom-topic /camera/image_raw
err 3 '^tilecap: bz2.bag: no odometry topic .*/camera/image_raw' --replay bz2.bag --odom-out o.jsonl
[ ! -e o.jsonl ] || fail "a failed odometry extraction left o.jsonl"
err 3 '^tilecap: mono16.bag: topic /camera/image_raw: message 0: encoding "mono16" is not supported' --replay mono16.bag
# A PNG that says yuv422 decodes fine (the pixels decide), so one that is not a PNG instead
# (a PNG whose deflate stream is broken also gets libpng's own "libpng error: ..." line).
python3 - <<'PY'
d = bytearray(open("yuv.bag", "rb").read())
i = d.find(b"\x89PNG")
d[i:i + 8] = b"GARBAGE!"
open("badpng.bag", "wb").write(d)
PY
err 3 '^tilecap: badpng.bag: topic /camera/image_raw: message 0: compressed image \(format "yuv422; png compressed yuv422"\) does not decode' \
  --replay badpng.bag
# A bz2 chunk with garbage in it: names the topic and the message it could not read. Frames
# before the bad chunk are complete and are kept (as when a camera fails mid-run).
python3 - <<'PY'
d = bytearray(open("bz2.bag", "rb").read())
i = d.find(b"BZh", d.find(b"compression=bz2"))
d[i + 200:i + 264] = b"\xff" * 64
open("badchunk.bag", "wb").write(d)
PY
rm -f out.jsonl
expect_exit 3 tilecap --out-dir img -o out.jsonl --replay badchunk.bag
[ "$(wc -l < last.err)" -eq 1 ] || { cat last.err; fail "bad chunk: expected one line"; }
[ ! -e out.jsonl ] || fail "no complete frame before the bad chunk, yet out.jsonl"
expect_err '^tilecap: badchunk.bag: topic /camera/image_raw: message 0: .*(compress|bz|integrity|data)'
to_bag run two.bag --no-odom
"$ROSPY" - two.bag <<'PY'
import sys, rosbag
from sensor_msgs.msg import Image
with rosbag.Bag(sys.argv[1], "a") as b:
    m = Image(height=1, width=1, encoding="mono8", step=1, data=b"\0")
    b.write("/camera2/image_raw", m)
PY
err 2 '^tilecap: two.bag has several image topics .*choose one with --image-topic' --replay two.bag
err 2 '^tilecap: --loop does not apply to bags' --replay good.bag --loop
err 2 '^tilecap: --image-topic, --odom-topic and --odom-out need --replay RUN.bag' --replay run/frames.jsonl --odom-out o.jsonl
expect_exit 2 tilecap --replay good.bag --odom-out - --out-dir img
expect_err 'both go to standard output'
tilecap --replay good.bag --odom-out - --frames 0 > o.jsonl
[ "$(grep -c . o.jsonl)" -eq "$(grep -c . run/odom.jsonl)" ] || fail "--odom-out - --frames 0"
expect_exit 0 tilecap --replay two.bag --image-topic /camera2/image_raw --out-dir img2 -o two.jsonl
[ "$(grep -c . two.jsonl)" -eq 1 ] || fail "--image-topic picks the second topic"
# tilefuse --bag-out: a bag that cannot be created
expect_exit 4 tilefuse -q --odom run/odom.jsonl --start 0,0,0 --bag-out no/such/dir/f.bag run/frames.jsonl -o f.jsonl
expect_err '^tilefuse: no/such/dir/f.bag: cannot create the bag'
[ ! -e f.jsonl ] || fail "tilefuse left f.jsonl"
echo "bad bags: one-line errors with their exit codes"
