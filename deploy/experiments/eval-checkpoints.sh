#!/usr/bin/env bash
# Closed-loop evaluation of existing GPM checkpoints, one eval job each on a local
# cluster (coordinator + 2 workers, two jobs at a time) kept in OUT: to compare
# evaluation protocols on the same policies, or to re-evaluate a run.
#
#   deploy/experiments/eval-checkpoints.sh OUT NAME=CHECKPOINT...
#
# Knobs (environment): SETTINGS (standard), EPISODES (10 per task and setting, seeds
# from 1000), FIT_EPISODES (3 per task on training seeds 0..), LOCKSTEP (0; 1: the
# robot applies each chunk LATENCY steps after its request, docs/job-spec.md "eval"),
# LATENCY (1), REFILL (0.5: the robot asks for a chunk once fewer than REFILL x 30
# actions remain; 1: at every step), BLEND (latest, or average: overlapping chunks are
# averaged), REPEAT (1: evaluate every checkpoint this many times, as NAME.r<i>).
# Prints, and writes to OUT/report.md, one row per evaluation. Binaries: WLA3_BIN_DIR
# (default build/bin).
set -euo pipefail
repo=$(cd "$(dirname "$0")/../.." && pwd)
out=$(realpath -m "${1:?"usage: eval-checkpoints.sh OUT NAME=CHECKPOINT..."}")
shift
(($# > 0)) || { echo "eval-checkpoints.sh: no NAME=CHECKPOINT given" >&2; exit 2; }
bin=${WLA3_BIN_DIR:-$repo/build/bin}
for b in wla3 wla3-coordinator wla3-worker wla3-policy wla3-g1sim; do
  [[ -x "$bin/$b" ]] || { echo "eval-checkpoints.sh: $bin/$b is missing: cmake --build --preset dev" >&2; exit 1; }
done
settings=${SETTINGS:-standard}
episodes=${EPISODES:-10}
fit_episodes=${FIT_EPISODES:-3}
lockstep=${LOCKSTEP:-0}
latency=${LATENCY:-1}
refill=${REFILL:-0.5}
blend=${BLEND:-latest}
repeat=${REPEAT:-1}
lockstep_yaml=false
[[ $lockstep == 1 ]] && lockstep_yaml=true
for arg in "$@"; do
  [[ $arg == *=* && -f ${arg#*=} ]] || { echo "eval-checkpoints.sh: '$arg' is not NAME=CHECKPOINT (an existing file)" >&2; exit 2; }
done
export WLA3_BIN_DIR=$bin OMP_WAIT_POLICY=passive
mkdir -p "$out/specs"
# shellcheck source=deploy/experiments/cluster-env.sh
source "$repo/deploy/experiments/cluster-env.sh"

names=()
for arg in "$@"; do
  for ((r = 1; r <= repeat; ++r)); do
    name=${arg%%=*}.r$r
    names+=("$name")
    cat >"$out/specs/$name.yaml" <<SPEC
version: 1
name: eval-$name
preset: tiny
seed: 1
pipeline:
  - stage: eval
    world_size: {min: 1, max: 1}
    options: {policy: gpm, checkpoint: "$(realpath "${arg#*=}")", settings: "$settings", episodes: $episodes, fit_episodes: $fit_episodes, lockstep: $lockstep_yaml, lockstep_latency_steps: $latency, refill: $refill, blend: $blend}
SPEC
    [[ -f "$out/specs/$name.job" ]] || "$wla3" submit "$out/specs/$name.yaml" >"$out/specs/$name.job"
  done
done
for name in "${names[@]}"; do
  "$wla3" watch --no-tty "$(cat "$out/specs/$name.job")" >"$out/$name.watch.log" 2>&1 ||
    { echo "eval-checkpoints.sh: $name failed; see $out/$name.watch.log" >&2; exit 1; }
done
python3 - "$out" "$cluster/artifacts" "$lockstep" "$latency" "$refill" "$blend" "${names[@]}" <<'PY' | tee "$out/report.md"
import json, sys
out, artifacts, lockstep, latency, refill, blend = sys.argv[1:7]
names = sys.argv[7:]
mode = f"lockstep, latency {latency} step(s)" if lockstep == "1" else "real time (unpaced)"
print(f"Evaluation: {mode}; refill {refill}, blend {blend}\n")
print("| checkpoint | unseen % | successes | fit % | chunks rejected |")
print("|---|---|---|---|---|")
for name in names:
    job = open(f"{out}/specs/{name}.job").read().strip()
    r = json.load(open(f"{artifacts}/{job}/0-eval/report.json"))
    fit = f"{100 * r['fit']['macro']:.1f}" if "fit" in r else "–"
    print(f"| {name} | {100 * r['macro']:.1f} | {r['successes']}/{r['episodes']} | {fit} | {r['chunks_rejected']} |")
PY
