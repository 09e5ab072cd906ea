#!/usr/bin/env bash
# The main job: on a fresh Debian 12 machine, installs what is missing, builds wla3,
# starts a local cluster (coordinator + 2 workers on a private DDS domain, in a
# temporary folder), submits deploy/jobs/doctor.yaml, follows it with `wla3 watch`
# (progress, then the table of workers with their GEMM GFLOP/s and DDS latency and
# bandwidth), shows the job's events, shuts the cluster down and exits with the job's
# status (0: succeeded; see docs/cli.md for the others).
#   deploy/quickstart.sh            WLA3_KEEP=1 keeps the cluster folder for inspection
set -euo pipefail
cd "$(dirname "$0")/.."

deploy/install-deps.sh
echo "== building (preset dev) =="
cmake --preset dev >/dev/null
cmake --build --preset dev -j "$(nproc)" --target wla3 wla3-coordinator wla3-worker

export WLA3_BIN_DIR=$PWD/build/bin
dir=$(mktemp -d /tmp/wla3-quickstart-XXXXXX)
# A private domain, so a cluster someone else runs here is not disturbed.
domain=${WLA3_DOMAIN:-$((100 + $$ % 100))}
cleanup() {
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
echo "== submitting deploy/jobs/doctor.yaml =="
job=$("$wla3" submit deploy/jobs/doctor.yaml)
echo "job: $job"
rc=0
"$wla3" watch "$job" || rc=$?
echo "== events of $job =="
"$wla3" logs "$job" || true
echo "== shutting the cluster down =="
exit "$rc"
