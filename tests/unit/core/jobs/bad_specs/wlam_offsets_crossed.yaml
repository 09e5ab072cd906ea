# expect: pipeline[0].options: h_max 1 is below h_min 3 (rule: h_min <= h_max)
version: 1
name: crossed
pipeline:
  - stage: wlam
    options: {data: eps, h_min: 3, h_max: 1}
