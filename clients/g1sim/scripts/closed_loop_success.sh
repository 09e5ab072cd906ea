#!/usr/bin/env bash
# Closed-loop success over DDS: starts `wla3-g1sim expert-serve` and `wla3-g1sim run` as
# separate processes on a private DDS domain, runs N seeded episodes per task in one
# setting, prints the run's success table, and with --write replaces the table between
# the "closed-loop-success" markers in docs/simulator.md.
#   clients/g1sim/scripts/closed_loop_success.sh [--episodes N] [--setting S] [--blend B]
#       [--rate-hz R] [--min-rate P] [--write]
# WLA3_BIN_DIR (default build/bin) locates wla3-g1sim. Exit 1 if a task is below
# --min-rate (default 90) percent, 2 on a usage error, 3 if the loop itself failed.
set -uo pipefail
repo="$(cd "$(dirname "$0")/../../.." && pwd)"
bin="$(realpath -m "${WLA3_BIN_DIR:-$repo/build/bin}")/wla3-g1sim"
episodes=20 setting=standard blend=latest rate=0 min_rate=90 write=0
while [[ $# -gt 0 ]]; do
  case "$1" in
    --episodes) episodes="$2"; shift 2 ;;
    --setting) setting="$2"; shift 2 ;;
    --blend) blend="$2"; shift 2 ;;
    --rate-hz) rate="$2"; shift 2 ;;
    --min-rate) min_rate="$2"; shift 2 ;;
    --write) write=1; shift ;;
    *) echo "unknown argument $1" >&2; exit 2 ;;
  esac
done
dir="$(mktemp -d)"
source "$repo/deploy/private_domain.sh"
take_private_domain || exit 3
serve=""
cleanup() {
  if [[ -n "$serve" ]]; then
    # TERM first, so the server unlinks its DDS shared memory; KILL after 3 s.
    kill "$serve" 2> /dev/null
    for _ in $(seq 30); do kill -0 "$serve" 2> /dev/null || break; sleep 0.1; done
    kill -9 "$serve" 2> /dev/null
    wait "$serve" 2> /dev/null
  fi
  rm -rf "$dir"
}
trap cleanup EXIT
cd "$dir"  # MuJoCo writes its warning log to the working directory
"$bin" --domain $domain expert-serve > serve.log 2>&1 &
serve=$!
for _ in $(seq 200); do grep -q "expert-serve ready" serve.log && break; sleep 0.1; done
grep -q "expert-serve ready" serve.log || { echo "expert-serve did not start"; cat serve.log; exit 3; }
start=$(date +%s)
"$bin" --domain $domain run --task all --setting "$setting" --episodes "$episodes" --seed 0 \
  --blend "$blend" --rate-hz "$rate" --min-rate "$min_rate" > run.log 2>&1
rc=$?
elapsed=$(( $(date +%s) - start ))
kill -TERM "$serve"; wait "$serve"; serve=""
if [[ $rc -ne 0 && $rc -ne 1 ]]; then echo "run failed ($rc):"; cat run.log; exit 3; fi
table=$(grep "^|" run.log)
counters=$(grep "^chunks " run.log | sed 's/^chunks //')
results=$(grep -c "^result robot" serve.log)
summary="setting $setting, $episodes seeded episodes per task (seeds 0..$((episodes - 1))), \`run --blend $blend --rate-hz $rate\` against \`expert-serve\` in separate processes over DDS (profile local), ${elapsed} s; the policy saw $results episode results on rt/wla3/episode_results"
echo "$table"
echo
echo "$summary"
echo "chunks: $counters"
if [[ $write -eq 1 ]]; then
  python3 - "$repo/docs/simulator.md" "$table" "$summary" <<'PY'
import sys
doc, table, summary = sys.argv[1], sys.argv[2], sys.argv[3]
s = open(doc).read()
begin, end = "<!-- closed-loop-success:begin -->", "<!-- closed-loop-success:end -->"
block = f"{begin}\n{table}\n\n{summary}.\n{end}"
i, j = s.index(begin), s.index(end) + len(end)
open(doc, "w").write(s[:i] + block + s[j:])
PY
fi
[[ $results -eq $(( episodes * 6 )) ]] || { echo "expert-serve saw $results results, want $(( episodes * 6 ))"; exit 3; }
exit $rc
