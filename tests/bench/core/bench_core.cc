// The core benchmark's C++ side: one training step (4-layer pre-norm transformer
// encoder, d=128, 4 heads, MLP 4x, GELU, seq 100, batch 32, MSE loss, forward +
// backward + AdamW) timed over several steps, or the GEMM roof (1024^3 products).
//
//   wla3_bench_core step --threads 2 --steps 10
//   wla3_bench_core gemm --threads 2
// Prints one line "key=value ..." with median ms and GFLOP/s. tests/bench/core/run.sh
// runs it next to the PyTorch script and summarises.
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

#include "wla3/nn/attention.h"
#include "wla3/nn/optimizer.h"
#include "wla3/tensor/ops.h"
#include "wla3/tensor/threading.h"

namespace {

using wla3::nn::ParameterArena;
using wla3::tensor::Tensor;

constexpr int64_t kBatch = 32, kSeq = 100, kDim = 128, kHeads = 4, kLayers = 4, kRatio = 4;

// GEMM FLOPs of one step: forward products, and twice that in backward (input and
// weight gradients; for attention dQ/dK/dV/dP). The same count is used for PyTorch.
double StepFlops() {
  const double n = double(kBatch * kSeq), d = double(kDim);
  const double linear = 2 * n * d * (3 * d) + 2 * n * d * d + 2 * (2 * n * d * kRatio * d);
  const double attention = 2 * (2.0 * kBatch * kSeq * kSeq * d);
  return 3.0 * kLayers * (linear + attention);
}

double Median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

double NowMs() {
  return std::chrono::duration<double, std::milli>(
             std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

int RunStep(int steps, int warmup) {
  ParameterArena arena(1);
  std::vector<wla3::nn::TransformerBlock> blocks;
  for (int i = 0; i < kLayers; ++i) {
    blocks.emplace_back(arena, "blocks." + std::to_string(i),
                        wla3::nn::TransformerBlockOptions{kDim, int(kHeads), kRatio});
  }
  wla3::nn::AdamW opt(arena, {0.9f, 0.999f, 1e-8f, 0.01f, 0.0f});
  wla3::tensor::Rng rng(2);
  Tensor x = wla3::tensor::RandomNormal({kBatch, kSeq, kDim}, rng);
  Tensor target = wla3::tensor::RandomNormal({kBatch, kSeq, kDim}, rng);
  std::vector<double> ms;
  float loss_value = 0;
  for (int s = 0; s < warmup + steps; ++s) {
    const double t0 = NowMs();
    arena.ZeroGrad();
    {
      wla3::tensor::Tape tape;
      Tensor h = x;
      for (const auto& b : blocks) h = b.Forward(h);
      Tensor loss = wla3::tensor::MseLoss(h, target);
      loss_value = loss.item();
      tape.Backward(loss);
    }
    opt.Step(1e-3f);
    const double t1 = NowMs();
    if (s >= warmup) ms.push_back(t1 - t0);
  }
  const double med = Median(ms);
  std::printf("impl=wla3 threads=%d ms_per_step=%.2f gflops=%.1f min_ms=%.2f loss=%.5f\n",
              wla3::tensor::NumThreads(), med, StepFlops() / (med * 1e6),
              *std::min_element(ms.begin(), ms.end()), loss_value);
  return 0;
}

int RunGemm(int reps) {
  const int64_t n = 1024;
  wla3::tensor::Rng rng(3);
  Tensor a = wla3::tensor::RandomNormal({n, n}, rng);
  Tensor b = wla3::tensor::RandomNormal({n, n}, rng);
  std::vector<double> ms;
  for (int r = 0; r < reps + 2; ++r) {
    const double t0 = NowMs();
    Tensor c = wla3::tensor::MatMul(a, b);
    const double t1 = NowMs();
    if (r >= 2) ms.push_back(t1 - t0);
  }
  const double med = Median(ms);
  std::printf("impl=gemm threads=%d n=%ld ms=%.2f gflops=%.1f\n", wla3::tensor::NumThreads(),
              long(n), med, 2.0 * n * n * n / (med * 1e6));
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2) {
    std::fprintf(stderr, "usage: %s step|gemm [--threads N] [--steps N] [--warmup N]\n", argv[0]);
    return 2;
  }
  const std::string mode = argv[1];
  int threads = 1, steps = 10, warmup = 2;
  for (int i = 2; i + 1 < argc; i += 2) {
    const std::string flag = argv[i];
    const int value = std::atoi(argv[i + 1]);
    if (flag == "--threads")
      threads = value;
    else if (flag == "--steps")
      steps = value;
    else if (flag == "--warmup")
      warmup = value;
    else {
      std::fprintf(stderr, "unknown flag %s\n", flag.c_str());
      return 2;
    }
  }
  if (threads < 1 || steps < 1 || warmup < 0) {
    std::fprintf(stderr, "--threads and --steps must be >= 1, --warmup >= 0\n");
    return 2;
  }
  wla3::tensor::SetNumThreads(threads);
  if (mode == "step") return RunStep(steps, warmup);
  if (mode == "gemm") return RunGemm(steps);
  std::fprintf(stderr, "unknown mode %s (step or gemm)\n", mode.c_str());
  return 2;
}
