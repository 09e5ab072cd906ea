#!/usr/bin/env bash
# include_cycles.py on small trees: it passes a tree without cycles (a pimpl pair x and
# x_impl that include each other counts as one module), and fails, naming the modules
# and an include that closes the loop, on a cycle through three modules and on a stage
# that includes a DDS header.
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
tmp="$(mktemp -d)"
trap 'rm -rf "$tmp"' EXIT
fail() { echo "FAIL: $*"; exit 1; }
put() { mkdir -p "$(dirname "$tmp/$1")"; printf '%s\n' "${@:2}" > "$tmp/$1"; }

# A clean tree: a -> b, and the pimpl pair b / b_impl.
put core/lib/include/wla3/lib/a.h '#include "wla3/lib/b.h"'
put core/lib/src/a.cc '#include "wla3/lib/a.h"'
put core/lib/include/wla3/lib/b.h '#pragma once'
put core/lib/src/b.cc '#include "wla3/lib/b.h"' '#include "b_impl.h"'
put core/lib/src/b_impl.h '#include "wla3/lib/b.h"'
out="$(python3 "$here/include_cycles.py" "$tmp")" || fail "a tree without cycles was refused: $out"
grep -q "cycles=0 layer_breaches=0" <<<"$out" || fail "no clean summary: $out"

# A cycle: b's source includes c, c includes a's header, and a includes b.
put core/lib/src/b.cc '#include "wla3/lib/b.h"' '#include "c.h"'
put core/lib/src/c.h '#include "wla3/lib/a.h"'
if out="$(python3 "$here/include_cycles.py" "$tmp")"; then fail "a cycle passed: $out"; fi
grep -q "include cycle among 3 modules: core/lib:a, core/lib:b, core/lib:c" <<<"$out" ||
  fail "the cycle was not named: $out"
grep -q 'core/lib/src/c.h includes "wla3/lib/a.h"' <<<"$out" || fail "no closing include: $out"

# A stage that includes a DDS header.
put core/lib/src/b.cc '#include "wla3/lib/b.h"'
put core/stages/src/s.cc '#include "wla3/dds/participant.h"'
if out="$(python3 "$here/include_cycles.py" "$tmp")"; then fail "a DDS include in a stage passed"; fi
grep -q "core/stages/src/s.cc includes wla3/dds/participant.h" <<<"$out" ||
  fail "the breach was not named: $out"
echo PASS
