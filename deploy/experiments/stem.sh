#!/usr/bin/env bash
# The GPM's visual tokenizer compared closed loop: patch tokens only against patch tokens
# plus the convolutional keypoint stem (gpm_mid `keypoints`, docs/gpm.md "Training
# recipe"), each trained with several job seeds on the same demonstrations and evaluated
# on scene seeds none of them trained on. Every number is computed by the jobs it submits
# to a local cluster (coordinator + 2 workers) kept in OUT.
#
#   deploy/experiments/stem.sh OUT
#
# One job records the demonstrations (g1: DEMOS per task, seeds 0..DEMOS-1, 32 px,
# standard setting). Then one job per (keypoints, seed): gpm_mid (baseline variant, g1
# only) -> gpm_post -> eval on the standard setting, EVAL_EPISODES per task from scene
# seed 1000 and FIT_EPISODES per task on training seeds. The two workers run two such
# jobs at a time (world size 1 each). Prints, and writes to OUT/report.md, one row per
# job and the mean and spread per keypoint count.
#
# Knobs (environment): DEMOS (20), KEYPOINTS ("0 16"), SEEDS ("1 2 3"), MID_STEPS (6000),
# POST_STEPS (2000), EVAL_EPISODES (10), FIT_EPISODES (3). Binaries: WLA3_BIN_DIR
# (default build/bin). A rerun on the same OUT follows the jobs already submitted.
set -euo pipefail
repo=$(cd "$(dirname "$0")/../.." && pwd)
out=$(realpath -m "${1:?"usage: stem.sh OUT"}")
bin=${WLA3_BIN_DIR:-$repo/build/bin}
for b in wla3 wla3-coordinator wla3-worker wla3-policy wla3-g1sim; do
  [[ -x "$bin/$b" ]] || { echo "stem.sh: $bin/$b is missing: cmake --build --preset dev" >&2; exit 1; }
done
demos=${DEMOS:-20}
keypoint_counts=${KEYPOINTS:-0 16}
seeds=${SEEDS:-1 2 3}
mid_steps=${MID_STEPS:-6000}
post_steps=${POST_STEPS:-2000}
eval_episodes=${EVAL_EPISODES:-10}
fit_episodes=${FIT_EPISODES:-3}
export WLA3_BIN_DIR=$bin OMP_WAIT_POLICY=passive
mkdir -p "$out/specs"
started=$(date +%s)
# shellcheck source=deploy/experiments/cluster-env.sh
source "$repo/deploy/experiments/cluster-env.sh"

# submit NAME: submits specs/NAME.yaml once and prints the job id (a rerun reuses it).
submit() {
  local name=$1
  [[ -f "$out/specs/$name.job" ]] || "$wla3" submit "$out/specs/$name.yaml" > "$out/specs/$name.job"
  cat "$out/specs/$name.job"
}
# follow NAME: waits for the job; fails with its log when it fails.
follow() {
  local name=$1
  "$wla3" watch --no-tty "$(cat "$out/specs/$name.job")" > "$out/$name.watch.log" 2>&1 ||
    { echo "stem.sh: job $name failed; see $out/$name.watch.log" >&2; exit 1; }
}

cat > "$out/specs/record.yaml" <<SPEC
version: 1
name: stem-record
preset: tiny
seed: 1
pipeline:
  - stage: record
    world_size: {min: 1, max: 2}
    options: {families: g1, tasks: all, settings: standard, episodes: $demos, image_size: 32}
SPEC
submit record > /dev/null
follow record
data=$cluster/artifacts/$(cat "$out/specs/record.job")/0-record

names=()
for kp in $keypoint_counts; do
  for seed in $seeds; do
    name=kp$kp-seed$seed
    names+=("$name")
    cat > "$out/specs/$name.yaml" <<SPEC
version: 1
name: stem-$name
preset: tiny
seed: $seed
pipeline:
  - stage: gpm_mid
    world_size: {min: 1, max: 1}
    options: {variant: baseline, keypoints: $kp, data: "$data", annotations: "", test_seed_mod: 10, steps: $mid_steps, global_batch: 32, lr_schedule: cosine, warmup_steps: 300, family_weights: g1=1}
  - stage: gpm_post
    world_size: {min: 1, max: 1}
    options: {init: ../0-gpm_mid/gpm_mid.ckpt, data: "$data", annotations: "", test_seed_mod: 10, steps: $post_steps, global_batch: 32, learning_rate: 0.0003, lr_schedule: cosine, warmup_steps: 100, family_weights: g1=1}
  - stage: eval
    world_size: {min: 1, max: 1}
    options: {policy: gpm, checkpoint: ../1-gpm_post/gpm_post.ckpt, settings: standard, episodes: $eval_episodes, fit_episodes: $fit_episodes}
SPEC
    submit "$name" > /dev/null
  done
done
for name in "${names[@]}"; do follow "$name"; done

python3 - "$out" "$cluster/artifacts" "$(( $(date +%s) - started ))" "${names[@]}" <<'PY' | tee "$out/report.md"
import json, statistics, sys
out, artifacts, wall, names = sys.argv[1], sys.argv[2], int(sys.argv[3]), sys.argv[4:]
print("| keypoints | job seed | unseen standard % | fit % | episodes |")
print("|---|---|---|---|---|")
by_kp = {}
for name in names:
    job = open(f"{out}/specs/{name}.job").read().strip()
    r = json.load(open(f"{artifacts}/{job}/2-eval/report.json"))
    kp, seed = name[2:].split("-seed")
    unseen, fit = 100 * r["macro"], 100 * r["fit"]["macro"]
    by_kp.setdefault(kp, []).append((unseen, fit))
    print(f"| {kp} | {seed} | {unseen:.1f} | {fit:.1f} | {r['episodes']} |")
print()
print("| keypoints | seeds | unseen mean % | unseen min-max | fit mean % |")
print("|---|---|---|---|---|")
for kp, rows in by_kp.items():
    u = [x[0] for x in rows]
    print(f"| {kp} | {len(rows)} | {statistics.mean(u):.1f} | {min(u):.1f}-{max(u):.1f} | "
          f"{statistics.mean(x[1] for x in rows):.1f} |")
print(f"\nwall time {wall} s")
PY
