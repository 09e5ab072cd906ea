#!/usr/bin/env bash
# A lockstep run repeats exactly: a learned policy (wla3-policy serving an untrained tiny
# GPM checkpoint, whose chunks depend on the step they answer) drives two `wla3-g1sim run
# --lockstep` processes with different robot ids, one after the other, the second while
# two CPU hogs load the machine. Both must report the same episodes, final robot state
# (state_hash) included. Without --lockstep the same two runs differ (the rows first
# applied depend on timing), which is what makes this test able to fail. A lockstep run
# paced at 30 Hz is refused (exit 2).
set -uo pipefail
bin="${WLA3_BIN_DIR:?}"
dir="$(mktemp -d)"
source "${WLA3_REPO_DIR:?}/deploy/private_domain.sh"
take_private_domain || exit 1
source "$(dirname "$0")/background_processes.sh"
cd "$dir"

"$bin/wla3-g1sim" --domain $domain run --lockstep --rate-hz 30 > paced.log 2>&1
[[ $? -eq 2 ]] || fail "a paced lockstep run was not refused with exit 2"
grep -q "lockstep" paced.log || fail "the refusal does not name lockstep"

"$bin/wla3_make_gpm_checkpoint" --preset tiny --out tiny.ckpt > make.log 2>&1 ||
  fail "no checkpoint"
"$bin/wla3-policy" --domain $domain --checkpoint tiny.ckpt > serve.log 2>&1 & pids+=($!)
for _ in $(seq 300); do grep -q "wla3-policy ready" serve.log && break; sleep 0.1; done
grep -q "wla3-policy ready" serve.log || fail "wla3-policy did not start"
run() {
  timeout 150 "$bin/wla3-g1sim" --domain $domain run --robot-id "$1" --task eraser,book \
    --episodes 2 --seed 11 --rate-hz 0 --max-steps 60 --lockstep > "$1.log" 2>&1 ||
    fail "robot $1 exited $?"
  grep "^episode robot" "$1.log" | sed 's/^episode robot [^ ]* //' > "$1.episodes"
  [[ $(grep -c "state_hash" "$1.episodes") -eq 4 ]] || fail "robot $1 did not report 4 episodes"
}
run first
yes > /dev/null & pids+=($!)
yes > /dev/null & pids+=($!)
run second
diff first.episodes second.episodes > diff.log || fail "the lockstep runs differ: $(cat diff.log)"
echo "PASS"
