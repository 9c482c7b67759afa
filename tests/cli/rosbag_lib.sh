# Shared setup of the ROS bag tests (sourced after lib.sh). Skips (exit 77, saying why) when the
# tools were built without bag support (TILELOC_ROSBAG=OFF or the packages missing) or when no
# Python with python3-rosbag is there to write the test bags.
set +e
tilecap --replay no-such.bag --list >support.out 2>support.err
support_rc=$?
set -e
if [ "$support_rc" -eq 5 ] && grep -q "without ROS bag support" support.err; then
  echo "SKIP: $(cat support.err)"
  exit 77
fi
[ "$support_rc" -eq 4 ] || { cat support.err >&2; fail "tilecap --replay no-such.bag exited $support_rc, expected 4"; }
ROSPY=""
for p in python3 /usr/bin/python3; do  # (a python3 earlier on PATH may not be Debian's)
  if "$p" -c 'import rosbag, sensor_msgs.msg, nav_msgs.msg' 2>/dev/null; then ROSPY=$p; break; fi
done
if [ -z "$ROSPY" ]; then
  echo "SKIP: no python3 with rosbag: apt-get install -y python3-rosbag python3-sensor-msgs python3-nav-msgs"
  exit 77
fi
# to_bag RUN BAG [options of tests/cli/run_to_bag.py]
to_bag() { "$ROSPY" "$TILELOC_SRC/tests/cli/run_to_bag.py" "$@"; }
# start_of RUN: the true pose of RUN's first frame as X,Y,THETA (tilematch --start)
start_of() {
  python3 -c "
import json, sys
f = [r for r in map(json.loads, open(sys.argv[1] + '/truth.jsonl')) if r['kind'] == 'frame'][0]
print('%r,%r,%r' % (f['x'], f['y'], f['theta']))" "$1"
}
