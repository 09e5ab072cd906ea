# expect: :4:11: pipeline: 0 stages (rule: 1 <= stages <= 32)
version: 1
name: x
pipeline: []
