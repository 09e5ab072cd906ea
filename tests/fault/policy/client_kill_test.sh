#!/usr/bin/env bash
# Fault test: a robot client killed (kill -9) while the policy service serves it and
# another robot. Separate processes on a private DDS domain: `wla3-policy --policy zero`
# (answers each observation with a chunk that holds the state: the service's whole loop,
# no model) with room for two robots, and three `wla3-g1sim run` robots A, B, C.
# A and B run; C asks and is refused (both slots taken); A is killed. Asserts:
#  - B is served without a stall: it runs its whole episode and waits no longer for
#    chunks than a robot alone does, plus a bound;
#  - A's slot is freed for C once A has been silent for --idle-forget-s: C runs its
#    whole episode, and waited no longer than that plus a bound;
#  - the service stays up and says it refused C while A held the slot.
set -uo pipefail
bin="${WLA3_BIN_DIR:?}"
source "${WLA3_REPO_DIR:?}/tests/fault/process_harness.sh"
steps_of() { grep -o "steps [0-9]*" "$1" | head -1 | cut -d' ' -f2; }
forget_s=8  # longer than a robot takes to start on a loaded host, so A still holds the slot when C asks
robot() {  # robot ID STEPS: one episode at 30 Hz that runs to its step limit
  exec "$bin/wla3-g1sim" --domain $domain run --robot-id "$1" --task eraser --episodes 1 \
    --seed 2 --rate-hz 30 --max-steps "$2" --policy-timeout-ms 20000 > "$1.log" 2>&1
}

"$bin/wla3-policy" --domain $domain --policy zero --max-robots 2 --idle-forget-s $forget_s \
  --status-period-ms 200 --metrics 127.0.0.1:0 > policy.log 2>&1 & service=$!; pids+=($service)
wait_for policy.log "wla3-policy ready" 20 || fail "wla3-policy did not start"
port=$(grep -o "metrics http://127.0.0.1:[0-9]*" policy.log | head -1 | sed 's/.*://')
[[ -n $port ]] || fail "wla3-policy named no metrics port"
metric() {  # metric PATTERN: the value of the service's /metrics sample matching it, or 0
  local n
  exec 3<> "/dev/tcp/127.0.0.1/$port" || { echo 0; return; }
  printf 'GET /metrics HTTP/1.0\r\nHost: 127.0.0.1\r\n\r\n' >&3
  n=$(grep -o "$1 [0-9.e+]*" <&3 | head -1 | awk '{print int($2)}')
  exec 3<&-
  echo "${n:-0}"
}
robots_served() { metric 'wla3_policy_robots{state="ok"}'; }
refused_c() { metric 'wla3_policy_observations_refused_total{reason="too_many_robots"}'; }

# A robot alone: how long it waits for chunks when nothing goes wrong.
(robot solo 90) || fail "the robot alone failed"
solo_wait=$(count wait_ms solo.log)
sleep $(( forget_s + 1 ))  # its slot is free again

robot B 240 & b=$!; pids+=($b)
robot A 240 & a=$!; pids+=($a)
# The order is read from the service's /metrics, not from sleeps, so that a loaded host
# (robots slow to start) cannot reorder it: both A and B hold a slot; C asks and is
# refused (no free slot); then A is killed, and its slot must pass to C.
for _ in $(seq 300); do (( $(robots_served) >= 2 )) && break; sleep 0.1; done
(( $(robots_served) >= 2 )) || fail "the service never served both A and B"
robot C 90 & c=$!; pids+=($c)
for _ in $(seq 300); do (( $(refused_c) >= 1 )) && break; sleep 0.1; done
(( $(refused_c) >= 1 )) || fail "the service did not refuse C while A and B held the slots"
kill -9 $a
wait $a 2> /dev/null
wait $b || fail "robot B exited $?"
wait $c || fail "robot C exited $?"
kill -0 $service 2> /dev/null || fail "the policy service is gone"
[[ $(steps_of B.log) == 240 ]] || fail "robot B did not run its whole episode"
[[ $(steps_of C.log) == 90 ]] || fail "robot C did not run its whole episode"
b_wait=$(count wait_ms B.log)
c_wait=$(count wait_ms C.log)
(( b_wait <= solo_wait + 1500 )) ||
  fail "robot B stalled: waited $b_wait ms (a robot alone: $solo_wait ms)"
(( c_wait <= forget_s * 1000 + 6000 )) ||  # + two re-request intervals (chunk deadline 2 s) + slack
  fail "robot C waited $c_wait ms for the killed robot's slot (forget after $forget_s s)"
kill -TERM $service
wait $service
grep -Eq "robots_refused[= ][1-9]" policy.log ||
  fail "the service never refused C while A held the slot"
echo "robot client killed: B waited $b_wait ms (alone $solo_wait ms), C $c_wait ms (forget after ${forget_s} s)"
