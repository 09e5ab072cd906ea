#!/usr/bin/env bash
# Every wla3 binary refuses a command line it cannot use with exit 2 and says what was
# wrong and where help is (the wla3 CLI with 4: its 2 means a cancelled job), and its
# --help ends with examples.
set -uo pipefail
bin=${WLA3_BIN_DIR:?}
fails=0
fail() { echo "FAIL: $*"; fails=$((fails + 1)); }
check() {  # check BINARY EXPECTED_RC ARGS...
  local b=$1 want=$2
  shift 2
  local out rc
  out=$("$bin/$b" "$@" 2>&1)
  rc=$?
  [[ $rc == "$want" ]] || fail "$b $*: exit $rc, expected $want: $out"
  [[ $out == *"--help"* ]] || fail "$b $*: the message does not say where help is: $out"
}
for b in wla3-coordinator wla3-worker wla3-policy wla3-g1sim; do
  check "$b" 2 --no-such-flag
  help=$("$bin/$b" --help 2>&1) || fail "$b --help exited non-zero"
  [[ $help == *"examples:"* ]] || fail "$b --help has no examples"
done
# A malformed value, named.
out=$("$bin/wla3-policy" --policy zero --max-chunks many 2>&1)
[[ $? == 2 && $out == *"max-chunks"* ]] || fail "wla3-policy --max-chunks many: $out"
out=$("$bin/wla3-coordinator" --db /tmp/x.db --artifacts /tmp --http nowhere 2>&1)
[[ $? == 2 && $out == *"--http"* && $out == *"nowhere"* ]] || fail "wla3-coordinator --http nowhere: $out"
check wla3 4 --no-such-flag
check wla3 4 submit
"$bin/wla3" --help >/dev/null 2>&1 || fail "wla3 --help exited non-zero"
[[ $fails == 0 ]] && echo PASS
exit $((fails > 0))
