#!/usr/bin/env bash
# bench/clutter_ablation.sh: which clutter makes a falsely trusted frame wrong.
#
# Renders one tilesim run, matches it (tracked on its odometry when its frames carry no prior),
# applies the shipped credibility parameters and takes every frame with an axis trusted beyond
# 1/2 in or 0.5 deg of the truth. Each such frame is rendered again ABL_RENDERS times, each time
# with fresh sensor noise, with the run's own scene and with its streaks, walls, stains, tape,
# or all of them left out; once with the robot held still at the frame's true pose (no motion
# blur), once moving through it (the trajectory of the true poses of the frames before and
# after it, straight between them; runs whose frames carry their own priors are independent
# poses and are only held still). The renders are matched with the true pose as the prior.
# Prints a Markdown table on stdout: per frame, motion and scene, the largest position error
# (mm) and heading error (deg) over the renders. Takes about a minute on two cores.
#
#   bash bench/clutter_ablation.sh [BUILD_DIR] > bench/results/clutter_ablation.md
#                                          (BUILD_DIR default <src>/build-bench)
#
# Environment:
#   ABL_RUNS="PRESET:FRAMES:SEED ..."  the tilesim runs (default "loop:-1:4 loop:-1:5 distracters:24:4",
#                     the unseen-seed runs of bench/run.sh with false trusts; FRAMES -1 = the
#                     preset's; loop runs at one frame a second)
#   ABL_RENDERS=N     renders per frame and scene (default 3)
#   ABL_SCRATCH=DIR   keep the runs there (default a temporary directory, removed at the end)
set -euo pipefail
SRC=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
BUILD=${1:-$SRC/build-bench}
read -r -a RUNS <<<"${ABL_RUNS:-loop:-1:4 loop:-1:5 distracters:24:4}"
RENDERS=${ABL_RENDERS:-3}
log() { printf 'clutter_ablation.sh: %s\n' "$*" >&2; }
command -v jq >/dev/null || { log "needs jq on PATH"; exit 1; }
[[ -f $BUILD/CMakeCache.txt ]] || cmake -S "$SRC" -B "$BUILD" -DCMAKE_BUILD_TYPE=Release >&2
cmake --build "$BUILD" -j2 --target tilesim tilematch tilecred >&2
export PATH=$BUILD/bin:$PATH TILELOC_SHARE=$SRC/share/tileloc
if [[ -n ${ABL_SCRATCH:-} ]]; then S=$ABL_SCRATCH; mkdir -p "$S"; else S=$(mktemp -d); trap 'rm -rf "$S"' EXIT; fi
# shellcheck source=bench/lib.sh
source "$SRC/bench/lib.sh"

# errors.jq: per matched record of a run, "frame ex ey etheta tx ty ttheta [trusted x y theta]"
# (errors in m, m and deg; the truth after them in m, m and rad), joined to the truth by frame
# number.
cat >"$S/errors.jq" <<'EOF'
def pi: 1 | atan * 4;
def wrapped_deg: (. - 2 * pi * ((. + pi) / (2 * pi) | floor)) * 180 / pi;
($T | map(select(.kind == "frame")) | INDEX(.frame | tostring)) as $t
| select(.match.ok) | $t[.frame | tostring] as $g
| [.frame, .match.pose.x - $g.x, .match.pose.y - $g.y, (.match.pose.theta - $g.theta | wrapped_deg),
   $g.x, $g.y, $g.theta]
+ (if .cred then [.cred.x.trusted, .cred.y.trusted, .cred.theta.trusted] else [] end)
| map(tostring) | join(" ")
EOF
errors() { jq -r --slurpfile T "$2" -f "$S/errors.jq" "$1"; }

scenes=(as-is no-streaks no-walls no-stains no-tape none)
filter_of() {
  case $1 in
    as-is) echo '.' ;;
    no-streaks) echo '.streaks = []' ;;
    no-walls) echo '.walls = []' ;;
    no-stains) echo '.stains = []' ;;
    no-tape) echo '.strips = []' ;;
    none) echo '.streaks = [] | .walls = [] | .stains = [] | .strips = [] | .tarps = [] | .marks = []' ;;
  esac
}

# one cell: render RENDERS frames of a scene along a trajectory, match them with the true pose as
# prior, and print the largest position / heading error; with a frame index only that frame of
# each render counts (the moving case renders a short stretch per seed)
render_cell() {  # DIR SCENE TRAJECTORY FRAMES TAKE
  local dir=$1 scene=$2 traj=$3 frames=$4 take=$5 i r
  for ((i = 1; i <= RENDERS; i++)); do
    r=$dir/$i
    tilesim --preset "$PRESET" --scene "$scene" --trajectory "$traj" --frames "$frames" --rate "$RATE" \
      --bayer --seed "$((1000 * SEED + i))" -q -o "$r"
    jq -c --argjson take "$take" 'select(.frame == $take)' "$r/frames.jsonl" >"$r/frame.jsonl"
    # the true pose as the prior
    jq -c --slurpfile T "$r/truth.jsonl" '. as $f | ($T[] | select(.kind == "frame" and .frame == $f.frame)) as $g
      | $f + {prior: {x: $g.x, y: $g.y, theta: $g.theta}}' "$r/frame.jsonl" >"$r/frame-prior.jsonl"
    # shellcheck disable=SC2046
    tilematch --calib "$r/calib-exact.json" $(tile_args "$r") --root "$r" --no-timing -q \
      -o "$r/match.jsonl" "$r/frame-prior.jsonl"
    errors "$r/match.jsonl" "$r/truth.jsonl"
  done | awk -v n="$RENDERS" '
    function abs(v) { return v < 0 ? -v : v }
    { p = 1000 * sqrt($2 * $2 + $3 * $3); h = abs($4); k++
      if (p > pm) pm = p; if (h > hm) hm = h }
    END { if (k < n) printf "%d of %d matched; ", k, n; if (k) printf "%.1f / %.2f", pm, hm }'
}

