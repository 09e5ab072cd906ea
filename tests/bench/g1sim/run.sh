#!/usr/bin/env bash
# g1sim benchmark (tests/bench/run g1sim [--steps N] [--episodes N]):
#  1. control steps per second on one core (taskset -c 0) with the three cameras
#     rendered every step (RGB + depth, 64×64, OSMesa), following the expert's plan;
#     physics alone; and the expert's planning time (wla3_bench_g1sim). Wall-clock
#     steps/s depend on what else runs on that core; steps per CPU-second (process CPU
#     time, llvmpipe's threads included) are what a dedicated core does;
#  2. recording throughput: `wla3-g1sim record --task all` (expert, 3 cameras + depth,
#     HDF5 writing) in one process on one core, then one process per core.
# Real time is 30 control steps/s. Ends with one summary line of key=value figures.
set -euo pipefail
build="${WLA3_BUILD_DIR:?set by tests/bench/run}"
g1sim="$build/bin/wla3-g1sim"
bench="$build/bin/wla3_bench_g1sim"
steps=300 episodes=1
while [[ $# -gt 0 ]]; do
  case "$1" in
    --steps) steps="$2"; shift 2 ;;
    --episodes) episodes="$2"; shift 2 ;;
    *) echo "g1sim/run.sh: unknown argument $1" >&2; exit 2 ;;
  esac
done
for b in "$g1sim" "$bench"; do
  [[ -x "$b" ]] || { echo "g1sim/run.sh: $b not built (cmake --build --preset dev --target wla3-g1sim wla3_bench_g1sim)" >&2; exit 2; }
done
dir="$(mktemp -d)"
trap 'rm -rf "$dir"' EXIT
cd "$dir"  # MuJoCo writes its warning log to the working directory
cores=$(nproc)

line=$(taskset -c 0 "$bench" --size 64 --steps "$steps" --task eraser)
get() { grep -o "$1=[0-9.]*" <<< "$line" | cut -d= -f2; }
render=$(get render_steps_per_s) render_cpu=$(get render_steps_per_cpu_s)
physics=$(get physics_steps_per_s) plan=$(get plan_ms)
rt=$(awk -v r="$render" 'BEGIN { printf "%.2f", r / 30 }')
rt_cpu=$(awk -v r="$render_cpu" 'BEGIN { printf "%.2f", r / 30 }')
load=$(cut -d' ' -f1 /proc/loadavg)
echo "one core, 3 cameras 64x64 RGB + depth rendered every step: $render steps/s wall (${rt}x real time at 30 Hz, load average $load), $render_cpu steps per CPU-second (${rt_cpu}x)"
echo "one core, physics only: $physics steps/s; expert plan: $plan ms"

record() {  # record LABEL JOBS CPULIST -> steps/s over all processes
  local t0 t1 n
  t0=$(date +%s.%N)
  taskset -c "$3" "$g1sim" record --task all --episodes "$episodes" --seed 100 --jobs "$2" \
    --out "$dir/$1" > "$dir/$1.log"
  t1=$(date +%s.%N)
  n=$(awk '{for (i = 1; i < NF; ++i) if ($i == "steps") s += $(i + 1)} END {print s}' "$dir/$1.log")
  awk -v s="$n" -v a="$t0" -v b="$t1" 'BEGIN { printf "%.1f", s / (b - a) }'
}
rec_one=$(record one 1 0)
rec_all=$(record all "$cores" "0-$((cores - 1))")
n_eps=$(( 6 * episodes ))
echo "recording ($n_eps episodes, expert + 3 cameras + depth + HDF5), 1 process on 1 core: $rec_one steps/s"
echo "recording, $cores processes on $cores cores: $rec_all steps/s ($(awk -v a="$rec_all" -v b="$rec_one" 'BEGIN { printf "%.2f", a / b }')x)"
echo "g1sim render_steps_per_s=$render realtime_factor=$rt render_steps_per_cpu_s=$render_cpu realtime_factor_cpu=$rt_cpu physics_steps_per_s=$physics plan_ms=$plan record_steps_per_s_one_core=$rec_one record_steps_per_s_parallel=$rec_all processes=$cores episodes=$n_eps load_average=$load"
