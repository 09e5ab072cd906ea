#!/usr/bin/env bash
# A local wla3 cluster: one coordinator and N workers on this machine, on one DDS domain,
# with their database, artifacts, logs and pid files in one folder.
#
#   deploy/cluster.sh start DIR [--workers N] [--domain D] [--profile P] [--http HOST:PORT]
#                               [--secure PKI_DIR] [--data-root DIR]...
#                                       (--http: the coordinator's dashboard, JSON API and
#                                       /metrics; port 0 picks one, named in coordinator.log)
#                                       (--data-root: a folder whose files job specs may
#                                       name by absolute path, for the coordinator and
#                                       every worker; repeatable; docs/job-spec.md)
#                                       (--secure: the secure profile on the bundle in
#                                       PKI_DIR, made there by deploy/security/make-pki if
#                                       it has no identity for a worker; the workers are
#                                       named worker-1..N after their identities, the CLI
#                                       of `env` is cli-1)
#   deploy/cluster.sh wait DIR          until every worker is listed idle (bounded, 60 s)
#   deploy/cluster.sh stop DIR          SIGTERM (workers drain, then the coordinator);
#                                       SIGKILL after a bound; idempotent
#   deploy/cluster.sh env DIR           prints the environment the CLI needs: eval it
#
# Binaries come from $WLA3_BIN_DIR (default: build/bin of this checkout).
set -euo pipefail

repo=$(cd "$(dirname "$0")/.." && pwd)
bin=${WLA3_BIN_DIR:-$repo/build/bin}
usage() { echo "usage: deploy/cluster.sh start|wait|stop|env DIR [--workers N] [--domain D] [--profile P] [--http HOST:PORT] [--secure PKI_DIR] [--data-root DIR]..." >&2; exit 2; }

[[ $# -ge 2 ]] || usage
cmd=$1; dir=$2; shift 2
workers=2; domain=${WLA3_DOMAIN:-0}; profile=${WLA3_DDS_PROFILE:-local}; http=(); pki=; roots=()
while [[ $# -gt 0 ]]; do
  case "$1" in
    --workers) workers=$2; shift 2 ;;
    --domain) domain=$2; shift 2 ;;
    --profile) profile=$2; shift 2 ;;
    --http) http=(--http "$2"); shift 2 ;;
    --secure) pki=$2; profile=secure; shift 2 ;;
    --data-root) roots+=(--data-root "$(realpath "$2")"); shift 2 ;;
    *) usage ;;
  esac
done

# Waits up to $2 seconds for pid $1 to exit; returns 1 if it is still there.
wait_pid() {
  local pid=$1 limit=$2 i
  for ((i = 0; i < limit * 10; i++)); do
    kill -0 "$pid" 2>/dev/null || return 0
    sleep 0.1
  done
  return 1
}

case "$cmd" in
  start)
    for b in wla3 wla3-coordinator wla3-worker; do
      [[ -x "$bin/$b" ]] || { echo "cluster.sh: $bin/$b is missing: build first (cmake --build --preset dev)" >&2; exit 1; }
    done
    mkdir -p "$dir/logs" "$dir/run"
    if [[ -f "$dir/run/coordinator.pid" ]] && kill -0 "$(cat "$dir/run/coordinator.pid")" 2>/dev/null; then
      echo "cluster.sh: a cluster is already running in $dir" >&2; exit 1
    fi
    prefix=w
    if [[ -n $pki ]]; then
      if [[ ! -f $pki/identities/worker-$workers/cert.pem ]]; then
        WLA3_BIN_DIR=$bin "$repo/deploy/security/make-pki" "$pki" --workers "$workers" >/dev/null
      fi
      pki=$(cd "$pki" && pwd)
      "$bin/wla3" security check "$pki" >/dev/null || exit 1
      prefix=worker-
    fi
    cat > "$dir/env" <<ENV
