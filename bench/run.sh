#!/usr/bin/env bash
# bench/run.sh: the ONE command that regenerates every benchmark number of tileloc.
#
#   bench/run.sh            build (Release) if needed, render tilesim data into a scratch dir,
#                           run the speed and accuracy benchmarks, write bench/results/results.md
#                           (+ SVG plots) and replace the block between <!-- bench:begin --> and
#                           <!-- bench:end --> in README.md (appended when the markers are missing).
#
# Environment:
#   BENCH_BUILD=DIR     build directory (default <src>/build-bench; configured Release if new)
#   BENCH_JOBS=N        parallel build jobs (default 2)
#   BENCH_SCRATCH=DIR   where the data goes (default a fresh mktemp dir; never committed)
#   BENCH_KEEP=1        keep the scratch dir (default: removed at the end)
#   BENCH_QUICK=1       small frame counts and one pass (a smoke run, numbers are noisier)
#   BENCH_LONG=0|1      also measure tilematch's peak RSS at 20,000 frames (default 1, 0 with QUICK)
#   BENCH_NO_README=1   do not touch README.md
#   BENCH_FRESH_SEEDS="4 5 6 7"  tilesim seeds of the unseen-data check (default 4 5 6 7; 4 with QUICK)
#   BENCH_REUSE=1       with BENCH_SCRATCH: keep the tilesim runs and the speed results already
#                       there (development only: the published numbers come from a full run)
set -euo pipefail

SRC=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
BUILD=${BENCH_BUILD:-$SRC/build-bench}
JOBS=${BENCH_JOBS:-2}
QUICK=${BENCH_QUICK:-0}
LONG=${BENCH_LONG:-}
RESULTS=$SRC/bench/results
log() { printf 'bench/run.sh: %s\n' "$*" >&2; }
# shellcheck source=bench/lib.sh
source "$SRC/bench/lib.sh"

for c in cmake jq awk; do
  command -v "$c" >/dev/null || { log "needs $c on PATH"; exit 1; }
done

# ------------------------------------------------------------------ build
if [[ ! -f $BUILD/CMakeCache.txt ]]; then
  cmake -S "$SRC" -B "$BUILD" -DCMAKE_BUILD_TYPE=Release >&2
fi
btype=$(sed -n 's/^CMAKE_BUILD_TYPE:[A-Z]*=//p' "$BUILD/CMakeCache.txt")
if [[ $btype != Release ]]; then
  log "warning: $BUILD is a '$btype' build, not Release: speed numbers will not be representative"
fi
TARGETS=(tilesim tileplan tilematch tilecred tilefuse tilecalib tilecap bench_speed bench_accuracy)
# Only what the benchmarks run (not the unit tests); a target that does not exist yet is skipped.
avail=$(cmake --build "$BUILD" --target help 2>/dev/null | sed -n 's/^\.\.\. \([A-Za-z_0-9]*\).*/\1/p')
build_targets=()
for t in "${TARGETS[@]}"; do grep -qx "$t" <<<"$avail" && build_targets+=("$t"); done
cmake --build "$BUILD" -j"$JOBS" --target "${build_targets[@]}" >&2
BIN=$BUILD/bin
BB=$BUILD/bench
export PATH=$BIN:$PATH
export TILELOC_SHARE=$SRC/share/tileloc
for t in tilesim tileplan tilecred tilefuse tilecalib; do
  [[ -x $BIN/$t ]] || { log "missing tool $BIN/$t"; exit 1; }
done
HAVE_TILEMATCH=0
[[ -x $BIN/tilematch ]] && HAVE_TILEMATCH=1
HAVE_TILECAP=0
[[ -x $BIN/tilecap ]] && HAVE_TILECAP=1

if [[ -n ${BENCH_SCRATCH:-} ]]; then
  S=$BENCH_SCRATCH
  mkdir -p "$S"
else
  S=$(mktemp -d "${TMPDIR:-/tmp}/tileloc-bench.XXXXXX")
fi
if [[ ${BENCH_KEEP:-0} != 1 && -z ${BENCH_SCRATCH:-} ]]; then trap 'rm -rf "$S"' EXIT; fi
log "scratch: $S"
mkdir -p "$S/runs" "$S/acc" "$S/learn" "$RESULTS"

