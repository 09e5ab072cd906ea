# Cluster check: every worker measures its GEMM throughput and its DDS latency and
# bandwidth to the coordinator; the result is one row per worker.
#   wla3 submit deploy/jobs/doctor.yaml && wla3 watch job-1
# Every key is documented in docs/job-spec.md.
version: 1
name: doctor
preset: tiny
seed: 1
pipeline:
  - stage: doctor
    world_size: {min: 1, max: 2}   # all workers up to 2; runs as soon as one is free
    max_attempts: 3
    options:
      rounds: 5
      gemm_n: 256
      ping_count: 20
      payload_bytes: 262144
      bandwidth_messages: 8
