#!/bin/sh
# tools/bench-rt.sh: make bench's real-time step (issue 15), in one hil/vm boot:
#   BUILD=dir tools/bench-rt.sh
# 1. the peer: cyclictest (rt-tests) alone for BENCH_RT_PEER_S seconds (default
#    30), one thread on the daemon's CPU (the VM's last), SCHED_FIFO 46 (above
#    every daemon thread), a 5 ms interval, memory locked; its latency
#    histogram (1 us bins up to 100 ms, overflows counted);
# 2. then hil/run's phase 1 of BENCH_RT_SCENARIO (default exp2-s-path-r10)
#    with the daemon under the heap counter (LD_PRELOAD
#    $BUILD/lib/dbw-alloc-count.so, tests/alloc_count_preload.c): every
#    allocation after READY=1, per thread; the same cyclictest runs beside it
#    for the whole run (the peer under the same load);
# 3. on the host, tools/bench_rt.py: each task's release latency (start minus
#    release, the daemon's own exit table: rel_p50, rel_p99, rel_max) as a ratio to the
#    peer's p99 and max beside it (and the p99 ratio to the peer alone), and
#    the allocation table; its figures also as rows of tools/bench_table.py
#    in $BUILD/bench/rows/rt.tsv (make bench's one table);
#    exit 1 when a real-time thread of the daemon (a periodic task, canrx,
#    cantx, the aperiodic server dbw-server) allocated after READY; the
#    server's count is also reported on its own line.
# DBW_ALLOC_TRACE=NAME[,NAME]: backtraces of those threads' allocations in
# run/gw.err (tests/alloc_count_preload.c), to find an allocation the table shows.
# Files: $BUILD/bench/rt/{cyclictest.hist,cyclictest.out,run/,alloc.txt via run/},
# $BUILD/bench/rows/rt.tsv.
set -eu
BUILD=${BUILD:-build}
top=$(cd "$(dirname "$0")/.." && pwd)
cd "$top"
out=$BUILD/bench/rt
scn=${BENCH_RT_SCENARIO:-exp2-s-path-r10}
peer_s=${BENCH_RT_PEER_S:-30}

if [ "${1:-}" = --inside ]; then
    cpu=$(($(nproc) - 1))
    echo "bench-rt: peer: cyclictest on CPU $cpu, SCHED_FIFO 46, 5 ms interval, ${peer_s} s"
    rc=0
    cyclictest -m -q -a "$cpu" -t 1 -p 46 -i 5000 -D "$peer_s" -h 100000 \
        --histfile="$out/cyclictest.hist" >"$out/cyclictest.out" 2>&1 || rc=$?
    [ $rc -eq 0 ] || echo "bench-rt: cyclictest failed (exit $rc): $(tail -n 1 "$out/cyclictest.out")"
    echo "bench-rt: $scn under the heap counter (hil/run phase 1), the peer again beside it"
    cyclictest -m -q -a "$cpu" -t 1 -p 46 -i 5000 -h 100000 \
        --histfile="$out/cyclictest-run.hist" >"$out/cyclictest-run.out" 2>&1 &
    cpid=$!
    DBW_HIL_GW_PRELOAD=$top/$BUILD/lib/dbw-alloc-count.so hil/run "$scn" --out "$out/run" --phase1 \
        >"$out/run.out" 2>&1 || echo "bench-rt: hil/run phase 1 failed: $(tail -n 1 "$out/run.out")"
    kill -INT "$cpid" 2>/dev/null # cyclictest writes its histogram on SIGINT
    wait "$cpid" || true
    exit 0
fi

command -v cyclictest >/dev/null 2>&1 ||
    { echo "bench-rt: no cyclictest (Debian rt-tests; make deps installs it)" >&2; exit 1; }
lib=$BUILD/lib/dbw-alloc-count.so
[ -f "$lib" ] || { echo "bench-rt: $lib not built (make bench builds it)" >&2; exit 1; }
rows=$BUILD/bench/rows/rt.tsv
rm -rf "$out" "$rows"
mkdir -p "$out/run" "$(dirname "$rows")"
hil/run "$scn" --out "$out/run" --prepare
hil/vm -- env BUILD="$BUILD" BENCH_RT_PEER_S="$peer_s" BENCH_RT_SCENARIO="$scn" \
    ${DBW_ALLOC_TRACE:+DBW_ALLOC_TRACE="$DBW_ALLOC_TRACE"} sh tools/bench-rt.sh --inside
# the command that reproduces the rows (the settings that differ from the defaults)
cmd="BUILD=$BUILD"
[ "$scn" = exp2-s-path-r10 ] || cmd="$cmd BENCH_RT_SCENARIO=$scn"
[ "$peer_s" = 30 ] || cmd="$cmd BENCH_RT_PEER_S=$peer_s"
exec "${PYTHON:-python3}" tools/bench_rt.py --dir "$out" --scenario "$scn" --peer-s "$peer_s" \
    --rows "$rows" --command "$cmd tools/bench-rt.sh"
