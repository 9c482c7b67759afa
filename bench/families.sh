#!/usr/bin/env bash
# bench/families.sh [--frames N] [--seed N] [--out DIR] [FAMILY...]: the suite on each tilesim
# floor family as a user would run it. Per family: a calibration run (tilesim --preset calib
# --floor F: tape squares and picks), its table built with `tilecalib build` from the picks, a run
# of N random poses with priors (tilesim --preset poses --floor F, Bayer frames), then
# `tileplan --calib | tilematch | tilecred` with the shipped defaults and the run's tile periods.
# Prints a markdown table per family (development and judging families from
# share/tileloc/families.json): right = position within 1/2 in and heading within 0.5 deg of the
# truth; trusted = all three axes trusted; a false trust = a trusted axis beyond its bound;
# skipped = match records tilecred refused (run with --skip-invalid), counted as wrong.
# random is rendered as RANDOM_DRAWS (6) runs of seeds seed, seed+1, ..., each its own draw.
# Needs tilesim tilecalib tileplan tilematch tilecred on PATH (or build/bin), jq and python3.
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
src=$(dirname "$here")
[[ -d $src/build/bin ]] && PATH=$src/build/bin:$PATH
frames=60 seed=1 out=${TMPDIR:-/tmp}/tileloc-families
fams=()
while (($#)); do
  case $1 in
    --frames) frames=$2; shift 2 ;;
    --seed) seed=$2; shift 2 ;;
    --out) out=$2; shift 2 ;;
    -h|--help) sed -n 2,10p "$0"; exit 0 ;;
    *) fams+=("$1"); shift ;;
  esac
done
split=$src/share/tileloc/families.json
if ((${#fams[@]} == 0)); then
  mapfile -t fams < <(jq -r '.development[], .judging[]' "$split")
fi
mkdir -p "$out"
# run_one FAMILY SEED FRAMES DIR: calibration from its picks, the run, and the records scored.
run_one() {
  local f=$1 sd=$2 n=$3 d=$4
  rm -rf "$d" && mkdir -p "$d"
  tilesim -q --preset calib --floor "$f" --seed "$sd" --out "$d/calib"
  tilecalib build -q --picks "$d/calib/picks.jsonl" --out "$d/calib.json" --truth "$d/calib/camera.json" \
    --report "$d/calib-report.json"
  tilesim -q --preset poses --floor "$f" --seed "$sd" --frames "$n" --bayer --out "$d/run"
  # shellcheck disable=SC2046
  (cd "$d/run" && tileplan -q --calib "$d/calib.json" --save-plan "$d/plan" --no-timing frames.jsonl |
    tilematch -q $(jq -r '.grid | "--tile-x=\(.period_x)m --tile-y=\(.period_y)m"' run.json) --no-timing |
    tilecred -q --skip-invalid >"$d/cred.jsonl" 2>"$d/cred.log")
}
for f in "${fams[@]}"; do
  role=$(jq -r --arg f "$f" 'if (.development | index($f)) then "development" elif (.judging | index($f)) then "judging" else "-" end' "$split")
  # random: one draw per run, so its frames come from $draws draws (seeds seed..seed+draws-1).
  draws=1
  [[ $f == random ]] && draws=${RANDOM_DRAWS:-6}
  dirs=()
  for ((k = 0; k < draws; k++)); do
    d=$out/$f/draw$k
    run_one "$f" $((seed + k)) $(((frames + draws - 1) / draws)) "$d"
    dirs+=("$d")
  done
  python3 "$here/families_score.py" "$f" "$role" "${dirs[@]}" >"$out/$f/score.json"
done
python3 "$here/families_score.py" --table "$out" "${fams[@]}"
