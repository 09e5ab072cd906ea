#!/usr/bin/env bash
# wla3-g1sim replay: one recorded g1 episode per task, replayed through the robot loop's
# chunk path, must reach the recorded success and the recorded state; files that cannot
# be replayed (another family, a missing file) exit 2 with a message naming the problem.
set -uo pipefail
bin="${WLA3_BIN_DIR:?}/wla3-g1sim"
dir="$(mktemp -d)"
trap 'rm -rf "$dir"' EXIT
fail() { echo "FAIL: $*"; exit 1; }

"$bin" record --task all --family g1 --episodes 1 --seed 3 --jobs 2 --size 32 --no-depth \
  --out "$dir/g1" > "$dir/record.log" || fail "record: $(cat "$dir/record.log")"
"$bin" replay "$dir/g1"/*.h5 > "$dir/replay.log" 2>&1 || fail "replay: $(cat "$dir/replay.log")"
cat "$dir/replay.log"
for task in eraser charger pencil_case stapler book trash; do
  grep -q "^replay .* task $task setting standard seed 3 .* agree$" "$dir/replay.log" ||
    fail "no agreeing replay of $task: $(cat "$dir/replay.log")"
done
# State deviation bound 1e-5: measured at most 4.1e-7 (seeds 0 and 3 of every task, and
# a failing 450-step episode), the float32 rounding of the recorded actions and states.
# A loop that runs every chunk row one step late still succeeds but deviates by 6e-2.
awk '$1 == "replay" && $2 != "summary:" {
       for (i = 1; i < NF; ++i) {
         if ($i == "recorded_success") rec = $(i + 1)
         if ($i == "replayed_success") rep = $(i + 1)
         if ($i == "max_state_dev") dev = $(i + 1)
       }
       if (rec != rep) { print "success differs: " $0; bad = 1 }
       if (dev + 0 > 1e-5) { print "state deviation above 1e-5: " $0; bad = 1 }
       ++n
     }
     END { exit (bad || n != 6) }' "$dir/replay.log" || fail "replay results"
grep -q "^replay summary: episodes 6 agree 6 differ 0 errors 0 " "$dir/replay.log" ||
  fail "summary: $(cat "$dir/replay.log")"

"$bin" record --task eraser --family human --episodes 1 --seed 3 --size 32 --out "$dir/human" \
  > "$dir/human.log" || fail "record human: $(cat "$dir/human.log")"
human="$dir/human/eraser_standard_human_3.h5"
out=$("$bin" replay "$human" 2>&1); rc=$?
[[ $rc -eq 2 ]] || fail "human episode: exit $rc: $out"
[[ "$out" == *"$human: family 'human' cannot be replayed"* ]] || fail "human episode: $out"

out=$("$bin" replay "$dir/missing.h5" 2>&1); rc=$?
[[ $rc -eq 2 ]] || fail "missing file: exit $rc: $out"
[[ "$out" == *"$dir/missing.h5: no such file"* ]] || fail "missing file: $out"
echo "PASS"
