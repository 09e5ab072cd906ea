# expect: missing required key 'pipeline'
version: 1
name: x
