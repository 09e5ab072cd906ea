#!/usr/bin/env bash
# The paper's closed-loop experiments (Figure 6 protocol) on a local cluster, every number
# computed by the jobs it submits (docs/results.md quotes the tables this prints).
#
#   deploy/experiments/closed-loop.sh ablation  OUT   baseline, + LAC-WM, + LARA, + SLA
#   deploy/experiments/closed-loop.sh scaling   OUT   mid-training data: 1/4, 1/2, all
#   deploy/experiments/closed-loop.sh alignment OUT   robot data: all, 5%, 5% + human demos
#
# Each run first trains what the variants share, as one job (record -> wlam -> annotate
# -> lacwm), then one job per variant (gpm_mid -> gpm_post -> eval) on the shared
# artifacts, and prints a Markdown table: open-loop robot-action MSE on held-out demos
# (scene seed % 3 == 2) against the mean action, and closed-loop success per setting
# and the macro-average over the six tasks. Everything stays under OUT (cluster database,
# artifacts, logs, tables). Knobs (environment): PRESET (tiny), EPISODES (recorded per
# family, task and setting; 3, 12 for scaling, 20 for alignment so that ~5% is one
# episode per family and task),
# EVAL_EPISODES (per task and setting; 2), MID_STEPS (600), POST_STEPS (1500), SEED (1).
# Binaries come from WLA3_BIN_DIR (default build/bin: cmake --build --preset dev).
set -euo pipefail
repo=$(cd "$(dirname "$0")/../.." && pwd)
mode=${1:?"usage: closed-loop.sh ablation|scaling|alignment OUT"}
out=$(realpath -m "${2:?"usage: closed-loop.sh ablation|scaling|alignment OUT"}")
case "$mode" in ablation | scaling | alignment) ;; *) echo "unknown experiment '$mode'" >&2; exit 2 ;; esac
bin=${WLA3_BIN_DIR:-$repo/build/bin}
for b in wla3 wla3-coordinator wla3-worker wla3-policy wla3-g1sim; do
  [[ -x "$bin/$b" ]] || { echo "closed-loop.sh: $bin/$b is missing: cmake --build --preset dev" >&2; exit 1; }
done
preset=${PRESET:-tiny}
default_episodes=3
[[ $mode == scaling ]] && default_episodes=12  # 8 training seeds: 2, 4 and 8 of them
[[ $mode == alignment ]] && default_episodes=20  # 14 training seeds: 1 of them is ~5%
episodes=${EPISODES:-$default_episodes}
eval_episodes=${EVAL_EPISODES:-2}
mid_steps=${MID_STEPS:-600}
post_steps=${POST_STEPS:-1500}
seed=${SEED:-1}
export WLA3_BIN_DIR=$bin OMP_WAIT_POLICY=passive
mkdir -p "$out/specs" "$out/data"
# shellcheck source=deploy/experiments/cluster-env.sh
source "$repo/deploy/experiments/cluster-env.sh"

# Submits a spec and follows it; prints the job id, fails if the job does.
run_job() {
  local spec=$1 job
  job=$("$wla3" submit "$spec")
  echo "== $job: $spec ==" >&2
  "$wla3" watch --no-tty "$job" > "$out/$(basename "$spec" .yaml).watch.log" 2>&1 ||
    { echo "closed-loop.sh: $job failed; see $out/$(basename "$spec" .yaml).watch.log" >&2; exit 1; }
  echo "$job"
}

families=g1,human,umi
cat > "$out/specs/shared.yaml" <<SPEC
version: 1
name: $mode-shared
preset: $preset
seed: $seed
pipeline:
  - stage: record
    world_size: {min: 1, max: 2}
    options: {families: "$families", tasks: all, settings: standard, episodes: $episodes, image_size: 32}
  - stage: wlam
    world_size: {min: 1, max: 2}
    options: {data: ../0-record, steps: 200}
  - stage: annotate
    world_size: {min: 1, max: 2}
    options: {data: ../0-record, checkpoint: ../1-wlam/wlam.ckpt}
  - stage: lacwm
    world_size: {min: 1, max: 2}
    options: {data: ../0-record, annotations: ../2-annotate, test_seed_mod: 3, steps: 300}
SPEC
shared=$(run_job "$out/specs/shared.yaml")
base=$cluster/artifacts/$shared
all_data=$base/0-record

