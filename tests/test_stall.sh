#!/bin/sh
# tests/test_stall.sh (host, TAP): tests/hil/stall.sh's stall_tied on
# synthetic `candump -L` captures and dbw-timer-witness files: which failures
# it ties to a measured stall (the HIL retries and skips rest on it) and which
# it must not.
set -u
. tests/hil/stall.sh
tmp=$(mktemp -d); trap 'rm -rf "$tmp"' EXIT
n=0
tap() { n=$((n + 1)); if [ "$1" -eq 0 ]; then echo "ok $n - $2"; else echo "not ok $n - $2"; fi; }
T0=1797500000
# cap FILE SIL_FROM SIL_TO REP_GAP_FROM REP_GAP_TO CMD_ID FAULT_ID: 2 s of a
# running car: STEERING_REPORT (enabled) and TRACTION_REPORT every 10 ms, the
# command CMD_ID every 10 ms except in [SIL_FROM, SIL_TO); at SIL_TO the PLC of
# FAULT_ID (200 steering, 210 traction) reports CMD_TIMEOUT; no STEERING_REPORT
# in (REP_GAP_FROM, REP_GAP_TO).
cap() {
    awk -v t0=$T0 -v s0="$2" -v s1="$3" -v g0="$4" -v g1="$5" -v cmd="$6" -v fid="$7" 'BEGIN {
        for (k = 0; k < 200; k++) {
            t = k / 100; ts = t0 + t + 0.0005
            if (!(t >= s0 && t < s1)) printf "(%.6f) vcan0 %s#0000000000AA\n", ts, cmd
            off = (t >= s1)
            if (!(t > g0 && t < g1)) {
                if (fid == "200" && off) printf "(%.6f) vcan0 200#0000000000030000\n", ts + 0.001
                else printf "(%.6f) vcan0 200#0000000001000000\n", ts + 0.001
            }
            if (fid == "210" && off) printf "(%.6f) vcan0 210#0000003000000000\n", ts + 0.002
            else printf "(%.6f) vcan0 210#0400000000000000\n", ts + 0.002
        }
    }' >"$1"
}
wit() { printf 'late 1 %.6f %.6f %.1f\nend 1 400 %.1f\n' "$(echo "$T0 + $2" | bc)" "$(echo "$T0 + $3" | bc)" "$(echo "($3 - $2) * 1000" | bc)" "$(echo "($3 - $2) * 1000" | bc)" >"$1"; }
: >"$tmp/none.txt"; echo "end 1 400 3.0" >"$tmp/quiet.txt"

# 1: the whole VM stopped: a STEERING_REPORT gap of 150 ms before the fault
cap "$tmp/a.log" 1.00 1.12 0.98 1.13 100 200
why=$(STALL_WITNESS=$tmp/none.txt stall_tied "$tmp/a.log"); rc=$?
[ $rc -eq 0 ] && echo "$why" | grep -q "STEERING_REPORT gap"; tap $? "a STEERING_REPORT gap longer than the watchdog before a steering CMD_TIMEOUT is tied ($why)"

# 2: only the daemon's CPU stopped: 0x100 silent 130 ms (0.99-1.12 s), the witness saw 95 ms of it
cap "$tmp/b.log" 1.00 1.12 9 9 100 200
wit "$tmp/w95.txt" 1.02 1.115
why=$(STALL_WITNESS=$tmp/w95.txt stall_tied "$tmp/b.log"); rc=$?
[ $rc -eq 0 ] && echo "$why" | grep -q "CPU 1 stood still 95 ms of the 130 ms silence of 0x100 before the steering PLC CMD_TIMEOUT (130 - 95 = 35 ms < 50 ms"; tap $? "a daemon CPU stall covering the command silence ties a steering CMD_TIMEOUT ($why)"

# 3: the same silence with no witness: not tied, and says why
why=$(STALL_WITNESS=$tmp/none.txt stall_tied "$tmp/b.log"); rc=$?
[ $rc -ne 0 ] && echo "$why" | grep -q "no daemon CPU witness"; tap $? "without a witness file the same failure is not tied ($why)"

# 4: a witness that saw nothing late: not tied
why=$(STALL_WITNESS=$tmp/quiet.txt stall_tied "$tmp/b.log"); rc=$?
[ $rc -ne 0 ] && echo "$why" | grep -q "covers 0 ms of the 130 ms"; tap $? "a witness with no late wake-up does not tie it ($why)"