# ------------------------------------------------------------------ data
# preset:frames (frames -1 = the preset's default); loop at 1 frame/s covers the whole ~48 m loop.
if [[ $QUICK == 1 ]]; then
  PRESETS=(loop:40 straight:15 static:12 noise:12 distracters:12 blur:6 metric:12)
  PASSES=1
  LOOP_RATE=2
else
  PRESETS=("${BENCH_PRESETS[@]}")
  PASSES=3
  LOOP_RATE=1
fi
[[ -z $LONG ]] && { [[ $QUICK == 1 ]] && LONG=0 || LONG=1; }
for pf in "${PRESETS[@]}"; do
  p=${pf%%:*}
  if [[ ${BENCH_REUSE:-0} == 1 && -f $S/runs/$p/truth.jsonl ]]; then continue; fi
  log "tilesim $pf"
  render_preset "$pf" "$S/runs/$p" "$LOOP_RATE" 2>>"$S/tilesim.log"
done
if [[ ${BENCH_REUSE:-0} != 1 || ! -f $S/runs/calib/picks.jsonl ]]; then
  tilesim --preset calib --out "$S/runs/calib" 2>>"$S/tilesim.log"
fi

# ------------------------------------------------------------------ speed
if [[ ${BENCH_REUSE:-0} == 1 && -f $S/speed.json && -f $S/speed.md ]]; then
  log "reusing $S/speed.md"
else
  log "bench_speed (this takes a while)"
  "$BB/bench_speed" --run "$S/runs/loop" --max-frames 200 --passes "$PASSES" --summary "$S/speed.json" \
    --plot-dir "$RESULTS" >"$S/speed.md"
fi

# ------------------------------------------------------------------ odometry error model
# The tracked runs (loop, straight) carry priors with a covariance; the odometry error model
# behind it is learned on the seed-1 loop run against its truth, over stretches of one frame
# interval, and used for every tracked run (the unseen seeds too: a robot's odometry is
# calibrated once).
tilefuse --odom "$S/runs/loop/odom.jsonl" --truth "$S/runs/loop/truth.jsonl" --learn-noise "$S/noise.json" \
  --segment "$(awk -v r="$LOOP_RATE" 'BEGIN { print 1 / r }')s" 2>>"$S/fuse.log"
export TRACK_NOISE=$S/noise.json

# ------------------------------------------------------------------ matching every preset
match_run() {  # $1 = run dir -> $1/match.jsonl
  local r=$1
  if [[ $HAVE_TILEMATCH == 1 ]]; then
    tilematch_run "$r" "$r/match.jsonl"
  else
    "$BB/bench_accuracy" match --run "$r" -o "$r/match.jsonl"
  fi
}
MATCHER="tilematch (frames + --calib, in-process fast path)"
[[ $HAVE_TILEMATCH == 1 ]] || MATCHER="bench_accuracy match (library fallback: tilematch was not built)"
names=()
for pf in "${PRESETS[@]}"; do
  p=${pf%%:*}
  names+=("$p")
  log "matching $p with $MATCHER"
  match_run "$S/runs/$p"
done

# ------------------------------------------------------------------ leave-one-out credibility
# leave_one_out SUFFIX LEARN_DIR ACC_DIR: for every preset, thresholds learned on the other
# presets' match$SUFFIX.jsonl judge its own (-> cred$SUFFIX.jsonl), and its stats go to ACC_DIR.
leave_one_out() {
  local sfx=$1 L=$2 A=$3 p q
  local margs
  for p in "${names[@]}"; do
    margs=()
    for q in "${names[@]}"; do
      [[ $q == "$p" ]] && continue
      margs+=("$S/runs/$q/match$sfx.jsonl" "$S/runs/$q/truth.jsonl")
    done
    "$BB/bench_accuracy" merge "$L/train-$p.jsonl" "$L/truth-$p.jsonl" "${margs[@]}"
    tilecred learn --world-error --truth "$L/truth-$p.jsonl" -o "$L/params-$p.json" \
      --report "$L/report-$p.json" "$L/train-$p.jsonl" 2>>"$S/learn.log"
    tilecred --params "$L/params-$p.json" -o "$S/runs/$p/cred$sfx.jsonl" "$S/runs/$p/match$sfx.jsonl"
    "$BB/bench_accuracy" stats --name "$p" --records "$S/runs/$p/cred$sfx.jsonl" --truth "$S/runs/$p/truth.jsonl" \
      -o "$A/$p.json"
  done
}
leave_one_out "" "$S/learn" "$S/acc"

