# expect: :6:5: pipeline[0].retries: unknown key (allowed: stage, name, world_size, max_attempts, checkpoint_interval, options)
version: 1
name: x
pipeline:
  - stage: doctor
    retries: 2
