# expect: :5:12: pipeline[0].stage: unknown stage 'doktor'
version: 1
name: x
pipeline:
  - stage: doktor
