#!/usr/bin/env bash
# deploy/slurm/wla3.sbatch on a real single-node Slurm that this test starts itself
# (munged, slurmctld and slurmd on this host, a minimal slurm.conf in a temporary
# folder, no system configuration touched): an sbatch of the doctor and of a two-worker
# regress job succeeds with the wla3 job's exit status, a failing spec's batch job fails,
# and scancel of a running job drains its workers and leaves no wla3 process behind.
# Skips, saying why, where Slurm's daemons cannot run (not installed, not root).
set -uo pipefail
bin=${WLA3_BIN_DIR:?}
repo=${WLA3_REPO_DIR:?}
skip() { echo "SKIP: $*"; exit 0; }
for b in munged slurmctld slurmd sbatch scontrol scancel srun; do
  command -v "$b" >/dev/null || [[ -x /usr/sbin/$b ]] ||
    skip "$b is not installed (apt-get install slurm-wlm munge)"
done
((EUID == 0)) || skip "a private slurmd runs its steps as root here; run as root"
export PATH=$PATH:/usr/sbin
tmp=$(mktemp -d /tmp/wla3-slurm-test.XXXXXX)
chmod 0755 "$tmp"
fails=0
fail() { echo "FAIL: $*"; fails=$((fails + 1)); }
daemons=()
cleanup() {
  local p
  [[ -f $tmp/slurm.conf ]] && SLURM_CONF=$tmp/slurm.conf scancel --quiet --full -u root 2>/dev/null
  for p in "${daemons[@]:-}"; do [[ -n $p ]] && kill -TERM "$p" 2>/dev/null; done
  for p in "${daemons[@]:-}"; do [[ -n $p ]] && timeout 10 tail --pid="$p" -f /dev/null; done
  for p in "${daemons[@]:-}"; do [[ -n $p ]] && kill -KILL "$p" 2>/dev/null; done
  rm -rf "$tmp"
}
trap cleanup EXIT
# shellcheck source=deploy/private_domain.sh
source "$repo/deploy/private_domain.sh"
take_private_domain || exit 1
export WLA3_DOMAIN=$domain WLA3_BIN_DIR=$bin

# munge: a key of our own and a socket in the temporary folder.
mkdir -m 0700 "$tmp/munge"
dd if=/dev/urandom of="$tmp/munge/munge.key" bs=1024 count=1 status=none
chmod 0400 "$tmp/munge/munge.key"
munged --force --key-file "$tmp/munge/munge.key" --socket "$tmp/munge/munge.socket" \
  --pid-file "$tmp/munge/munged.pid" --log-file "$tmp/munge/munged.log" \
  --seed-file "$tmp/munge/munged.seed" || skip "munged does not start: $(cat "$tmp/munge/munged.log" 2>/dev/null)"
daemons+=("$(cat "$tmp/munge/munged.pid")")

