#!/usr/bin/env bash
# WLAM pipeline and benchmark on recorded g1sim episodes (docs/results.md, docs/benchmarks.md).
#
#   tests/bench/run wlam [STEPS] [REPEATS]          # the benchmark: samples/s at small with 1
#                                                   # and 2 workers (median of REPEATS runs of
#                                                   # STEPS steps each, default 24 and 3) on
#                                                   # WLA3_WLAM_DATA or 18 freshly recorded
#                                                   # episodes; last line key=value
#   tests/bench/wlam/run.sh record  DATA [EPISODES] # EPISODES (3) per task per family, 32 px
#   tests/bench/wlam/run.sh pipeline DATA OUT PRESET SEED [key=value ...]
#                                                   # wlam -> annotate -> probe, prints the table
#   tests/bench/wlam/run.sh ablations DATA OUT PRESET SEED [key=value ...]
#                                                   # the pipeline once per variant of paper
#                                                   # Table 5, then the z_bar rows as a table
#   tests/bench/wlam/run.sh seeds DATA OUT PRESET "SEEDS" [key=value ...]
#                                                   # the pipeline once per job seed into
#                                                   # OUT/s<seed> (a finished seed is kept),
#                                                   # then the mean ± sd tables
#                                                   # (probe_seeds.py)
#   tests/bench/wlam/run.sh speed DATA OUT PRESET STEPS [key=value ...]
#                                                   # samples/s with 1 and 2 workers, once
#
# The build folder is BUILD, else WLA3_BUILD_DIR (set by tests/bench/run), else build/.
# Options after SEED go to the wlam stage (e.g. inputs=primary dropout=false overlap=false
# steps=400).
set -euo pipefail
root="$(cd "$(dirname "$0")/../../.." && pwd)"
build="${BUILD:-${WLA3_BUILD_DIR:-$root/build}}"
run="$build/bin/wla3_wlam_run"
export OMP_WAIT_POLICY=passive
source "$root/tests/bench/common.sh"
mode="${1:-bench}"
[[ $# -gt 0 ]] && shift
[[ $mode =~ ^[0-9]+$ ]] && set -- "$mode" "$@" && mode=bench

# speed_once DATA OUT PRESET WORLD [--set k=v ...]: one wlam attempt of WORLD ranks as
# separate processes; prints rank 0's global samples/s.
speed_once() {
  local data="$1" out="$2" preset="$3" world="$4"
  shift 4
  local attempt="wlam-speed-$world-$$-$RANDOM" pids=() rank
  mkdir -p "$out"
  for ((rank = 0; rank < world; ++rank)); do
    # Each worker gets its share of the cores, as on a machine with one worker per
    # core group.
    OMP_NUM_THREADS=$(( $(nproc) / world > 0 ? $(nproc) / world : 1 )) \
      "$run" --stage wlam --preset "$preset" --seed 1 --rank "$rank" --world "$world" \
      --attempt "$attempt" --artifacts "$out/speed-$world" --every 1000000 \
      --set "data=$data" "$@" > "$out/speed-$world.rank$rank.log" 2>&1 &
    pids+=($!)
  done
  local failed=0
  for pid in "${pids[@]}"; do wait "$pid" || failed=1; done
  if (( failed )); then
    echo "wlam speed: an attempt of world $world failed; see $out/speed-$world.rank*.log" >&2
    return 1
  fi
  grep -o '"samples_per_s": [0-9.e+]*' "$out/speed-$world.rank0.log" | awk '{print $2}'
}

case "$mode" in
  bench)
    steps="${1:-24}" repeats="${2:-3}"
    work="$(mktemp -d)"
    trap 'rm -rf "$work"' EXIT
    data="$(bench_episodes "$build" "$work" 1 "${WLA3_WLAM_DATA:-}")"
    echo "wlam small: $steps steps of 32 transitions, h = 2, median of $repeats runs per world"
    echo "| workers | samples/s runs | median samples/s |"
    echo "| --- | --- | --- |"
    # run_once WORLD I: the I-th timed attempt of WORLD workers.
    run_once() {
      # h = 2 fixed, the configuration docs/benchmarks.md's figures were measured in.
      speed_once "$data" "$work/run-$2" small "$1" --set "steps=$steps" --set global_batch=32 \
        --set h_min=2 --set h_max=2
    }
    declare -A med
    for world in 1 2; do
      runs="$(bench_repeat "$repeats" run_once "$world")"
      med[$world]="$(bench_median <<< "$runs")"
      echo "| $world | $(echo $runs) | ${med[$world]} |"
    done
    echo "wlam_small_samples_per_s_1=${med[1]} wlam_small_samples_per_s_2=${med[2]}" \
      "speedup_2_over_1=$(awk -v a="${med[2]}" -v b="${med[1]}" 'BEGIN {printf "%.2f", a / b}')"
    ;;
  record)
    bench_record "$build" "${1:?DATA}" "${2:-3}"
    ;;
  pipeline)
    data="${1:?DATA}" out="${2:?OUT}" preset="${3:?PRESET}" seed="${4:?SEED}"
    shift 4
    sets=(--set "data=$data")
    for kv in "$@"; do sets+=(--set "$kv"); done
    mkdir -p "$out"
    : > "$out/wall.txt"
    # Wall seconds of each stage go to OUT/wall.txt.
    timed() {
      local name="$1" t0
      shift
      t0=$(date +%s)
      "$@"
      echo "$name $(( $(date +%s) - t0 ))" >> "$out/wall.txt"
    }
    timed wlam "$run" --stage wlam --preset "$preset" --seed "$seed" --artifacts "$out/0-wlam" \
      --attempt "wlam-$seed-$$" --every 50 "${sets[@]}"
    timed annotate "$run" --stage annotate --preset "$preset" --seed "$seed" \
      --artifacts "$out/1-annotate" --set "data=$data"
    timed probe "$run" --stage probe --preset "$preset" --seed "$seed" --artifacts "$out/2-probe" \
      --set "data=$data"
    cat "$out/2-probe/probe.md"
    sed 's/^/wall_s /' "$out/wall.txt"
    ;;
  ablations)
    data="${1:?DATA}" out="${2:?OUT}" preset="${3:?PRESET}" seed="${4:?SEED}"
    shift 4
    # Paper Table 5: the five variants, each with the same seed, data and options.
    names=(primary cameras full no-dropout no-overlap)
    opts=("inputs=primary" "inputs=cameras" "" "dropout=false" "overlap=false")
    mkdir -p "$out"
    for i in "${!names[@]}"; do
      extra=()
      [[ -n "${opts[$i]}" ]] && extra=("${opts[$i]}")
      "$0" pipeline "$data" "$out/${names[$i]}" "$preset" "$seed" "$@" "${extra[@]}" \
        > "$out/${names[$i]}.log" 2>&1
    done
    echo "| variant | human top-1 % | robot top-1 % | avg % | control MSE | wlam wall s |"
    echo "| --- | --- | --- | --- | --- | --- |"
    for i in "${!names[@]}"; do
      d="$out/${names[$i]}"
      jq -r --arg v "${names[$i]}" --arg w "$(awk '$1 == "wlam" {print $2}' "$d/wall.txt")" \
        '.table[] | select(.feature == "WLAM z_bar") |
         "| \($v) | \(.human_top1 * 10000 | round / 100) | \(.robot_top1 * 10000 | round / 100) | \(.avg_top1 * 10000 | round / 100) | \(.control_mse * 1000 | round / 1000) | \($w) |"' \
        "$d/2-probe/probe.json"
    done
    ;;
  seeds)
    data="${1:?DATA}" out="${2:?OUT}" preset="${3:?PRESET}" seeds="${4:?SEEDS}"
    shift 4
    mkdir -p "$out"
    outs=()
    for seed in $seeds; do
      d="$out/s$seed"
      outs+=("$d")
      [[ -f "$d/2-probe/probe.json" ]] && continue
      "$0" pipeline "$data" "$d" "$preset" "$seed" "$@" > "$out/s$seed.log" 2>&1 ||
        { echo "wlam seeds: seed $seed failed; see $out/s$seed.log" >&2; exit 1; }
    done
    python3 "$root/tests/bench/wlam/probe_seeds.py" "$(basename "$out")=$(IFS=,; echo "${outs[*]}")"
    ;;
  speed)
    data="${1:?DATA}" out="${2:?OUT}" preset="${3:?PRESET}" steps="${4:-20}"
    shift 4
    sets=(--set "steps=$steps")
    for kv in "$@"; do sets+=(--set "$kv"); done
    for world in 1 2; do
      echo "world $world samples_per_s $(speed_once "$data" "$out" "$preset" "$world" "${sets[@]}")"
    done
    ;;
  *) echo "unknown mode $mode" >&2; exit 2 ;;
esac
