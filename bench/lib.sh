# Shell helpers shared by the bench scripts (sourced, not run). They need jq and tilematch on PATH.

# The tilesim runs the benchmark measures and the shipped credibility file is learned from, as
# PRESET:FRAMES (-1 = the preset's own length). The presets of random poses get 60 frames: with
# 10-24, a ratio of assigned to measured variance scatters by more than 2x from sampling alone
# (10 independent errors: 14% of the time), and frames as rare as a wall over 3/4 of the view
# went unseen (two false trusts in 60-frame runs that 24-frame runs never showed). static stands
# at one pose per 20 frames (tilesim --stations): the frames of one pose share its error, so a
# single pose's variance ratio was one draw (3.0 on seed 1, 0.75-1.4 on seeds 4 and 5).
BENCH_PRESETS=(loop:-1 straight:-1 static:80 noise:60 distracters:60 blur:60 metric:60)

# The start pose of a tracking run (no per-frame prior): its first true frame pose.
start_of() {
  jq -rn 'first(inputs | select(.kind=="frame")) | "\(.x)m,\(.y)m,\(.theta)rad"' "$1/truth.jsonl"
}
# The run's tile periods as tilematch options.
tile_args() {
  jq -r '.grid | "--tile-x=\(.period_x)m --tile-y=\(.period_y)m"' "$1/run.json"
}
# render_preset PRESET:FRAMES OUT LOOP_RATE [tilesim options...]: a tilesim run of one benchmark
# preset as Bayer frames (FRAMES -1 = the preset's default; LOOP_RATE frames/s for the loop;
# static: a station per 20 frames).
render_preset() {
  local p=${1%%:*} n=${1##*:} out=$2 rate=$3
  shift 3
  local args=(--preset "$p" --bayer --out "$out")
  [[ $n != -1 ]] && args+=(--frames "$n")
  [[ $p == loop ]] && args+=(--rate "$rate")
  [[ $p == static && $n -ge 40 ]] && args+=(--stations $((n / 20)))
  tilesim "${args[@]}" "$@"
}
has_prior() { jq -en 'first(inputs) | has("prior")' "$1/frames.jsonl" >/dev/null; }

# tilematch_run RUN_DIR OUT [tilematch options...]: match a tilesim run through its exact
# calibration, with its tile periods; runs without priors are tracked on their odometry from the
# first true pose (with the odometry error model of $TRACK_NOISE when set: a tilefuse
# --learn-noise file, which makes the tracking priors' covariance, and so the prior gate, tight).
tilematch_run() {
  local r=$1 out=$2
  shift 2
  local margs=(--calib "$r/calib-exact.json")
  # shellcheck disable=SC2207
  margs+=($(tile_args "$r"))
  if ! has_prior "$r"; then
    margs+=(--odom "$r/odom.jsonl" --start "$(start_of "$r")")
    [[ -n ${TRACK_NOISE:-} ]] && margs+=(--noise "$TRACK_NOISE")
  fi
  tilematch "${margs[@]}" --no-timing "$@" -o "$out" "$r/frames.jsonl"
}
