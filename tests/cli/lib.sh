# Shared helpers for the CLI tests (sourced). Each test runs in its own scratch directory.
set -euo pipefail
: "${TILELOC_BIN:?run through ctest}" "${TILELOC_SRC:?}" "${TILELOC_SCRATCH:?}"
export PATH="$TILELOC_BIN:$PATH"
rm -rf "$TILELOC_SCRATCH"
mkdir -p "$TILELOC_SCRATCH"
cd "$TILELOC_SCRATCH"

fail() { echo "FAIL: $*" >&2; exit 1; }
# expect_exit CODE cmd...: runs cmd, asserts its exit code; stderr is kept in ./last.err
expect_exit() {
  local want=$1; shift
  set +e
  "$@" >last.out 2>last.err
  local got=$?
  set -e
  [ "$got" -eq "$want" ] || { cat last.err >&2; fail "'$*' exited $got, expected $want"; }
}
# expect_err REGEX: the last stderr matches
expect_err() { grep -Eq -- "$1" last.err || { cat last.err >&2; fail "stderr does not match /$1/"; }; }
# json_get FILE LINE EXPR: a value from a JSON-lines file via python3 (present on Debian)
jq_py() { python3 -c "import json,sys; recs=[json.loads(l) for l in open(sys.argv[1]) if l.strip()]; print(eval(sys.argv[2]))" "$@"; }
# with_truth_priors RUN OUT [FIRST]: RUN's frame records from frame FIRST on (default 0), each
# with the true pose of its frame as the prior, written to OUT
with_truth_priors() {
  python3 - "$1" "$2" "${3:-0}" <<'PY'
import json, sys
run, out, first = sys.argv[1], sys.argv[2], int(sys.argv[3])
truth = {t["frame"]: t for t in map(json.loads, open(run + "/truth.jsonl")) if t["kind"] == "frame"}
with open(out, "w") as f:
    for line in open(run + "/frames.jsonl"):
        r = json.loads(line)
        if r["frame"] < first:
            continue
        t = truth[r["frame"]]
        r["prior"] = {"x": t["x"], "y": t["y"], "theta": t["theta"]}
        f.write(json.dumps(r) + "\n")
PY
}
