#!/bin/sh
# tests/hil/test_gateway.sh: dbw-gatewayd closed loop with dbw-plant on vcan0
# (inside hil/vm). TAP output.
#
#  - a bad config is refused with its FILE:LINE reason (exit 2, nothing starts);
#  - exp2 (S-path, 1 m/s, LGPC R = 10): the daemon starts (enable handshake),
#    drives the path to its end and stops; the ground truth, the daemon's log
#    (with its per-task timing) and run log go to
#    $BUILD/hil-artifacts/gateway/ for tests/hil/check_gateway.sh (lateral RMS
#    against dbw-sim's, on the host);
#  - an obstacle on the path brings the car to a stop before it, no fault;
#  - a GPS dropout brings dead reckoning, then a safe stop (gps_lost);
#  - kill -9 of the daemon: both PLCs disengage within their watchdog time
#    (measured on the bus: last GW_STEERING_CMD -> first report ENABLED = 0).
#
# The VM is QEMU TCG on a shared host: a stall of the whole VM longer than a
# PLC watchdog (100 ms) disengages the PLCs through no fault of the daemon. A
# case whose attempt failed is repeated (at most twice more) only when a stall
# is measured to be tied to THAT failure in THAT attempt (tests/hil/stall.sh:
# a STEERING_REPORT gap longer than the tripped watchdog inside the window of
# the first timeout-type fault on the bus); each retry is a "# RETRY" line
# with the gap and the window (tools/run-tests.sh counts them). A failure
# without such a stall is reported at once. When the last attempt's failure is
# tied to a stall, the case's stall-sensitive checks (tap_s) are skips with
# that line; its other checks (exit status, statistics, CRC counts) stay strict.
set -u
ATT_MAX=${DBW_GW_ATTEMPTS:-3}   # attempts per closed-loop case
BUILD=${BUILD:-build}
BIN=$BUILD/bin
IF=vcan0
VEH=src/control/params/minibaja.ini
CFG=hil/gateway-vcan.ini
ART=$BUILD/hil-artifacts/gateway
rm -rf "$ART"; mkdir -p "$ART"
# The emulated nodes stand for separate hardware: give dbw-plant CPU 0 at a
# SCHED_FIFO priority above every daemon thread (which the daemon pins to the
# last CPU), so the guest's own scheduling never delays the PLCs' reports.
PLANT_RT=""
if chrt -f 60 true 2>/dev/null && taskset -c 0 true 2>/dev/null; then PLANT_RT="chrt -f 60 taskset -c 0"; fi
n=0
. tests/hil/stall.sh
. tests/hil/gw_common.sh
trap 'for p in $PIDS; do kill -9 $p 2>/dev/null; done' EXIT
# run NAME SCENARIO SECONDS UNTIL_REGEX [extra gateway args...]: gw_run (tests/hil/gw_common.sh)
run() { gw_run "$@"; }

# last value of column COL in the truth log, and the max
tcol() { awk -F, -v c="$2" 'NR == 1 { for (i = 1; i <= NF; i++) if ($i == c) k = i; next } { v = $k } END { print v }' "$1"; }
tmax() { awk -F, -v c="$2" 'NR == 1 { for (i = 1; i <= NF; i++) if ($i == c) k = i; next } $k > m { m = $k } END { print m + 0 }' "$1"; }
tmin() { awk -F, -v c="$2" 'NR == 1 { for (i = 1; i <= NF; i++) if ($i == c) k = i; m = 1e9; next } $k < m { m = $k } END { print m }' "$1"; }

