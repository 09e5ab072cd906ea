#!/usr/bin/env bash
# The experiment scripts' job specs are valid as submit would check them: closed-loop.sh
# writes every spec of the paper's three experiments with DRY_RUN=1 and `wla3 validate`s
# each (no cluster, nothing trained), so a change to a stage's options that breaks an
# experiment fails here rather than an hour into it. The modes that build on a policy.sh
# run refuse to start without one, saying so, and their specs are valid on one.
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
# The modes on a policy.sh run: refused without one; with the layout of one (its main
# job's spec and stage folders; nothing in them is read by a dry run), every spec valid.
shared=$tmp/shared
mkdir -p "$shared/specs" "$shared/cluster/artifacts/job-1/3-lacwm"
echo job-1 > "$shared/specs/main.job"
printf 'version: 1\nname: policy-main\nseed: 1\n' > "$shared/specs/main.yaml"
for mode in post-steps settings-data dagger noise-scale; do
  out=$(env -u SHARED DRY_RUN=1 WLA3_BIN_DIR=$bin "$repo/deploy/experiments/closed-loop.sh" "$mode" "$tmp/$mode" 2>&1)
  rc=$?
  [[ $rc == 2 && $out == *"set SHARED=OUT"* ]] || fail "$mode without SHARED: exit $rc: $out"
  out=$(SHARED=$shared DRY_RUN=1 TAKEOVER_SHARE=0.25 WLA3_BIN_DIR=$bin \
    "$repo/deploy/experiments/closed-loop.sh" "$mode" "$tmp/$mode-shared" 2>&1)
  rc=$?
  [[ $rc == 0 && $out == *"every spec of $mode is valid"* ]] || fail "$mode on SHARED: exit $rc: $out"
done
out=$("$repo/deploy/experiments/closed-loop.sh" nonsense "$tmp/x" 2>&1)
[[ $? == 2 && $out == *usage* ]] || fail "an unknown mode: $out"
((fails == 0)) && echo "experiment specs: ok"
exit $((fails > 0))
