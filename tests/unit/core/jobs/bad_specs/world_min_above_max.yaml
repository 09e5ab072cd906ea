# expect: :6:17: pipeline[0].world_size: min 4 > max 2
version: 1
name: x
pipeline:
  - stage: doctor
    world_size: {min: 4, max: 2}