# ---- 1. bad config refused ----------------------------------------------------
tmpd=$(mktemp -d)
sed 's/^speed_m_s = 1$/speed_m_s = 1\nspeeed_limit = 3/' $CFG >"$tmpd/bad.ini"
sed -i "s#^file = \.\./#file = $(pwd)/#; s#^file = paths/#file = $(pwd)/hil/paths/#" "$tmpd/bad.ini"
line=$(grep -n '^speeed_limit' "$tmpd/bad.ini" | cut -d: -f1)
$BIN/dbw-gatewayd --config "$tmpd/bad.ini" 2>"$ART/bad.err"; rc=$?
grep -q "$tmpd/bad.ini:$line: \[run\] speeed_limit: unknown key" "$ART/bad.err" && ! grep -q ready "$ART/bad.err"
[ $? -eq 0 ] && [ $rc -eq 2 ]; tap $? "a bad config is refused with its reason ($(head -c 120 "$ART/bad.err" | tr -d '\n'), exit $rc)"
$BIN/dbw-gatewayd --config "$tmpd/bad.ini" --check-config >/dev/null 2>&1; rc=$?
[ $rc -eq 2 ]; tap $? "--check-config exits 2 on it"
$BIN/dbw-gatewayd --config $CFG --check-config >"$ART/check.out" 2>&1; rc=$?
[ $rc -eq 0 ] && grep -q "verdict: SCHEDULABLE" "$ART/check.out"; tap $? "--check-config accepts the shipped HIL config and prints the schedule (exit $rc)"
$BIN/dbw-gatewayd --config $CFG --set can.interface=vcan9 2>"$ART/nodev.err"; rc=$?
[ $rc -eq 2 ] && grep -q vcan9 "$ART/nodev.err"; tap $? "a missing interface is refused by name (exit $rc)"
rm -rf "$tmpd"

# ---- 2. exp2 closed loop ----------------------------------------------------------
att=0; good=1; tied=""
while [ $att -lt $ATT_MAX ]; do
    att=$((att + 1))
    run exp2 hil/gateway/plant-exp2.ini 75 "mode IDLE|SAFE_STOP"
    if grep -q "mode IDLE: stopped" "$ART/exp2/gw.err" && ! grep -q SAFE_STOP "$ART/exp2/gw.err"; then good=0; break; fi
    cp "$ART/exp2/gw.err" "$ART/exp2-attempt$att.err"
    failed_attempt exp2 $att "$ART/exp2/candump.log" || break
done
case_end exp2 $good
[ -n "$SKIPNOTE" ] && echo "$tied" >"$ART/exp2/disturbed"
echo "$att" >"$ART/exp2/attempts"
tap_s $good "exp2: handshake, path driven to its end, controlled stop to IDLE (attempt $att of $ATT_MAX$( [ $good -ne 0 ] && echo ": $(grep -m1 SAFE_STOP "$ART/exp2/gw.err")"))"
grep -q "mode RUNNING: both PLCs enabled" "$ART/exp2/gw.err"; tap_s $? "exp2: both PLCs engaged through the enable handshake"
grep -q "end of the path" "$ART/exp2/gw.err"; tap_s $? "exp2: the end of the path brings the controlled stop"
grep -q "task statistics" "$ART/exp2/gw.err" && [ "$(cat "$ART/exp2/gw.rc")" = 0 ]
tap $? "exp2: SIGTERM exits 0 with the per-task statistics"
[ -s "$ART/exp2/run.csv" ] && [ "$(wc -l <"$ART/exp2/run.csv")" -gt 100 ]; tap $? "exp2: J5 wrote the run log ($(wc -l <"$ART/exp2/run.csv" 2>/dev/null) lines)"
grep "dbw-gatewayd:   " "$ART/exp2/gw.err" | sed 's/^<6>dbw-gatewayd: */# /'

# ---- 3. obstacle ------------------------------------------------------------------
SKIPNOTE=""
att=0; good=1; tied=""
while [ $att -lt $ATT_MAX ]; do
    att=$((att + 1))
    run obstacle hil/gateway/plant-exp2-obstacle.ini 16 "SAFE_STOP"
    t=$ART/obstacle/truth.csv
    vmax=$(tmax "$t" speed_m_s); vfin=$(tcol "$t" speed_m_s); dmin=$(tmin "$t" obstacle_dist_m)
    if ! grep -q SAFE_STOP "$ART/obstacle/gw.err"; then good=0; break; fi
    failed_attempt obstacle $att "$ART/obstacle/candump.log" || break
