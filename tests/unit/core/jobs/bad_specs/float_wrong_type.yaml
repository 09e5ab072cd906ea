# expect: pipeline[0].options.min_gflops: 'fast' is not a number
version: 1
name: x
pipeline:
  - stage: doctor
    options:
      min_gflops: fast
