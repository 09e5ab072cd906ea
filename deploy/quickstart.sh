#!/usr/bin/env bash
# The main job: on a fresh Debian 12 machine, installs what is missing, builds wla3,
# starts a local cluster (coordinator + 2 workers on a private DDS domain, in a
# temporary folder) and runs the whole WLA3 pipeline on the tiny preset as one job
# (deploy/jobs/quickstart.yaml): record the datasets in the simulator -> WLAM -> annotate
# -> latent-action probes -> LAC-WM -> GPM mid-training -> GPM post-training -> closed-loop
# eval over DDS. It follows the job with `wla3 watch` (a progress bar per stage), prints
# the probe table and the eval success table, then serves the trained policy live with
# wla3-policy and drives a simulated G1 client with it over DDS (one episode per task)
# and prints that success table. Exits with the job's status (0: succeeded; see
# docs/cli.md for the others). On 2 cores: about 4 minutes to build, 6 to run (the
# pipeline, then the live episodes at 30 Hz), plus apt on a fresh machine.
#   deploy/quickstart.sh                 the pipeline above
#   deploy/quickstart.sh --doctor        only the doctor job (cluster health, ~1 minute)
# WLA3_KEEP=1 keeps the cluster folder (database, artifacts, logs) for inspection.
set -euo pipefail
cd "$(dirname "$0")/.."
job_file=deploy/jobs/quickstart.yaml
case "${1:-}" in
  "") ;;
  --doctor) job_file=deploy/jobs/doctor.yaml ;;
  *) echo "usage: deploy/quickstart.sh [--doctor]" >&2; exit 2 ;;
esac
started=$SECONDS

deploy/install-deps.sh
echo "== building (preset dev) =="
cmake --preset dev >/dev/null
cmake --build --preset dev -j "$(nproc)" \
  --target wla3 wla3-coordinator wla3-worker wla3-policy wla3-g1sim

export WLA3_BIN_DIR=$PWD/build/bin
# Training threads sleep when idle instead of spinning: the two workers, the policy
# service and the simulator share the machine's cores.
export OMP_WAIT_POLICY=passive
dir=$(mktemp -d /tmp/wla3-quickstart-XXXXXX)
# A private domain, so a cluster someone else runs here is not disturbed.
domain=${WLA3_DOMAIN:-$((100 + $$ % 100))}
policy_pid=""
cleanup() {
  if [[ -n "$policy_pid" ]]; then kill "$policy_pid" 2>/dev/null || true; wait "$policy_pid" 2>/dev/null || true; fi
  deploy/cluster.sh stop "$dir" || true
  if [[ -n "${WLA3_KEEP:-}" ]]; then echo "cluster folder kept: $dir"; else rm -rf "$dir"; fi
}
trap cleanup EXIT

echo "== starting a local cluster =="
deploy/cluster.sh start "$dir" --workers 2 --domain "$domain"
deploy/cluster.sh wait "$dir"
# shellcheck disable=SC1091
source "$dir/env"
wla3=build/bin/wla3

"$wla3" workers
echo "== submitting $job_file =="
job=$("$wla3" submit "$job_file")
echo "job: $job"
rc=0
"$wla3" watch "$job" || rc=$?
echo "== events of $job =="
"$wla3" logs "$job" | tail -n 40 || true
artifacts=$dir/artifacts/$job
if [[ $rc -ne 0 || $job_file != deploy/jobs/quickstart.yaml ]]; then
  echo "== $job ended with exit code $rc after $((SECONDS - started)) s =="
  exit "$rc"
fi

echo "== latent-action probes ($artifacts/3-probe/probe.md) =="
cat "$artifacts/3-probe/probe.md"
echo
echo "== closed-loop success, eval stage ($artifacts/7-eval/report.md) =="
cat "$artifacts/7-eval/report.md"
echo

echo "== live: wla3-policy serving the trained policy, a simulated G1 driven over DDS =="
live=$dir/live
mkdir -p "$live"
build/bin/wla3-policy --checkpoint "$artifacts/6-gpm_post/gpm_post.ckpt" \
  --service-id quickstart-policy >"$live/policy.log" 2>&1 &
policy_pid=$!
for ((i = 0; i < 600; i++)); do
  grep -q "wla3-policy ready" "$live/policy.log" && break
  kill -0 "$policy_pid" 2>/dev/null || { cat "$live/policy.log"; echo "wla3-policy exited" >&2; exit 1; }
  sleep 0.1
done
grep -q "wla3-policy ready" "$live/policy.log" || { echo "wla3-policy was not ready within 60 s" >&2; exit 1; }
# One episode per task in the standard setting at the robot's own 30 Hz, each chunk
# requested and executed over DDS; the simulator prints every episode and the table.
build/bin/wla3-g1sim run --task all --setting standard --episodes 1 --seed 2000 \
  --rate-hz 30 --robot-id quickstart-g1 || echo "(the live run ended with exit code $?)"
echo "== done in $((SECONDS - started)) s; artifacts of $job were in $artifacts =="
exit "$rc"