done
case_end obstacle $good
awk -v a="$vmax" -v b="$vfin" -v d="$dmin" 'BEGIN { exit !(a > 0.5 && b < 0.05 && d > 0.3) }' && [ $good -eq 0 ]
tap_s $? "an obstacle on the path brings a stop before it without a fault (max speed $vmax, final $vfin m/s, closest $dmin m; attempt $att)"
grep -q "mode RUNNING" "$ART/obstacle/gw.err" && ! grep -q "SAFE_STOP" "$ART/obstacle/gw.err" &&
    ! sed -n "/SIGTERM/q;p" "$ART/obstacle/gw.err" | grep -q "mode STOPPING\|mode IDLE"
tap_s $? "obstacle: the daemon stays RUNNING (the stop is the speed loop's, not a fault)"

# ---- 4. GPS dropout ---------------------------------------------------------------
SKIPNOTE=""
att=0; good=1; tied=""
while [ $att -lt $ATT_MAX ]; do
    att=$((att + 1))
    run gps hil/gateway/plant-exp2-gps.ini 30 "safe stop \(gps_lost\) complete|mode IDLE"
    grep -q "fault gps_lost" "$ART/gps/gw.err" && { good=0; break; }
    failed_attempt gps $att "$ART/gps/candump.log" || break
done
case_end gps $good
g=$ART/gps/gw.err
grep -q "dead reckoning" "$g"; tap_s $? "GPS dropout: the daemon dead-reckons ($(grep -m1 'dead reckoning' "$g" | sed 's/^<[0-9]>dbw-gatewayd: //'))"
grep -q "mode SAFE_STOP: fault gps_lost" "$g"; tap_s $? "GPS dropout beyond the bound: SAFE_STOP with reason gps_lost ($(grep -m1 'fault gps_lost' "$g" | sed 's/^<[0-9]>dbw-gatewayd: //' | head -c 120); attempt $att)"
vfin=$(tcol "$ART/gps/truth.csv" speed_m_s); vmax=$(tmax "$ART/gps/truth.csv" speed_m_s)
grep -q "safe stop (gps_lost) complete" "$g" && awk -v b="$vfin" -v a="$vmax" 'BEGIN { exit !(a > 0.5 && b < 0.05) }'
tap_s $? "GPS dropout: the car brakes to a stop, then the PLCs are disabled (max $vmax, final $vfin m/s)"
# the scenario also corrupts the CRC of 5 compass frames at 5 s
rl=$(grep -m1 'CAN rx rejected:' "$g" | sed 's/^<[0-9]>dbw-gatewayd: //')
echo "$rl" | grep -q 'crc 5 '; tap $? "5 compass frames with a bad CRC are rejected and counted by reason (${rl:-no CAN rx rejected line})"

