# expect: :6:17: pipeline[0].world_size: 0 is out of range (rule: 1 <= world_size <= 1024)
version: 1
name: x
pipeline:
  - stage: doctor
    world_size: 0