export WLA3_DOMAIN=$domain
export WLA3_DDS_PROFILE=$profile
export WLA3_BIN_DIR=$bin
ENV
    [[ -z $pki ]] || printf 'export WLA3_SECURITY_DIR=%s\nexport WLA3_IDENTITY=cli-1\n' "$pki" >> "$dir/env"
    export WLA3_DOMAIN=$domain WLA3_DDS_PROFILE=$profile
    [[ -z $pki ]] || export WLA3_SECURITY_DIR=$pki
    # The domain is claimed in the registry of private domains that the tests and the
    # eval stage also use (deploy/private_domain.sh): an flock on D.lock in the user's
    # private claims folder, held by the cluster's processes (they inherit the
    # descriptor) while any runs. So no test's participants join this cluster's domain,
    # and no second cluster starts on it: a status request would otherwise be answered
    # by the other coordinator.
    # shellcheck source=deploy/private_domain.sh
    source "$repo/deploy/private_domain.sh"
    locks=$(domain_lock_dir) || { echo "cluster.sh: cannot claim DDS domain $domain" >&2; exit 1; }
    [[ ! -L $locks/$domain.lock ]] || { echo "cluster.sh: $locks/$domain.lock is a link; remove it" >&2; exit 1; }
    exec {lock_fd}>>"$locks/$domain.lock"
    if ! flock -n "$lock_fd"; then
      echo "cluster.sh: DDS domain $domain is in use by a running wla3 test or cluster" \
           "($locks/$domain.lock is locked); choose another with --domain" >&2
      exit 1
    fi
    WLA3_IDENTITY=coordinator "$bin/wla3-coordinator" --db "$dir/jobs.db" \
      --artifacts "$dir/artifacts" "${http[@]}" "${roots[@]}" >"$dir/logs/coordinator.log" 2>&1 &
    echo $! >"$dir/run/coordinator.pid"
    # Each worker's compute core gets its share of this host's cores: two workers with
    # two threads each on two cores wait at every op's barrier for a descheduled thread,
    # which made a training step several times slower than one thread each.
    threads=${OMP_NUM_THREADS:-$(( $(nproc) / workers > 0 ? $(nproc) / workers : 1 ))}
    for ((i = 1; i <= workers; i++)); do
      OMP_NUM_THREADS=$threads WLA3_IDENTITY=$prefix$i "$bin/wla3-worker" --name "$prefix$i" \
        "${roots[@]}" >"$dir/logs/$prefix$i.log" 2>&1 &
      echo $! >"$dir/run/$prefix$i.pid"
    done
    exec {lock_fd}>&-  # the processes keep the lock; this shell's copy goes
    echo "cluster: coordinator + $workers workers ($threads compute threads each) on DDS domain $domain ($profile profile); logs in $dir/logs"
    ;;
  wait)
    # shellcheck disable=SC1091
    source "$dir/env"
    n=$(ls "$dir/run" | grep -c '^w.*\.pid$' || true)
    for ((i = 0; i < 120; i++)); do
      # Ready is registered: idle, or already busy with an attempt that a restarted
      # cluster hands back to it.
      up=$("$WLA3_BIN_DIR/wla3" --json --timeout-ms 3000 workers 2>/dev/null |
           grep -Eo '"state": *"(idle|busy)"' | wc -l || true)
      if [[ "$up" -ge "$n" ]]; then echo "cluster: $n workers ready"; exit 0; fi
      sleep 0.5
    done
    echo "cluster.sh: workers did not all come up within 60 s; see $dir/logs" >&2
    exit 1
    ;;
  stop)
    [[ -d "$dir/run" ]] || exit 0
    # Workers first (they drain and hand back what they run), then the coordinator.
    for f in "$dir"/run/w*.pid "$dir/run/coordinator.pid"; do
      [[ -f "$f" ]] || continue
      pid=$(cat "$f")
      if kill -0 "$pid" 2>/dev/null; then
        kill -TERM "$pid" 2>/dev/null || true
        if ! wait_pid "$pid" 35; then
          echo "cluster.sh: $(basename "$f" .pid) did not stop within 35 s; killing it" >&2
          kill -KILL "$pid" 2>/dev/null || true
        fi
      fi
      rm -f "$f"
    done
    echo "cluster: stopped"
    ;;
  env)
    cat "$dir/env"
    ;;
  *) usage ;;
esac
