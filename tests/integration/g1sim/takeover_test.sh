#!/usr/bin/env bash
# Expert takeovers (DAgger data) over DDS: `wla3-g1sim run --takeover` against a real
# policy process on a private domain.
# - Against the scripted expert (expert-serve), an episode with takeovers at steps 20
#   (before the grasp) and 150 (the object in the hand) ends exactly as the same episode
#   without them (same state_hash): a takeover runs on a copy. Each takeover's recording
#   is a valid g1 episode that starts at its step and reaches the goal.
# - Against the zero policy (wla3-policy --policy zero: the arm driven to the zero pose,
#   far from any demonstration), the expert still finishes the task from there.
# - Takeovers without --lockstep, or with steps out of order, are refused (exit 2).
set -uo pipefail
bin="${WLA3_BIN_DIR:?}"
dir="$(mktemp -d)"
source "${WLA3_REPO_DIR:?}/deploy/private_domain.sh"
take_private_domain || exit 1
source "$(dirname "$0")/background_processes.sh"
cd "$dir"

"$bin/wla3-g1sim" --domain $domain run --takeover t --takeover-steps 20 > unpaced.log 2>&1
[[ $? -eq 2 ]] || fail "takeovers without --lockstep were not refused with exit 2"
grep -q "lockstep" unpaced.log || fail "the refusal does not name lockstep"
"$bin/wla3-g1sim" --domain $domain run --rate-hz 0 --lockstep --takeover t \
  --takeover-steps 60,20 > order.log 2>&1
[[ $? -eq 2 ]] || fail "descending takeover steps were not refused with exit 2"
grep -q "ascend" order.log || fail "the refusal does not say the steps must ascend"

"$bin/wla3-g1sim" --domain $domain expert-serve > serve.log 2>&1 & pids+=($!)
for _ in $(seq 200); do grep -q "expert-serve ready" serve.log && break; sleep 0.1; done
grep -q "expert-serve ready" serve.log || fail "expert-serve did not start"
run() {  # run NAME TASK ARGS...: one lockstep episode, seed 4
  local name=$1 task=$2
  shift 2
  timeout 150 "$bin/wla3-g1sim" --domain $domain run --robot-id "$name" --task "$task" \
    --episodes 1 --seed 4 --rate-hz 0 --lockstep --size 32 "$@" > "$name.log" 2>&1 ||
    fail "robot $name exited $?"
}
run plain stapler
run taken stapler --takeover "$dir/expert" --takeover-steps 20,150
hash() { grep -o "state_hash [0-9a-f]*" "$1" | head -1; }
[[ -n $(hash plain.log) && $(hash plain.log) == $(hash taken.log) ]] ||
  fail "the episode with takeovers ended elsewhere: $(hash plain.log) vs $(hash taken.log)"
grep -q "success 1 .*takeovers 2 takeover_successes 2 takeovers_unplanned 0" taken.log ||
  fail "the episode does not report two successful takeovers"
grasp=$(grep -o "grasp_step [0-9-]*" taken.log | cut -d' ' -f2)
((grasp > 20 && grasp < 150)) || fail "grasp step $grasp is not between the takeovers"
for k in 20 150; do
  f="$dir/expert/stapler_standard_g1_4_t$k.h5"
  "$bin/wla3-g1sim" inspect "$f" > "inspect-$k.log" 2>&1 || fail "$f is not a valid episode"
  grep -q "family g1 .* success 1 takeover_step $k" "inspect-$k.log" ||
    fail "$f: not a successful recording taken over at step $k"
done

kill "${pids[0]}"
"$bin/wla3-policy" --domain $domain --policy zero > zero.log 2>&1 & pids+=($!)
for _ in $(seq 300); do grep -q "wla3-policy ready" zero.log && break; sleep 0.1; done
grep -q "wla3-policy ready" zero.log || fail "wla3-policy --policy zero did not start"
run zero book --max-steps 80 --takeover "$dir/zero" --takeover-steps 60
grep -q "success 0 .*takeovers 1 takeover_successes 1" zero.log ||
  fail "the expert did not finish the zero policy's episode"
"$bin/wla3-g1sim" inspect "$dir/zero/book_standard_g1_4_t60.h5" | grep -q "success 1 takeover_step 60" ||
  fail "no successful takeover recording of the zero policy's episode"
echo "PASS"
