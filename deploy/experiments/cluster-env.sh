# Sourced by the experiment scripts: starts a local cluster (coordinator + 2 workers) in
# $out/cluster on a private DDS domain, stops it when the script exits, sets `cluster`
# and `wla3` (the CLI) with the cluster's environment exported, and defines run_job.
# Needs: repo (this checkout), bin (the binaries' folder), out (the experiment folder).
cluster=$out/cluster
domain=${WLA3_DOMAIN:-$((100 + $$ % 100))}
cleanup() { "$repo/deploy/cluster.sh" stop "$cluster" >/dev/null || true; }
trap cleanup EXIT
# Jobs name earlier jobs' artifacts, this folder's data and a SHARED run's by absolute
# path: those are the cluster's data roots (docs/job-spec.md).
"$repo/deploy/cluster.sh" start "$cluster" --workers 2 --domain "$domain" --data-root "$out" \
  ${shared_out:+--data-root "$shared_out"}
"$repo/deploy/cluster.sh" wait "$cluster"
# shellcheck disable=SC1091
source "$cluster/env"
wla3=$bin/wla3

# run_job NAME: submits $out/specs/NAME.yaml once (a rerun of the script follows the job
# already submitted, whose stages resume), waits for it and prints its artifact folder.
run_job() {
  local name=$1 job
  if [[ -f "$out/specs/$name.job" ]]; then
    job=$(cat "$out/specs/$name.job")
  else
    job=$("$wla3" submit "$out/specs/$name.yaml")
    echo "$job" >"$out/specs/$name.job"
  fi
  echo "== $job: $name ==" >&2
  # A watch that lost the coordinator for a while (exit 3: a host too loaded to answer,
  # the job going on) is started again, up to 10 times; any other failure ends the run.
  local rc tries=0
  while :; do
    "$wla3" watch --no-tty "$job" >>"$out/$name.watch.log" 2>&1 && rc=0 || rc=$?
    ((rc == 3 && ++tries <= 10)) || break
    echo "$(basename "$0"): lost the coordinator while watching $job ($name); watching again" >&2
    sleep 5
  done
  ((rc == 0)) ||
    { echo "$(basename "$0"): $job ($name) failed; see $out/$name.watch.log" >&2; exit 1; }
  echo "$cluster/artifacts/$job"
}
