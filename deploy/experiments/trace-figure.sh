#!/usr/bin/env bash
# The trace timeline of a real two-rank run, drawn (docs/observability.md "Trace
# timeline"): a local cluster (coordinator + 2 workers) runs a `regress` job with
# `trace: true` and `overlap_exchange: on` (every gradient bucket sent as soon as
# backward has finished it), then gnuplot draws steps FIRST..FIRST+2 of both ranks'
# rank-<r>/trace.json: each rank's training loop (forward, loss sync, backward, exchange
# wait, optimizer) above its gradient exchange (one box per bucket).
#
#   deploy/experiments/trace-figure.sh OUT [FIRST]     # writes OUT/trace.png (FIRST: 20)
#
# The traces themselves open in Perfetto (ui.perfetto.dev) or chrome://tracing.
set -euo pipefail
repo=$(cd "$(dirname "$0")/../.." && pwd)
out=$(realpath -m "${1:?usage: trace-figure.sh OUT [FIRST]}")
first=${2:-20}
bin=${WLA3_BIN_DIR:-$repo/build/bin}
mkdir -p "$out/specs"
cat >"$out/specs/trace.yaml" <<SPEC
version: 1
name: trace-figure
seed: 1
pipeline:
  - stage: regress
    world_size: {min: 2, max: 2}
    options: {steps: $((first + 10)), hidden: 512, global_batch: 256, bucket_floats: 65536, overlap_exchange: "on", trace: true, trace_steps: $((first + 10))}
SPEC
# shellcheck source=deploy/experiments/cluster-env.sh
source "$repo/deploy/experiments/cluster-env.sh"
a=$(run_job trace)/0-regress
/usr/bin/python3 - "$a" "$out" "$first" <<'PY'
import json, sys
art, out, first = sys.argv[1], sys.argv[2], int(sys.argv[3])
steps = range(first, first + 3)
colour = {"forward": 1, "loss sync": 2, "backward": 3, "exchange wait": 4, "optimizer": 5, "bucket": 6}
spans, t0 = [], None
for rank in (0, 1):
    ev = json.load(open(f"{art}/rank-{rank}/trace.json"))["traceEvents"]
    for e in ev:
        if e["ph"] != "X" or e["args"]["step"] not in steps:
            continue
        spans.append((rank, e["tid"], e["name"], e["ts"], e["ts"] + e["dur"]))
t0 = min(s[3] for s in spans)
with open(f"{out}/trace.dat", "w") as f:
    for rank, tid, name, b, e in spans:
        row = 3 - (2 * rank + tid)  # rank 0 loop on top
        kind = "bucket" if name.startswith("bucket") else name
        f.write(f"{(b - t0) / 1e3:.4f} {(e - t0) / 1e3:.4f} {row} {colour[kind]}\n")
labels = ", ".join(f'"{n}" {r}' for n, r in
                   [("rank 0 loop", 3), ("rank 0 exchange", 2), ("rank 1 loop", 1), ("rank 1 exchange", 0)])
gp = f"""set terminal pngcairo size 1200,360 font "sans,11" noenhanced
set output "{out}/trace.png"
set title "trace.json of a 2-rank regress run, steps {first}-{first + 2}, overlap_exchange on"
set xlabel "ms"
set ytics ({labels})
set yrange [-0.6:3.6]
set style fill solid 0.9 border lc rgb "#ffffff"
set key outside right
set palette defined (1 "#1b6fd8", 2 "#a66f00", 3 "#18864b", 4 "#c0392b", 5 "#8e44ad", 6 "#16a085")
unset colorbox
set cbrange [1:6]
plot "{out}/trace.dat" using (($1+$2)/2):3:(($2-$1)/2):(0.35):4 with boxxyerror lc palette notitle, \\
  NaN with boxes lc rgb "#1b6fd8" title "forward", NaN with boxes lc rgb "#a66f00" title "loss sync", \\
  NaN with boxes lc rgb "#18864b" title "backward", NaN with boxes lc rgb "#c0392b" title "exchange wait", \\
  NaN with boxes lc rgb "#8e44ad" title "optimizer", NaN with boxes lc rgb "#16a085" title "bucket exchange"
"""
open(f"{out}/trace.gp", "w").write(gp)
PY
gnuplot "$out/trace.gp"
echo "trace-figure.sh: $out/trace.png (traces: $a/rank-*/trace.json)"
