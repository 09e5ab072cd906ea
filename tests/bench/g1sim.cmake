# g1sim benchmark: run with `tests/bench/run g1sim` (tests/bench/g1sim/run.sh).
