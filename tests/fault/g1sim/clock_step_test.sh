#!/usr/bin/env bash
# Fault test: the robot host's wall clock steps while an episode runs. libfaketime is
# preloaded into `wla3-g1sim run` with its offset in a file that is re-read on every
# clock call and rewritten every 0.3 s: +30 s, +60 s, ... forward, then back to +0 s.
# Monotonic time is left alone, as an NTP step leaves it. The scripted expert
# (`expert-serve`, on the true clock) is the policy: its answer for step s does not
# depend on timing. Asserts:
#  - the episode succeeds, with the final state_hash of an episode whose clock never
#    stepped;
#  - no chunk was dropped as late or as answering an old observation: a chunk's age is
#    measured on the robot's monotonic clock, so a step neither ages chunks in flight nor
#    freshens old ones.
# Skipped (exit 77) where libfaketime is not installed.
set -uo pipefail
faketime=/usr/lib/x86_64-linux-gnu/faketime/libfaketimeMT.so.1
[[ -f $faketime ]] || { echo "SKIP: $faketime is missing (Debian package faketime)"; exit 77; }
bin="${WLA3_BIN_DIR:?}/wla3-g1sim"
source "${WLA3_REPO_DIR:?}/tests/fault/process_harness.sh"
episode=(--task eraser --episodes 1 --seed 4 --chunk-deadline-ms 1000 --policy-timeout-ms 20000)

"$bin" --domain $domain expert-serve > serve.log 2>&1 & pids+=($!)
wait_for serve.log "expert-serve ready" 20 || fail "expert-serve did not start"

# The episode on the true clock.
timeout 90 "$bin" --domain $domain run "${episode[@]}" --rate-hz 30 > run0.log 2>&1 ||
  fail "the episode on the true clock failed"
want=$(field state_hash run0.log)
[[ -n "$want" ]] || fail "no state_hash from the episode on the true clock"

# The same episode while its clock steps.
echo "+0s" > offset
LD_PRELOAD=$faketime FAKETIME_TIMESTAMP_FILE="$dir/offset" FAKETIME_NO_CACHE=1 \
  FAKETIME_DONT_FAKE_MONOTONIC=1 \
  timeout 120 "$bin" --domain $domain run "${episode[@]}" --rate-hz 30 > run1.log 2>&1 &
robot=$!
pids+=($robot)
steps=0
for s in $(seq 30 30 600); do
  kill -0 $robot 2> /dev/null || break
  sleep 0.3
  echo "+${s}s" > offset.new && mv offset.new offset
  steps=$((steps + 1))
done
echo "+0s" > offset.new && mv offset.new offset
wait $robot
rc=$?
[[ $rc -eq 0 ]] || fail "the episode whose clock stepped exited $rc"
grep -q "success 1" run1.log || fail "the episode whose clock stepped did not succeed"
got=$(field state_hash run1.log)
[[ "$got" == "$want" ]] || fail "final state $got differs from the true clock's $want"
for k in late old_observation; do
  n=$(count "rejected_$k" run1.log)
  [[ -n "$n" ]] || fail "no rejected_$k counter"
  (( n == 0 )) || fail "$n chunks dropped as $k after $steps clock steps"
done
echo "robot clock stepped $steps times by 30 s during the episode: state $got as on the true clock, no chunk dropped"
