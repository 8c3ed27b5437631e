#!/bin/sh
# tools/bench.sh: the benchmarks of `make bench` (not part of the tests).
#   BUILD=dir tools/bench.sh [reps]
# 1. dbw-bench-ctl: per-step timing of LGPC (unconstrained, constrained with
#    active constraints, delay compensation), E-SSPC, dynamic GPC and the J2
#    designs; writes the constrained LGPC QP to $BUILD/bench/lgpc_qp.json.
# 2. tools/bench_osqp.py: the same QP solved by OSQP (Python package from the
#    pinned venv), solutions compared, time ratios printed.
# 3. If valgrind is installed: instructions per step (callgrind, collected
#    inside the step function only), the machine-independent cost measure.
# 4. tools/bench-rt.sh (BENCH_RT=0 leaves it out): in one hil/vm boot, each
#    task's release latency as a ratio to cyclictest's, and the heap
#    allocations per thread after READY=1; exit 1 when a real-time thread
#    (periodic task, canrx, cantx, the server) allocated (or the step could
#    not run).
set -eu
BUILD=${BUILD:-build}
reps=${1:-20000}
top=$(cd "$(dirname "$0")/.." && pwd)
cd "$top"
out=$BUILD/bench
mkdir -p "$out"
bin=$BUILD/bin/dbw-bench-ctl
"$bin" --reps "$reps" --json "$out/lgpc_qp.json" | tee "$out/ctl.txt"
"$BUILD/venv/bin/python" tools/bench_osqp.py "$out/lgpc_qp.json" 200 | tee "$out/osqp.txt"

if command -v valgrind >/dev/null 2>&1; then
    n=200
    echo
    echo "# instructions per step (valgrind callgrind, $n steps, N2 = Nu = 30; dynamic GPC N2 = [10 10], Nu = 10)"
    printf '| %-34s | %14s | %s\n' "step" "instructions" "flops counted by the step"
    echo "|------------------------------------|----------------|------"
    for case in lgpc-unc:ctl_lgpc_step lgpc-con:ctl_lgpc_step essp-unc:ctl_essp_step \
                essp-con:ctl_essp_step dyn:ctl_dyn_step; do
        name=${case%%:*}
        fn=${case#*:}
        cg=$out/callgrind.$name
        info=$(valgrind --tool=callgrind --toggle-collect="$fn" --callgrind-out-file="$cg" \
                   "$bin" --only "$name" --reps "$n" 2>/dev/null)
        ir=$(sed -n 's/^totals: *\([0-9]*\).*/\1/p; s/^summary: *\([0-9]*\).*/\1/p' "$cg" | head -n 1)
        printf '| %-34s | %14d | %s\n' "$name" $((ir / n)) "$info"
    done
fi

if [ "${BENCH_RT:-1}" = 1 ]; then
    rc=0
    BUILD=$BUILD tools/bench-rt.sh >"$out/rt.txt" 2>&1 || rc=$?
    grep -v '^hil/run: \|^hil/vm: ' "$out/rt.txt" || true
    [ $rc -eq 0 ] || { echo "bench: tools/bench-rt.sh failed (exit $rc; $out/rt.txt)" >&2; exit $rc; }
fi
