# expect: pipeline[0].options: warmup_steps 300 is not below steps 300 (rule: a cosine schedule anneals after its warm-up)
version: 1
name: warm
pipeline:
  - stage: gpm_post
    options: {data: eps, annotations: ann, lr_schedule: cosine, steps: 300, warmup_steps: 300}
