# expect: :7:15: pipeline[0].options.rounds: must be a scalar of type int
version: 1
name: x
pipeline:
  - stage: doctor
    options:
      rounds: [1, 2]
