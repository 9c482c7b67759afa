#!/usr/bin/env bash
# bench/detectors.sh: the four edge detectors side by side on floor families (issue 41).
#
# Per floor family (bench/floor_scene.py) renders DET_FRAMES parked frames with tilesim (the
# static preset at as many stations as frames: each frame a random pose without clutter, with a
# prior off by ~3 cm and ~0.4 deg), and per detector (default options otherwise) runs
#   tilematch --calib ... --detector D | tilecred
# and prints a Markdown table: fraction of frames matched within 1/2 in and 0.5 deg of the
# truth, share of frames trusted on all three axes, RMS position / heading error of the trusted
# frames, mean plan-view edge points, and the whole-process CPU time per frame (/usr/bin/time,
# user + system) of tileplan alone (edges and plan view) and of tilematch --calib (edges, plan
# view, match and the photometric refinement), each over the frames DET_REPEAT times in one
# process (so that the start-up and /usr/bin/time's 10 ms steps weigh little). speckled and dark-grout are the families the
# automatic thresholds were developed on; checker, dim and mosaic judge them.
#
#   bash bench/detectors.sh [BUILD_DIR] > bench/results/detectors.md   (BUILD_DIR default <src>/build)
#
# Environment: DET_FRAMES (default 20), DET_SEED (default 3), DET_REPEAT (default 5), DET_FAMILIES (default
# "speckled dark-grout checker dim mosaic"), DET_DETECTORS (default "sobel canny laplace wlv"),
# DET_SCRATCH=DIR keeps the runs there (default a temporary directory, removed at the end).
set -euo pipefail
SRC=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
BUILD=${1:-$SRC/build}
FRAMES=${DET_FRAMES:-20}
SEED=${DET_SEED:-3}
REPEAT=${DET_REPEAT:-5}
read -r -a FAMILIES <<<"${DET_FAMILIES:-speckled dark-grout checker dim mosaic}"
read -r -a DETECTORS <<<"${DET_DETECTORS:-sobel canny laplace wlv}"
log() { printf 'detectors.sh: %s\n' "$*" >&2; }
[[ -x /usr/bin/time ]] || { log "needs /usr/bin/time"; exit 1; }
[[ -f $BUILD/CMakeCache.txt ]] || cmake -S "$SRC" -B "$BUILD" -DCMAKE_BUILD_TYPE=Release >&2
cmake --build "$BUILD" -j2 --target tilesim tileplan tilematch tilecred >&2
export PATH=$BUILD/bin:$PATH TILELOC_SHARE=$SRC/share/tileloc
if [[ -n ${DET_SCRATCH:-} ]]; then S=$DET_SCRATCH; mkdir -p "$S"; else S=$(mktemp -d); trap 'rm -rf "$S"' EXIT; fi

# cpu_ms FRAMES cmd...: runs cmd (stdout to $S/out), prints its user + system CPU ms per frame
cpu_ms() {
  local n=$1; shift
  /usr/bin/time -f '%U %S' -o "$S/time" "$@" >"$S/out" || { log "failed: $*"; exit 1; }
  awk -v n="$n" '{ printf "%.2f", 1000 * ($1 + $2) / n }' "$S/time"
}

echo "| floor | role | detector | right | trusted | trusted RMS (mm / deg) | edge points | tileplan ms/frame | tilematch --calib ms/frame |"
echo "|---|---|---|---|---|---|---|---|---|"
for fam in "${FAMILIES[@]}"; do
  r=$S/$fam
  role=judge
  [[ $fam == speckled || $fam == dark-grout ]] && role=develop
  if [[ ! -f $r/frames.jsonl ]]; then
    log "rendering $fam ($FRAMES frames)"
    tilesim --print-scene --preset static | python3 "$SRC/bench/floor_scene.py" "$fam" >"$S/$fam.json"
    tilesim --preset static --scene "$S/$fam.json" --frames "$FRAMES" --stations "$FRAMES" --seed "$SEED" -q -o "$r"
  fi
  # the frames DET_REPEAT times, beside them (their image paths are relative to the file)
  for ((i = 0; i < REPEAT; i++)); do cat "$r/frames.jsonl"; done >"$r/repeated.jsonl"
  n=$((FRAMES * REPEAT))
  for d in "${DETECTORS[@]}"; do
    plan_ms=$(cpu_ms "$n" tileplan --calib "$r/calib-exact.json" --detector "$d" --no-timing -q "$r/repeated.jsonl") || exit 1
    match_ms=$(cpu_ms "$n" tilematch --calib "$r/calib-exact.json" --detector "$d" --no-timing -q "$r/repeated.jsonl") || exit 1
    head -n "$FRAMES" "$S/out" | tilecred -q -o "$S/cred-$fam-$d.jsonl"
    read -r n right trusted rms_mm rms_deg edges < <(python3 "$SRC/bench/score_matches.py" "$r" "$S/cred-$fam-$d.jsonl")
    printf '| %s | %s | %s | %d/%d | %d/%d | %s / %s | %s | %s | %s |\n' "$fam" "$role" "$d" "$right" "$n" \
      "$trusted" "$n" "$rms_mm" "$rms_deg" "$edges" "$plan_ms" "$match_ms"
  done
done
