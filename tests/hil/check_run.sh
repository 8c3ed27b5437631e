#!/bin/sh
# tests/hil/check_run.sh (host, after the HIL boot): the reports of the runs
# test_run.sh left in $BUILD/hil-artifacts/run/. For each: hil/run's phase 2
# (--report-only: dbw-sim, plots, report.md, metrics.json) and its end state
# against the scenario's documented one ([hil] expect_*); every frame of its
# candump decodes with cantools and passes its CRC and counter checks
# (tests/hil/check_bus.py; the flood's ID 0x050 is the second sender's, not
# the DBC's). exp2 (the LGPC and the shipped mpc): the HIL lateral RMS against dbw-sim's from rest within
# 20 % (the tolerance of check_gateway.sh; the HIL loop adds sensor noise,
# GPS latency, the estimator, CAN and real threads on a TCG VM).
set -u
BUILD=${BUILD:-build}
export BUILD
ART=$BUILD/hil-artifacts/run
PY=$BUILD/venv/bin/python
n=0
tap() { n=$((n + 1)); if [ "$1" -eq 0 ]; then echo "ok $n - $2"; else echo "not ok $n - $2"; fi; }
. tests/hil/stall.sh
# tap_or_stall RC BUSLOG TEXT: a failing end state is a skip only when a VM
# stall is tied to that failure in that attempt's capture (stall_tied: a
# STEERING_REPORT gap longer than the tripped watchdog inside the window of
# the first timeout-type fault); the skip line gives the gap and the window.
# Any other failing end state is a failure (with stall_tied's reason).
tap_or_stall() {
    n=$((n + 1))
    if [ "$1" -eq 0 ]; then echo "ok $n - $3"; return; fi
    if why=$(stall_tied "$2"); then echo "ok $n - $3 # SKIP the VM stalled: $why"
    else echo "not ok $n - $3"; echo "# no stall tied to it: $why"; fi
}
ls "$ART"/*/run.env >/dev/null 2>&1 || { echo "not ok 1 - no hil/run artifacts in $ART (did test_run.sh run?)"; exit 0; }
for env in "$ART"/*/run.env; do
    d=$(dirname "$env"); s=$(basename "$d")
    hil/run "$s" --out "$d" --report-only >"$d/report.out" 2>&1; rc=$?
    [ $rc -le 1 ] && [ -s "$d/report.md" ] && [ -s "$d/metrics.json" ] && [ -s "$d/xy.png" ]
    tap $? "$s: report.md, metrics.json and the plots written ($(grep -c '^!\[' "$d/report.md" 2>/dev/null) plots)"
    line=$(grep '^end state:' "$d/report.out")
    att=$(sed -n 's/^attempts=//p' "$env"); retried=$(sed -n 's/^retried_faults=//p' "$env")
    [ $rc -eq 0 ]; tap_or_stall $? "$d/bus.log" "$s ends in its documented state: $line (attempt $att${retried:+, earlier: $retried})"
    foreign=""; grep -q '^action=flood' "$env" && foreign=050
    b=$("$PY" tests/hil/check_bus.py "$d/bus.log" can_dbc/minibaja.dbc --foreign "$foreign" --drops "$d/candump.err"); rc=$?
    tap $rc "$s: every frame decodes with cantools, CRC and counters pass: $b"
done
for e in exp2-s-path-r10 exp2-s-path-mpc; do
d=$ART/$e
if [ -s "$d/metrics.json" ]; then
    r=$("$PY" -c 'import json,sys; m=json.load(open(sys.argv[1])); print(m["hil"]["lateral_rms_m"], m["sim"]["lateral_rms_m"], m["hil"]["path_completed"])' "$d/metrics.json")
    set -- $r
    line="$e lateral RMS through hil/run: HIL $1 m vs dbw-sim $2 m from rest (path completed $3)"
    if [ "$3" != 1 ] && why=$(stall_tied "$d/bus.log"); then
        n=$((n + 1)); echo "ok $n - $line # SKIP not completed, the VM stalled: $why"
    elif [ "$3" != 1 ]; then
        n=$((n + 1)); echo "not ok $n - $line: the HIL run did not complete the path ($why)"
    elif awk -v a="$1" -v b="$2" 'BEGIN { d = a - b; if (d < 0) d = -d; exit !(b > 0 && d <= 0.2 * b) }'; then
        tap 0 "$line: within 20%"
    else
        n=$((n + 1)); echo "not ok $n - $line: beyond 20% of dbw-sim's"
    fi
fi
done
