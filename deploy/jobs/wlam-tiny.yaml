# WLAM on the tiny preset: pre-training -> annotation (z_bar, g, c_seg) -> probe table.
# requires: /tmp/wla3-episodes
# Record the episodes first (3 per task and family, 32 px frames):
#   tests/bench/wlam/run.sh record /tmp/wla3-episodes
#   wla3 submit deploy/jobs/wlam-tiny.yaml && wla3 watch job-1
# The probe table is written to <artifacts>/<job>/2-probe/probe.md. Every key is
# documented in docs/job-spec.md and docs/wlam.md. Ablations (paper Table 5): set
# inputs: primary | cameras | full, dropout: false, or overlap: false on the wlam stage.
version: 1
name: wlam-tiny
preset: tiny
seed: 1
pipeline:
  - stage: wlam
    world_size: {min: 1, max: 2}
    max_attempts: 3
    options:
      data: /tmp/wla3-episodes
      inputs: full
      dropout: true
      overlap: true
      h_min: 1
      h_max: 2
      steps: 200
  - stage: annotate
    world_size: {min: 1, max: 2}
    max_attempts: 3
    options:
      data: /tmp/wla3-episodes
      checkpoint: ../0-wlam/wlam.ckpt
      segment: 30
  - stage: probe
    world_size: {min: 1, max: 1}
    max_attempts: 2
    options:
      data: /tmp/wla3-episodes
      annotations: ../1-annotate
      checkpoint: ../0-wlam/wlam.ckpt
      test_seed_mod: 3
