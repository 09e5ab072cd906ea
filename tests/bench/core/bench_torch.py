#!/usr/bin/python3
"""The core benchmark's PyTorch side: the same training step as bench_core.cc.

4-layer pre-norm transformer encoder (torch.nn.TransformerEncoderLayer, norm_first,
batch_first, GELU, dropout 0), d=128, 4 heads, MLP 4x, seq 100, batch 32, MSE loss,
forward + backward + AdamW. Prints one key=value line like wla3_bench_core.

    /usr/bin/python3 tests/bench/core/bench_torch.py --threads 2 --steps 10
"""
import argparse
import statistics
import time

import torch

BATCH, SEQ, DIM, HEADS, LAYERS, RATIO = 32, 100, 128, 4, 4, 4


def step_flops():
    # Same GEMM FLOP count as bench_core.cc.
    n, d = BATCH * SEQ, DIM
    linear = 2 * n * d * 3 * d + 2 * n * d * d + 2 * (2 * n * d * RATIO * d)
    attention = 2 * (2.0 * BATCH * SEQ * SEQ * d)
    return 3.0 * LAYERS * (linear + attention)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--steps", type=int, default=10)
    ap.add_argument("--warmup", type=int, default=2)
    args = ap.parse_args()
    torch.set_num_threads(args.threads)
    torch.manual_seed(0)
    layer = torch.nn.TransformerEncoderLayer(DIM, HEADS, RATIO * DIM, dropout=0.0,
                                             activation="gelu", batch_first=True,
                                             norm_first=True)
    model = torch.nn.TransformerEncoder(layer, LAYERS, enable_nested_tensor=False)
    opt = torch.optim.AdamW(model.parameters(), lr=1e-3, weight_decay=0.01)
    x = torch.randn(BATCH, SEQ, DIM)
    target = torch.randn(BATCH, SEQ, DIM)
    times = []
    for s in range(args.warmup + args.steps):
        t0 = time.perf_counter()
        opt.zero_grad(set_to_none=True)
        loss = torch.nn.functional.mse_loss(model(x), target)
        loss.backward()
        opt.step()
        t1 = time.perf_counter()
        if s >= args.warmup:
            times.append((t1 - t0) * 1e3)
    med = statistics.median(times)
    print(f"impl=pytorch threads={torch.get_num_threads()} ms_per_step={med:.2f} "
          f"gflops={step_flops() / (med * 1e6):.1f} min_ms={min(times):.2f} "
          f"loss={loss.item():.5f}")


if __name__ == "__main__":
    main()
