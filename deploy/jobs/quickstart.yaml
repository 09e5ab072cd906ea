# The whole WLA3 pipeline on the tiny preset, data included, as one job: what
# deploy/quickstart.sh submits to its local cluster.
#   record    scripted-expert episodes: g1 20 per task (seeds 0..19), human and umi 3
#             per task (seeds 0..2); 6 tasks; standard setting; 32 px
#   wlam      WLAM pre-training                      -> 1-wlam/wlam.ckpt
#   annotate  z_bar, g and c_seg per step            -> 2-annotate/
#   probe     linear probes vs chance / random-init / pixel-difference -> 3-probe/probe.md
#   lacwm     LAC-WM pre-training                    -> 4-lacwm/lacwm.ckpt
#   gpm_mid   GPM mid-training on the g1 demos, variant baseline (VLM + flow-matching
#             expert; see below) with the keypoint stem (16 spatial-softmax keypoints
#             per camera) and the object-localisation head -> 5-gpm_mid/gpm_mid.ckpt
#   gpm_post  GPM post-training on the g1 demos, 6 000 steps (longer post-training
#             generalised better: docs/results.md "Longer post-training")
#                                                    -> 6-gpm_post/gpm_post.ckpt
#   eval      the policy drives the simulated G1 (64 px cameras, resized by the policy
#             service) over DDS on seeds from 1000 (never trained on), 10 per task and
#             setting, and on training seeds 0..2 for the fit -> 7-eval/report.{md,json,png};
#             in lockstep (each chunk applied one control step after its request), so
#             the table repeats whatever else the machine is doing
# The GPM variant is `baseline`: at this budget it succeeds about twice as often as the
# full WLA3 GPM (LAC-WM context, latent branch, SLA; mid-training on every family), whose
# runs reached 7-10 % on unseen standard seeds against 15-18 % (docs/results.md "First
# trained policies that complete tasks"). Set `variant: full` (and drop family_weights
# from gpm_mid) for the paper's model; deploy/experiments/policy.sh runs it.
# Held out of training: probe seed % 3 == 2; lacwm and gpm seed % 10 == 9 (their open-loop
# checks read those). Failed demonstrations are not trained on. The policy stages anneal
# their learning rate (cosine), which halves the robot loss at the same step count
# (docs/gpm.md "Training recipe"). Every key is documented in docs/job-spec.md.
# long: about 20 minutes on 2 cores; tests/integration/pipeline runs it on small counts.
version: 1
name: quickstart
preset: tiny
seed: 1
pipeline:
  - stage: record
    world_size: {min: 1, max: 2}
    max_attempts: 3
    options:
      families: g1,human,umi
      tasks: all
      settings: standard
      episodes: 3
      family_episodes: g1=20
      image_size: 32
  - stage: wlam
    world_size: {min: 1, max: 2}
    max_attempts: 3
    options:
      data: ../0-record
      steps: 200
  - stage: annotate
    world_size: {min: 1, max: 2}
    max_attempts: 3
    options:
      data: ../0-record
      checkpoint: ../1-wlam/wlam.ckpt
  - stage: probe
    world_size: {min: 1, max: 1}
    max_attempts: 2
    options:
      data: ../0-record
      annotations: ../2-annotate
      checkpoint: ../1-wlam/wlam.ckpt
  - stage: lacwm
    world_size: {min: 1, max: 2}
    max_attempts: 3
    options:
      data: ../0-record
      annotations: ../2-annotate
      test_seed_mod: 10
      steps: 300
  - stage: gpm_mid
    world_size: {min: 1, max: 2}
    max_attempts: 3
    options:
      variant: baseline
      keypoints: 16
      data: ../0-record
      annotations: ../2-annotate
      lacwm: ../4-lacwm/lacwm.ckpt
      test_seed_mod: 10
      steps: 6000
      global_batch: 32
      lr_schedule: cosine
      warmup_steps: 300
      family_weights: g1=1
      locate_object: true
  - stage: gpm_post
    world_size: {min: 1, max: 2}
    max_attempts: 3
    options:
      init: ../5-gpm_mid/gpm_mid.ckpt
      data: ../0-record
      annotations: ../2-annotate
      test_seed_mod: 10
      steps: 6000
      global_batch: 32
      learning_rate: 0.0005
      lr_schedule: cosine
      warmup_steps: 200
      family_weights: g1=1
  - stage: eval
    world_size: {min: 1, max: 2}
    max_attempts: 2
    options:
      policy: gpm
      checkpoint: ../6-gpm_post/gpm_post.ckpt
      settings: all
      episodes: 10
      fit_episodes: 3
      lockstep: true
