# expect: :6:5: pipeline[1].name: stage name 'doctor' is used twice
version: 1
name: x
pipeline:
  - stage: doctor
  - stage: doctor
