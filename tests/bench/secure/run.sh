#!/usr/bin/env bash
# tests/bench/run secure — what the secure profile costs against the plain one, side by
# side in one run, with a fresh bundle from deploy/security/make-pki:
#  - the collective across hosts: 2 ranks in 2 network namespaces whose links are shaped
#    to 1 Gbit/s (the collective benchmark's netns setup), Fast DDS over UDP, ring
#    allreduce of 4, 16 and 64 MiB; plain, then secure (identities worker-1, worker-2)
#    with the collective's wla3c/* topics signed (the default governance) and with them
#    encrypted (make-pki --encrypt-collective), to choose the default by its cost;
#  - the policy's observation -> chunk round trip (wla3_bench_policy, one request at a
#    time): zero-compute and the small GPM (an untrained gpm_post checkpoint, 10 flow
#    steps), on the local profile (shared memory, as the secure profile uses on one host) and
#    on the secure one (policy-1 and robot-1).
# Medians of BENCH_REPEATS (3) runs each. Goal: at least 0.8 of plain busbw, p99 at most
# 1.2x plain. Last line (secure: the default governance):
#   busbw_secure_over_plain_16MiB=.. busbw_encrypted_over_plain_16MiB=.. p99_secure_over_plain=..
set -uo pipefail
bin="${WLA3_BUILD_DIR:?}/bin"
repo="${WLA3_REPO_DIR:?}"
repeats="${BENCH_REPEATS:-3}"
count="${BENCH_COUNT:-300}"
for b in wla3 wla3_bench_allreduce wla3-policy wla3_bench_policy wla3_make_gpm_checkpoint; do
  [[ -x "$bin/$b" ]] || { echo "secure bench: $bin/$b is not built" >&2; exit 2; }
done
work="$(mktemp -d /tmp/wla3-bench-secure.XXXXXX)"
pids=()
source "$repo/tests/bench/collective/netns.sh"
source "$repo/deploy/private_domain.sh"
cleanup() {
  for p in "${pids[@]:-}"; do [[ -n "$p" ]] && kill -9 "$p" 2> /dev/null; done
  wait 2> /dev/null
  netns_cleanup
  [[ -n "${BENCH_KEEP:-}" ]] && echo "kept $work" >&2 || rm -rf "$work"
}
trap cleanup EXIT
take_private_domain || exit 1
pki="$work/pki"
WLA3_BIN_DIR="$bin" "$repo/deploy/security/make-pki" "$pki" --workers 2 --policies 1 --robots 1 \
  --clis 0 > "$work/pki.log" 2>&1 || { echo "secure bench: make-pki failed: $(tail -3 "$work/pki.log")" >&2; exit 1; }
WLA3_BIN_DIR="$bin" "$repo/deploy/security/make-pki" "$work/pki-encrypted" --workers 2 --policies 0 \
  --robots 0 --clis 0 --encrypt-collective > "$work/pki-encrypted.log" 2>&1 ||
  { echo "secure bench: make-pki --encrypt-collective failed: $(tail -3 "$work/pki-encrypted.log")" >&2; exit 1; }
median() { sort -g | awk '{v[NR]=$1} END{if (NR) print v[int((NR+1)/2)]; else print "NA"}'; }
field() { grep -o "size_bytes=$2 .*" "$1" | grep -o "busbw_GBps=[0-9.]*" | cut -d= -f2; }
ratio() { awk -v a="$1" -v b="$2" 'BEGIN{if (a == "NA" || b == "NA" || b == 0) print "NA"; else printf "%.3f", a/b}'; }

