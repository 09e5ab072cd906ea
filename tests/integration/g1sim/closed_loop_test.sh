#!/usr/bin/env bash
# Closed loop over DDS with two robots: one `wla3-g1sim expert-serve` serves two
# `wla3-g1sim run` processes (different --robot-id keys, latest and average blending)
# at the same time on a private domain. Every episode must succeed, each robot must
# execute only its own chunks, and the policy must see every episode's result.
# left-bench runs paced at 30 Hz for four episodes (about 25 s) while right-bench runs
# unpaced for two (a few seconds), so their lifetimes overlap however the host schedules
# them: each robot is live while the other is being served, and must see (and ignore)
# the other's chunks.
set -uo pipefail
bin="${WLA3_BIN_DIR:?}/wla3-g1sim"
dir="$(mktemp -d)"
source "${WLA3_REPO_DIR:?}/deploy/private_domain.sh"
take_private_domain || exit 1
source "$(dirname "$0")/background_processes.sh"
count() { grep -o "$1=[0-9]*" "$2" | tail -1 | cut -d= -f2; }
cd "$dir"

"$bin" --domain $domain expert-serve > serve.log 2>&1 & pids+=($!)
for _ in $(seq 200); do grep -q "expert-serve ready" serve.log && break; sleep 0.1; done
grep -q "expert-serve ready" serve.log || fail "expert-serve did not start"
timeout 150 "$bin" --domain $domain run --robot-id left-bench --task eraser,trash --episodes 2 \
  --seed 7 --blend latest --rate-hz 30 --min-rate 100 > a.log 2>&1 & a=$!
timeout 120 "$bin" --domain $domain run --robot-id right-bench --task book,stapler \
  --episodes 1 --seed 8 --blend average --refill 0.8 --rate-hz 0 --min-rate 100 > b.log 2>&1 & b=$!
wait $a; rca=$?
wait $b; rcb=$?
[[ $rca -eq 0 ]] || fail "robot left-bench exited $rca"
[[ $rcb -eq 0 ]] || fail "robot right-bench exited $rcb"
episodes() { [[ $1 == a.log ]] && echo 4 || echo 2; }
for f in a.log b.log; do
  [[ $(grep -c "success 1" $f) -eq $(episodes $f) ]] || fail "$f: not every episode succeeded"
  [[ $(count rejected $f) -eq 0 ]] || fail "$f: the expert's chunks were rejected"
  [[ $(count chunks_accepted $f) -gt 0 ]] || fail "$f: no chunk accepted"
  grep -q "| .* | standard | .* | 100.0% |" $f || fail "$f: no success table"
  # Every task is carried: each episode reports the step its hand first held the object.
  grep "^episode robot" $f | awk '{ g = -1; for (i = 1; i < NF; ++i) { if ($i == "steps") s = $(i + 1);
      if ($i == "grasp_step") g = $(i + 1) } if (g < 1 || g > s) bad = 1 } END { exit bad }' ||
    fail "$f: an episode reports no grasp step within it"
  # The expert's hand reaches the object: within 5 cm of its centre (the book is grasped
  # 4.5 cm above it, every other object within a few millimetres).
  grep "^episode robot" $f | awk '{ r = 1; for (i = 1; i < NF; ++i) if ($i == "reach_m") r = $(i + 1);
      if (!(r >= 0 && r < 0.05)) bad = 1 } END { exit bad }' ||
    fail "$f: an expert episode reports no reach within 5 cm of the object"
done
# Both robots share the chunk topic: each saw (and ignored) the other's chunks.
[[ $(count other_robot a.log) -gt 0 && $(count other_robot b.log) -gt 0 ]] ||
  fail "robots did not share the chunk topic"
for _ in $(seq 50); do [[ $(grep -c "^result robot" serve.log) -ge 6 ]] && break; sleep 0.1; done
[[ $(grep -c "^result robot left-bench .* success 1" serve.log) -eq 4 ]] || fail "left results"
[[ $(grep -c "^result robot right-bench .* success 1" serve.log) -eq 2 ]] || fail "right results"
echo "PASS"
