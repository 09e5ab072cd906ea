# expect: :6:1: colour: unknown key
version: 1
name: doctor
pipeline:
  - stage: doctor
colour: blue
