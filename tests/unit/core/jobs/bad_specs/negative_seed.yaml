# expect: :4:7: seed: -1 is out of range
version: 1
name: x
seed: -1
pipeline:
  - stage: doctor
