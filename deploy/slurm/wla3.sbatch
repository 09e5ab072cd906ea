#!/usr/bin/env bash
# A wla3 cluster inside one Slurm allocation, running one job spec: the coordinator (and,
# on several nodes, a DDS discovery server) on the allocation's first node, workers on
# every node, the spec submitted and followed; the batch job's exit status is the wla3
# job's (0 succeeded, 1 failed, 2 cancelled, 3 the cluster did not come up).
#
#   sbatch --nodes=2 deploy/slurm/wla3.sbatch SPEC.yaml [--set KEY=VALUE]...
#   sbatch --nodes=1 --ntasks-per-node=2 deploy/slurm/wla3.sbatch deploy/jobs/doctor.yaml
#
# Each task of the allocation is one worker (--ntasks-per-node, default 1), with the
# node's CPUs shared among its workers as compute threads.
#
# Environment (sbatch passes the submitter's by default):
#   WLA3_BIN_DIR           the binaries (default: build/bin under the submit folder)
#   WLA3_SLURM_DIR         the cluster's database, artifacts and logs, on a filesystem
#                          every node sees (default: wla3-slurm-JOBID under the submit folder)
#   WLA3_DDS_PROFILE       local (one node) or lan (several: the discovery server on the
#                          first node, WLA3_DISCOVERY_PORT 11811); the default is by node
#                          count; tcp and secure are refused (not supported here yet)
#   WLA3_DOMAIN            the DDS domain (default: 1 + JOBID % 200, so that two jobs of
#                          one partition keep apart)
#   WLA3_DATA_ROOT         a folder whose files specs may name by absolute path
#                          (docs/job-spec.md), for the coordinator and every worker
#
# scancel: Slurm sends SIGTERM to every step and to this script; the workers drain (the
# running attempt is handed back), the coordinator stops after them, and this script
# exits 2. docs/deploy.md "Slurm".
#SBATCH --job-name=wla3
#SBATCH --ntasks-per-node=1
#SBATCH --signal=B:TERM@60
set -uo pipefail

