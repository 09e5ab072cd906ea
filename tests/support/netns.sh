#!/usr/bin/env bash
# Network namespaces as stand-in hosts for multi-host tests (PLATFORM.md: participants
# in different namespaces count as different hosts: no shared memory, real UDP).
#
#   netns.sh check                      exit 0 if namespaces can be made here, else 77
#                                       with the reason on stderr (tests then skip)
#   netns.sh up PREFIX SUBNET N         N hosts PREFIX-h0..h(N-1), each with lo up and
#                                       a veth to a bridge in namespace PREFIX-br;
#                                       host i gets 10.231.SUBNET.(i+1)/24
#   netns.sh down PREFIX                removes every namespace PREFIX-* (idempotent)
#   netns.sh addr SUBNET I              prints host I's address
#
# Only namespaces and addresses the calling test names are touched: the root namespace
# gets nothing (the bridge lives in its own namespace). PREFIX: [a-z0-9-]{1,10};
# SUBNET: 0..255 (pick one per test, e.g. from its DDS domain).
set -euo pipefail

die() { echo "netns.sh: $*" >&2; exit 2; }
IP=$(command -v ip || true)

check_prefix() { [[ "$1" =~ ^[a-z0-9-]{1,10}$ ]] || die "bad prefix '$1' (rule: [a-z0-9-]{1,10})"; }

cmd=${1:-}
case "$cmd" in
  check)
    if [[ -z "$IP" ]]; then echo "netns.sh: 'ip' (iproute2) is not installed" >&2; exit 77; fi
    probe="wla3chk-$$"
    if ! "$IP" netns add "$probe" 2>/tmp/wla3-netns-check.$$; then
      echo "netns.sh: cannot create network namespaces here: $(cat /tmp/wla3-netns-check.$$)" >&2
      rm -f /tmp/wla3-netns-check.$$
      exit 77
    fi
    rm -f /tmp/wla3-netns-check.$$
    if ! "$IP" netns exec "$probe" "$IP" link set lo up 2>/dev/null; then
      "$IP" netns del "$probe" 2>/dev/null || true
      echo "netns.sh: namespaces can be made but not entered (no CAP_SYS_ADMIN?)" >&2
      exit 77
    fi
    "$IP" netns del "$probe"
    ;;
  up)
    [[ $# -eq 4 ]] || die "usage: netns.sh up PREFIX SUBNET N"
    prefix=$2; subnet=$3; n=$4
    check_prefix "$prefix"
    [[ "$subnet" =~ ^[0-9]+$ && $subnet -le 255 ]] || die "bad subnet '$subnet' (rule: 0..255)"
    [[ "$n" =~ ^[0-9]+$ && $n -ge 1 && $n -le 16 ]] || die "bad host count '$n' (rule: 1..16)"
    "$0" down "$prefix"
    br="$prefix-br"
    "$IP" netns add "$br"
    "$IP" -n "$br" link add br0 type bridge
    "$IP" -n "$br" link set br0 up
    "$IP" -n "$br" link set lo up
    for ((i = 0; i < n; i++)); do
      host="$prefix-h$i"
      "$IP" netns add "$host"
      "$IP" -n "$host" link set lo up
      # Create the pair inside the host namespace, then move the bridge end over.
      "$IP" -n "$host" link add eth0 type veth peer name "p$i"
      "$IP" -n "$host" link set "p$i" netns "$br"
      "$IP" -n "$br" link set "p$i" master br0
      "$IP" -n "$br" link set "p$i" up
      "$IP" -n "$host" addr add "10.231.$subnet.$((i + 1))/24" dev eth0
      "$IP" -n "$host" link set eth0 up
      # Multicast (SPDP without a discovery server) needs a route on the interface.
      "$IP" -n "$host" route add 224.0.0.0/4 dev eth0 2>/dev/null || true
      echo "$host 10.231.$subnet.$((i + 1))"
    done
    ;;
  down)
    [[ $# -eq 2 ]] || die "usage: netns.sh down PREFIX"
    prefix=$2
    check_prefix "$prefix"
    for ns in $("$IP" netns list 2>/dev/null | awk '{print $1}'); do
      if [[ "$ns" == "$prefix-"* ]]; then
        # Stray processes keep a namespace's veth alive; the test reaps its own first.
        "$IP" netns del "$ns" 2>/dev/null || true
      fi
    done
    ;;
  addr)
    [[ $# -eq 3 ]] || die "usage: netns.sh addr SUBNET I"
    echo "10.231.$2.$(($3 + 1))"
    ;;
  *)
    die "usage: netns.sh check | up PREFIX SUBNET N | down PREFIX | addr SUBNET I"
    ;;
esac
