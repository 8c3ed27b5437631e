#!/bin/sh
# tests/hil/test_run.sh: hil/run's phase 1 end to end (inside hil/vm), TAP.
# Each HIL scenario of $DBW_RUN_SCENARIOS (default: exp2 with the paper's LGPC R = 10
# and with the shipped controller mpc (with one corrupted command frame), and the fault
# scenarios override, actuator, e2e-burst and second-sender (the bad-frame policy); crash, obstacle and GPS dropout are covered
# by tests/hil/test_gateway.sh, so they are left out here to keep the VM time
# small; "all" runs every one, flood included) is run by `hil/run NAME --no-report`
# into $BUILD/hil-artifacts/run/NAME: candump, dbw-plant, dbw-gatewayd, the
# drive (dbw-console over DDS), the end, the stop, the files. The report, the
# bus check and the end states are checked on the host by check_run.sh.
set -u
BUILD=${BUILD:-build}
export BUILD
ART=$BUILD/hil-artifacts/run
mkdir -p "$ART"
ALL="exp2-s-path-r10 exp2-s-path-mpc fault-crash fault-override fault-actuator fault-obstacle fault-gps-dropout fault-flood fault-e2e-burst fault-second-sender"
SCNS=${DBW_RUN_SCENARIOS:-"exp2-s-path-r10 exp2-s-path-mpc fault-override fault-actuator fault-second-sender"}
[ "$SCNS" = all ] && SCNS=$ALL
n=0
tap() { n=$((n + 1)); if [ "$1" -eq 0 ]; then echo "ok $n - $2"; else echo "not ok $n - $2"; fi; }
. tests/hil/stall.sh
# tap_run OK TEXT DIR: a check of what a run of DIR did; a failure is a skip
# only when the run's last attempt (hil/run retries up to its limit, each
# tied to a stall) ended in a timeout-type fault tied to a measured VM stall
# on its own bus (tests/hil/stall.sh, as check_run.sh does for its checks)
tap_run() {
    if [ "$1" -ne 0 ] && why=$(STALL_WITNESS=$3/witness.txt stall_tied "$3/bus.log"); then
        n=$((n + 1)); echo "ok $n - $2 # SKIP the run's last attempt was cut short by a VM stall: $why"
    else tap "$1" "$2"; fi
}
hil/run no-such-scenario --no-report >/dev/null 2>"$ART/nosuch.err"; rc=$?
[ $rc -eq 2 ] && grep -q "HIL scenarios:" "$ART/nosuch.err"; tap $? "an unknown scenario is refused with the list (exit $rc)"
hil/run sim-9ms-fastdrive-cascade --no-report >/dev/null 2>"$ART/offline.err"; rc=$?
[ $rc -eq 2 ] && grep -q "offline" "$ART/offline.err"; tap $? "a 9 m/s sim scenario is refused as offline-only (exit $rc)"
for s in $SCNS; do
    d=$ART/$s; rm -rf "$d"; mkdir -p "$d"
    t0=$(date +%s)
    hil/run "$s" --out "$d" --no-report >"$d/hil-run.out" 2>&1; rc=$?
    t1=$(date +%s)
    ok=1
    [ $rc -eq 0 ] && [ -s "$d/bus.log" ] && [ -s "$d/truth.csv" ] && [ -s "$d/gw.err" ] && [ -s "$d/run.env" ] && ok=0
    end=$(sed -n 's/^end=//p' "$d/run.env" 2>/dev/null); att=$(sed -n 's/^attempts=//p' "$d/run.env" 2>/dev/null)
    grep '^# RETRY ' "$d/hil-run.out" # hil/run's retries, each tied to a measured stall (counted by tools/run-tests.sh)
    tap $ok "hil/run $s: phase 1 wrote bus.log, truth.csv, gw.err, run.env (exit $rc, ended by ${end:-?}, attempt ${att:-?}, $((t1 - t0)) s)"
done
for e in exp2-s-path-r10 exp2-s-path-mpc; do
    d=$ART/$e
    [ -d "$d" ] || continue
    grep -q '^hil/run: drive: dbw-console' "$d/hil-run.out"
    tap $? "hil/run $e: drives the run through dbw-console and says so ($(grep -m1 '^hil/run: drive: ' "$d/hil-run.out" | cut -c1-100))"
done
d=$ART/exp2-s-path-r10
if [ -d "$d" ]; then
    # the console's own words: path accepted, start accepted, the run log fetched over DDS
    samples=$(($(wc -l <"$d/run-console.csv" 2>/dev/null || echo 1) - 1))
    grep -q '^path (.* points): accepted' "$d/console.log" && grep -q '^start: accepted' "$d/console.log" && [ "$samples" -ge 100 ]
    tap_run $? "dbw-console loaded the path, started the run and fetched its run log over DDS ($samples samples; $(grep -c '^\$ dbw-console' "$d/console.log" 2>/dev/null) console calls)" "$d"
    grep -q 'hil/run: .* s  mode RUNNING' "$d/hil-run.out"
    tap $? "hil/run printed a progress line with elapsed time, mode and s ($(tr '\r' '\n' <"$d/hil-run.out" | grep 'mode RUNNING' | tail -1 | sed 's/  */ /g'))"
    # its output is a file here: progress comes as separate lines (not one
    # line of carriage returns), a new one every few seconds
    pl=$(grep -c '^hil/run: .* s  mode ' "$d/hil-run.out")
    [ "$pl" -ge 2 ] && ! grep -q 'hil/run: .* s  mode .*hil/run: .* s  mode ' "$d/hil-run.out"
    tap $? "hil/run's progress into a file comes as $pl separate lines (one progress per line)"
fi