say() { echo "wla3.sbatch: $*" >&2; }
[[ $# -ge 1 ]] || { say "usage: sbatch [OPTIONS] wla3.sbatch SPEC.yaml [--set KEY=VALUE]..."; exit 2; }
spec=$(realpath "$1"); shift
[[ -f $spec ]] || { say "no job spec at $spec"; exit 2; }
: "${SLURM_JOB_ID:?wla3.sbatch runs under sbatch (no SLURM_JOB_ID)}"
submit_dir=${SLURM_SUBMIT_DIR:-$PWD}
bin=$(realpath "${WLA3_BIN_DIR:-$submit_dir/build/bin}")
for b in wla3 wla3-coordinator wla3-worker; do
  [[ -x $bin/$b ]] || { say "$bin/$b is missing: set WLA3_BIN_DIR to the wla3 binaries"; exit 2; }
done
dir=$(realpath -m "${WLA3_SLURM_DIR:-$submit_dir/wla3-slurm-$SLURM_JOB_ID}")
mkdir -p "$dir/logs" "$dir/artifacts"
mapfile -t nodes < <(scontrol show hostnames "$SLURM_JOB_NODELIST")
head=${nodes[0]}
per_node=${SLURM_NTASKS_PER_NODE:-1}
workers=$((${#nodes[@]} * per_node))
profile=${WLA3_DDS_PROFILE:-}
[[ -n $profile ]] || { if ((${#nodes[@]} == 1)); then profile=local; else profile=lan; fi; }
# tcp needs a listening port per process and secure a bundle per identity: not yet here.
[[ $profile == local || $profile == lan ]] ||
  { say "profile $profile: this recipe runs local (one node) or lan (several); tcp and secure are not supported by it yet"; exit 2; }
[[ $profile == local && ${#nodes[@]} -gt 1 ]] &&
  { say "profile local reaches one host only: use lan across ${#nodes[@]} nodes"; exit 2; }
export WLA3_DDS_PROFILE=$profile WLA3_DOMAIN=${WLA3_DOMAIN:-$((1 + SLURM_JOB_ID % 200))}
roots=()
[[ -z ${WLA3_DATA_ROOT:-} ]] || roots=(--data-root "$(realpath "$WLA3_DATA_ROOT")")

# Every process is a step of the allocation that overlaps the others (they share its
# CPUs); a step whose task exits does not end the others.
step() { srun --overlap --kill-on-bad-exit=0 "$@"; }
pids=()
stop_all() {
  # Workers first (SIGTERM drains them), then the coordinator and the discovery server;
  # srun forwards the signal to its tasks. Bounded: Slurm kills what is left anyway.
  local p
  for p in "${worker_pids[@]:-}"; do [[ -n $p ]] && kill -TERM "$p" 2>/dev/null; done
  for p in "${worker_pids[@]:-}"; do [[ -n $p ]] && timeout 40 tail --pid="$p" -f /dev/null; done
  for p in "${pids[@]:-}"; do [[ -n $p ]] && kill -TERM "$p" 2>/dev/null; done
  for p in "${pids[@]:-}"; do [[ -n $p ]] && timeout 10 tail --pid="$p" -f /dev/null; done
}
cancelled=0
trap 'cancelled=1; say "cancelled: draining the workers"; stop_all; exit 2' TERM INT

if [[ $profile == lan ]]; then
  # The discovery server listens on the first node's address as the other nodes reach it.
  ip=$(srun --overlap -N1 -n1 -w "$head" hostname -I | awk '{print $1}')
  port=${WLA3_DISCOVERY_PORT:-11811}
  export WLA3_DISCOVERY_SERVER=$ip:$port
  step -N1 -n1 -w "$head" fastdds discovery -i 0 -l "$ip" -p "$port" \
    >"$dir/logs/discovery.log" 2>&1 &
  pids+=($!)
fi
step -N1 -n1 -w "$head" "$bin/wla3-coordinator" --db "$dir/jobs.db" --artifacts "$dir/artifacts" \
  "${roots[@]}" >"$dir/logs/coordinator.log" 2>&1 &
pids+=($!)
# A drained worker hands its attempt back before Slurm's KillWait (after the SIGTERM of
# scancel or of the time limit) turns into SIGKILL.
kill_wait=$(scontrol show config 2>/dev/null | awk '$1 == "KillWait" {print $3}')
drain_ms=$(( (${kill_wait:-30} - 5) * 1000 )); ((drain_ms >= 1000)) || drain_ms=1000
# One step starts every worker: task t on node n is w-<node>-<t>; each has its share of
# the node's CPUs (SLURM_CPUS_ON_NODE) as compute threads. CPUs are not bound per task:
# the steps overlap, and a worker's compute threads are its own concern.
worker_pids=()
step -N"${#nodes[@]}" --ntasks-per-node="$per_node" --cpu-bind=none bash -c '
  threads=$(( ${SLURM_CPUS_ON_NODE:-$(nproc)} / '"$per_node"' )); ((threads > 0)) || threads=1
  OMP_NUM_THREADS=$threads exec "$0" --name "w-$(hostname -s)-$SLURM_LOCALID" "$@"
' "$bin/wla3-worker" --drain-timeout-ms "$drain_ms" "${roots[@]}" >"$dir/logs/workers.log" 2>&1 &
worker_pids+=($!)
say "coordinator on $head, $workers workers on ${#nodes[*]} nodes, profile $profile, domain $WLA3_DOMAIN; logs in $dir/logs"

# Bounded: every worker registered within 120 s, or the cluster did not come up.
up=0
for ((i = 0; i < 240; i++)); do
  up=$("$bin/wla3" --json --timeout-ms 3000 workers 2>/dev/null |
       grep -Eo '"state": *"(idle|busy)"' | wc -l || true)
  ((up >= workers)) && break
  sleep 0.5
done
if ((up < workers)); then
  say "only $up of $workers workers registered within 120 s; see $dir/logs"
  stop_all; exit 3
fi
# The same spec (and --set) submitted again on the same WLA3_SLURM_DIR follows the job an
# earlier allocation left unfinished (a scancel or a time limit: its attempt was handed
# back, and its stages resume from their checkpoints) rather than starting it twice.
key=$(cat "$spec" <(printf '%s\n' "$@") | sha256sum | cut -c1-64)
job=
if [[ -f $dir/job && $(sed -n 2p "$dir/job") == "$key" ]]; then
  old=$(sed -n 1p "$dir/job")
  state=$("$bin/wla3" --json status "$old" 2>/dev/null |
          python3 -c 'import json,sys; print(json.load(sys.stdin).get("state", ""))' 2>/dev/null)
  if [[ $state == queued || $state == running ]]; then
    job=$old
    say "following $job, which an earlier allocation left $state"
  fi
fi
if [[ -z $job ]]; then
  job=$("$bin/wla3" submit "$spec" "$@") || { say "the spec was refused"; stop_all; exit 2; }
  printf '%s\n%s\n' "$job" "$key" >"$dir/job"
  say "submitted $spec as $job"
fi
# watch runs in the background so that the TERM trap runs at once on scancel.
"$bin/wla3" watch --no-tty "$job" &
watch_pid=$!
wait "$watch_pid"
rc=$?
((cancelled)) && exit 2
say "$job ended (watch exit $rc)"
stop_all
exit "$rc"
