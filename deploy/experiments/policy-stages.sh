# Sourced by policy.sh and closed-loop.sh: the policy stages of the recipe docs/gpm.md
# chose (gpm_mid -> gpm_post -> eval), as one place for both.
#
#   shared_stages                                     (record, wlam, annotate, lacwm)
#   policy_stages DATA SETTINGS EPISODES FIT FIRST    (mid_stage + post_eval_stages)
#
# prints the three stages' spec lines. DATA: gpm_mid's episodes (and gpm_post's);
# SETTINGS, EPISODES, FIT: the eval's settings, episodes per task x setting and fit
# episodes per task on training seeds 0..; FIRST: the index gpm_mid gets in its job.
# Reads: variant, keypoints, annotations, lacwm, mid_families,
# head_crop, locate, lockstep, select_episodes; and, when set, post_data (gpm_post's
# episodes instead of DATA), post_families (gpm_post's family_weights; g1=1) and
# eval_tasks (the eval's tasks; all), mid_extra and post_extra (more gpm_mid and gpm_post
# options, ", key: value").
#
# Sets the recipe's defaults that docs/gpm.md chose, one place for both scripts (a caller
# may change them per job): model, gpm_mid's model widths (gpm_post inherits them), from
# MODEL (small); mid_steps and post_steps, the two schedules' lengths, from MID_STEPS
# (6000) and POST_STEPS (6000: the plateau of docs/results.md "Longer post-training").
model=${MODEL:-small}
mid_steps=${MID_STEPS:-6000}
post_steps=${POST_STEPS:-6000}
# shared_stages: the four stages before the policy that every policy of the recipe
# shares (record -> wlam -> annotate -> lacwm), first in its job. Reads: other, demos,
# partial (the record stage's human/UMI, whole and partial g1 episodes per task),
# head_crop.
shared_stages() {
  cat <<SPEC
  - stage: record
    world_size: {min: 1, max: 2}
    max_attempts: 3
    options: {families: "g1,human,umi", tasks: all, settings: standard, episodes: $other, family_episodes: "g1=$demos", partial_episodes: "g1=$partial", image_size: 64}
  - stage: wlam
    # One rank: each rank holds every episode with its flow targets (over 12 GB measured
    # for these 756), so two ranks exhaust a 24 GB host and a worker misses its liveliness.
    # The result is the same at any world size (DESIGN.md §5).
    world_size: {min: 1, max: 1}
    max_attempts: 3
    options: {data: ../0-record, steps: 400, probe_holdout: false}
  - stage: annotate
    world_size: {min: 1, max: 2}
    max_attempts: 3
    options: {data: ../0-record, checkpoint: ../1-wlam/wlam.ckpt}
  - stage: lacwm
    world_size: {min: 1, max: 2}
    max_attempts: 3
    options: {data: ../0-record, annotations: ../2-annotate, test_seed_mod: 10, steps: 600, head_crop: "$head_crop"}
SPEC
}

policy_stages() {
  mid_stage "$1"
  post_eval_stages "../$5-gpm_mid/gpm_mid.ckpt" "${post_data:-$1}" "$2" "$3" "$4" "$(($5 + 1))"
}

# mid_stage DATA: the gpm_mid stage alone.
mid_stage() {
  cat <<SPEC
  - stage: gpm_mid
    world_size: {min: 1, max: 2}
    max_attempts: 3
    options: {variant: $variant, model: $model, keypoints: $keypoints, data: "$1", annotations: "$annotations", lacwm: "$lacwm", test_seed_mod: 10, steps: $mid_steps, global_batch: 32, lr_schedule: cosine, warmup_steps: 300, learning_rate: 0.001, family_weights: "$mid_families", head_crop: "$head_crop", locate_object: $locate${mid_extra:-}}
SPEC
}

# post_eval_stages INIT DATA SETTINGS EPISODES FIT POST: gpm_post from the checkpoint INIT
# on DATA, at index POST of its job, and the eval of its checkpoints.
post_eval_stages() {
  local init=$1 data=$2 settings=$3 episodes=$4 fit=$5 i=$6
  local weights=${post_families:-g1=1} tasks=${eval_tasks:-all} select=""
  if ((select_episodes > 0)); then
    select=", select_from: ../$i-gpm_post/checkpoints, select_episodes: $select_episodes, select_seed: 500"
  fi
  cat <<SPEC
  - stage: gpm_post
    world_size: {min: 1, max: 2}
    max_attempts: 3
    checkpoint_interval: $((post_steps / 4))
    options: {init: "$init", data: "$data", annotations: "$annotations", test_seed_mod: 10, steps: $post_steps, global_batch: 32, family_weights: "$weights", lr_schedule: cosine, warmup_steps: 200, learning_rate: 0.0005${post_extra:-}}
  - stage: eval
    world_size: {min: 1, max: 2}
    max_attempts: 2
    options: {policy: gpm, checkpoint: ../$i-gpm_post/gpm_post.ckpt, tasks: "$tasks", settings: $settings, episodes: $episodes, fit_episodes: $fit, fit_seed: 0, lockstep: $lockstep$select}
SPEC
}
