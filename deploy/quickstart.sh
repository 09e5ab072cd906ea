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
# docs/cli.md for the others). On 2 cores: about 12 minutes to build, 17 to run (the
# pipeline, then the live episodes at 30 Hz), plus apt on a fresh machine.
#   deploy/quickstart.sh                 the pipeline above
#   deploy/quickstart.sh --doctor        only the doctor job (cluster health, ~1 minute)
#   deploy/quickstart.sh --out DIR       outputs in DIR instead of ./wla3-quickstart
#   deploy/quickstart.sh --secure        everything on the secure DDS profile, with a PKI
#                                        made in DIR/pki (docs/security.md)
# Everything stays in the output folder: the cluster (job store, logs, every stage's
# artifacts) under cluster/, the loss curves (`wla3 plot`) under curves/, the rollout
# videos of the eval (videos/) and of the live run (live-videos/), and links to the eval
# report and the trained checkpoint; a second run replaces the folder.
set -euo pipefail
usage="usage: deploy/quickstart.sh [--doctor] [--out DIR] [--secure]"
job_file=deploy/jobs/quickstart.yaml
out=wla3-quickstart
secure=0
while (($# > 0)); do
  case "$1" in
    --doctor) job_file=deploy/jobs/doctor.yaml ;;
    --out) out=${2:?$usage}; shift ;;
    --secure) secure=1 ;;
    -h | --help) echo "$usage"; exit 0 ;;
    *) echo "$usage" >&2; exit 2 ;;
  esac
  shift
done
out=$(realpath -m "$out")
cd "$(dirname "$0")/.."
started=$SECONDS
# A second run replaces the folder, but only one this script made.
if [[ -e $out && ! -f $out/.wla3-quickstart ]] && [[ -n $(ls -A "$out" 2>/dev/null) ]]; then
  echo "quickstart: $out exists and is not a quickstart folder; choose another with --out" >&2
  exit 2
fi

deploy/install-deps.sh
echo "== building (preset dev) =="
cmake --preset dev >/dev/null
cmake --build --preset dev -j "$(nproc)" \
  --target wla3 wla3-coordinator wla3-worker wla3-policy wla3-g1sim

export WLA3_BIN_DIR=$PWD/build/bin
# Training threads sleep when idle instead of spinning: the two workers, the policy
# service and the simulator share the machine's cores.
export OMP_WAIT_POLICY=passive
[[ -f $out/cluster/env ]] && deploy/cluster.sh stop "$out/cluster" >/dev/null 2>&1 || true
rm -rf "$out"
mkdir -p "$out"
touch "$out/.wla3-quickstart"
dir=$out/cluster
# A private domain, so a cluster someone else runs here is not disturbed.
domain=${WLA3_DOMAIN:-$((100 + $$ % 100))}
policy_pid=""
cleanup() {
  if [[ -n "$policy_pid" ]]; then kill "$policy_pid" 2>/dev/null || true; wait "$policy_pid" 2>/dev/null || true; fi
  deploy/cluster.sh stop "$dir" || true
}
trap cleanup EXIT

secure_args=()
if ((secure)); then
  echo "== making a PKI in $out/pki (deploy/security/make-pki) =="
  deploy/security/make-pki "$out/pki" --workers 2
  secure_args=(--secure "$out/pki")
fi
echo "== starting a local cluster =="
deploy/cluster.sh start "$dir" --workers 2 --domain "$domain" --http 127.0.0.1:0 "${secure_args[@]}"
deploy/cluster.sh wait "$dir"
dashboard=$(grep -o 'dashboard on http://[^ ]*' "$dir/logs/coordinator.log" | head -1 | cut -d' ' -f3)
[[ -n $dashboard ]] && echo "dashboard: $dashboard (live progress and loss curves; /metrics for Prometheus)"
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
echo "== loss curves ($out/curves) =="
"$wla3" plot "$job" --out "$out/curves" || echo "(wla3 plot ended with exit code $?)"
ln -sfn "cluster/artifacts/$job/7-eval" "$out/eval"
ln -sfn "cluster/artifacts/$job/7-eval/videos" "$out/videos"
ln -sfn "cluster/artifacts/$job/6-gpm_post/gpm_post.ckpt" "$out/gpm_post.ckpt"

echo "== live: wla3-policy serving the trained policy, a simulated G1 driven over DDS =="
live=$dir/live
mkdir -p "$live"
# On the secure profile the service and the robot are identities of their own
# (WLA3_IDENTITY; the cluster's env names the CLI's); elsewhere it is ignored.
WLA3_IDENTITY=policy-1 build/bin/wla3-policy --checkpoint "$artifacts/6-gpm_post/gpm_post.ckpt" \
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
WLA3_IDENTITY=robot-1 build/bin/wla3-g1sim run --task all --setting standard --episodes 1 --seed 2000 \
  --rate-hz 30 --robot-id quickstart-g1 --video "$out/live-videos" ||
  echo "(the live run ended with exit code $?)"
echo "== done in $((SECONDS - started)) s; in $out: =="
echo "  eval report     $out/eval/report.md (and report.json, report.png)"
echo "  loss curves     $out/curves/<stage>.png (wla3 plot; data and gnuplot scripts beside)"
echo "  rollout videos  $out/videos/<task>_<setting>_<seed>.mp4 (eval), $out/live-videos/ (live run);"
echo "                  H.264, which a browser plays; the dashboard shows them too"
echo "  checkpoint      $out/gpm_post.ckpt (serve it: build/bin/wla3-policy --checkpoint $out/gpm_post.ckpt)"
echo "  every stage     $artifacts (metrics.jsonl, checkpoints, logs)"
exit "$rc"
