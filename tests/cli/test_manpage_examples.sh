#!/usr/bin/env bash
# The EXAMPLES of every man page (and tileloc(7)'s pipeline) run as written, so that no documented
# command can rot. Each page's examples run in order in a fresh directory holding a small tilesim
# run under the names the pages use (run, sim, cal.json, frames.jsonl, ...). tilesim commands get
# --threads 1 and a few frames (--frames 3, or --snapshots 2 for the calib preset); commands with a
# "..." placeholder, a live camera, no end (--loop) or a ROS bag (the rosbag tests run those) are listed and skipped, not run.
source "$TILELOC_SRC/tests/cli/lib.sh"
limit=${TILELOC_EXAMPLE_TIMEOUT:-300}

tilesim --preset static --frames 5 --rate 1 --threads 1 -q -o base/run  # 5 s: --learn-noise compares 1 s stretches
(
  cd base
  ln -s run sim
  ln -s run/frames frames
  cp run/calib-exact.json cal.json; cp run/calib-exact.json calib.json; cp run/calib-exact.bin .
  cp run/frames.jsonl run/odom.jsonl run/truth.jsonl .
  tileplan -q --calib cal.json --save-plan plan --no-timing frames.jsonl > planned.jsonl
  tilematch -q --no-timing planned.jsonl > match.jsonl
  cp match.jsonl other-match.jsonl; cp match.jsonl control.jsonl; cp match.jsonl tarp.jsonl
  tilecred -q match.jsonl > cred.jsonl
  tilefuse -q --odom odom.jsonl --truth truth.jsonl --learn-noise noise.json
  mkdir snapshots; cp run/frames/*.pgm snapshots/
)

# examples PAGE: the example commands of PAGE, one per line (\e continuations joined).
examples() {
  python3 - "$1" <<'PY'
import re, sys
page = sys.argv[1]
lines = open(page).read().split("\n")
out, inside, block, cont = [], False, False, ""
section = None
for l in lines:
    if l.startswith(".Sh "):
        section = l[4:].strip()
        continue
    wanted = section == "EXAMPLES" or (page.endswith("tileloc.7") and section == "THE PIPELINE")
    if not wanted:
        continue
    if l.startswith(".Bd -literal"): block = True; continue
    if l.startswith(".Ed"): block = False; continue
    if l.startswith(".Dl "): text = l[4:]
    elif block and not l.startswith("."): text = l
    else: continue
    text = text.replace("\\e", "\\").replace("\\-", "-").replace("\\(aq", "'").strip()
    if text.startswith("$ "): text = text[2:]
    text = cont + text
    if text.endswith("\\"): cont = text[:-1].rstrip() + " "; continue
    if text.endswith("|"): cont = text + " "; continue
    cont = ""
    out.append(text)
print("\n".join(out))
PY
}

ran=0 skipped=0
for page in "$TILELOC_SRC"/man/*.1 "$TILELOC_SRC"/man/tileloc.7; do
  name=$(basename "$page")
  rm -rf "ex-$name"; cp -a base "ex-$name"
  while IFS= read -r cmd; do
    [ -n "$cmd" ] || continue
    case "$cmd" in
      *...*|*.bag*|*--list*|*--guid*|*--device*|*--loop*|"tilecap --duration"*) echo "skip ($name): $cmd"; skipped=$((skipped + 1)); continue ;;
    esac
    # tileloc(7)'s pipeline starts at a live camera: replay the run instead
    run=${cmd/#tilecap |/tilecap --replay frames.jsonl |}
    run=$(python3 - "$run" <<'PY'
import re, sys
c = sys.argv[1]
def small(m):
    s = m.group(0)
    if "--print-scene" in s: return s
    s += " --threads 1"
    if "--preset calib" in s: s += " --snapshots 2"
    elif "--frames" not in s: s += " --frames 3"
    return s
print(re.sub(r"tilesim [^|;>]*?(?=\s*(\||>|$))", small, c))
PY
)
    echo "run ($name): $run"
    set +e
    (cd "ex-$name" && timeout "$limit" bash -o pipefail -c "$run" > ../last.out 2> ../last.err)
    rc=$?
    set -e
    [ $rc -eq 0 ] || { cat last.err >&2; fail "$name example exited $rc: $cmd"; }
    ran=$((ran + 1))
  done < <(examples "$page")
done
[ $ran -ge 25 ] || fail "only $ran examples ran"
echo "examples run: $ran, skipped: $skipped"
echo ok
