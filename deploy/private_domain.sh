# Sourced by deploy/cluster.sh and by the g1sim scripts and tests: the shell side of the
# private DDS domain claims of wla3/common/domain_lock.h (flocks on
# /tmp/wla3-UID/domains/<domain>.lock, in a folder private to the user).
#   domain_lock_dir          prints that folder, made mode 0700 if missing; fails with
#                            the reason when it is not this user's private folder
#   take_private_domain      sets $domain to a free domain in 100..229 and keeps its lock
#                            held by this shell (and the children it starts) until it exits
domain_lock_dir() {
  local d
  for d in "/tmp/wla3-$(id -u)" "/tmp/wla3-$(id -u)/domains"; do
    [[ -e $d || -L $d ]] || mkdir -m 0700 "$d" 2> /dev/null || [[ -d $d ]] ||
      { echo "cannot create $d" >&2; return 1; }
    if [[ -L $d || ! -d $d ]]; then echo "$d is not a folder (or is a link); remove it" >&2; return 1; fi
    [[ -O $d ]] || { echo "$d belongs to another user" >&2; return 1; }
    [[ $(stat -c %a "$d") == 700 ]] || { echo "$d has mode $(stat -c %a "$d"): others may change it; chmod 0700 $d" >&2; return 1; }
  done
  echo "/tmp/wla3-$(id -u)/domains"
}
take_private_domain() {
  local dir start d i fd
  dir=$(domain_lock_dir) || return 1
  start=$(( $$ % 130 ))
  for (( i = 0; i < 130; ++i )); do
    d=$(( 100 + (start + i) % 130 ))
    [[ -L $dir/$d.lock ]] && continue
    exec {fd}> "$dir/$d.lock" || continue
    if flock -n "$fd"; then domain=$d; return 0; fi
    exec {fd}>&-
  done
  echo "no free DDS test domain in 100..229 (every lock in $dir is held)" >&2
  return 1
}
