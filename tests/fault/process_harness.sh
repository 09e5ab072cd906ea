# Sourced by the fault tests that run real processes from a shell: a scratch folder
# ($dir, the working directory, since MuJoCo writes its warning log there), a private DDS
# domain ($domain), the started processes ($pids, killed -9 on exit) and the helpers
# fail, wait_for, count and field. Needs WLA3_REPO_DIR.
dir="$(mktemp -d)"
source "${WLA3_REPO_DIR:?}/deploy/private_domain.sh"
take_private_domain || exit 1
pids=()
cleanup() {
  for p in "${pids[@]}"; do kill -9 "$p" 2> /dev/null; done
  wait 2> /dev/null
  rm -rf "$dir"
}
trap cleanup EXIT
# fail MESSAGE: prints it and the tail of every log in $dir, then exits 1.
fail() { echo "FAIL: $*"; for f in "$dir"/*.log; do echo "== $f"; tail -20 "$f"; done; exit 1; }
# wait_for FILE TEXT SECONDS: true once FILE holds TEXT, false after SECONDS.
wait_for() {
  for _ in $(seq $(( $3 * 10 ))); do grep -q "$2" "$1" 2> /dev/null && return 0; sleep 0.1; done
  return 1
}
# count NAME FILE: the last NAME=N of FILE (the robot's counters line).
count() { grep -o "$1=[0-9]*" "$2" | tail -1 | cut -d= -f2; }
# field NAME FILE: the word after the last "NAME " of FILE (state_hash, success).
field() { grep -o "$1 [^ ]*" "$2" | tail -1 | cut -d' ' -f2; }
cd "$dir" || exit 1
