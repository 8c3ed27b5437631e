#!/bin/sh
# tests/test_rt_trace.sh: tools/rt_trace.py (the diagnostic of tools/rt-trace.sh)
# splits a release latency as the trace says: on a hand-made trace, dbw-tau1's
# timer expires 200 us late (hrtimer now - expires), then dbw-canrx runs
# 300 us before tau1 is switched in: total 500, timer 200, wait 300, canrx 300
# named; a second release on an idle CPU waits 50 us behind <idle>; with
# canrx made less urgent than tau1 its 300 us count as blocking. A trace with
# no dbw- release is an error, not an empty table.
set -u
top=$(cd "$(dirname "$0")/.." && pwd)
cd "$top"
d=$(mktemp -d)
trap 'rm -rf "$d"' EXIT
cat >"$d/t.txt" <<'T'
# tracer: nop
        dbw-tau1-10    [001] d..2.     0.990000: hrtimer_start: hrtimer=00000000aaaa0001 function=hrtimer_wakeup expires=1000000000 softexpires=1000000000 mode=ABS was_armed=0
        dbw-tau1-10    [001] d..2.     0.990010: sched_switch: prev_comm=dbw-tau1 prev_pid=10 prev_prio=89 prev_state=S ==> next_comm=dbw-canrx next_pid=11 next_prio=60
       dbw-canrx-11    [001] d.h1.     1.000500: hrtimer_expire_entry: hrtimer=00000000aaaa0001 function=hrtimer_wakeup now=1000200000
       dbw-canrx-11    [001] dNh3.     1.000510: sched_wakeup: comm=dbw-tau1 pid=10 prio=89 target_cpu=001
       dbw-canrx-11    [001] d..2.     1.000800: sched_switch: prev_comm=dbw-canrx prev_pid=11 prev_prio=60 prev_state=S ==> next_comm=dbw-tau1 next_pid=10 next_prio=89
        dbw-tau1-10    [001] d..2.     1.001000: hrtimer_start: hrtimer=00000000aaaa0001 function=hrtimer_wakeup expires=1050000000 softexpires=1050000000 mode=ABS was_armed=0
        dbw-tau1-10    [001] d..2.     1.001010: sched_switch: prev_comm=dbw-tau1 prev_pid=10 prev_prio=89 prev_state=S ==> next_comm=swapper/1 next_pid=0 next_prio=120
          <idle>-0     [001] d.h1.     1.050000: hrtimer_expire_entry: hrtimer=00000000aaaa0001 function=hrtimer_wakeup now=1050000000
          <idle>-0     [001] d..2.     1.050050: sched_switch: prev_comm=swapper/1 prev_pid=0 prev_prio=120 prev_state=R ==> next_comm=dbw-tau1 next_pid=10 next_prio=89
T
out=$(python3 tools/rt_trace.py --trace "$d/t.txt" --cpu 1 --keep-s 100 2>&1)
rc=$?
row=$(printf '%s\n' "$out" | grep -m1 '^| dbw-tau1 ')
# all releases: 2 of them (500 and 50 us)
if [ $rc -eq 0 ] && printf '%s\n' "$row" | grep -q '|        2 |       2 |' &&
    printf '%s\n' "$row" | grep -q '|     500.0 |' && printf '%s\n' "$row" | grep -q 'dbw-canrx 150'; then
    echo "ok 1 - two releases of dbw-tau1: max 500 us, the wait's dbw-canrx 300 us (150 per release) named"
else
    echo "not ok 1 - two releases of dbw-tau1: max 500 us, the wait's dbw-canrx 300 us (150 per release) named"
    printf '%s\n' "$out" | sed 's/^/#   /'
fi
late=$(printf '%s\n' "$out" | sed -n '/^## late/,$p' | grep -m1 '^| dbw-tau1 ')
if printf '%s\n' "$late" | grep -q '|       1 |' && printf '%s\n' "$late" | grep -q '|      200.0 |     300.0 |' &&
    printf '%s\n' "$late" | grep -q 'dbw-canrx 300'; then
    echo "ok 2 - the late release (above p90): timer part 200 us, wait 300 us, all of it dbw-canrx"
else
    echo "not ok 2 - the late release (above p90): timer part 200 us, wait 300 us, all of it dbw-canrx"
    printf '%s\n' "$late" | sed 's/^/#   /'
fi
# the same trace with canrx less urgent than tau1 (kernel prio 95 > 89): its
# 300 us in tau1's wait are blocking (a held ceiling or a kernel section)
sed 's/next_comm=dbw-canrx next_pid=11 next_prio=60/next_comm=dbw-canrx next_pid=11 next_prio=95/' "$d/t.txt" >"$d/b.txt"
blk=$(python3 tools/rt_trace.py --trace "$d/b.txt" --cpu 1 --keep-s 100 2>&1 | sed -n '/^## lower-priority/,$p' | grep -m1 '^| dbw-tau1 ')
if printf '%s\n' "$blk" | grep -q '|        2 |             1 |           300.0 | dbw-canrx 300 |' &&
    python3 tools/rt_trace.py --trace "$d/t.txt" --cpu 1 --keep-s 100 2>&1 | sed -n '/^## lower-priority/,$p' |
    grep -m1 '^| dbw-tau1 ' | grep -q '|             0 |'; then
    echo "ok 3 - a less urgent dbw- thread in the wait is blocking (1 of 2 releases, 300 us, named); a more urgent one is not"
else
    echo "not ok 3 - a less urgent dbw- thread in the wait is blocking (1 of 2 releases, 300 us, named); a more urgent one is not"
    printf '%s\n' "$blk" | sed 's/^/#   /'
fi
grep -v 'dbw-tau1' "$d/t.txt" | sed 's/dbw-canrx/other/g' >"$d/none.txt"
msg=$(python3 tools/rt_trace.py --trace "$d/none.txt" --cpu 1 2>&1)
rc=$?
if [ $rc -eq 1 ] && printf '%s\n' "$msg" | grep -q "no release of a dbw- thread in $d/none.txt"; then
    echo "ok 4 - a trace without a dbw- release exits 1 naming the file"
else
    echo "not ok 4 - a trace without a dbw- release exits 1 naming the file (exit $rc)"
    printf '%s\n' "$msg" | sed 's/^/#   /'
fi
echo "1..4"
