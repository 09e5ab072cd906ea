# expect: :4:9: preset: 'huge' is not a preset (rule: one of: tiny, small, paper)
version: 1
name: x
preset: huge
pipeline:
  - stage: doctor
