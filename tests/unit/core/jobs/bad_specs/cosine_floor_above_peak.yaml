# expect: pipeline[0].options: min_learning_rate 0.01 is above learning_rate 0.001 (rule: min_learning_rate <= learning_rate)
version: 1
name: floor
pipeline:
  - stage: wlam
    options: {data: eps, lr_schedule: cosine, learning_rate: 0.001, min_learning_rate: 0.01}
