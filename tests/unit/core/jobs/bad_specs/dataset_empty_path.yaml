# expect: :5:9: datasets.demo: path must not be empty
version: 1
name: x
datasets:
  demo: ""
pipeline:
  - stage: doctor
