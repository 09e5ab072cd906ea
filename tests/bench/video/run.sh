#!/usr/bin/env bash
# What a rollout video costs the simulated robot (docs/benchmarks.md "Rollout videos"):
# the scripted expert served over DDS (`wla3-g1sim expert-serve`) drives `wla3-g1sim run`
# in lockstep through one episode of every task, with `--video DIR` (an H.264 frame of
# the overview and head cameras per control step) and without, alternated, REPEATS runs
# each. Lockstep with the expert repeats the same steps, so the figure is wall time per
# control step of the whole run (simulation, observations, chunk exchange, video).
#
#   tests/bench/run video [REPEATS]     # default 3
#
# Last line: key=value (ms_per_step with and without, overhead_pct from the medians).
set -euo pipefail
root="$(cd "$(dirname "$0")/../../.." && pwd)"
build="${WLA3_BUILD_DIR:-$root/build}"
g1sim="$build/bin/wla3-g1sim"
source "$root/tests/bench/common.sh"
repeats=${1:-3}
work=$(mktemp -d)
domain=$((180 + $$ % 40))
"$g1sim" --domain "$domain" expert-serve >"$work/expert.log" 2>&1 &
expert=$!
trap 'kill $expert 2>/dev/null; wait $expert 2>/dev/null; rm -rf "$work"' EXIT
for ((i = 0; i < 100; ++i)); do grep -q "expert-serve ready" "$work/expert.log" && break; sleep 0.1; done

# one VIDEO INDEX: one run; prints "MS_PER_STEP STEPS".
one() {
  local video=$1 i=$2 args=() t0 t1 out steps
  [[ $video == 1 ]] && args=(--video "$work/videos-$i")
  t0=$(date +%s%N)
  out=$("$g1sim" --domain "$domain" run --task all --episodes 1 --seed 1000 --lockstep --rate-hz 0 \
    --robot-id "bench-$video-$i" "${args[@]}" 2>&1) || { echo "$out" >&2; return 1; }
  t1=$(date +%s%N)
  steps=$(grep -o ' steps [0-9]*' <<<"$out" | awk '{s += $2} END {print s}')
  awk -v t=$((t1 - t0)) -v s="$steps" 'BEGIN {printf "%.3f %d\n", t / 1e6 / s, s}'
}
with=() without=()
for ((i = 0; i < repeats; ++i)); do
  read -r w ws < <(one 1 "$i")
  read -r wo wos < <(one 0 "$i")
  [[ $ws == "$wos" ]] || { echo "video bench: the runs took $ws and $wos steps" >&2; exit 1; }
  n=$(ls "$work/videos-$i"/*.mp4 | wc -l)
  ((n == 6)) || { echo "video bench: $n videos written, expected 6" >&2; exit 1; }
  with+=("$w") without+=("$wo")
  echo "run $i: $ws steps; ms per step with video $w, without $wo"
done
w=$(printf '%s\n' "${with[@]}" | bench_median)
wo=$(printf '%s\n' "${without[@]}" | bench_median)
echo "median ms per control step: with video $w, without $wo"
awk -v w="$w" -v wo="$wo" -v r="$repeats" -v s="$ws" 'BEGIN {
  printf "bench=video steps=%d repeats=%d ms_per_step_with=%.3f ms_per_step_without=%.3f overhead_pct=%.1f\n", s, r, w, wo, 100 * (w - wo) / wo }'
