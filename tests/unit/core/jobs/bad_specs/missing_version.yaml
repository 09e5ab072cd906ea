# expect: missing required key 'version'
name: x
pipeline:
  - stage: doctor
