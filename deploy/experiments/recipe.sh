#!/usr/bin/env bash
# Policy recipes compared closed loop: each ARM is a set of extra gpm_mid options, trained
# with several job seeds on the same demonstrations and evaluated on scene seeds none of
# them trained on (docs/gpm.md "Training recipe"). Every number is computed by the jobs
# it submits to a local cluster (coordinator + 2 workers) kept in OUT.
#
#   deploy/experiments/recipe.sh OUT NAME="OPTIONS" [NAME="OPTIONS" ...]
#   deploy/experiments/recipe.sh out/rel absolute="relative_actions: false" \
#                                        relative="relative_actions: true"
#
# OPTIONS is the inside of a YAML flow mapping ("keypoints: 0, head_crop: \"0.1,0.3,0.9,0.75\"")
# added to, or overriding, the base gpm_mid options: baseline variant, the keypoint stem
# (16), g1 only, MID_STEPS at 32 per batch, cosine from 1e-3. One job records the
# demonstrations (g1: DEMOS per task, seeds 0..DEMOS-1, RECORD_SIZE px, standard setting). Then one
# job per (arm, seed): gpm_mid -> gpm_post (POST_STEPS, cosine from 3e-4) -> eval on the
# standard setting, EVAL_EPISODES per task from scene seed 1000 and FIT_EPISODES per task
# on training seeds, in lockstep (LOCKSTEP=1: each chunk applied one control step after
# its request, so the figures repeat whatever the load; 0: real time). The two workers
# run two jobs at a time (world size 1 each). Prints, and writes to OUT/report.md, one row
# per job and the mean and spread per arm.
#
# Knobs (environment): DEMOS (20), HUMAN (0: human-hand demos per task recorded beside
# the g1 ones, seeds 0..HUMAN-1, for arms whose family_weights name human), RECORD_SIZE (32; 64 where an arm sets image_size 64), SEEDS ("1 2 3"), MID_STEPS (6000), POST_STEPS (2000),
# EVAL_EPISODES (10), FIT_EPISODES (3), LOCKSTEP (1), DATA (an existing folder of
# recordings to train on instead of recording one), POST_OPTIONS (extra gpm_post options,
# the inside of a YAML flow mapping, for every arm). Binaries: WLA3_BIN_DIR (default
# build/bin). A rerun on the same OUT follows the jobs already submitted.
set -euo pipefail
repo=$(cd "$(dirname "$0")/../.." && pwd)
usage="usage: recipe.sh OUT NAME=\"OPTIONS\" [NAME=\"OPTIONS\" ...]"
out=$(realpath -m "${1:?$usage}")
shift
(($# > 0)) || { echo "$usage" >&2; exit 2; }
for arm in "$@"; do
  [[ $arm == *=* && ${arm%%=*} =~ ^[A-Za-z0-9_]+$ ]] ||
    { echo "recipe.sh: '$arm' is not NAME=\"OPTIONS\" (NAME: letters, digits, _)" >&2; exit 2; }
done
bin=${WLA3_BIN_DIR:-$repo/build/bin}
for b in wla3 wla3-coordinator wla3-worker wla3-policy wla3-g1sim; do
  [[ -x "$bin/$b" ]] || { echo "recipe.sh: $bin/$b is missing: cmake --build --preset dev" >&2; exit 1; }
done
demos=${DEMOS:-20}
human=${HUMAN:-0}
families=g1 family_episodes=""
((human > 0)) && families=g1,human family_episodes="g1=$demos,human=$human"
record_size=${RECORD_SIZE:-32}
seeds=${SEEDS:-1 2 3}
mid_steps=${MID_STEPS:-6000}
post_steps=${POST_STEPS:-2000}
eval_episodes=${EVAL_EPISODES:-10}
fit_episodes=${FIT_EPISODES:-3}
lockstep=true
[[ ${LOCKSTEP:-1} == 0 ]] && lockstep=false
export WLA3_BIN_DIR=$bin OMP_WAIT_POLICY=passive
mkdir -p "$out/specs"
started=$(date +%s)
# shellcheck source=deploy/experiments/cluster-env.sh
source "$repo/deploy/experiments/cluster-env.sh"

# submit NAME: submits specs/NAME.yaml once (a rerun reuses the job).
submit() {
  local name=$1
  [[ -f "$out/specs/$name.job" ]] || "$wla3" submit "$out/specs/$name.yaml" >"$out/specs/$name.job"
}
# follow NAME: waits for the job; fails with its log when it fails.
follow() {
  local name=$1
  "$wla3" watch --no-tty "$(cat "$out/specs/$name.job")" >"$out/$name.watch.log" 2>&1 ||
    { echo "recipe.sh: job $name failed; see $out/$name.watch.log" >&2; exit 1; }
}

if [[ -n ${DATA:-} ]]; then
  data=$(realpath "$DATA")
else
cat >"$out/specs/record.yaml" <<SPEC
version: 1
name: recipe-record
preset: tiny
seed: 1
pipeline:
  - stage: record
    world_size: {min: 1, max: 2}
    options: {families: "$families", tasks: all, settings: standard, episodes: $demos, family_episodes: "$family_episodes", image_size: $record_size}
SPEC
submit record
follow record
data=$cluster/artifacts/$(cat "$out/specs/record.job")/0-record
fi
post_options=${POST_OPTIONS:+, $POST_OPTIONS}

names=()
# Seed-major order, so that the first pair of jobs to finish compares arms.
for seed in $seeds; do
  for arm in "$@"; do
    arm_name=${arm%%=*} arm_options=${arm#*=}
    name=$arm_name-seed$seed
    names+=("$name")
    # Later keys of a YAML flow mapping cannot repeat earlier ones, so the arm's options
    # replace the base ones of the same name.
    base="variant: baseline, keypoints: 16, data: \"$data\", annotations: \"\", test_seed_mod: 10, steps: $mid_steps, global_batch: 32, lr_schedule: cosine, warmup_steps: 300, learning_rate: 0.001, family_weights: g1=1"
    mid=$(python3 - "$base" "$arm_options" <<'PY'
import sys
import re
def items(s):
    # key: value pairs of a flow mapping; a double-quoted value may hold commas.
    return {k: v.strip() for k, v in re.findall(r'\s*(\w+)\s*:\s*("[^"]*"|[^,]*)\s*,?', s)}
merged = items(sys.argv[1]) | items(sys.argv[2])
print(", ".join(f"{k}: {v}" for k, v in merged.items()))
PY
)
    cat >"$out/specs/$name.yaml" <<SPEC
version: 1
name: recipe-$name
preset: tiny
seed: $seed
pipeline:
  - stage: gpm_mid
    world_size: {min: 1, max: 1}
    options: {$mid}
  - stage: gpm_post
    world_size: {min: 1, max: 1}
    options: {init: ../0-gpm_mid/gpm_mid.ckpt, data: "$data", annotations: "", test_seed_mod: 10, steps: $post_steps, global_batch: 32, learning_rate: 0.0003, lr_schedule: cosine, warmup_steps: 100, family_weights: g1=1$post_options}
  - stage: eval
    world_size: {min: 1, max: 1}
    options: {policy: gpm, checkpoint: ../1-gpm_post/gpm_post.ckpt, settings: standard, episodes: $eval_episodes, fit_episodes: $fit_episodes, lockstep: $lockstep}
SPEC
    submit "$name"
  done
done
for name in "${names[@]}"; do follow "$name"; done

python3 - "$out" "$cluster/artifacts" "$(($(date +%s) - started))" "$lockstep" "${names[@]}" <<'PY' | tee "$out/report.md"
import json, statistics, sys
out, artifacts, wall, lockstep, names = sys.argv[1], sys.argv[2], int(sys.argv[3]), sys.argv[4], sys.argv[5:]
print(f"Eval: standard setting, {'lockstep' if lockstep == 'true' else 'real time'}.\n")
print("| arm | job seed | unseen standard % | fit % | episodes | open-loop joint RMSE rad (hold state) |")
print("|---|---|---|---|---|---|")
by_arm = {}
for name in names:
    job = open(f"{out}/specs/{name}.job").read().strip()
    r = json.load(open(f"{artifacts}/{job}/2-eval/report.json"))
    ol = json.load(open(f"{artifacts}/{job}/1-gpm_post/eval.json"))
    arm, seed = name.rsplit("-seed", 1)
    unseen, fit = 100 * r["macro"], 100 * r["fit"]["macro"]
    by_arm.setdefault(arm, []).append((unseen, fit))
    rmse = lambda k: (ol.get(k) or {}).get("joint_rmse_rad")
    fmt = lambda v: "–" if v is None else f"{v:.3f}"
    print(f"| {arm} | {seed} | {unseen:.1f} | {fit:.1f} | {r['episodes']} | "
          f"{fmt(rmse('policy'))} ({fmt(rmse('hold_state'))}) |")
print()
print("| arm | seeds | unseen mean % | unseen min-max | fit mean % |")
print("|---|---|---|---|---|")
for arm, rows in by_arm.items():
    u = [x[0] for x in rows]
    print(f"| {arm} | {len(rows)} | {statistics.mean(u):.1f} | {min(u):.1f}-{max(u):.1f} | "
          f"{statistics.mean(x[1] for x in rows):.1f} |")
print(f"\nwall time {wall} s")
PY
