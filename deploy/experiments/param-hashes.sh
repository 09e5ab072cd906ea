#!/usr/bin/env bash
# The parameter hashes of two fixed-seed training runs, for checking that a change to
# the code leaves training bit for bit the same: a regress run (world 2, the collective's
# exactness check) and a tiny WLAM run (world 2) on freshly recorded episodes, in one
# job on a local cluster (coordinator + 2 workers) in OUT.
#
#   WLA3_BIN_DIR=/path/to/old/bin deploy/experiments/param-hashes.sh OUT_OLD
#   deploy/experiments/param-hashes.sh OUT_NEW
#   diff OUT_OLD/hashes.txt OUT_NEW/hashes.txt      # empty: the same training
#
# Writes OUT/hashes.txt: one "STAGE param_hash=H steps=N world=W" line per training
# stage, from the job's result rows. Binaries: WLA3_BIN_DIR (default build/bin).
set -euo pipefail
repo=$(cd "$(dirname "$0")/../.." && pwd)
out=$(realpath -m "${1:?"usage: param-hashes.sh OUT"}")
bin=${WLA3_BIN_DIR:-$repo/build/bin}
for b in wla3 wla3-coordinator wla3-worker wla3-g1sim; do
  [[ -x "$bin/$b" ]] || { echo "param-hashes.sh: $bin/$b is missing" >&2; exit 1; }
done
mkdir -p "$out/specs"
export WLA3_BIN_DIR=$bin OMP_WAIT_POLICY=passive
cat >"$out/specs/hashes.yaml" <<SPEC
version: 1
name: param-hashes
preset: tiny
seed: 7
pipeline:
  - stage: record
    world_size: {min: 1, max: 1}
    options: {families: g1, tasks: all, settings: standard, episodes: 2, image_size: 32}
  - stage: regress
    world_size: {min: 2, max: 2}
    options: {steps: 60}
  - stage: wlam
    world_size: {min: 2, max: 2}
    options: {data: ../0-record, steps: 40}
SPEC
# shellcheck source=cluster-env.sh
source "$repo/deploy/experiments/cluster-env.sh"
dir=$(run_job hashes)
job=$(basename "$dir")
"$wla3" --json status "$job" >"$out/status.json"
python3 - "$out/status.json" >"$out/hashes.txt" <<'PY'
import json, sys
status = json.load(open(sys.argv[1]))
for s in status["stages"]:
    ranks = (s.get("result") or {}).get("ranks") or []
    if ranks and "param_hash" in ranks[0]:  # rank 0's row first; every rank agrees
        r = ranks[0]
        print(f'{s["kind"]} param_hash={r["param_hash"]} steps={r.get("steps")} world={r.get("world")}')
PY
[[ -s "$out/hashes.txt" ]] || { echo "param-hashes.sh: no param_hash in $out/status.json" >&2; exit 1; }
cat "$out/hashes.txt"
