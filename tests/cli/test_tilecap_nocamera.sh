#!/usr/bin/env bash
# The libdc1394 path without hardware: up to "no camera" with exit status 5 and a message that
# names the cause (no FireWire platform / no /dev/fw* access / no camera). Usage errors come
# before any camera is touched (exit 2). A machine with an IEEE-1394 camera skips (77).
source "$TILELOC_SRC/tests/cli/lib.sh"

set +e
tilecap --list >list.out 2>list.err
list_rc=$?
set -e
if grep -q '^dc1394' list.out; then
  echo "SKIP: an IEEE-1394 camera is attached (tilecap --list); this test needs a machine without one"
  exit 77
fi

# Default source is dc1394: no camera -> 5, with the diagnosis.
expect_exit 5 tilecap --out-dir frames -o frames.jsonl
expect_err '^tilecap: (no IEEE-1394 camera found|libdc1394 cannot start|cannot enumerate IEEE-1394 cameras)'
expect_err '/dev/fw|FireWire|IEEE-1394'
[ "$(wc -l < last.err)" -eq 1 ] || { cat last.err; fail "expected one line on stderr"; }
[ ! -e frames.jsonl ] || fail "no camera must not leave an output file"
expect_exit 5 tilecap --source dc1394 --guid 0x00b09d01006fb1c6 --out-dir frames
expect_err 'IEEE-1394'
expect_exit 5 tilecap --camera-index 3 --raw --mode format7_0 --fps 60 --out-dir frames
# Without /dev/fw* nodes the message says how to get them.
if ! ls /dev/fw* >/dev/null 2>&1; then
  expect_exit 5 tilecap --out-dir frames
  expect_err 'no /dev/fw\* device nodes.*firewire-ohci'
fi

# --list: 5 with a reason when there is no camera of any kind, else 0.
if [ -s list.out ]; then
  [ "$list_rc" -eq 0 ] || fail "--list found cameras but exited $list_rc"
else
  [ "$list_rc" -eq 5 ] || { cat list.err; fail "--list without cameras exited $list_rc, expected 5"; }
  grep -Eq 'no camera found' list.err || { cat list.err; fail "--list message"; }
fi

# V4L2: a missing device is 5 too.
expect_exit 5 tilecap --device /dev/video99 --out-dir frames
expect_err 'no V4L2 device /dev/video99'

# Usage errors are found before the camera: 2.
expect_exit 2 tilecap --mode 640x480_rgb8 --out-dir frames
expect_err 'unknown video mode'
expect_exit 2 tilecap --fps 25 --out-dir frames
expect_err 'IIDC cameras run at'
expect_exit 2 tilecap --iso-speed 300 --out-dir frames
expect_exit 2 tilecap --shutter fast --out-dir frames
expect_exit 2 tilecap --dma-buffers 1 --out-dir frames
expect_exit 2 tilecap --guid xyz --out-dir frames
expect_exit 2 tilecap --camera-index -1 --out-dir frames
expect_exit 2 tilecap --source firewire
expect_exit 2 tilecap --sensor rgb --out-dir frames
expect_exit 2 tilecap
expect_err 'give --out-dir'
echo "ok"
