#!/usr/bin/env bash
# Every tool has a man page that lints clean and agrees with its --help: every long option that
# --help (of the tool and of each subcommand) lists is documented with .Fl, and every option the
# man page lists with ".It Fl" exists in --help.
source "$TILELOC_SRC/tests/cli/lib.sh"
command -v mandoc >/dev/null || { echo "mandoc missing (Debian package mandoc)"; exit 77; }
man="$TILELOC_SRC/man"
status=0
for page in "$man"/*.[157]; do
  out=$(mandoc -T lint -W warning "$page" 2>&1 || true)
  if [ -n "$out" ]; then echo "$out"; echo "FAIL: $page does not lint clean"; status=1; fi
done

help_options() {  # long options listed in CLI11 help text on stdin
  grep -E '^ +-' | grep -oE '(^|[ ,])--[a-z0-9][a-z0-9-]*' | sed 's/^[ ,]*//' | sort -u
}
subcommands() {  # names under "SUBCOMMANDS:" in CLI11 help text on stdin
  awk 'toupper($0) ~ /^SUBCOMMANDS:/{s=1;next} /^[A-Za-z]/{s=0} s && /^  [a-z]/{print $1}'
}
ntools=0
for exe in "$TILELOC_BIN"/tile*; do
  tool=$(basename "$exe")
  page="$man/$tool.1"
  ntools=$((ntools + 1))
  [ -f "$page" ] || { echo "FAIL: $tool has no man page $page"; status=1; continue; }
  "$exe" --help > help.txt || { echo "FAIL: $tool --help exited non-zero"; status=1; continue; }
  for sub in $(subcommands < help.txt); do
    "$exe" "$sub" --help >> help.txt || { echo "FAIL: $tool $sub --help failed"; status=1; }
  done
  help_options < help.txt > help.opts
  grep -oE 'Fl -[a-z0-9][a-z0-9-]*' "$page" | sed 's/^Fl -/--/' | sort -u > man.all
  grep -E '^\.It .*Fl -' "$page" | grep -oE 'Fl -[a-z0-9][a-z0-9-]*' | sed 's/^Fl -/--/' | sort -u > man.items
  missing=$(comm -23 help.opts man.all)
  extra=$(comm -13 help.opts man.items)
  [ -z "$missing" ] || { echo "FAIL: $tool: in --help but not in $page:" $missing; status=1; }
  [ -z "$extra" ] || { echo "FAIL: $tool: in $page but not in --help:" $extra; status=1; }
  "$exe" --version | grep -Eq "^$tool \(tileloc\) [0-9]+\.[0-9]+\.[0-9]+$" || { echo "FAIL: $tool --version"; status=1; }
  grep -q '^\.Sh EXIT STATUS' "$page" || { echo "FAIL: $page has no EXIT STATUS"; status=1; }
done
echo "checked $ntools tools"
exit $status
