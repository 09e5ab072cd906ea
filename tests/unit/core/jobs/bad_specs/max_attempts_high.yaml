# expect: :4:15: max_attempts: 99 is out of range (rule: 1 <= max_attempts <= 20)
version: 1
name: x
max_attempts: 99
pipeline:
  - stage: doctor
