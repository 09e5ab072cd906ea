#!/usr/bin/env bash
# A lockstep run repeats exactly: two `wla3-g1sim run --lockstep` processes with different
# robot ids, one after the other against one `wla3-g1sim expert-serve`, must report the
# same episodes (task, seed, success and step count), the second while two CPU hogs load
# the machine, so the policy answers at another pace. A lockstep run paced at 30 Hz is
# refused (exit 2).
set -uo pipefail
bin="${WLA3_BIN_DIR:?}/wla3-g1sim"
dir="$(mktemp -d)"
source "${WLA3_REPO_DIR:?}/clients/g1sim/scripts/private_domain.sh"
take_private_domain || exit 1
pids=()
cleanup() {
  for p in "${pids[@]}"; do kill "$p" 2> /dev/null; done
  for _ in $(seq 30); do
    alive=0
    for p in "${pids[@]}"; do kill -0 "$p" 2> /dev/null && alive=1; done
    [[ $alive -eq 0 ]] && break
    sleep 0.1
  done
  for p in "${pids[@]}"; do kill -9 "$p" 2> /dev/null; done
  wait 2> /dev/null
  rm -rf "$dir"
}
trap cleanup EXIT
fail() { echo "FAIL: $*"; for f in "$dir"/*.log; do echo "== $f"; tail -20 "$f"; done; exit 1; }
cd "$dir"

"$bin" --domain $domain run --lockstep --rate-hz 30 > paced.log 2>&1
[[ $? -eq 2 ]] || fail "a paced lockstep run was not refused with exit 2"
grep -q "lockstep" paced.log || fail "the refusal does not name lockstep"

"$bin" --domain $domain expert-serve > serve.log 2>&1 & pids+=($!)
for _ in $(seq 200); do grep -q "expert-serve ready" serve.log && break; sleep 0.1; done
grep -q "expert-serve ready" serve.log || fail "expert-serve did not start"
run() {
  timeout 150 "$bin" --domain $domain run --robot-id "$1" --task eraser,book --episodes 2 \
    --seed 11 --rate-hz 0 --lockstep > "$1.log" 2>&1 || fail "robot $1 exited $?"
  grep "^episode robot" "$1.log" | sed 's/^episode robot [^ ]* //' > "$1.episodes"
  [[ $(wc -l < "$1.episodes") -eq 4 ]] || fail "robot $1 did not report 4 episodes"
}
run first
yes > /dev/null & pids+=($!)
yes > /dev/null & pids+=($!)
run second
diff first.episodes second.episodes > diff.log || fail "the lockstep runs differ: $(cat diff.log)"
grep -q "success 1" first.episodes || fail "no episode succeeded"
echo "PASS"
