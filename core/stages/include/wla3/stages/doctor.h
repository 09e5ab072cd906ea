// The doctor stage: a real cluster check. Each rank measures, every round, its GEMM
// throughput with Eigen (best of gemm_repeats n x n float products), its DDS round-trip
// latency to the coordinator (ping_count small echo requests) and its upload bandwidth
// (bandwidth_messages requests of payload_bytes, answered with the byte count only).
// Rank 0 checkpoints the round reached, so a rescheduled attempt continues from there.
//
// Result row (JSON): host, cores, gflops, rtt_us_p50, rtt_us_p99, bandwidth_MBps,
// rounds. Options and their rules: core/jobs stage schema "doctor", docs/job-spec.md.
#pragma once

#include <memory>

#include "wla3/stages/stage.h"

namespace wla3::stages {

std::unique_ptr<Stage> MakeDoctorStage();

// One GEMM measurement: best GFLOP/s over `repeats` products of n x n float matrices
// on `threads` threads (0: all cores). Exposed for tests and benchmarks.
double MeasureGemmGflops(int n, int repeats, int threads, uint64_t seed);

}  // namespace wla3::stages