free_port() { python3 -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1",0)); print(s.getsockname()[1])'; }
node=$(hostname -s)
cpus=$(nproc)
mem=$(( $(awk '/MemTotal/ {print $2}' /proc/meminfo) / 1024 / 2 ))
mkdir -p "$tmp/state" "$tmp/spool" "$tmp/submit"
cat > "$tmp/slurm.conf" <<CONF
ClusterName=wla3test
SlurmctldHost=$node(127.0.0.1)
SlurmctldPort=$(free_port)
SlurmdPort=$(free_port)
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
AuthInfo=socket=$tmp/munge/munge.socket
CredType=cred/munge
StateSaveLocation=$tmp/state
SlurmdSpoolDir=$tmp/spool
SlurmctldPidFile=$tmp/slurmctld.pid
SlurmdPidFile=$tmp/slurmd.pid
SlurmctldLogFile=$tmp/slurmctld.log
SlurmdLogFile=$tmp/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
SchedulerType=sched/backfill
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
MpiDefault=none
ReturnToService=2
KillWait=10
MinJobAge=600
NodeName=$node NodeAddr=127.0.0.1 CPUs=$cpus RealMemory=$mem State=UNKNOWN
PartitionName=test Nodes=$node Default=YES MaxTime=INFINITE State=UP
CONF
export SLURM_CONF=$tmp/slurm.conf
slurmctld -D -i -f "$SLURM_CONF" >"$tmp/slurmctld.out" 2>&1 &
daemons+=($!)
slurmd -D -f "$SLURM_CONF" -N "$node" >"$tmp/slurmd.out" 2>&1 &
daemons+=($!)
# Bounded: the node is up within 30 s.
up=
for ((i = 0; i < 60; i++)); do
  state=$(sinfo -h -n "$node" -o %T 2>/dev/null)
  [[ $state == idle* ]] && { up=1; break; }
  sleep 0.5
done
[[ -n $up ]] || skip "the private slurmd did not come up within 30 s (state '$state'): $(tail -3 "$tmp/slurmd.log" "$tmp/slurmctld.log" 2>&1)"

sbatch_run() {  # sbatch_run NAME [sbatch options] SCRIPT ARGS: waits (at most 200 s; 124 past it); prints the exit code
  local name=$1; shift
  (cd "$tmp/submit" && timeout 200 sbatch --wait --parsable -J "$name" -o "$tmp/$name.out" "$@" >"$tmp/$name.id" 2>"$tmp/$name.err")
  echo $?
}

# 1. The doctor on one node, one worker: exit 0 and the workers' row in the output.
rc=$(sbatch_run doctor -N1 "$repo/deploy/slurm/wla3.sbatch" "$repo/deploy/jobs/doctor.yaml")
[[ $rc == 0 ]] || fail "doctor: sbatch exit $rc: $(cat "$tmp/doctor.out" "$tmp/doctor.err")"
grep -q "succeeded" "$tmp/doctor.out" || fail "doctor: no 'succeeded' in the batch output: $(tail -20 "$tmp/doctor.out")"

# 1b. The several-node path on this node: the lan profile through the discovery server
# the recipe starts on the first node (the address `hostname -I` gives first).
rc=$(WLA3_DDS_PROFILE=lan sbatch_run doctor-lan -N1 "$repo/deploy/slurm/wla3.sbatch" "$repo/deploy/jobs/doctor.yaml")
[[ $rc == 0 ]] || fail "doctor on lan: sbatch exit $rc: $(cat "$tmp/doctor-lan.out"; tail -n 5 "$tmp"/submit/wla3-slurm-*/logs/discovery.log)"
grep -q "profile lan" "$tmp/doctor-lan.out" || fail "doctor on lan: the recipe did not say profile lan: $(cat "$tmp/doctor-lan.out")"
# A profile the recipe does not carry is refused, saying why.
rc=$(WLA3_DDS_PROFILE=tcp sbatch_run doctor-tcp -N1 "$repo/deploy/slurm/wla3.sbatch" "$repo/deploy/jobs/doctor.yaml")
[[ $rc == 2 ]] && grep -q "tcp and secure are not supported" "$tmp/doctor-tcp.out" ||
  fail "profile tcp: exit $rc: $(cat "$tmp/doctor-tcp.out")"

# 2. regress over two workers of the node, exact to its spec.
cat > "$tmp/regress.yaml" <<SPEC
version: 1
name: slurm-regress
seed: 5
pipeline:
  - stage: regress
    world_size: 2
    max_attempts: 2
    options: {steps: 40, global_batch: 32}
SPEC
rc=$(sbatch_run regress -N1 --ntasks-per-node=2 "$repo/deploy/slurm/wla3.sbatch" "$tmp/regress.yaml")
[[ $rc == 0 ]] || fail "regress: sbatch exit $rc: $(cat "$tmp/regress.out" "$tmp/regress.err"; tail -n 20 "$tmp"/submit/wla3-slurm-*/logs/*)"
d=$tmp/submit/wla3-slurm-$(cut -d';' -f1 "$tmp/regress.id")
[[ $(grep -Ec '\(regress, rank [01] of 2\)' "$d/logs/workers.log" 2>/dev/null) == 2 ]] ||
  fail "regress: the two workers did not each run a rank: $(cat "$d/logs/workers.log")"

# 3. A spec the coordinator refuses: the batch job fails, saying so.
printf 'version: 1\nname: bad\npipeline:\n  - stage: no_such_stage\n' > "$tmp/bad.yaml"
rc=$(sbatch_run bad -N1 "$repo/deploy/slurm/wla3.sbatch" "$tmp/bad.yaml")
[[ $rc != 0 ]] || fail "a refused spec: the batch job exited 0"
grep -q "no_such_stage" "$tmp/bad.out" "$tmp/bad.err" || fail "a refused spec: the output does not name the stage: $(cat "$tmp/bad.out")"

# 4. scancel of a running job: the workers drain (the attempt is handed back) and no wla3
# process outlives the batch job.
sed 's/steps: 40/steps: 10000000/; s/slurm-regress/slurm-long/; s/world_size: 2/world_size: 1/' "$tmp/regress.yaml" > "$tmp/long.yaml"
job=$(cd "$tmp/submit" && sbatch --parsable -J long -o "$tmp/long.out" -N1 \
  "$repo/deploy/slurm/wla3.sbatch" "$tmp/long.yaml")
running=
for ((i = 0; i < 120; i++)); do
  grep -q "submitted" "$tmp/long.out" 2>/dev/null && grep -q "running" "$tmp/long.out" && { running=1; break; }
  sleep 0.5
done
[[ -n $running ]] || fail "scancel: the long job was not running within 60 s: $(cat "$tmp/long.out"; tail -n 20 "$tmp/submit/wla3-slurm-$job"/logs/*)"
scancel "$job"
ended=
for ((i = 0; i < 180; i++)); do
  st=$(scontrol show job "$job" 2>/dev/null | grep -o 'JobState=[A-Z_]*' | cut -d= -f2)
  [[ $st == CANCELLED || $st == COMPLETED || $st == FAILED ]] && { ended=1; break; }
  sleep 0.5
done
[[ -n $ended ]] || fail "scancel: the batch job had not ended 90 s later (state $st)"
[[ $st == CANCELLED ]] || fail "scancel: the batch job ended $st"
log=$tmp/submit/wla3-slurm-$job/logs/workers.log
grep -q "draining" "$log" && grep -q "handing .* back" "$log" ||
  fail "scancel: the worker did not drain and hand its attempt back: $(tail -n 8 "$log")"
sleep 1
# The job's processes carry its SLURM_JOB_ID (other tests' wla3 processes do not).
left=()
for p in $(pgrep -f "$bin/wla3" || true); do
  tr '\0' '\n' <"/proc/$p/environ" 2>/dev/null | grep -qx "SLURM_JOB_ID=$job" && left+=("$p")
done
((${#left[@]} == 0)) || fail "scancel: wla3 processes left: $(ps -o pid,args -p "$(IFS=,; echo "${left[*]}")")"

# 5. The same spec on the same folder again: the new allocation follows the job the
# cancelled one left queued instead of submitting it twice.
job2=$(cd "$tmp/submit" && WLA3_SLURM_DIR=$tmp/submit/wla3-slurm-$job sbatch --parsable -J long2 \
  -o "$tmp/long2.out" -N1 "$repo/deploy/slurm/wla3.sbatch" "$tmp/long.yaml")
following=
for ((i = 0; i < 120; i++)); do
  grep -Eq "following job-1, which an earlier allocation left (queued|running)" "$tmp/long2.out" 2>/dev/null &&
    { following=1; break; }
  grep -q "submitted" "$tmp/long2.out" 2>/dev/null && break
  sleep 0.5
done
[[ -n $following ]] || fail "a second allocation on the folder did not follow job-1: $(cat "$tmp/long2.out")"
scancel "$job2"

((fails == 0)) && echo "slurm: ok"
exit $((fails > 0))
