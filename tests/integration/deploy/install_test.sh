#!/usr/bin/env bash
# `cmake --install` into a fresh prefix, then the installed tree on its own: the five
# programs, the DDS profiles they read from the prefix (not the source tree), the job
# specs, recipes and docs; the systemd units with the prefix's paths, checked by
# `systemd-analyze verify`; and a cluster of the installed programs, moved to another
# prefix, running the doctor.
set -uo pipefail
build=${WLA3_BUILD_DIR:?}
repo=${WLA3_REPO_DIR:?}
tmp=$(mktemp -d)
pids=()
cleanup() {
  local p
  for p in "${pids[@]:-}"; do [[ -n $p ]] && kill -TERM "$p" 2>/dev/null; done
  for p in "${pids[@]:-}"; do [[ -n $p ]] && timeout 40 tail --pid="$p" -f /dev/null; done
  rm -rf "$tmp"
}
trap cleanup EXIT
fails=0
fail() { echo "FAIL: $*"; fails=$((fails + 1)); }

prefix=$tmp/prefix
cmake --install "$build" --prefix "$prefix" >"$tmp/install.log" 2>&1 ||
  { echo "FAIL: cmake --install: $(tail -n 5 "$tmp/install.log")"; exit 1; }
for f in bin/wla3 bin/wla3-coordinator bin/wla3-worker bin/wla3-policy bin/wla3-g1sim \
  share/wla3/dds/local.xml share/wla3/dds/lan.xml share/wla3/dds/tcp.xml share/wla3/dds/secure.xml \
  share/wla3/jobs/doctor.yaml share/wla3/slurm/wla3.sbatch share/wla3/security/make-pki \
  share/wla3/systemd/wla3.env share/doc/wla3/deploy.md \
  lib/systemd/system/wla3-coordinator.service lib/systemd/system/wla3-worker@.service \
  lib/systemd/system/wla3-discovery.service; do
  [[ -e $prefix/$f ]] || fail "not installed: $f"
done
# Only the shipped programs: no test or benchmark binary in the prefix.
extra=$(ls "$prefix/bin" | grep -vxE 'wla3|wla3-coordinator|wla3-worker|wla3-policy|wla3-g1sim')
[[ -z $extra ]] || fail "installed beside the programs: $extra"

# The units name the prefix's programs and pass systemd's own check.
grep -q "ExecStart=$prefix/bin/wla3-worker " "$prefix/lib/systemd/system/wla3-worker@.service" ||
  fail "wla3-worker@.service does not start $prefix/bin/wla3-worker"
if command -v systemd-analyze >/dev/null; then
  units=$tmp/units
  mkdir -p "$units"
  cp "$prefix"/lib/systemd/system/wla3-{coordinator,discovery}.service "$units/"
  cp "$prefix/lib/systemd/system/wla3-worker@.service" "$units/wla3-worker@.service"
  (cd "$units" && SYSTEMD_LOG_LEVEL=warning systemd-analyze verify --man=no \
    wla3-coordinator.service wla3-discovery.service wla3-worker@1.service) >"$tmp/verify.log" 2>&1 ||
    fail "systemd-analyze verify: $(cat "$tmp/verify.log")"
  # Everything it says is about the units, not noise from this host's own units.
  grep -E 'wla3-(coordinator|discovery|worker)' "$tmp/verify.log" && fail "systemd-analyze verify warned"
else
  echo "note: no systemd-analyze here; the units were not verified"
fi

# The installed programs read the installed profiles: with the prefix's local.xml broken,
# a participant fails naming that file, while the build tree's programs are unaffected.
mkdir -p "$tmp/broken/bin"
cp "$prefix/bin/wla3" "$tmp/broken/bin/"
cp -a "$prefix/share" "$tmp/broken/"
echo "<not-a-profile" >"$tmp/broken/share/wla3/dds/local.xml"
out=$(env -u WLA3_DDS_DIR WLA3_DOMAIN=0 "$tmp/broken/bin/wla3" --timeout-ms 500 workers 2>&1)
[[ $out == *"$tmp/broken/share/wla3/dds/local.xml"* ]] ||
  fail "an installed program did not read its prefix's profile: $out"

# A cluster of the installed programs, after moving the prefix: the doctor succeeds.
mv "$prefix" "$tmp/moved"
# shellcheck source=deploy/private_domain.sh
source "$repo/deploy/private_domain.sh"
take_private_domain || exit 1
export WLA3_DOMAIN=$domain
unset WLA3_DDS_DIR WLA3_BIN_DIR
bin=$tmp/moved/bin
"$bin/wla3-coordinator" --db "$tmp/jobs.db" --artifacts "$tmp/artifacts" >"$tmp/coordinator.log" 2>&1 &
pids+=($!)
OMP_NUM_THREADS=1 "$bin/wla3-worker" --name installed-1 >"$tmp/worker.log" 2>&1 &
pids=("$!" "${pids[@]}")
job=$("$bin/wla3" --timeout-ms 20000 submit "$tmp/moved/share/wla3/jobs/doctor.yaml" 2>&1) ||
  fail "submit with the installed CLI: $job"
if [[ $job == job-* ]]; then
  timeout 120 "$bin/wla3" watch --no-tty "$job" >"$tmp/watch.log" 2>&1 ||
    fail "the doctor on the installed programs: $(tail -n 5 "$tmp/watch.log" "$tmp/worker.log")"
fi
((fails == 0)) && echo "install: ok"
exit $((fails > 0))
