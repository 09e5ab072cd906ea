#!/usr/bin/env bash
# Fault test of the robot client (`wla3-g1sim run`), as separate processes on a private
# DDS domain:
#  1. expert-serve and a broken policy (g1sim_bad_policy --mode flood) answer together:
#     the episodes still succeed, and every kind of bad chunk is rejected and counted,
#     among them chunks within the joint limits that would swing a joint (the robot's
#     own jump bounds);
#     the chunks whose CDR bytes are malformed (a boolean of 2) are dropped by DDS, and
#     the robot process lives on;
#  2. only a policy whose answers are all later than the chunk deadline: the run ends
#     with a clear error and a non-zero exit, having counted the late chunks;
#  3. no policy at all: a clear error within the bound, non-zero exit;
#  4. a policy whose every other answer is non-finite: each refused answer is asked for
#     again (counted as rerequested) and the episode runs to its step limit.
set -uo pipefail
bin="${WLA3_BIN_DIR:?}/wla3-g1sim"
bad="${WLA3_TEST_BIN_DIR:?}/g1sim_bad_policy"
source "${WLA3_REPO_DIR:?}/tests/fault/process_harness.sh"

"$bin" --domain $domain expert-serve > serve.log 2>&1 & pids+=($!)
"$bad" --domain $domain --mode flood > bad.log 2>&1 & pids+=($!)
wait_for serve.log "expert-serve ready" 20 || fail "expert-serve did not start"
wait_for bad.log "bad-policy ready" 20 || fail "bad policy did not start"
timeout 120 "$bin" --domain $domain run --task eraser,book --episodes 1 --seed 4 --rate-hz 0 \
  --chunk-deadline-ms 500 --min-rate 100 > run.log 2>&1
rc=$?
[[ $rc -eq 0 ]] || fail "run under a chunk flood exited $rc"
[[ $(grep -c "success 1" run.log) -eq 2 ]] || fail "episodes did not succeed under the flood"
for k in malformed non_finite out_of_limits old_observation jump; do
  n=$(count "rejected_$k" run.log)
  [[ -n "$n" && "$n" -gt 0 ]] || fail "no $k chunk was counted"
done
for k in other_robot other_episode; do
  n=$(count "$k" run.log)
  [[ -n "$n" && "$n" -gt 0 ]] || fail "no $k chunk was counted"
done
accepted=$(count chunks_accepted run.log)
received=$(count chunks_received run.log)
rejected=$(count rejected run.log)
[[ "$rejected" -ge $(( received / 2 )) ]] || fail "too few rejections: $rejected of $received"
echo "flood: received $received, accepted $accepted, rejected $rejected"
kill -TERM "${pids[@]}"; wait; pids=()

"$bad" --domain $domain --mode late --delay-ms 600 > late.log 2>&1 & pids+=($!)
wait_for late.log "bad-policy ready" 20 || fail "late policy did not start"
start=$(date +%s)
timeout 60 "$bin" --domain $domain run --task charger --episodes 1 --rate-hz 0 \
  --chunk-deadline-ms 200 --policy-timeout-ms 3000 > run_late.log 2>&1
rc=$?
[[ $rc -ne 0 && $rc -ne 124 ]] || fail "run against a late policy exited $rc"
grep -q "no usable action chunk" run_late.log || fail "no clear error for a late policy"
n=$(count rejected_late run_late.log)
[[ -n "$n" && "$n" -gt 0 ]] || fail "late chunks were not counted"
(( $(date +%s) - start <= 20 )) || fail "late policy: the run took too long to give up"
kill -TERM "${pids[@]}"; wait; pids=()

start=$(date +%s)
timeout 60 "$bin" --domain $domain run --task eraser --episodes 1 --policy-timeout-ms 2000 \
  > run_none.log 2>&1
rc=$?
[[ $rc -ne 0 && $rc -ne 124 ]] || fail "run without a policy exited $rc"
grep -q "no policy subscribed" run_none.log || fail "no clear error without a policy"
(( $(date +%s) - start <= 15 )) || fail "no policy: the run took too long to give up"

"$bad" --domain $domain --mode alternate > alt.log 2>&1 & pids+=($!)
wait_for alt.log "bad-policy ready" 20 || fail "alternating policy did not start"
timeout 60 "$bin" --domain $domain run --task eraser --episodes 1 --rate-hz 0 --max-steps 90 \
  --policy-timeout-ms 10000 > run_alt.log 2>&1
rc=$?
[[ $rc -eq 0 ]] || fail "run against an alternating policy exited $rc"
grep -q "steps 90 reason step_limit" run_alt.log || fail "the episode did not reach its step limit"
n=$(count rejected_non_finite run_alt.log)
[[ -n "$n" && "$n" -gt 0 ]] || fail "no non-finite chunk was counted"
r=$(count rerequested run_alt.log)
[[ -n "$r" && "$r" -ge 1 ]] || fail "no refused answer was asked for again"
echo "alternate: rejected $n, rerequested $r"
kill -TERM "${pids[@]}"; wait; pids=()
echo "PASS"