# ablate_run PRESET FRAMES SEED: one run's section of the table
ablate_run() {
  local PRESET=$1 FRAMES=$2 SEED=$3
  local run=$S/$PRESET-s$SEED sc line bad
  [[ -f $run/truth.jsonl ]] || render_preset "$PRESET:$FRAMES" "$run" 1 --seed "$SEED" -q
  tilematch_run "$run" "$run/match.jsonl" -q
  tilecred -q -o "$run/cred.jsonl" "$run/match.jsonl"
  # the false trusts: frame, the trusted axes beyond the bound, the errors
  mapfile -t bad < <(errors "$run/cred.jsonl" "$run/truth.jsonl" | awk '
    function abs(v) { return v < 0 ? -v : v }
    { axes = ""
      if ($8 == "true" && abs($2) > 0.0127) axes = axes "x"
      if ($9 == "true" && abs($3) > 0.0127) axes = axes (axes == "" ? "" : ",") "y"
      if ($10 == "true" && abs($4) > 0.5) axes = axes (axes == "" ? "" : ",") "theta"
      if (axes != "") print $1, axes, $2, $3, $4, $5, $6, $7 }')
  log "$PRESET seed $SEED: ${#bad[@]} frames with an axis trusted beyond 1/2 in or 0.5 deg"

  local RATE truth_frames
  RATE=$(jq -r '.rate' "$run/run.json")
  mapfile -t truth_frames < <(jq -c 'select(.kind == "frame") | {t, x, y, theta, frame}' "$run/truth.jsonl")
  printf '\n## %s, seed %s\n\n' "$PRESET" "$SEED"
  printf '| frame | trusted beyond the bound | error in the run (mm / deg) | robot |'
  for sc in "${scenes[@]}"; do printf ' %s |' "$sc"; done
  printf '\n|---:|---|---|---|'
  for _ in "${scenes[@]}"; do printf -- '---|'; done
  printf '\n'
  for line in "${bad[@]}"; do
    read -r frame axes ex ey et tx ty tt <<<"$line"
    err=$(awk -v x="$ex" -v y="$ey" -v t="$et" 'BEGIN { printf "%.1f / %.2f", 1000 * sqrt(x * x + y * y), (t < 0 ? -t : t) }')
    d=$run/f$frame
    mkdir -p "$d"
    # the frame's scene: its own when the preset varies the scene per frame (scenes.jsonl)
    if [[ -f $run/scenes.jsonl ]]; then
      jq -c --argjson f "$frame" 'select(.frame == $f) | .scene' "$run/scenes.jsonl" >"$d/scene.json"
    else
      cp "$run/scene.json" "$d/scene.json"
    fi
    for sc in "${scenes[@]}"; do jq "$(filter_of "$sc")" "$d/scene.json" >"$d/scene-$sc.json"; done
    for t in 0 10; do jq -nc --argjson t "$t" --argjson x "$tx" --argjson y "$ty" --argjson th "$tt" \
      '{t: $t, x: $x, y: $y, theta: $th}'; done >"$d/still.jsonl"
    # the true poses from the frame before to the frame after, the frame at t = 1 / rate (or 0)
    first=$((frame > 0 ? frame - 1 : 0))
    printf '%s\n' "${truth_frames[@]}" | jq -c --argjson a "$first" --argjson b "$((frame + 1))" --argjson rate "$RATE" \
      'select(.frame >= $a and .frame <= $b) | {t: ((.frame - $a) / $rate), x, y, theta}' >"$d/moving.jsonl"
    take=$((frame - first))
    printf '| %s | %s | %s | held still |' "$frame" "$axes" "$err"
    for sc in "${scenes[@]}"; do printf ' %s |' "$(render_cell "$d/still-$sc" "$d/scene-$sc.json" "$d/still.jsonl" 1 0)"; done
    printf '\n'
    # frames with their own priors are independent poses (no trajectory to move along)
    if ! has_prior "$run"; then
      printf '| | | | moving |'
      for sc in "${scenes[@]}"; do
        printf ' %s |' "$(render_cell "$d/moving-$sc" "$d/scene-$sc.json" "$d/moving.jsonl" "$((take + 1))" "$take")"
      done
      printf '\n'
    fi
  done
  printf '\nLargest position error (mm) / heading error (deg) over %s renders per cell; %s, seed %s, shipped credibility.\n' \
    "$RENDERS" "$PRESET" "$SEED"
}

echo "# Clutter ablation of the falsely trusted frames"
echo
echo "Generated by \`bench/clutter_ablation.sh\` on $(date -u '+%Y-%m-%d %H:%M UTC') from commit $(git -C "$SRC" rev-parse --short HEAD 2>/dev/null || echo unknown)."
for spec in "${RUNS[@]}"; do
  IFS=: read -r preset frames seed <<<"$spec"
  ablate_run "$preset" "$frames" "$seed"
done
