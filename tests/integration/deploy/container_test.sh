#!/usr/bin/env bash
# The image of deploy/container/build-image runs a cluster across containers: a
# discovery server, the coordinator and two workers, each in its own container on a
# podman network of its own (one network namespace each, the `lan` profile through the
# discovery server), and a CLI in a fifth container submits the doctor, which succeeds.
# Skips, saying why, where podman cannot run a container or the image has not been built
# (building it takes minutes and the Debian mirror, so it is a step of its own:
# deploy/container/build-image, docs/deploy.md "Containers").
set -uo pipefail
repo=${WLA3_REPO_DIR:?}
image=${WLA3_IMAGE:-localhost/wla3:dev}
skip() { echo "SKIP: $*"; exit 0; }
command -v podman >/dev/null || skip "podman is not installed (apt-get install podman containernetworking-plugins)"
podman image exists "$image" || skip "no image $image: build it with deploy/container/build-image"
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
# Podman's defaults, or else a configuration of this test's own for hosts whose crun
# refuses the cgroup layout or whose sandbox forbids setting rlimits: runc, cgroupfs and
# no default ulimits (the host's podman configuration is left alone).
runtime=()
if ! podman run --rm --network none "$image" true >"$tmp/default.log" 2>&1; then
  printf '[containers]\ndefault_ulimits = []\n[engine]\ncgroup_manager = "cgroupfs"\n' >"$tmp/containers.conf"
  export CONTAINERS_CONF=$tmp/containers.conf
  runtime=(--runtime runc)
  podman run "${runtime[@]}" --rm --network none "$image" true >"$tmp/runc.log" 2>&1 ||
    skip "podman cannot run a container here: $(tail -n 1 "$tmp/default.log"); with runc and cgroupfs: $(tail -n 1 "$tmp/runc.log")"
  echo "note: podman's defaults fail here ($(tail -n 1 "$tmp/default.log")); running with runc, cgroupfs and no default ulimits"
fi
# shellcheck source=deploy/private_domain.sh
source "$repo/deploy/private_domain.sh"
take_private_domain || exit 1
net=wla3-test-$$
names=()
cleanup() {
  local n
  for n in "${names[@]:-}"; do [[ -n $n ]] && podman rm -f -t 5 "$n" >/dev/null 2>&1; done
  podman network rm -f "$net" >/dev/null 2>&1
  rm -rf "$tmp"
}
trap cleanup EXIT
# A subnet of its own, from the test's domain, so that two runs never share addresses.
subnet=10.$((90 + domain % 100)).$((domain % 250)).0/24
prefix=${subnet%.0/24}
podman network create --subnet "$subnet" "$net" >/dev/null ||
  skip "podman cannot create a network here: $(podman network create --subnet "$subnet" "$net" 2>&1 | tail -n 1)"
# --shm-size: each participant of the lan profile maps a 64 MiB shared-memory segment
# (deploy/dds/lan.xml), and podman's default /dev/shm of 64 MB ends it with SIGBUS.
env=(--shm-size 512m -e "WLA3_DOMAIN=$domain" -e WLA3_DDS_PROFILE=lan -e "WLA3_DISCOVERY_SERVER=$prefix.2:11811")
run() {  # run NAME IP COMMAND...: a detached container on the test's network
  local name=$1-$$ ip=$2; shift 2
  names+=("$name")
  podman run "${runtime[@]}" -d --name "$name" --network "$net" --ip "$ip" "${env[@]}" "$image" "$@" >/dev/null
}
run discovery "$prefix.2" fastdds discovery -i 0 -l "$prefix.2" -p 11811 || { echo "FAIL: discovery container"; exit 1; }
run coordinator "$prefix.3" wla3-coordinator --db /var/lib/wla3/jobs.db --artifacts /var/lib/wla3/artifacts ||
  { echo "FAIL: coordinator container"; exit 1; }
for i in 1 2; do
  run "worker$i" "$prefix.$((3 + i))" env OMP_NUM_THREADS=1 wla3-worker --name "container-$i" ||
    { echo "FAIL: worker container $i"; exit 1; }
done
# The CLI in a container of its own; bounded: the doctor needs both workers, so it also
# shows that each container found the others through the discovery server.
names+=("cli-$$")
out=$(timeout 180 podman run "${runtime[@]}" --name "cli-$$" --network "$net" --ip "$prefix.9" "${env[@]}" "$image" \
  wla3 --timeout-ms 30000 submit --wait --set doctor.world_size=2 /opt/wla3/share/wla3/jobs/doctor.yaml 2>&1)
rc=$?
if [[ $rc != 0 ]]; then
  echo "FAIL: the doctor across containers: exit $rc: $out"
  for n in "${names[@]}"; do echo "== $n"; podman logs --tail 5 "$n" 2>&1; done
  exit 1
fi
[[ $out == *succeeded* ]] || { echo "FAIL: the doctor's output does not say succeeded: $out"; exit 1; }
echo "container cluster: ok"
