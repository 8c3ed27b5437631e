#!/bin/sh
# tools/bench.sh: the benchmarks of `make bench` (not part of the tests).
#   BUILD=dir tools/bench.sh [reps]
# 1. dbw-bench-ctl: per-step timing of LGPC (unconstrained, constrained with
#    active constraints, delay compensation), E-SSPC, dynamic GPC and the J2
#    designs; writes the constrained LGPC QP to $BUILD/bench/lgpc_qp.json.
# 2. tools/bench_osqp.py: the same QP solved by OSQP (Python package from the
#    pinned venv), solutions compared, time ratios printed.
set -eu
BUILD=${BUILD:-build}
reps=${1:-20000}
top=$(cd "$(dirname "$0")/.." && pwd)
cd "$top"
out=$BUILD/bench
mkdir -p "$out"
"$BUILD/bin/dbw-bench-ctl" --reps "$reps" --json "$out/lgpc_qp.json" | tee "$out/ctl.txt"
"$BUILD/venv/bin/python" tools/bench_osqp.py "$out/lgpc_qp.json" 200 | tee "$out/osqp.txt"