# 5: a stall too short to excuse the silence (the daemon's own share 100 ms >= 50)
wit "$tmp/w30.txt" 1.02 1.05
why=$(STALL_WITNESS=$tmp/w30.txt stall_tied "$tmp/b.log"); rc=$?
[ $rc -ne 0 ] && echo "$why" | grep -q "the rest 100 ms >= 50 ms, half the 100 ms watchdog"; tap $? "a 30 ms stall in a 130 ms silence is not tied: the rest is the daemon's ($why)"

# 6: a stall outside the silence does not count
wit "$tmp/wout.txt" 0.20 0.40
why=$(STALL_WITNESS=$tmp/wout.txt stall_tied "$tmp/b.log"); rc=$?
[ $rc -ne 0 ]; tap $? "a stall before the command silence is not tied ($why)"

# 7: traction: 0x102 silent, TRACTION_REPORT CMD_TIMEOUT, the witness covers it
cap "$tmp/c.log" 1.00 1.12 9 9 102 210
why=$(STALL_WITNESS=$tmp/w95.txt stall_tied "$tmp/c.log"); rc=$?
[ $rc -eq 0 ] && echo "$why" | grep -q "silence of 0x102 before the traction PLC CMD_TIMEOUT"; tap $? "a daemon CPU stall ties a traction CMD_TIMEOUT through 0x102 ($why)"

# 8: a capture without the watched command cannot use the witness
grep -v ' 102#' "$tmp/c.log" >"$tmp/d.log"
why=$(STALL_WITNESS=$tmp/w95.txt stall_tied "$tmp/d.log"); rc=$?
[ $rc -ne 0 ] && echo "$why" | grep -q "not in the capture"; tap $? "without the command in the capture the witness does not apply ($why)"

# 9: an authenticated bus (issue 16): the steering command is the twin 0x110,
# and the witness ties its silence like that of 0x100
cap "$tmp/e.log" 1.00 1.12 9 9 110 200
why=$(STALL_WITNESS=$tmp/w95.txt stall_tied "$tmp/e.log"); rc=$?
[ $rc -eq 0 ] && echo "$why" | grep -q "CPU 1 stood still 95 ms of the 130 ms silence of 0x110 before the steering PLC CMD_TIMEOUT"; tap $? "a daemon CPU stall ties a steering CMD_TIMEOUT through the authenticated twin 0x110 ($why)"

# 10: the PLC timed out while its command never paused: not tied, and said so
cap "$tmp/f.log" 3 3 9 9 100 200
awk '$3 ~ /^200#/ && substr($1, 2, 17) + 0 >= '$T0' + 1.12 { sub(/200#0000000001000000/, "200#0000000000030000") } { print }' "$tmp/f.log" >"$tmp/g.log"
why=$(STALL_WITNESS=$tmp/w95.txt stall_tied "$tmp/g.log"); rc=$?
[ $rc -ne 0 ] && echo "$why" | grep -q "0x100 was not silent over 30 ms in that window"; tap $? "a CMD_TIMEOUT with the command on the bus all along is not tied, and says so ($why)"

# 11-12: dbw-timer-witness itself: with --gap-ms 0 every wake-up is a late line
# (a wake-up is never early), and SIGTERM ends it with the count
W=${BUILD:-build}/bin/dbw-timer-witness
if [ ! -x "$W" ]; then
    n=$((n + 1)); echo "not ok $n - $W is built (make)"
elif ! chrt -f 70 true 2>/dev/null; then
    n=$((n + 2)); echo "ok $((n - 1)) - witness lines # SKIP SCHED_FIFO 70 refused here (chrt -f 70 true failed)"; echo "ok $n - witness end line # SKIP as above"
else
    "$W" --cpu 0 --priority 70 --period-ms 5 --gap-ms 0 --out "$tmp/w.txt" & wp=$!
    sleep 0.5; kill -TERM $wp; wait $wp; rc=$?
    late=$(grep -c '^late 0 ' "$tmp/w.txt"); endl=$(grep '^end 0 ' "$tmp/w.txt")
    wk=$(echo "$endl" | awk '{ print $3 }')
    [ $rc -eq 0 ] && [ -n "$endl" ]; tap $? "the witness ends on SIGTERM with its end line (rc $rc: $endl)"
    [ "${late:-0}" -gt 0 ] && [ "$late" = "$wk" ]; tap $? "with --gap-ms 0 each of its wake-ups is a late line ($late lines, $wk wake-ups)"
fi
"$W" --cpu 0 >/dev/null 2>"$tmp/e.txt"; rc=$?
[ $rc -eq 2 ] && grep -q -- "--out FILE are required" "$tmp/e.txt"; tap $? "the witness without --out exits 2 naming it ($(cat "$tmp/e.txt"))"
echo "1..$n"
