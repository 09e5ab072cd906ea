# expect: :2:10: version: 2 is out of range (rule: 1 <= version <= 1)
version: 2
name: x
pipeline:
  - stage: doctor
