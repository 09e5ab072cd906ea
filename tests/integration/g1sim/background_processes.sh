# Sourced by the g1sim integration tests that start processes in the background: `pids`
# collects them; on exit they get TERM (so DDS processes unlink their shared memory),
# KILL after 3 s, and $dir (the caller's scratch folder) is removed. fail MESSAGE prints
# it with the tail of every log in $dir and exits 1.
pids=()
cleanup() {
  for p in "${pids[@]}"; do kill "$p" 2> /dev/null; done
  for _ in $(seq 30); do
    alive=0
    for p in "${pids[@]}"; do kill -0 "$p" 2> /dev/null && alive=1; done
    [[ $alive -eq 0 ]] && break
    sleep 0.1
  done
  for p in "${pids[@]}"; do kill -9 "$p" 2> /dev/null; done
  wait 2> /dev/null
  rm -rf "$dir"
}
trap cleanup EXIT
fail() { echo "FAIL: $*"; for f in "$dir"/*.log; do echo "== $f"; tail -20 "$f"; done; exit 1; }
