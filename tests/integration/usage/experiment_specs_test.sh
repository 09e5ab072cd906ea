#!/usr/bin/env bash
# The experiment scripts' job specs are valid as submit would check them: closed-loop.sh
# writes every spec of the paper's three experiments with DRY_RUN=1 and `wla3 validate`s
# each (no cluster, nothing trained), so a change to a stage's options that breaks an
# experiment fails here rather than an hour into it. The modes that build on a policy.sh
# run refuse to start without one, saying so.
set -uo pipefail
bin=${WLA3_BIN_DIR:?}
repo=${WLA3_REPO_DIR:?}
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
fails=0
fail() { echo "FAIL: $*"; fails=$((fails + 1)); }
for mode in ablation scaling alignment; do
  out=$(env -u SHARED DRY_RUN=1 WLA3_BIN_DIR=$bin "$repo/deploy/experiments/closed-loop.sh" "$mode" \
    "$tmp/$mode" 2>&1)
  rc=$?
  [[ $rc == 0 && $out == *"every spec of $mode is valid"* ]] || fail "$mode: exit $rc: $out"
  specs=$(ls "$tmp/$mode/specs"/*.yaml 2>/dev/null | wc -l)
  ((specs >= 3)) || fail "$mode: $specs specs written"
done
for mode in post-steps settings-data; do
  out=$(env -u SHARED DRY_RUN=1 WLA3_BIN_DIR=$bin "$repo/deploy/experiments/closed-loop.sh" "$mode" "$tmp/$mode" 2>&1)
  rc=$?
  [[ $rc == 2 && $out == *"set SHARED=OUT"* ]] || fail "$mode without SHARED: exit $rc: $out"
done
out=$("$repo/deploy/experiments/closed-loop.sh" nonsense "$tmp/x" 2>&1)
[[ $? == 2 && $out == *usage* ]] || fail "an unknown mode: $out"
((fails == 0)) && echo "experiment specs: ok"
exit $((fails > 0))
