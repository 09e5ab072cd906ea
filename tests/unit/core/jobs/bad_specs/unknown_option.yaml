# expect: :7:7: pipeline[0].options.gemm_size: unknown key
version: 1
name: x
pipeline:
  - stage: doctor
    options:
      gemm_size: 512