# A folder of links to the episodes of $all_data that `keep FILE` accepts (held-out
# seeds are always kept: they are never trained on, and the open-loop test reads them).
subset() {
  local name=$1 keep=$2 f
  mkdir -p "$out/data/$name"
  for f in "$all_data"/*.h5; do
    if "$keep" "$(basename "$f" .h5)"; then ln -sf "$f" "$out/data/$name/"; fi
  done
  echo "$out/data/$name"
}
seed_of() { echo "${1##*_}"; }
family_of() { local s=${1%_*}; echo "${s##*_}"; }
held_out() { (( $(seed_of "$1") % 3 == 2 )); }
# Training seeds are 0, 1, 3, 4, 6, 7, ...: the k-th of them is seed k + k / 2.
train_index() { local s; s=$(seed_of "$1"); echo $(( s - s / 3 )); }
n_train=$(( episodes - episodes / 3 ))
quarter() { held_out "$1" || (( $(train_index "$1") < (n_train + 3) / 4 )); }
half() { held_out "$1" || (( $(train_index "$1") < (n_train + 1) / 2 )); }
no_human() { [[ $(family_of "$1") != human ]]; }
robot_5pct() {
  local fam; fam=$(family_of "$1")
  [[ $fam != human ]] && { held_out "$1" || (( $(train_index "$1") * 20 < n_train )); }
}
robot_5pct_human() { robot_5pct "$1" || [[ $(family_of "$1") == human ]]; }

# name|variant|mid-training data
variants=()
case "$mode" in
  ablation)
    for v in baseline lacwm lara full; do variants+=("$v|$v|$all_data"); done ;;
  scaling)
    variants+=("quarter|full|$(subset quarter quarter)")
    variants+=("half|full|$(subset half half)")
    variants+=("all|full|$all_data") ;;
  alignment)
    variants+=("robot_all|full|$(subset robot_all no_human)")
    variants+=("robot_5pct|full|$(subset robot_5pct robot_5pct)")
    variants+=("robot_5pct_human|full|$(subset robot_5pct_human robot_5pct_human)") ;;
esac

rows=()
for entry in "${variants[@]}"; do
  IFS='|' read -r name variant data <<<"$entry"
  cat > "$out/specs/$name.yaml" <<SPEC
version: 1
name: $mode-$name
preset: $preset
seed: $seed
pipeline:
  - stage: gpm_mid
    world_size: {min: 1, max: 2}
    options: {variant: $variant, data: "$data", annotations: "$base/2-annotate", lacwm: "$base/3-lacwm/lacwm.ckpt", test_seed_mod: 3, steps: $mid_steps, global_batch: 32}
  - stage: gpm_post
    world_size: {min: 1, max: 2}
    options: {init: ../0-gpm_mid/gpm_mid.ckpt, data: "$all_data", annotations: "$base/2-annotate", test_seed_mod: 3, steps: $post_steps, global_batch: 32, learning_rate: 0.001}
  - stage: eval
    world_size: {min: 1, max: 2}
    options: {policy: gpm, checkpoint: ../1-gpm_post/gpm_post.ckpt, settings: all, episodes: $eval_episodes, image_size: 32}
SPEC
  job=$(run_job "$out/specs/$name.yaml")
  a=$cluster/artifacts/$job
  mid_episodes=0
  for f in "$data"/*.h5; do held_out "$(basename "$f" .h5)" || mid_episodes=$((mid_episodes + 1)); done
  rows+=("$(python3 - "$name" "$variant" "$mid_episodes" "$a" <<'PY'
import json, sys
name, variant, n, a = sys.argv[1:]
ol = json.load(open(f"{a}/1-gpm_post/eval.json"))
r = json.load(open(f"{a}/2-eval/report.json"))
s = r["per_setting"]
cells = " | ".join(f"{100 * s.get(k, 0):.1f}" for k in ("standard", "spatial", "illumination", "background"))
print(f"| {name} | {variant} | {n} | {ol['mse']:.3f} | {ol['mse_mean_action']:.3f} | {cells} | **{100 * r['macro']:.1f}** | {r['episodes']} |")
PY
)")
done

{
  echo "| run | variant | mid-training episodes (held-out excluded) | open-loop MSE | mean-action MSE | standard % | spatial % | illumination % | background % | macro % | episodes |"
  echo "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |"
  printf '%s\n' "${rows[@]}"
} | tee "$out/$mode.md"
echo "shared job $shared; tables and specs in $out"