# ------------------------------------------------------------------ thin edges, leave-one-out
# The same folds with thin edges (tilematch --thin), their thresholds learned on thin matches.
thin_names=()
if [[ $HAVE_TILEMATCH == 1 ]]; then
  mkdir -p "$S/learn-thin" "$S/acc-thin"
  rm -f "$S"/acc-thin/*.json
  for p in "${names[@]}"; do
    log "matching $p with thin edges"
    tilematch_run "$S/runs/$p" "$S/runs/$p/match-thin.jsonl" --thin
  done
  leave_one_out -thin "$S/learn-thin" "$S/acc-thin"
  thin_names=("${names[@]}")
fi

# ------------------------------------------------------------------ unseen seeds, shipped thresholds
# The shipped share/tileloc/credibility.json is learned on seeds 2 and 3 (learn_shipped_credibility.sh),
# the folds above on seed 1; these runs use other seeds, so neither set of thresholds has seen them.
# Seeds 4 to 6 have been looked at during development (the default --depth-fraction was chosen
# with a failure of seed 5 in view, tilematch's --photo-polarity with one of seed 6); 7 was
# added afterwards, unseen.
FRESH_SEEDS=${BENCH_FRESH_SEEDS:-}
[[ -z $FRESH_SEEDS ]] && { [[ $QUICK == 1 ]] && FRESH_SEEDS="4" || FRESH_SEEDS="4 5 6 7"; }
mkdir -p "$S/fresh" "$S/fresh-fold"
rm -f "$S"/fresh/*.json "$S"/fresh-fold/*.json
fresh_names=()
for seed in $FRESH_SEEDS; do
  for pf in "${PRESETS[@]}"; do
    p=${pf%%:*} r=$S/runs-s$seed/$p
    if [[ ${BENCH_REUSE:-0} != 1 || ! -f $r/truth.jsonl ]]; then
      log "tilesim $pf seed $seed"
      render_preset "$pf" "$r" "$LOOP_RATE" --seed "$seed" 2>>"$S/tilesim.log"
    fi
    log "matching $p seed $seed"
    match_run "$r"
    # judged twice: shipped thresholds -> fresh/, the preset's seed-1 fold -> fresh-fold/
    for judge in "fresh=$SRC/share/tileloc/credibility.json" "fresh-fold=$S/learn/params-$p.json"; do
      d=${judge%%=*}
      tilecred --params "${judge#*=}" -o "$r/cred-$d.jsonl" "$r/match.jsonl"
      "$BB/bench_accuracy" stats --name "$p s$seed" --records "$r/cred-$d.jsonl" --truth "$r/truth.jsonl" \
        -o "$S/$d/$p-s$seed.json"
    done
    fresh_names+=("$p-s$seed")
  done
done

# ------------------------------------------------------------------ fused loop
L=$S/runs/loop
rm -f "$RESULTS/loop_fused.svg"
tilefuse --odom "$L/odom.jsonl" --start "$(start_of "$L")" --truth "$L/truth.jsonl" --report "$S/fuse.json" \
  --plot "$RESULTS/loop_fused.svg" -o "$S/fused.jsonl" "$L/cred.jsonl" 2>>"$S/fuse.log"
# the same with the process noise the tracking used (learned above) instead of tilefuse's defaults
tilefuse --odom "$L/odom.jsonl" --start "$(start_of "$L")" --truth "$L/truth.jsonl" --report "$S/fuse-learned.json" \
  --noise "$S/noise.json" -o "$S/fused-learned.jsonl" "$L/cred.jsonl" 2>>"$S/fuse.log"

# ------------------------------------------------------------------ calibration methods
C=$S/runs/calib
calib_args=()
for m in bilinear model; do
  tilecalib build --picks "$C/picks.jsonl" --method "$m" --out "$S/calib-$m.json" --truth "$C/camera.json" \
    --report "$S/calib-$m-report.json" 2>>"$S/calib.log"
  calib_args+=(--calib "$m=$S/calib-$m-report.json")
done

# ------------------------------------------------------------------ whole pipe vs in-process
now() { date +%s.%N; }
nloop=$(wc -l <"$L/frames.jsonl")
pipe_fps=null
fast_fps=null
if [[ $HAVE_TILEMATCH == 1 ]]; then
  # shellcheck disable=SC2207
  targs=($(tile_args "$L"))
  t0=$(now)
  mkdir -p "$S/plan-images"
  st0=$(start_of "$L")
  # from the run dir: paths in records on stdin resolve against the working directory
  (cd "$L" && tileplan --calib calib-exact.json --save-plan "$S/plan-images" --no-timing frames.jsonl |
    tilematch "${targs[@]}" --odom odom.jsonl --start "$st0" --no-timing |
    tilecred >"$S/pipe.jsonl")
  t1=$(now)
  pipe_fps=$(awk -v n="$nloop" -v a="$t0" -v b="$t1" 'BEGIN { printf "%.3f", n / (b - a) }')
  t0=$(now)
  tilematch --calib "$L/calib-exact.json" "${targs[@]}" --odom "$L/odom.jsonl" --start "$(start_of "$L")" \
    --no-timing "$L/frames.jsonl" | tilecred >"$S/fast.jsonl"
  t1=$(now)
  fast_fps=$(awk -v n="$nloop" -v a="$t0" -v b="$t1" 'BEGIN { printf "%.3f", n / (b - a) }')
fi
inproc_fps=$(jq '.fps_1' "$S/speed.json")
printf '{"version":1,"frames":%s,"pipe_fps":%s,"fast_fps":%s,"inprocess_fps":%s}\n' \
  "$nloop" "$pipe_fps" "$fast_fps" "$inproc_fps" >"$S/pipe.json"

# ------------------------------------------------------------------ peak memory of tilematch
rss_args=()
if [[ $HAVE_TILEMATCH == 1 && $HAVE_TILECAP == 1 ]]; then
  counts=(1000)
  [[ $LONG == 1 ]] && counts+=(20000)
  st=$S/runs/static
  for n in "${counts[@]}"; do
    tilecap --replay "$st/frames.jsonl" --loop --frames "$n" -o "$S/frames-$n.jsonl" 2>>"$S/tilecap.log"
    mcmd=(tilematch --calib "$st/calib-exact.json" --no-timing -o /dev/null "$S/frames-$n.jsonl")
    if [[ -x /usr/bin/time ]]; then
      /usr/bin/time -o "$S/rss-$n.json" \
        -f '{"version":1,"max_rss_kb":%M,"wall_s":%e,"user_s":%U,"sys_s":%S,"exit":%x,"via":"/usr/bin/time"}' \
        "${mcmd[@]}"
    else
      "$BB/bench_accuracy" rss -o "$S/rss-$n.json" -- "${mcmd[@]}"
    fi
    rss_args+=(--rss "$n frames=$S/rss-$n.json")
  done
fi

# ------------------------------------------------------------------ results
"$BB/bench_accuracy" summary --speed "$S/speed.json" --stats-dir "$S/acc" --fresh-dir "$S/fresh" --fuse "$S/fuse.json" \
  "${calib_args[@]}" --pipe "$S/pipe.json" "${rss_args[@]}" >"$S/block.md"

acc_files=()
for p in "${names[@]}"; do acc_files+=("$S/acc/$p.json"); done
{
  echo "# tileloc benchmark results"
  echo
  echo "Generated by \`bench/run.sh\` on $(date -u '+%Y-%m-%d %H:%M UTC') from commit $(git -C "$SRC" rev-parse --short HEAD 2>/dev/null || echo unknown)."
  echo "Do not edit: rerun the script. Data: tilesim runs rendered into a scratch directory (not committed)."
  [[ $QUICK == 1 ]] && echo "**Quick run (BENCH_QUICK=1): small frame counts, one pass.**"
  echo
  echo "## Summary"
  echo
  sed 's| Full tables: \[bench/results/results.md\](bench/results/results.md)\.||' "$S/block.md"
  echo
  cat "$S/speed.md"
  echo "## Accuracy and trust (per tilesim preset)"
  echo
  echo "Matching: $MATCHER, default options; priors from the records, or (loop, straight) tracking on"
  echo "the odometry from the first true pose, their priors carrying the covariance of the odometry error"
  jq -r '"model that `tilefuse --learn-noise` learned on the seed-1 loop run (forward \(.forward * 1e10 | round / 1e10) m^2/m, lateral \(.lateral * 1e10 | round / 1e10) m^2/m, turn \(.turn * 1e10 | round / 1e10) rad^2/rad, heading drift \(.heading_drift * 1e10 | round / 1e10) rad^2/m, over \(.learned.segments) stretches of \(.learned.segment) s), so that the prior gate of `tilecred` (Mahalanobis distance 4) applies to them."' "$S/noise.json"
  echo "Credibility thresholds for each preset are learned by"
  echo "\`tilecred learn --world-error\` on the OTHER presets (leave one out), then applied with \`tilecred\`."
  echo "Errors are world errors against truth.jsonl (alias errors count). A false trust is a trusted axis"
  echo "with an error above 1/2 in (x, y) or 0.5 deg (θ); \"bad frames rejected\" counts the untrusted axes"
  echo "with such errors (what the gate caught). Position = frames with x and y both trusted."
  echo
  "$BB/bench_accuracy" table "${acc_files[@]}"
  echo
  echo "Learned thresholds per fold (trained without the named preset):"
  echo
  echo "| left out | x rms_max / mse_max | y rms_max / mse_max | θ rms_max / mse_max |"
  echo "|---|---:|---:|---:|"
  for p in "${names[@]}"; do
    jq -r --arg p "$p" '"| \($p) | \(.x.rms_max|tostring|.[0:6]) / \(.x.mse_max|tostring|.[0:8]) | \(.y.rms_max|tostring|.[0:6]) / \(.y.mse_max|tostring|.[0:8]) | \(.theta.rms_max|tostring|.[0:6]) / \(.theta.mse_max|tostring|.[0:8]) |"' \
      "$S/learn/params-$p.json"
  done
  echo
  if ((${#thin_names[@]} > 0)); then
    echo "### Thin edges (\`--thin\`), leave-one-out"
    echo
    echo "The same runs matched with \`tilematch --thin\` (one point per edge crossing at its sub-pixel position,"
    echo "see tileplan(1)), the folds' thresholds learned on those matches. The tracked runs' trackers still"
    echo "decide their re-anchoring with the shipped thresholds, learned on the default edges."
    echo
    thin_files=()
    for p in "${thin_names[@]}"; do thin_files+=("$S/acc-thin/$p.json"); done
    "$BB/bench_accuracy" table "${thin_files[@]}"
    echo
  fi
  echo "## Unseen seeds"
  echo
  echo "The same presets rendered with seed(s) $FRESH_SEEDS, which no threshold was learned on. First with the"
  echo "shipped \`share/tileloc/credibility.json\` (learned on seeds 2 and 3 by"
  echo "\`bench/learn_shipped_credibility.sh\`, with the band between 1/2 and 1 in, or 0.5 and 1 deg, as a marginal"
  echo "zone the thresholds need not separate), which is what a user meets on new data:"
  echo
  fresh_files=(); fold_files=()
  for f in "${fresh_names[@]}"; do fresh_files+=("$S/fresh/$f.json"); fold_files+=("$S/fresh-fold/$f.json"); done
  "$BB/bench_accuracy" table "${fresh_files[@]}"
  echo
  echo "Then with each preset's leave-one-out fold from seed 1 (the thresholds of the first table above):"
  echo
  "$BB/bench_accuracy" table "${fold_files[@]}"
  echo
  echo "## Fused \`loop\` trajectory"
  echo
  jq -r '"| | RMS position (mm) | max (mm) | final (mm) | RMS heading (deg) | final heading (deg) |\n|---|---:|---:|---:|---:|---:|\n" +
    "| fused (tilefuse) | \(.fused.rms*1000|.*10|round/10) | \(.fused.max*1000|.*10|round/10) | \(.fused.final*1000|.*10|round/10) | \(.fused.theta_rms*180/3.141592653589793|.*1000|round/1000) | \(.fused.final_theta*180/3.141592653589793|.*1000|round/1000) |\n" +
    "| fused, with the learned process noise (--noise) | \($learned[0].fused.rms*1000|.*10|round/10) | \($learned[0].fused.max*1000|.*10|round/10) | \($learned[0].fused.final*1000|.*10|round/10) | \($learned[0].fused.theta_rms*180/3.141592653589793|.*1000|round/1000) | \($learned[0].fused.final_theta*180/3.141592653589793|.*1000|round/1000) |\n" +
    "| odometry alone (drift) | \(.odometry.rms*1000|.*10|round/10) | \(.odometry.max*1000|.*10|round/10) | \(.odometry.final*1000|.*10|round/10) | \(.odometry.theta_rms*180/3.141592653589793|.*1000|round/1000) | \(.odometry.final_theta*180/3.141592653589793|.*1000|round/1000) |\n\n" +
    "Measurements: \(.counts.measurements), applied \(.counts.applied), untrusted \(.counts.untrusted), gated \(.counts.gated) (with the learned process noise: applied \($learned[0].counts.applied), gated \($learned[0].counts.gated)). The plot shows the default run."' --slurpfile learned "$S/fuse-learned.json" "$S/fuse.json"
  echo
  echo "![fused loop trajectory](loop_fused.svg)"
  echo
  echo "## Calibration table error vs truth (tilesim \`calib\` preset, \`tilecalib build --truth\`)"
  echo
  echo "| method | plan->pixel RMS (px) | p95 (px) | max (px) | image->floor RMS (mm) | p95 (mm) | max (mm) | plan cells covered |"
  echo "|---|---:|---:|---:|---:|---:|---:|---:|"
  for m in bilinear model; do
    jq -r --arg m "$m" '.truth as $t | ($t.plan_to_image_px // $t.plan_px) as $p | ($t.image_to_floor_mm // $t.image_mm) as $i |
      def r(k): if . == null then "–" else (.*k|round/k) end;
      "| \($m) | \($p.rms|r(1000)) | \($p.p95|r(1000)) | \($p.max|r(1000)) | \($i.rms|r(100)) | \($i.p95|r(100)) | \($i.max|r(100)) | \(if $t.plan_cells then "\($t.plan_cells.valid_both) of \($t.plan_cells.valid_truth)" else $p.n end) |"' \
      "$S/calib-$m-report.json"
  done
  echo
  echo "## Whole pipe vs in-process (\`loop\` run, $nloop frames)"
  echo
  echo "| path | frames/s |"
  echo "|---|---:|"
  jq -r '"| tileplan \\| tilematch \\| tilecred (pipes, plan-view images between tools) | \(if .pipe_fps == null then "not measured (no tilematch)" else (.pipe_fps|round) end) |\n| tilematch --calib (frames in, fast path) \\| tilecred | \(if .fast_fps == null then "not measured (no tilematch)" else (.fast_fps|round) end) |\n| in-process library path, one thread (bench_speed) | \(.inprocess_fps|round) |"' "$S/pipe.json"
  echo
  echo "Wall clock, including reading the PGM frames and writing JSON; one frame at a time per tool."
  echo
  echo "## Peak memory of tilematch"
  echo
  if ((${#rss_args[@]})); then
    echo "| frames | peak RSS (MB) | wall (s) | CPU (s) |"
    echo "|---:|---:|---:|---:|"
    for n in 1000 20000; do
      [[ -f $S/rss-$n.json ]] || continue
      jq -r --arg n "$n" '"| \($n) | \(.max_rss_kb/1024*10|round/10) | \(.wall_s*10|round/10) | \((.user_s+.sys_s)*10|round/10) |"' "$S/rss-$n.json"
    done
  else
    echo "Not measured: tilematch or tilecap was not built."
  fi
} >"$RESULTS/results.md"
log "wrote $RESULTS/results.md"

# ------------------------------------------------------------------ README block
if [[ ${BENCH_NO_README:-0} != 1 ]]; then
  README=$SRC/README.md
  if grep -q '<!-- bench:begin -->' "$README" && grep -q '<!-- bench:end -->' "$README"; then
    awk -v blk="$S/block.md" '
      /<!-- bench:begin -->/ { print; while ((getline l < blk) > 0) print l; skip = 1; next }
      /<!-- bench:end -->/   { skip = 0 }
      !skip { print }' "$README" >"$S/README.new"
  else
    { cat "$README"; echo; echo '<!-- bench:begin -->'; cat "$S/block.md"; echo '<!-- bench:end -->'; } >"$S/README.new"
  fi
  cat "$S/README.new" >"$README"
  log "updated the benchmark block of $README"
fi
cat "$S/block.md"
