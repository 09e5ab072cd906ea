#!/usr/bin/env bash
# The robot and its policy on different hosts: a discovery server, the scripted expert
# (`wla3-g1sim expert-serve`) and a robot (`wla3-g1sim run`) in three network namespaces
# (three hosts: no shared memory, real UDP), over the `lan` profile with the
# --discovery-server and --interfaces flags. Asserts that the episode succeeds with the
# final state_hash of the same episode on one host. Skipped (exit 77) where network
# namespaces are not permitted.
set -uo pipefail
netns="${WLA3_REPO_DIR:?}/tests/support/netns.sh"
"$netns" check || exit 77
bin="${WLA3_BIN_DIR:?}/wla3-g1sim"
source "${WLA3_REPO_DIR:?}/tests/fault/process_harness.sh"
prefix="w3g$domain"
subnet=$domain
"$netns" up "$prefix" "$subnet" 3 > /dev/null || fail "netns.sh up failed"
trap '"$netns" down "$prefix"; cleanup' EXIT
addr() { "$netns" addr "$subnet" "$1"; }
on() { local h=$1; shift; ip netns exec "$prefix-h$h" "$@"; }
# spawn_on H CMD...: CMD in the background on host H, its pid in pids. `on H CMD &` would
# record the pid of the subshell running the function, and the cleanup's kill would
# leave CMD running after the test (an expert-serve was found so, an hour on).
spawn_on() { local h=$1; shift; ip netns exec "$prefix-h$h" "$@" & pids+=($!); }
episode=(--task eraser --episodes 1 --seed 4 --policy-timeout-ms 20000)

# The same episode on one host first.
"$bin" --domain $domain expert-serve > serve0.log 2>&1 & pids+=($!)
wait_for serve0.log "expert-serve ready" 20 || fail "expert-serve did not start"
timeout 60 "$bin" --domain $domain run "${episode[@]}" --rate-hz 0 > run0.log 2>&1 ||
  fail "the one-host run failed"
want=$(field state_hash run0.log)
[[ -n "$want" ]] || fail "no state_hash from the one-host run"
kill -TERM "${pids[@]}"; wait; pids=()

server="$(addr 0):11811"
# The server binary itself: `fastdds discovery` is a Python wrapper whose kill leaves it.
spawn_on 0 fast-discovery-server -i 0 -l "$(addr 0)" -p 11811 > discovery.log 2>&1
lan() { echo --domain $domain --profile lan --discovery-server "$server" --interfaces "$(addr "$1"),127.0.0.1"; }
# shellcheck disable=SC2046
spawn_on 1 "$bin" $(lan 1) expert-serve > serve.log 2>&1
wait_for serve.log "expert-serve ready" 20 || fail "expert-serve did not start on host 1"
# shellcheck disable=SC2046
on 2 timeout 90 "$bin" $(lan 2) run "${episode[@]}" --rate-hz 0 > run.log 2>&1 ||
  fail "the run on host 2 against the expert on host 1 failed"
grep -q "success 1" run.log || fail "the episode across hosts did not succeed"
got=$(field state_hash run.log)
[[ "$got" == "$want" ]] || fail "final state $got across hosts, $want on one host"
echo "robot on host 2, expert on host 1, discovery server on host 0: state $got as on one host"
