# expect: :3:7: name: 'Doctor Job' breaks the rule [a-z0-9_.-]{1,64}
version: 1
name: Doctor Job
pipeline:
  - stage: doctor
