# The whole WLA3 training pipeline on the tiny preset: WLAM pre-training -> annotation
# (z_bar, g, c_seg) -> LAC-WM pre-training -> GPM mid-training -> GPM post-training.
# requires: /tmp/wla3-episodes
# Record the episodes first (3 per task and family, 32 px frames):
#   tests/bench/wlam/run.sh record /tmp/wla3-episodes
#   wla3 submit deploy/jobs/gpm-tiny.yaml && wla3 watch job-1
# <artifacts>/<job>/4-gpm_post/gpm_post.ckpt is the policy checkpoint (the policy
# service loads it); 4-gpm_post/eval.json holds the open-loop robot-action MSE on the
# held-out demos (seed % 3 == 2) against the mean action, 2-lacwm/lacwm_eval.json the
# LAC-WM future-feature error per conditioning mode.
# Cumulative ablation (paper Fig. 6): set `variant` of the gpm_mid stage to
#   baseline  VLM + Perceiver flow-matching expert, robot actions only
#   lacwm     + LAC-WM context
#   lara      + the latent-action branch
#   full      + SLA (the full WLA3)
# (gpm_post inherits the variant from its gpm_mid checkpoint). Every key is documented
# in docs/job-spec.md and docs/gpm.md.
version: 1
name: gpm-tiny
preset: tiny
seed: 1
pipeline:
  - stage: wlam
    world_size: {min: 1, max: 2}
    max_attempts: 3
    options:
      data: /tmp/wla3-episodes
      steps: 200
      probe_holdout: false  # no probe follows: every episode trains the WLAM
  - stage: annotate
    world_size: {min: 1, max: 2}
    max_attempts: 3
    options:
      data: /tmp/wla3-episodes
      checkpoint: ../0-wlam/wlam.ckpt
      segment: 30
  - stage: lacwm
    world_size: {min: 1, max: 2}
    max_attempts: 3
    options:
      data: /tmp/wla3-episodes
      annotations: ../1-annotate
      horizon: 4
      p_drop_language: 0.3
      p_drop_latent: 0.3
      lambda_temporal: 0.5
      test_seed_mod: 3
      steps: 300
  - stage: gpm_mid
    world_size: {min: 1, max: 2}
    max_attempts: 3
    options:
      variant: full
      data: /tmp/wla3-episodes
      annotations: ../1-annotate
      lacwm: ../2-lacwm/lacwm.ckpt
      lambda_lat: 1.0
      lambda_rob: 1.0
      lambda_sem: 0.1
      ema_rho: 0.99
      test_seed_mod: 3
      steps: 300
  - stage: gpm_post
    world_size: {min: 1, max: 2}
    max_attempts: 3
    options:
      init: ../3-gpm_mid/gpm_mid.ckpt
      data: /tmp/wla3-episodes
      annotations: ../1-annotate
      test_seed_mod: 3
      eval_seed: 7
      steps: 200
