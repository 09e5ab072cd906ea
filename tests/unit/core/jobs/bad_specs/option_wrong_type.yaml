# expect: :7:15: pipeline[0].options.rounds: 'many' is not an int
version: 1
name: x
pipeline:
  - stage: doctor
    options:
      rounds: many
