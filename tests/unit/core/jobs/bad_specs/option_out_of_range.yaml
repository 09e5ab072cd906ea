# expect: :7:15: pipeline[0].options.gemm_n: 8192 is out of range (rule: 16 <= gemm_n <= 4096
version: 1
name: x
pipeline:
  - stage: doctor
    options:
      gemm_n: 8192
