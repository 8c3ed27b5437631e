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
    if why=$(STALL_WITNESS=$(dirname "$2")/witness.txt stall_tied "$2"); then echo "ok $n - $3 # SKIP the VM stalled: $why"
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
    # how hil/run's loop ended (until, timeout, console_failed, daemon_exited, kill9)
    # and, for the last three, its one-line cause: in the verdict, so a failure
    # names its cause in make test's summary
    ended=$(sed -n 's/^end=//p' "$env"); detail=$(sed -n 's/^end_detail=//p' "$env")
    gwrc=$(sed -n 's/^gw_rc=//p' "$env")
    [ $rc -eq 0 ]; tap_or_stall $? "$d/bus.log" "$s ends in its documented state: $line (attempt $att${retried:+, earlier: $retried}; ended by ${ended:-?}${detail:+: $detail}; daemon exit ${gwrc:-?})"
    foreign=""; grep -q '^action=flood' "$env" && foreign=050
    act=$(sed -n 's/^action=//p' "$env")
    extra=""
    case $act in
        corrupt1) extra="--injected 100:1" ;;
        corrupt_burst) extra="--injected 100:8" ;;
        second_sender) extra="--second-sender 100" ;;
    esac
    b=$("$PY" tests/hil/check_bus.py "$d/bus.log" can_dbc/minibaja.dbc --foreign "$foreign" $extra --drops "$d/candump.err"); rc=$?
    tap $rc "$s: every frame decodes with cantools, CRC and counters pass: $b"
    # the bad-frame policy (src/can/dbw_can_e2e.h), timed on the bus capture:
    # one bad frame: no disengage for it; a burst (strike 4 at the 4th frame,
    # +10 ms report) and a second sender (3 conflicts, ~40-60 ms, +10 ms report):
    # the steering PLC disengages with its reason within 80 / 150 ms (60 ms of VM
    # slack as for the watchdog), the daemon's SAFE_STOP (GW_HEARTBEAT STATE
    # FAULT: 100 ms supervisor + 100 ms heartbeat period) within 400 ms
    case $act in
        corrupt1|corrupt_burst|second_sender)
            kind=single; want=""; bound=0
            [ "$act" = corrupt_burst ] && kind=burst want=5 bound=80
            [ "$act" = second_sender ] && kind=second want=10 bound=150
            j=$("$PY" tests/hil/e2e_timing.py "$d/bus.log" can_dbc/minibaja.dbc --id 100 --kind $kind)
            rj=$(sed -n 's/.*steering engaged [0-9]*, rejected crc \([0-9]*\).*/\1/p' "$d/plant.err")
            if [ $kind = single ]; then
                "$PY" -c 'import json,sys; m=json.loads(sys.argv[1]); sys.exit(not ("error" not in m and (m.get("plc_off_ms") is None or m["plc_off_ms"] > 1000 or m.get("plc_reason") == 1)))' "$j"
                r=$?; [ "${rj:-0}" = 1 ] || r=1
                tap $r "$s: one corrupted GW_STEERING_CMD: rejected and counted by the steering PLC (crc $rj), no disengage for it, the car kept driving: $j"
            else
                "$PY" -c 'import json,sys; m=json.loads(sys.argv[1]); w=int(sys.argv[2]); b=float(sys.argv[3]); sys.exit(not (m.get("plc_reason") == w and m.get("plc_off_ms", 1e9) <= b and m.get("safe_stop_ms", 1e9) <= 400 and "rest_ms" in m))' "$j" $want $bound
                tap_or_stall $? "$d/bus.log" "$s: the steering PLC disengaged with DISENGAGE_REASON $want within $bound ms, the daemon in SAFE_STOP within 400 ms, then at rest: $j"
            fi ;;
    esac
done
for e in exp2-s-path-r10 exp2-s-path-mpc; do
d=$ART/$e
if [ -s "$d/metrics.json" ]; then
    r=$("$PY" -c 'import json,sys; m=json.load(open(sys.argv[1])); print(m["hil"]["lateral_rms_m"], m["sim"]["lateral_rms_m"], m["hil"]["path_completed"])' "$d/metrics.json")
    set -- $r
    line="$e lateral RMS through hil/run: HIL $1 m vs dbw-sim $2 m from rest (path completed $3)"
    if [ "$3" != 1 ] && why=$(STALL_WITNESS=$d/witness.txt stall_tied "$d/bus.log"); then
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
