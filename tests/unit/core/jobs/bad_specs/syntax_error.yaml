# expect: YAML syntax:
version: 1
name: x
pipeline:
  - stage: doctor
    options: {rounds: 3
