#!/usr/bin/env bash
# tests/bench/run core [--rounds R] [--steps S]
# Our training step (wla3_bench_core) and PyTorch's (bench_torch.py) at 1 and 2
# threads, with the GEMM roof (1024^3) at each thread count, measured interleaved in
# rounds so that load from other processes hits all sides alike. Reports medians over
# rounds of per-round medians; the last line is the summary:
#   speedup_vs_pytorch_1t=X speedup_vs_pytorch_2t=Y roof_fraction=Z
# roof_fraction is our step's GEMM GFLOP/s over the GEMM roof at the same thread count,
# the smaller of the 1- and 2-thread values.
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
bin="${WLA3_BUILD_DIR:?set by tests/bench/run}/bin/wla3_bench_core"
rounds=3
steps=10
while [[ $# -gt 0 ]]; do
  case "$1" in
    --rounds) rounds="$2"; shift 2 ;;
    --steps) steps="$2"; shift 2 ;;
    *) echo "core/run.sh: unknown argument $1" >&2; exit 2 ;;
  esac
done
if [[ ! -x "$bin" ]]; then
  echo "core/run.sh: $bin not built (cmake --build --preset dev --target wla3_bench_core)" >&2
  exit 2
fi
if ! /usr/bin/python3 -c "import torch" 2>/dev/null; then
  echo "core/run.sh: PyTorch missing (deploy/install-deps.sh --bench)" >&2
  exit 2
fi
echo "# core benchmark: $(nproc) cores, $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | xargs)"
echo "# rounds=$rounds steps=$steps; load average: $(cut -d' ' -f1-3 /proc/loadavg)"
# Threads that sleep at barriers instead of spinning: on a machine shared with other
# processes spinning threads steal the cores their own team needs (measured here:
# 2-thread steps 2-4x slower with the default spin policy under load). Applies to
# both sides alike (PyTorch uses the same libgomp).
export OMP_WAIT_POLICY="${OMP_WAIT_POLICY:-passive}"
echo "# OMP_WAIT_POLICY=$OMP_WAIT_POLICY"
out="$(mktemp)"
trap 'rm -f "$out"' EXIT
for ((r = 1; r <= rounds; r++)); do
  for t in 1 2; do
    "$bin" gemm --threads "$t" --steps 10 | sed "s/^/round=$r /" | tee -a "$out"
    "$bin" step --threads "$t" --steps "$steps" | sed "s/^/round=$r /" | tee -a "$out"
    /usr/bin/python3 "$here/bench_torch.py" --threads "$t" --steps "$steps" |
      sed "s/^/round=$r /" | tee -a "$out"
  done
done
/usr/bin/python3 - "$out" <<'PY'
import statistics, sys
rows = []
for line in open(sys.argv[1]):
    rows.append(dict(kv.split("=", 1) for kv in line.split()))
def med(impl, threads, key):
    return statistics.median(float(r[key]) for r in rows
                             if r["impl"] == impl and r["threads"] == str(threads))
res = {}
for t in (1, 2):
    ours, torch_ms = med("wla3", t, "ms_per_step"), med("pytorch", t, "ms_per_step")
    ours_gf, torch_gf, roof = med("wla3", t, "gflops"), med("pytorch", t, "gflops"), med("gemm", t, "gflops")
    res[t] = (torch_ms / ours, ours_gf / roof)
    print(f"threads={t} wla3_ms_per_step={ours:.1f} pytorch_ms_per_step={torch_ms:.1f} "
          f"wla3_gflops={ours_gf:.1f} pytorch_gflops={torch_gf:.1f} gemm_roof_gflops={roof:.1f} "
          f"speedup={torch_ms / ours:.2f} roof_fraction={ours_gf / roof:.2f}")
print(f"speedup_vs_pytorch_1t={res[1][0]:.2f} speedup_vs_pytorch_2t={res[2][0]:.2f} "
      f"roof_fraction={min(res[1][1], res[2][1]):.2f}")
PY
