#!/usr/bin/env bash
# g1sim benchmark: simulated control steps per second with the three cameras (and depth)
# rendered at the default 64×64, scripted expert included, on one core (taskset), and the
# aggregate rate of parallel recording processes on all cores. Real time is 30 steps/s.
set -euo pipefail
bin="$WLA3_BUILD_DIR/bin/wla3-g1sim"
episodes="${G1SIM_BENCH_EPISODES:-6}"
dir="$(mktemp -d)"
trap 'rm -rf "$dir"' EXIT
cores=$(nproc)
run() {  # run LABEL JOBS CPULIST
  local t0 t1 steps
  t0=$(date +%s.%N)
  taskset -c "$3" "$bin" record --task all --episodes 1 --seed 100 --jobs "$2" --out "$dir/$1" > "$dir/$1.log"
  t1=$(date +%s.%N)
  steps=$(awk '{for (i = 1; i < NF; ++i) if ($i == "steps") s += $(i + 1)} END {print s}' "$dir/$1.log")
  awk -v s="$steps" -v a="$t0" -v b="$t1" 'BEGIN { printf "%.1f", s / (b - a) }'
}
one=$(run one 1 0)
all=$(run all "$cores" "0-$((cores - 1))")
echo "one core, 3 cameras 64x64 + depth, expert + HDF5 writing: $one steps/s ($(awk -v r="$one" 'BEGIN{printf "%.1f", r/30}')x real time at 30 Hz)"
echo "$cores processes on $cores cores: $all steps/s"
echo "g1sim steps_per_s_one_core=$one realtime_factor=$(awk -v r="$one" 'BEGIN{printf "%.2f", r/30}') steps_per_s_parallel=$all processes=$cores episodes=6"
