#!/usr/bin/env bash
# What the metric history costs a training step (docs/benchmarks.md "Metric history"):
# the same tiny-preset WLAM run with `metrics_every: 1` (a metrics.jsonl row every step,
# the default) and `metrics_every: 0` (none), alternated, REPEATS runs of STEPS steps
# each, one rank. The figure is the training loop's samples/s (forward, backward,
# optimiser and the per-step callback that writes the row; data loading excluded).
#
#   tests/bench/run metrics [STEPS] [REPEATS]     # default 200 and 3
#   WLA3_WLAM_DATA=DIR tests/bench/run metrics    # on recorded episodes instead of 18 new
#
# Last line: key=value (samples_per_s with and without, overhead_pct = (without - with) /
# without, from the medians).
set -euo pipefail
root="$(cd "$(dirname "$0")/../../.." && pwd)"
build="${WLA3_BUILD_DIR:-$root/build}"
run="$build/bin/wla3_wlam_run"
export OMP_WAIT_POLICY=passive OMP_NUM_THREADS=${OMP_NUM_THREADS:-1}
source "$root/tests/bench/common.sh"
steps=${1:-200}
repeats=${2:-3}
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
data=$(bench_episodes "$build" "$work" 1 "${WLA3_WLAM_DATA:-}")

# one EVERY INDEX: one run; prints its samples/s.
one() {
  local every=$1 i=$2 out
  out=$("$run" --stage wlam --preset tiny --artifacts "$work/run-$every-$i" --seed 1 \
    --domain $((150 + i)) --set data="$data" --set steps="$steps" --set metrics_every="$every" 2>&1) ||
    { echo "$out" >&2; return 1; }
  grep -o '"samples_per_s": [0-9.e+-]*' <<<"$out" | tail -1 | awk '{print $2}'
}
with=() without=()
for ((i = 0; i < repeats; ++i)); do
  with+=("$(one 1 "$i")")
  without+=("$(one 0 "$i")")
  [[ -f $work/run-1-$i/metrics.jsonl && ! -f $work/run-0-$i/metrics.jsonl ]] ||
    { echo "metrics bench: metrics_every did not switch the history on and off" >&2; exit 1; }
  echo "run $i: samples/s with history ${with[-1]}, without ${without[-1]}"
done
w=$(printf '%s\n' "${with[@]}" | bench_median)
wo=$(printf '%s\n' "${without[@]}" | bench_median)
rows=$(wc -l <"$work/run-1-0/metrics.jsonl")
echo "median samples/s: with history $w, without $wo ($rows rows written per run of $steps steps)"
awk -v w="$w" -v wo="$wo" -v s="$steps" -v r="$repeats" 'BEGIN {
  printf "bench=metrics preset=tiny steps=%d repeats=%d samples_per_s_with=%.2f samples_per_s_without=%.2f overhead_pct=%.2f\n", s, r, w, wo, 100 * (wo - w) / wo }'
