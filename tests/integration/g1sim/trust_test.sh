#!/usr/bin/env bash
# The robot executes chunks only from the policy service it trusts. Separate processes
# on a private DDS domain; two services answer every observation: the scripted expert,
# whose chunks finish the task, and the zero-compute policy, whose chunks hold the arms
# still. Each lockstep episode (deterministic) must end exactly as it does against the
# trusted service alone, with the other's chunks counted as untrusted and its writer
# logged; trusting the one and then the other is each case's control.
#  1. By service id (`run --trust-service`): the ids both services announce on
#     rt/wla3/policy_status.
#  2. By authenticated identity under the secure profile (`run --trust-identity`):
#     policy-1 serves the expert, policy-2 the hold, and the robot is robot-1. Trusting
#     an identity on a plain profile is refused (exit 2).
#  3. A robot in its own namespace under the secure profile (`run --namespace`): the
#     role grants cover rt/NS/wla3/... (`wla3 security documents`), so the episode ends
#     as against the expert on the shared topics.
set -uo pipefail
bin="${WLA3_BIN_DIR:?}"
source "${WLA3_REPO_DIR:?}/tests/fault/process_harness.sh"
episode=(--task eraser --episodes 1 --seed 4 --rate-hz 0 --lockstep --max-steps 200
  --policy-timeout-ms 20000)
dds=()        # the DDS flags of every process (the secure case sets them)
robot_dds=()  # and the robot's own (its identity)

# serve WHAT NAME [IDENTITY]: starts the expert or the hold policy as service NAME.
serve() {
  local id=()
  [[ -n ${3:-} ]] && id=(--identity "$3")
  if [[ $1 == expert ]]; then
    "$bin/wla3-g1sim" --domain $domain "${dds[@]}" "${id[@]}" expert-serve --service-id "$2" \
      > "$2.log" 2>&1 & pids+=($!)
    wait_for "$2.log" "expert-serve ready" 30 || fail "expert-serve $2 did not start"
  else
    "$bin/wla3-policy" --domain $domain "${dds[@]}" "${id[@]}" --policy zero --service-id "$2" \
      > "$2.log" 2>&1 & pids+=($!)
    wait_for "$2.log" "wla3-policy ready" 30 || fail "wla3-policy $2 did not start"
  fi
}
stop_services() { kill -TERM "${pids[@]}" 2> /dev/null; wait 2> /dev/null; pids=(); }
# robot LOG [RUN FLAGS...]: one lockstep episode.
robot() {
  local log=$1
  shift
  timeout 120 "$bin/wla3-g1sim" --domain $domain "${dds[@]}" "${robot_dds[@]}" run "${episode[@]}" "$@" \
    > "$log" 2>&1
}
# trusting LOG WANT_HASH SUCCESS [RUN FLAGS...]: an episode that trusts one service ends
# as against that service alone, and the other's chunks reached the robot (the
# control) and were dropped. A robot starts once one policy has matched, so an episode
# may end before the other service is discovered (the secure handshake is slower): then
# it is run again, up to three times.
trusting() {
  local log=$1 want=$2 success=$3 got untrusted=0 try
  shift 3
  for try in 1 2 3; do
    robot "$log" "$@" || fail "$log: the run exited $?"
    untrusted=$(count rejected_untrusted "$log")
    [[ -n $untrusted && $untrusted -gt 0 ]] && break
  done
  [[ -n $untrusted && $untrusted -gt 0 ]] ||
    fail "$log: in three episodes no chunk of the other service reached the robot"
  got=$(field state_hash "$log")
  [[ "$got" == "$want" ]] || fail "$log: final state $got, not the trusted service's alone ($want)"
  grep -q "success $success" "$log" || fail "$log: success is not $success"
  grep -q "not the trusted policy service" "$log" || fail "$log: the untrusted writer was not logged"
  echo "$log: as against the trusted service alone; $untrusted untrusted chunks dropped (try $try)"
}

# The references: each service alone.
serve expert ref-expert
robot expert-alone.log || fail "the run against the expert alone exited $?"
stop_services
serve hold ref-hold
robot hold-alone.log || fail "the run against the hold alone exited $?"
stop_services
want_expert=$(field state_hash expert-alone.log)
want_hold=$(field state_hash hold-alone.log)
grep -q "success 1" expert-alone.log || fail "the expert alone did not succeed"
[[ -n $want_expert && -n $want_hold && $want_expert != "$want_hold" ]] ||
  fail "the references do not differ: expert $want_expert, hold $want_hold"

# 1. By service id.
serve expert svc-expert
serve hold svc-hold
trusting id-expert.log "$want_expert" 1 --trust-service svc-expert
trusting id-hold.log "$want_hold" 0 --trust-service svc-hold
stop_services

# 2. By authenticated identity.
robot plain-identity.log --trust-identity policy-1
[[ $? -eq 2 ]] || fail "trusting an identity on a plain profile was not refused with exit 2"
grep -q "needs --profile secure" plain-identity.log || fail "the refusal does not say why"
pki="$dir/pki"
"${WLA3_REPO_DIR}/deploy/security/make-pki" "$pki" --policies 2 --robots 1 --workers 0 \
  --clis 0 > pki.log 2>&1 || fail "make-pki failed: $(tail -5 pki.log)"
dds=(--profile secure --security-dir "$pki")
serve expert sec-expert policy-1
serve hold sec-hold policy-2
robot_dds=(--identity robot-1)
trusting run-sec-expert.log "$want_expert" 1 --trust-identity policy-1
trusting run-sec-hold.log "$want_hold" 0 --trust-identity policy-2
stop_services

# 3. A namespace under the secure profile.
"$bin/wla3-g1sim" --domain $domain "${dds[@]}" --identity policy-1 expert-serve \
  --namespace lab/g1a --service-id ns-expert > ns-expert.log 2>&1 & pids+=($!)
wait_for ns-expert.log "expert-serve ready" 30 || fail "expert-serve in lab/g1a did not start"
robot run-sec-namespace.log --namespace lab/g1a || fail "the secure run in lab/g1a exited $?"
[[ $(field state_hash run-sec-namespace.log) == "$want_expert" ]] ||
  fail "the secure run in lab/g1a did not end as against the expert: $(tail -3 run-sec-namespace.log)"
grep -q "success 1" run-sec-namespace.log || fail "the secure run in lab/g1a did not succeed"
echo "run-sec-namespace.log: secure, namespace lab/g1a, as against the expert alone"
stop_services
echo "PASS"
