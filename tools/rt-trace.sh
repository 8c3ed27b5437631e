#!/bin/sh
# tools/rt-trace.sh: where a late release's time goes (issue 15, item 2), in
# one hil/vm boot. Not a benchmark (the tracing itself costs time) and not a
# test: a diagnostic for the release latencies `make bench` reports.
#   BUILD=dir tools/rt-trace.sh [seconds]
# In the VM: the kernel's scheduler and timer trace points (tracefs:
# sched_switch, sched_wakeup, hrtimer_start, hrtimer_expire_entry) on for
# hil/run's phase 1 of RT_TRACE_SCENARIO (default exp2-s-path-r10) with the
# same cyclictest beside it as tools/bench-rt.sh runs (SCHED_FIFO 46, the
# daemon's CPU, 5 ms), traced from RT_TRACE_FROM_S (default 22) s into the
# run for `seconds` (default 20), while the car drives. On the host, tools/rt_trace.py
# splits each periodic task's release latency (requested release to running)
# into the timer's part (requested expiry to the wake-up) and the wait while
# runnable, and names what ran on the CPU meanwhile, for the late releases
# (above the task's own p90) and for all. Files: $BUILD/rt-trace/.
set -eu
BUILD=${BUILD:-build}
top=$(cd "$(dirname "$0")/.." && pwd)
cd "$top"
out=$BUILD/rt-trace
scn=${RT_TRACE_SCENARIO:-exp2-s-path-r10}
keep_s=${1:-20}
case $keep_s in '' | *[!0-9]*) echo "rt-trace: seconds must be a whole number, got '$keep_s'" >&2; exit 2 ;; esac

if [ "${RT_TRACE_INSIDE:-0}" = 1 ]; then
    tr=/sys/kernel/tracing
    [ -d "$tr/events" ] || mount -t tracefs nodev "$tr" ||
        { echo "rt-trace: cannot mount tracefs on $tr" >&2; exit 1; }
    cpu=$(($(nproc) - 1))
    echo 0 >"$tr/tracing_on"
    echo >"$tr/trace"
    echo 16384 >"$tr/buffer_size_kb"
    for e in sched/sched_switch sched/sched_wakeup timer/hrtimer_start \
        timer/hrtimer_expire_entry; do
        echo 1 >"$tr/events/$e/enable"
    done
    echo "rt-trace: $scn with the scheduler traced, cyclictest on CPU $cpu beside it"
    cyclictest -m -q -a "$cpu" -t 1 -p 46 -i 5000 >"$out/cyclictest.out" 2>&1 &
    cpid=$!
    # the trace's window: from RT_TRACE_FROM_S (default 22) seconds after the
    # run starts, for `seconds`; the run drives from about 15 s to 57 s. Traced
    # from the start, the TCG VM is too slow for the console's discovery.
    (sleep "${RT_TRACE_FROM_S:-22}" && echo 1 >"$tr/tracing_on" && sleep "$keep_s" &&
        echo 0 >"$tr/tracing_on") &
    wpid=$!
    hil/run "$scn" --out "$out/run" --phase1 >"$out/run.out" 2>&1 ||
        echo "rt-trace: hil/run phase 1 failed: $(tail -n 1 "$out/run.out")"
    wait "$wpid" || true
    echo 0 >"$tr/tracing_on"
    kill -INT "$cpid" 2>/dev/null || true
    wait "$cpid" || true
    echo "$cpu" >"$out/cpu.txt"
    cat "$tr/trace" >"$out/trace.txt"
    echo >"$tr/trace"
    exit 0
fi

command -v cyclictest >/dev/null 2>&1 ||
    { echo "rt-trace: no cyclictest (Debian rt-tests; make deps installs it)" >&2; exit 1; }
rm -rf "$out"
mkdir -p "$out/run"
hil/run "$scn" --out "$out/run" --prepare
hil/vm -- env BUILD="$BUILD" RT_TRACE_INSIDE=1 RT_TRACE_SCENARIO="$scn" sh tools/rt-trace.sh "$keep_s"
[ -s "$out/trace.txt" ] || { echo "rt-trace: no trace in $out/trace.txt" >&2; exit 1; }
exec "${PYTHON:-python3}" tools/rt_trace.py --trace "$out/trace.txt" --cpu "$(cat "$out/cpu.txt")" \
    --gw-log "$out/run/gw.err" --keep-s "$keep_s"
