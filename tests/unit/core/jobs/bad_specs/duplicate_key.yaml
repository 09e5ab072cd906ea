# expect: :4:1: name: duplicate key
version: 1
name: x
name: y
pipeline:
  - stage: doctor
