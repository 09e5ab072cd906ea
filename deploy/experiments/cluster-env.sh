# Sourced by the experiment scripts: starts a local cluster (coordinator + 2 workers) in
# $out/cluster on a private DDS domain, stops it when the script exits, and sets
# `cluster` and `wla3` (the CLI) with the cluster's environment exported.
# Needs: repo (this checkout), bin (the binaries' folder), out (the experiment folder).
cluster=$out/cluster
domain=${WLA3_DOMAIN:-$((100 + $$ % 100))}
cleanup() { "$repo/deploy/cluster.sh" stop "$cluster" >/dev/null || true; }
trap cleanup EXIT
"$repo/deploy/cluster.sh" start "$cluster" --workers 2 --domain "$domain"
"$repo/deploy/cluster.sh" wait "$cluster"
# shellcheck disable=SC1091
source "$cluster/env"
wla3=$bin/wla3