# 1. The collective across two network namespaces.
sizes="4194304,16777216,67108864"
declare -A busbw
if netns_pair "$$"; then
  # allreduce KIND REPEAT: one run of both ranks; rank 0's lines in $work/KIND.REPEAT.
  allreduce() {
    local kind=$1 rep=$2 sec0=() sec1=() p1
    local bundle=$pki
    [[ $kind == encrypted ]] && bundle=$work/pki-encrypted
    if [[ $kind != plain ]]; then
      sec0=(--security-dir "$bundle" --identity worker-1)
      sec1=(--security-dir "$bundle" --identity worker-2)
    fi
    ip netns exec "${ns_name[1]}" "$bin/wla3_bench_allreduce" --rank 1 --world 2 --domain "$domain" \
      --mode net --interfaces "${ns_addr[1]}" --sizes "$sizes" --seconds 1 "${sec1[@]}" \
      > /dev/null 2> "$work/$kind.$rep.err1" & p1=$!; pids+=($p1)
    ip netns exec "${ns_name[0]}" "$bin/wla3_bench_allreduce" --rank 0 --world 2 --domain "$domain" \
      --mode net --interfaces "${ns_addr[0]}" --sizes "$sizes" --seconds 1 "${sec0[@]}" \
      > "$work/$kind.$rep" 2> "$work/$kind.$rep.err0" || echo "secure bench: $kind allreduce failed: $(head -3 "$work/$kind.$rep.err0")" >&2
    wait "$p1" 2> /dev/null
  }
  for rep in $(seq "$repeats"); do
    for kind in plain secure encrypted; do allreduce "$kind" "$rep"; done
  done
  mbps() { awk -v b="$1" 'BEGIN{if (b == "NA") print "NA"; else printf "%.1f", b*1000}'; }
  echo "# collective: 2 ranks in 2 network namespaces, links shaped to 1 Gbit/s, ring allreduce;"
  echo "# busbw MB/s (medians of $repeats), signed = the default governance, encrypted = --encrypt-collective"
  printf '%-10s %10s %10s %10s %14s %17s\n' size plain signed encrypted signed/plain encrypted/plain
  for size in ${sizes//,/ }; do
    for kind in plain secure encrypted; do
      busbw[$kind.$size]=$(for rep in $(seq "$repeats"); do field "$work/$kind.$rep" "$size"; done | median)
    done
    printf '%-10s %10s %10s %10s %14s %17s\n' "$size" "$(mbps "${busbw[plain.$size]}")" \
      "$(mbps "${busbw[secure.$size]}")" "$(mbps "${busbw[encrypted.$size]}")" \
      "$(ratio "${busbw[secure.$size]}" "${busbw[plain.$size]}")" \
      "$(ratio "${busbw[encrypted.$size]}" "${busbw[plain.$size]}")"
  done
else
  echo "# network namespaces not permitted here: the collective figures are skipped"
fi

# 2. The policy's round trip.
"$bin/wla3_make_gpm_checkpoint" --preset small --out "$work/small.ckpt" > "$work/ckpt.log" 2>&1 ||
  { echo "secure bench: no small checkpoint: $(tail -3 "$work/ckpt.log")" >&2; exit 1; }
# policy KIND LABEL REPEAT POLICY-ARGS...: one wla3_bench_policy run; its lines in $work/LABEL.KIND.REPEAT.
policy() {
  local kind=$1 label=$2 rep=$3 env=() p
  shift 3
  env=(WLA3_DDS_PROFILE=local)
  [[ $kind == secure ]] && env=(WLA3_DDS_PROFILE=secure WLA3_SECURITY_DIR="$pki")
  env "${env[@]}" WLA3_IDENTITY=policy-1 "$bin/wla3-policy" --domain "$domain" "$@" \
    > "$work/$label.$kind.$rep.policy" 2>&1 & p=$!; pids+=($p)
  for _ in $(seq 300); do grep -q "wla3-policy ready" "$work/$label.$kind.$rep.policy" && break; sleep 0.1; done
  env "${env[@]}" WLA3_IDENTITY=robot-1 "$bin/wla3_bench_policy" --domain "$domain" --count "$count" \
    --warmup 20 --label "$label" > "$work/$label.$kind.$rep" 2>&1 ||
    echo "secure bench: $kind $label policy run failed: $(tail -3 "$work/$label.$kind.$rep")" >&2
  kill "$p" 2> /dev/null; wait "$p" 2> /dev/null
}
value() { grep -o "$1=[0-9.]*" "$2" 2> /dev/null | tail -1 | cut -d= -f2; }
declare -A lat
for rep in $(seq "$repeats"); do
  for kind in plain secure; do
    policy "$kind" zero "$rep" --policy zero
    policy "$kind" small "$rep" --checkpoint "$work/small.ckpt" --flow-steps 10
  done
done
echo
echo "# policy round trip, ms (plain: the local profile; both carry it over shared memory on one host)"
printf '%-6s %-4s %10s %10s %8s\n' policy pct plain secure ratio
for label in zero small; do
  for q in p50 p99; do
    for kind in plain secure; do
      lat[$label.$q.$kind]=$(for rep in $(seq "$repeats"); do value "${label}_${q}_ms" "$work/$label.$kind.$rep"; done | median)
    done
    printf '%-6s %-4s %10s %10s %8s\n' "$label" "$q" "${lat[$label.$q.plain]}" "${lat[$label.$q.secure]}" \
      "$(ratio "${lat[$label.$q.secure]}" "${lat[$label.$q.plain]}")"
  done
done
echo "busbw_secure_over_plain_16MiB=$(ratio "${busbw[secure.16777216]:-NA}" "${busbw[plain.16777216]:-NA}")" \
  "busbw_encrypted_over_plain_16MiB=$(ratio "${busbw[encrypted.16777216]:-NA}" "${busbw[plain.16777216]:-NA}")" \
  "p99_secure_over_plain=$(ratio "${lat[small.p99.secure]}" "${lat[small.p99.plain]}")"
