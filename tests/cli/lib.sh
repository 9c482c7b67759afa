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
