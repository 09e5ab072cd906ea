# Sourced by policy.sh and closed-loop.sh: the policy stages of the recipe docs/gpm.md
# chose (gpm_mid -> gpm_post -> eval), as one place for both.
#
#   policy_stages DATA SETTINGS EPISODES FIT FIRST
#
# prints the three stages' spec lines. DATA: gpm_mid's episodes (and gpm_post's);
# SETTINGS, EPISODES, FIT: the eval's settings, episodes per task x setting and fit
# episodes per task on training seeds 0..; FIRST: the index gpm_mid gets in its job.
# Reads: variant, keypoints, annotations, lacwm, mid_steps, post_steps, mid_families,
# head_crop, locate, lockstep, select_episodes; and, when set, post_data (gpm_post's
# episodes instead of DATA), post_families (gpm_post's family_weights; g1=1) and
# eval_tasks (the eval's tasks; all).
policy_stages() {
  local data=$1 settings=$2 episodes=$3 fit=$4 i=$5
  local post=${post_data:-$1} post_weights=${post_families:-g1=1} tasks=${eval_tasks:-all}
  local select=""
  if ((select_episodes > 0)); then
    select=", select_from: ../$((i + 1))-gpm_post/checkpoints, select_episodes: $select_episodes, select_seed: 500"
  fi
  cat <<SPEC
  - stage: gpm_mid
    world_size: {min: 1, max: 2}
    max_attempts: 3
    options: {variant: $variant, keypoints: $keypoints, data: "$data", annotations: "$annotations", lacwm: "$lacwm", test_seed_mod: 10, steps: $mid_steps, global_batch: 32, lr_schedule: cosine, warmup_steps: 300, learning_rate: 0.001, family_weights: "$mid_families", head_crop: "$head_crop", locate_object: $locate}
  - stage: gpm_post
    world_size: {min: 1, max: 2}
    max_attempts: 3
    checkpoint_interval: $((post_steps / 4))
    options: {init: ../$i-gpm_mid/gpm_mid.ckpt, data: "$post", annotations: "$annotations", test_seed_mod: 10, steps: $post_steps, global_batch: 32, family_weights: "$post_weights", lr_schedule: cosine, warmup_steps: 200, learning_rate: 0.0005}
  - stage: eval
    world_size: {min: 1, max: 2}
    max_attempts: 2
    options: {policy: gpm, checkpoint: ../$((i + 1))-gpm_post/gpm_post.ckpt, tasks: "$tasks", settings: $settings, episodes: $episodes, fit_episodes: $fit, fit_seed: 0, lockstep: $lockstep$select}
SPEC
}
