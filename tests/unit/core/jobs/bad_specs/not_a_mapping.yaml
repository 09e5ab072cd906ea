# expect: :2:1: must be a mapping
- just
- a list
