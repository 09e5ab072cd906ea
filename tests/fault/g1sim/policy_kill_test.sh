#!/usr/bin/env bash
# Fault test: the policy a robot runs against is killed (kill -9) in the middle of an
# episode and another one with the same role starts a few seconds later. Separate
# processes on a private DDS domain, the scripted expert (`expert-serve`) as the policy,
# because its answer for step s does not depend on timing: an episode that held still
# while nothing answered ends in exactly the state of one that was never interrupted.
# Asserts:
#  - the episode succeeds, with the final state_hash of the uninterrupted run: the robot
#    executed nothing during the outage (no stale or invented action) and lost nothing;
#  - it waited through the outage, less the chunk it may still have been executing when the
#    policy died (it held position instead of running on);
#  - it resumed within a bound of the new policy's start: wait_ms <= outage + 2 chunk
#    deadlines (the re-request interval).
set -uo pipefail
bin="${WLA3_BIN_DIR:?}/wla3-g1sim"
source "${WLA3_REPO_DIR:?}/tests/fault/process_harness.sh"
now_ms() { date +%s%3N; }
episode=(--task eraser --episodes 1 --seed 4 --chunk-deadline-ms 1000 --policy-timeout-ms 20000)

# The uninterrupted episode.
"$bin" --domain $domain expert-serve > serve0.log 2>&1 & pids+=($!)
wait_for serve0.log "expert-serve ready" 20 || fail "expert-serve did not start"
timeout 60 "$bin" --domain $domain run "${episode[@]}" --rate-hz 0 > run0.log 2>&1 ||
  fail "the uninterrupted run failed"
want=$(field state_hash run0.log)
[[ -n "$want" ]] || fail "no state_hash from the uninterrupted run"
kill -TERM "${pids[@]}"; wait; pids=()

# The same episode at 30 Hz; its policy is killed 1.5 s after it planned the episode.
"$bin" --domain $domain --log-level info expert-serve > serve1.log 2>&1 & first=$!; pids+=($first)
wait_for serve1.log "expert-serve ready" 20 || fail "expert-serve did not start"
timeout 90 "$bin" --domain $domain run "${episode[@]}" --rate-hz 30 > run1.log 2>&1 & robot=$!
pids+=($robot)
wait_for serve1.log "planned" 20 || fail "the policy never planned the episode"
sleep 1.5
kill -9 $first
killed=$(now_ms)
wait $first 2> /dev/null
sleep 3
"$bin" --domain $domain --log-level info expert-serve > serve2.log 2>&1 & pids+=($!)
wait_for serve2.log "expert-serve ready" 20 || fail "the second expert-serve did not start"
outage=$(( $(now_ms) - killed ))
wait $robot
rc=$?
[[ $rc -eq 0 ]] || fail "the interrupted run exited $rc"
grep -q "success 1" run1.log || fail "the interrupted episode did not succeed"
got=$(field state_hash run1.log)
[[ "$got" == "$want" ]] || fail "final state $got differs from the uninterrupted run's $want"
waited=$(count wait_ms run1.log)
[[ -n "$waited" ]] || fail "no wait_ms counter"
# The robot may hold up to one chunk (30 steps at 30 Hz, 1 s) queued at the kill, and
# executes it before it starts to wait; the outage also counts the harness' 0.1 s poll.
queued_ms=1000
(( waited >= outage - queued_ms - 100 )) || fail "waited $waited ms through an outage of $outage ms"
(( waited <= outage + 2000 + 1000 )) ||
  fail "resumed too late: waited $waited ms for an outage of $outage ms"
grep -q "planned" serve2.log || fail "the new policy never answered the robot"
echo "policy killed mid-episode: outage ${outage} ms, robot waited ${waited} ms, state $got as uninterrupted"
