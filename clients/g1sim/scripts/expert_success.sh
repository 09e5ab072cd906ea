#!/usr/bin/env bash
# Expert success rate per task: records N seeded scripted-expert episodes per task in
# one setting (default: 50, standard) with wla3-g1sim record, checks every file with
# wla3-g1sim inspect, and prints a Markdown table. With --write it also replaces the
# table between the "expert-success" markers in docs/simulator.md.
#   clients/g1sim/scripts/expert_success.sh [--episodes N] [--setting S] [--jobs J] [--write]
# WLA3_BIN_DIR (default build/bin) locates wla3-g1sim. Exit 1 if any episode fails
# inspect or a task is below --min-rate (default 95).
set -euo pipefail
repo="$(cd "$(dirname "$0")/../../.." && pwd)"
bin="${WLA3_BIN_DIR:-$repo/build/bin}/wla3-g1sim"
episodes=50 setting=standard jobs=2 write=0 min_rate=95
while [[ $# -gt 0 ]]; do
  case "$1" in
    --episodes) episodes="$2"; shift 2 ;;
    --setting) setting="$2"; shift 2 ;;
    --jobs) jobs="$2"; shift 2 ;;
    --min-rate) min_rate="$2"; shift 2 ;;
    --write) write=1; shift ;;
    *) echo "unknown argument $1" >&2; exit 2 ;;
  esac
done
out="$(mktemp -d)"
trap 'rm -rf "$out"' EXIT
start=$(date +%s)
"$bin" record --task all --setting "$setting" --family g1 --episodes "$episodes" --seed 0 \
  --jobs "$jobs" --out "$out" > "$out/record.log" || true
elapsed=$(( $(date +%s) - start ))
inspect_fail=0
"$bin" inspect "$out"/*.h5 > "$out/inspect.log" || inspect_fail=1
invalid=$(grep -c ": INVALID:" "$out/inspect.log" || true)
table="| task | episodes | successes | success rate | passed inspect |
| --- | --- | --- | --- | --- |"
status=0
for task in eraser charger pencil_case stapler book trash; do
  n=$(grep -c "task $task setting" "$out/record.log" || true)
  ok=$(grep "task $task setting" "$out/record.log" | grep -c "success 1" || true)
  bad=$(grep "/${task}_${setting}_" "$out/inspect.log" | grep -c ": INVALID:" || true)
  rate=$(awk -v a="$ok" -v b="$n" 'BEGIN { printf "%.1f", b ? 100 * a / b : 0 }')
  table+=$'\n'"| $task | $n | $ok | $rate% | $((n - bad))/$n |"
  if awk -v r="$rate" -v m="$min_rate" 'BEGIN { exit !(r < m) }'; then status=1; fi
  [[ "$n" -eq "$episodes" ]] || status=1
done
summary="setting $setting, $episodes seeded episodes per task (seeds 0..$((episodes - 1))), 64×64 cameras with depth, recorded with --jobs $jobs in ${elapsed} s; $invalid files failed inspect"
echo "$table"
echo
echo "$summary"
if [[ $write -eq 1 ]]; then
  doc="$repo/docs/simulator.md"
  python3 - "$doc" "$table" "$summary" "$*" <<'PY'
import sys
doc, table, summary = sys.argv[1], sys.argv[2], sys.argv[3]
s = open(doc).read()
begin, end = "<!-- expert-success:begin -->", "<!-- expert-success:end -->"
block = f"{begin}\n{table}\n\n{summary}.\n{end}"
i, j = s.index(begin), s.index(end) + len(end)
open(doc, "w").write(s[:i] + block + s[j:])
PY
fi
[[ $inspect_fail -eq 0 && $invalid -eq 0 ]] || status=1
exit $status
