#!/usr/bin/env bash
# tests/bench/run policy [--tiny CKPT] [--small CKPT] [--count N]
# Observation -> chunk latency of wla3-policy over DDS on one host (local profile), measured
# by wla3_bench_policy: one G1 observation at a time (three 64x64 rgb8 cameras + depth),
# waiting for the chunk that names it.
#   tiny, small: the GPM at those presets with 10 flow steps (gpm_post checkpoints; env
#                WLA3_GPM_TINY / WLA3_GPM_SMALL or --tiny / --small);
#   zero:        the same loop with the zero-compute policy (no model): the DDS overhead.
# Targets: p99 <= 50 ms at small; DDS overhead <= 1 ms. Last line:
#   p50_ms_small=.. p99_ms_small=.. dds_overhead_ms=..
# A preset without a checkpoint is reported as NA (and says so); the zero-compute run
# needs nothing.
set -uo pipefail
bin="${WLA3_BUILD_DIR:?}/bin"
tiny="${WLA3_GPM_TINY:-}"
small="${WLA3_GPM_SMALL:-}"
count=300
while [[ $# -gt 0 ]]; do
  case "$1" in
    --tiny) tiny="$2"; shift 2 ;;
    --small) small="$2"; shift 2 ;;
    --count) count="$2"; shift 2 ;;
    *) echo "usage: tests/bench/run policy [--tiny CKPT] [--small CKPT] [--count N]" >&2; exit 2 ;;
  esac
done
for b in wla3-policy wla3_bench_policy; do
  [[ -x "$bin/$b" ]] || { echo "policy bench: $bin/$b is not built" >&2; exit 2; }
done
source "${WLA3_REPO_DIR:?}/deploy/private_domain.sh"
take_private_domain || exit 1
dir="$(mktemp -d)"
pid=""
cleanup() { [[ -n "$pid" ]] && kill -9 "$pid" 2> /dev/null; wait 2> /dev/null; rm -rf "$dir"; }
trap cleanup EXIT

# measure LABEL POLICY-ARGS...: prints the bench lines, leaves p50/p99 in $dir/LABEL.
measure() {
  local label="$1"; shift
  "$bin/wla3-policy" --domain "$domain" "$@" > "$dir/$label.policy.log" 2>&1 & pid=$!
  for _ in $(seq 300); do grep -q "wla3-policy ready" "$dir/$label.policy.log" && break; sleep 0.1; done
  if ! grep -q "wla3-policy ready" "$dir/$label.policy.log"; then
    echo "$label: wla3-policy did not start:"; tail -5 "$dir/$label.policy.log"; return 1
  fi
  "$bin/wla3_bench_policy" --domain "$domain" --count "$count" --warmup 20 --label "$label" \
    | tee "$dir/$label.out"
  kill "$pid" 2> /dev/null; wait "$pid" 2> /dev/null; pid=""
}
value() { grep -o "$1=[0-9.]*" "$dir/$2.out" 2> /dev/null | tail -1 | cut -d= -f2; }

echo "host: $(nproc) cores, $(uname -r); Fast DDS local profile (SHM + UDP loopback)"
measure zero --policy zero
for preset in tiny small; do
  ckpt="$tiny"; [[ $preset == small ]] && ckpt="$small"
  if [[ -n "$ckpt" && -f "$ckpt" ]]; then
    measure "$preset" --checkpoint "$ckpt" --flow-steps 10
  else
    echo "$preset: NA (no gpm_post checkpoint at the $preset preset: pass --$preset CKPT or set WLA3_GPM_${preset^^})"
  fi
done
p50s="$(value small_p50_ms small)"; p99s="$(value small_p99_ms small)"
over="$(value zero_p50_ms zero)"
echo "p50_ms_small=${p50s:-NA} p99_ms_small=${p99s:-NA} dds_overhead_ms=${over:-NA}"