# ---- 5. kill -9 -------------------------------------------------------------------
SKIPNOTE=""
katt=0; tied=""
while [ $katt -lt $ATT_MAX ]; do
katt=$((katt + 1))
d=$ART/kill; rm -rf "$d"; mkdir -p "$d"
candump -L "$IF,011:7FF,100:7FF,101:7FF,102:7FF,200:7FF,210:7FF,700:7FF" >"$d/candump.log" 2>/dev/null &
cd_pid=$!
$PLANT_RT $BIN/dbw-plant --can $IF --vehicle $VEH --scenario hil/gateway/plant-exp2.ini --truth "$d/truth.csv" >/dev/null 2>"$d/plant.err" &
pl_pid=$!
sleep 0.3
$BIN/dbw-gatewayd --config $CFG 2>"$d/gw.err" &
gw_pid=$!
PIDS="$cd_pid $pl_pid $gw_pid"
t_end=$(($(date +%s) + 20)); while [ "$(date +%s)" -lt $t_end ] && ! grep -q "mode RUNNING" "$d/gw.err"; do sleep 0.2; done
sleep 3
kill -9 $gw_pid; wait $gw_pid 2>/dev/null
sleep 1.5
kill -TERM $pl_pid; wait $pl_pid 2>/dev/null
kill $cd_pid; wait $cd_pid 2>/dev/null
PIDS=""
# both PLCs must still report ENABLED just before the daemon's last command
# (else a VM stall had disengaged them already: "none"). The delays are on the
# kernel's receive clock; the PLC watchdogs run in plant time, which catches up
# in bursts after a VM stall, so a delay may come out shorter than the 0.1 s
# watchdog: the reason codes (CMD_TIMEOUT / HEARTBEAT_TIMEOUT) are the evidence
# of who disengaged them, the bound 0.32 s (heartbeat watchdog + one report) the
# timing check.
# (ts) vcan0 ID#DATA; STEERING_REPORT 200: ENABLED = byte 4 bit 0, reason = byte 5 low
# nibble; TRACTION_REPORT 210: ENABLED = byte 0 bit 2, reason = byte 3 high nibble
awk '
  function hex(h,   i, v) { v = 0; h = toupper(h); for (i = 1; i <= length(h); i++) v = v * 16 + index("0123456789ABCDEF", substr(h, i, 1)) - 1; return v }
  { t = substr($1, 2, length($1) - 2); split($3, p, "#"); id = p[1]; data = p[2] }
  NR == FNR { if (id == "100") last = t; next }
  last == "" { next }
  t <= last { if (id == "200") es = hex(substr(data, 9, 2)) % 2; if (id == "210") et = int(hex(substr(data, 1, 2)) / 4) % 2; next }
  id == "200" && s == "" { b = hex(substr(data, 9, 2)); if (b % 2 == 0) { s = t; sr = hex(substr(data, 11, 2)) % 16 } }
  id == "210" && r == "" { b = hex(substr(data, 1, 2)); if (int(b / 4) % 2 == 0) { r = t; rr = int(hex(substr(data, 7, 2)) / 16) } }
  END { if (last == "" || s == "" || r == "" || es != 1 || et != 1) { print "none"; exit }
        printf "%.3f %.3f %d %d\n", s - last, r - last, sr, rr }' "$d/candump.log" "$d/candump.log" >"$d/disengage.txt"
read ds dt sr tr <"$d/disengage.txt"
kgood=1
grep -q "mode RUNNING" "$d/gw.err" && [ "$ds" != none ] &&
    awk -v a="$ds" -v b="$dt" 'BEGIN { exit !(a > 0 && b > 0 && a <= 0.32 && b <= 0.32) }' &&
    [ "$sr" -eq 3 -o "$sr" -eq 4 ] && [ "$tr" -eq 3 -o "$tr" -eq 4 ] && { kgood=0; break; }
# the failure: the PLCs were already disengaged before the last command (a
# fault before it), or the disengagement after the kill came late (the first
# timeout fault is then the kill's own)
lastcmd=0; [ "$ds" = none ] && lastcmd=$(awk '$3 ~ /^100#/ { t = substr($1, 2, length($1) - 2) } END { print (t == "" ? 0 : t) }' "$d/candump.log")
failed_attempt kill $katt "$d/candump.log" "$lastcmd" || break
done
case_end kill $kgood
[ $kgood -eq 0 ]
tap_s $? "kill -9 of the daemon while RUNNING: steering PLC disengaged ${ds} s, traction ${dt} s after the last command (watchdogs 0.1 s command, 0.3 s heartbeat; reasons $sr/$tr = CMD_TIMEOUT 3 | HEARTBEAT_TIMEOUT 4; attempt $katt)"
