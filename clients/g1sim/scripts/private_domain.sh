# Sourced by the g1sim scripts and tests: `take_private_domain` sets $domain to a DDS
# domain in 100..229 that no other test process holds, using the same lock files as
# wla3::testing::UniqueDomain() (/tmp/wla3-test-domains/<domain>.lock, flock). The
# lock stays held by this shell (and the children it starts) until it exits.
take_private_domain() {
  local dir=/tmp/wla3-test-domains start d i fd
  mkdir -p "$dir" && chmod 0777 "$dir" 2> /dev/null
  start=$(( $$ % 130 ))
  for (( i = 0; i < 130; ++i )); do
    d=$(( 100 + (start + i) % 130 ))
    exec {fd}> "$dir/$d.lock" || continue
    if flock -n "$fd"; then domain=$d; return 0; fi
    exec {fd}>&-
  done
  echo "no free DDS test domain in 100..229" >&2
  return 1
}
