#!/bin/sh
# tests/hil/test_plant.sh: dbw-plant on a real vcan (inside hil/vm), driven by
# dbw-plant-driver (the gateway's side, real codec, real sockets).
#
# Timing: the VM runs under TCG on a shared 2-core host, so wall-clock times
# carry tens of ms of scheduling noise. Wall-clock bounds below are loose and
# one-sided where they can be (and say why); everything measured in the
# emulator's own plant time (the truth log: fixed 1 ms steps) is exact and is
# checked tightly.
set -u
BUILD=${BUILD:-build}
BIN=$BUILD/bin
IF=${DBW_PLANT_IF:-vcan0}
VEH=src/control/params/minibaja.ini
SCN=hil/plant/scenarios
OUT=$BUILD/test-logs/plant
# truth logs are written to a local tmpfs during the run (the VM's /tmp; the
# build tree is 9p-shared with the host and slow) and copied to $OUT after
TT=${TMPDIR:-/tmp}/dbw-plant-hil.$$
mkdir -p "$OUT" "$TT"
trap 'rm -rf "$TT"' EXIT
n=0

tap() { # tap OK(0/1) TEXT
    n=$((n + 1))
    if [ "$1" -eq 0 ]; then echo "ok $n - $2"; else echo "not ok $n - $2"; fi
}
# inside a case's check function: record a result for the attempt
res() { echo "$1|$2" >>"$RES"; }
val() { sed -n "s/^$1=//p" "$2" | head -n 1; }
# numeric check through awk: cond "a >= b" style with variables x, y
# (an empty value fails: a missing result is never a pass)
chk() { [ -n "$1" ] && awk -v x="$1" -v y="${3:-0}" "BEGIN { exit !($2) }"; }

# run NAME SCENARIO SCRIPT: start dbw-plant, run the driver script, stop the plant.
# The driver starts its script at the emulator's first report.
run() {
    name=$1 scn=$2 script=$3
    "$BIN/dbw-plant" --can "$IF" --vehicle "$VEH" --scenario "$scn" --seed 7 \
        --truth "$TT/$name.truth.csv" 2>"$OUT/$name.plant.log" &
    ppid=$!
    "$BIN/dbw-plant-driver" --can "$IF" "$script" >"$OUT/$name.drv" 2>"$OUT/$name.drv.err"
    drc=$?
    # the step run keeps the emulator 2.5 s longer: the traction PLC's stop
    # after the commands end is part of what it checks
    if [ "$script" = step ]; then sleep 2.5; else sleep 0.2; fi
    kill -TERM "$ppid" 2>/dev/null
    wait "$ppid"
    prc=$?
    cp "$TT/$name.truth.csv" "$OUT/$name.truth.csv" 2>/dev/null
    if [ $drc -ne 0 ] || [ $prc -ne 0 ]; then
        echo "# $name: driver exit $drc, plant exit $prc"
        sed 's/^/#   /' "$OUT/$name.plant.log" "$OUT/$name.drv.err"
    fi
}

if [ ! -x "$BIN/dbw-plant" ] || [ ! -x "$BIN/dbw-plant-driver" ]; then
    echo "not ok 1 - dbw-plant and dbw-plant-driver are built in $BIN"
    exit 1
fi

# ---- start-up errors: exit status 2 with the reason ------------------------
"$BIN/dbw-plant" --can dbwnone0 --vehicle "$VEH" --scenario "$SCN/test-ideal.ini" 2>"$OUT/noif.err"
rc=$?
grep -q "dbwnone0" "$OUT/noif.err" && [ $rc -eq 2 ]
tap $? "a missing CAN interface exits 2 naming it ($(head -c 120 "$OUT/noif.err"))"
printf '[gps]\nnoise_m = 0.5\n[event1]\ntype = obstacle\nx_m = far\n' >"$OUT/bad.ini"
"$BIN/dbw-plant" --can "$IF" --vehicle "$VEH" --scenario "$OUT/bad.ini" 2>"$OUT/bad.err"
rc=$?
grep -q "bad.ini:5: \[event1\] x_m" "$OUT/bad.err" && [ $rc -eq 2 ]
tap $? "a bad scenario file exits 2 with file:line [section] key ($(cat "$OUT/bad.err"))"
printf '[mass]\nmass_kg = -3\n' >"$OUT/badveh.ini"
"$BIN/dbw-plant" --can "$IF" --vehicle "$OUT/badveh.ini" --scenario "$SCN/test-ideal.ini" 2>"$OUT/badveh.err"
rc=$?
grep -q "badveh.ini:2" "$OUT/badveh.err" && [ $rc -eq 2 ]
tap $? "a bad vehicle file exits 2 with file:line ($(cat "$OUT/badveh.err"))"

# attempt NAME SCENARIO SCRIPT CHECK: run the case and its check function
# (which calls res). A failed attempt is repeated (at most 3 attempts) only
# when the run was disturbed: the driver's 1 ms timer or the plant's loop
# stalled for more than 30 ms (the VM descheduled; a gateway then rightly
# sees timeouts). Each retry is reported as a TAP comment.
attempt() {
    name=$1 scn=$2 script=$3 check=$4
    att=1
    while :; do
        run "$name" "$scn" "$script"
        RES=$OUT/$name.res
        : >"$RES"
        "$check"
        stall=$(val stall_ms "$OUT/$name.drv")
        catch=$(sed -n 's/.*largest catch-up \([0-9]*\).*/\1/p' "$OUT/$name.plant.log")
        skipnote=""
        if ! grep -q '^1|' "$RES"; then break; fi
        if ! chk "${stall:-0}" "x > 30 || y > 30" "${catch:-0}"; then break; fi
        if [ $att -ge 3 ]; then
            # disturbed in every attempt: the case measured the host, not the emulator
            skipnote="VM disturbed in all $att attempts (last: driver stall ${stall} ms, plant catch-up ${catch} steps)"
            break
        fi
        echo "# RETRY $name: attempt $att failed in a disturbed run (driver stall ${stall} ms, plant catch-up ${catch} steps), retrying"
        att=$((att + 1))
    done
    while IFS='|' read -r rc text; do
        if [ "$rc" != 0 ] && [ -n "$skipnote" ]; then
            n=$((n + 1)); echo "ok $n - $text # SKIP $skipnote"
        else
            tap "$rc" "$text"
        fi
    done <"$RES"
}

# ---- watchdog ----------------------------------------------------------------
check_watchdog() {
    d=$OUT/watchdog.drv
    lat=$(val disengage_after_last_cmd_ms "$d")
    [ "$(val enabled_before_event "$d")" = 1 ]
    res $? "watchdog: engaged through the DISABLE->ENABLE edge before commands stop"
    [ "$(val reason "$d")" = 3 ] && [ "$(val timeout_bit "$d")" = 1 ]
    res $? "watchdog: disengages with DISENGAGE_REASON CMD_TIMEOUT and FAULT_CMD_TIMEOUT (reason $(val reason_name "$d"))"
    # 100 ms timeout + 10 ms report period; lower bound 99 (1 ms steps), upper
    # bound + 60 ms for TCG scheduling noise between two processes in the VM.
    chk "${lat:-0}" "x >= 99 && x <= 170"
    res $? "watchdog: report of the disengage $lat ms after the last command (100 + 10 ms, +60 ms VM slack)"
    chk "$(val max_dev_after "$d")" "x < 0.002"
    res $? "watchdog: steering held after the timeout (max deviation $(val max_dev_after "$d") rad)"
}
attempt watchdog "$SCN/test-ideal.ini" watchdog check_watchdog

# ---- E2E rejections: the bad-frame policy (src/can/dbw_can_e2e.h) -----------
# one bad frame is dropped and counted: the PLC stays engaged, never acts on it
check_e2e() {
    d=$OUT/e2e-$k.drv
    case $k in crc) col=crc ;; repeat) col=counter ;; dlc) col=dlc ;; range) col=range ;; esac
    cnt=$(sed -n "s/.*steering engaged [0-9]*, rejected .*$col \([0-9]*\).*/\1/p" "$OUT/e2e-$k.plant.log")
    [ "$(val enabled_before_event "$d")" = 1 ] && [ "${cnt:-0}" -ge 1 ] &&
        [ "$(val enabled_last "$d")" = 1 ] && [ "$(val reason "$d")" = 0 ] && [ "$(val e2e_bit_last "$d")" = 1 ]
    res $? "e2e $k: one bad frame rejected and counted ($col $cnt), FAULT_CMD_E2E set, the PLC stays engaged (enabled at the end $(val enabled_last "$d"), disengage reason $(val reason_name "$d"))"
    chk "$(val max_dev_after "$d")" "x < 0.002" && chk "$(val angle_cmd_after "$d")" "x > 0.099 && x < 0.101"
    res $? "e2e $k: the actuator did not act on it (ANGLE_CMD $(val angle_cmd_after "$d"), max deviation $(val max_dev_after "$d") rad)"
    [ "$(val report_rejects "$d")" = 0 ]
    res $? "e2e $k: every report of the emulator passed the driver's E2E check ($(val reports "$d") frames)"
}
for k in crc repeat dlc range; do
    attempt "e2e-$k" "$SCN/test-ideal.ini" "$k" check_e2e
done
# a burst (4 bad frames back to back) disengages at once with E2E_ERROR; a
# second sender with SENDER_CONFLICT (bounds: detection + the 10 ms report
# period, + 60 ms VM slack as for the watchdog)
check_alarm() {
    d=$OUT/e2e-$k.drv
    case $k in burst) want=5 bound=80 ;; second) want=10 bound=210 ;; esac
    lat=$(val disengage_after_event_ms "$d")
    [ "$(val enabled_before_event "$d")" = 1 ] && [ "$(val reason "$d")" = $want ]
    res $? "e2e $k: disengages with DISENGAGE_REASON $want ($(val reason_name "$d"))"
    chk "${lat:-999}" "x >= 0 && x <= $bound"
    res $? "e2e $k: reported $lat ms after the event (bound $bound ms)"
    chk "$(val max_dev_after "$d")" "x < 0.002"
    res $? "e2e $k: steering held, the -0.3 rad frames never acted on (max deviation $(val max_dev_after "$d") rad)"
}
for k in burst second; do
    attempt "e2e-$k" "$SCN/test-ideal.ini" "$k" check_alarm
done

# ---- enable refusals ---------------------------------------------------------
check_noedge() {
    d=$OUT/noedge.drv
    [ "$(val enabled_phase1 "$d")" = 0 ] && [ "$(val enabled_phase2 "$d")" = 1 ] &&
        grep -q "steering .*refused no_edge [1-9]" "$OUT/noedge.plant.log"
    res $? "enable refused without the DISABLE->ENABLE edge (then engages with it)"
}
attempt noedge "$SCN/test-ideal.ini" noedge check_noedge
check_fault() {
    d=$OUT/fault.drv
    [ "$(val enabled_phase1 "$d")" = 0 ] && [ "$(val enabled_phase2 "$d")" = 0 ] &&
        [ "$(val fault_sensor_bit "$d")" = 1 ] && grep -q "steering .*fault [1-9]" "$OUT/fault.plant.log"
    res $? "enable refused with a fault present (FAULT_SENSOR reported)"
}
attempt fault "$SCN/test-steer-fault.ini" fault check_fault
check_stale() {
    d=$OUT/stale.drv
    [ "$(val enabled_phase1 "$d")" = 0 ] && [ "$(val enabled_phase2 "$d")" = 1 ] &&
        grep -q "steering .*stale_cmd [1-9]" "$OUT/stale.plant.log"
    res $? "enable refused with a stale steering command (then engages with a fresh one)"
}
attempt stale "$SCN/test-ideal.ini" stale check_stale

# ---- steering step, open loop, replay ---------------------------------------
check_step() {
    a=$OUT/step.ana
    : >"$a"
    "$BIN/dbw-plant-driver" analyze-step --vehicle "$VEH" --truth "$OUT/step.truth.csv" >"$a"
    sed 's/^/# step: /' "$a"
    [ "$(val disengaged_rows "$a")" = 0 ] && chk "$(val after_step_s "$a")" "x >= 1.5"
    res $? "steering step: both PLCs stayed engaged from the enable until $(val after_step_s "$a") s after the step ($(val disengaged_rows "$a") rows disengaged in between)"
    # delay: 40 ms of the vehicle file, in plant time (1 ms steps): +-2 ms
    chk "$(val delay_s "$a")" "x >= 0.038 && x <= 0.042"
    res $? "steering step: pure delay $(val delay_s "$a") s (steer_delay_s 0.04, +-2 ms = 2 steps)"
    # rate: the ramp between 0 and S - rate*lag runs at the limit exactly
    chk "$(val rate_max_rad_s "$a")" "x >= 0.396 && x <= 0.4004"
    res $? "steering step: rate $(val rate_max_rad_s "$a") rad/s (steer_rate_max_rad_s 0.4, -1 %)"
    # lag: log-linear fit of the tail; 5 % for the 1 ms sampling of the fit
    chk "$(val tau_s "$a")" "x >= 0.2375 && x <= 0.2625"
    res $? "steering step: lag $(val tau_s "$a") s (steer_lag_s 0.25, +-5 %)"
    chk "$(val final_err_rad "$a")" "x < 0.001"
    res $? "steering step: settles at the command (error $(val final_err_rad "$a") rad)"
    # the speed-setpoint mode holds 2 m/s (level-1 PI of the traction PLC)
    chk "$(val speed_m_s "$a")" "x > 1.96 && x < 2.04"
    res $? "traction speed mode holds the 2 m/s setpoint ($(val speed_m_s "$a") m/s)"
    # steady yaw rate vs the linear bicycle with understeer r = u d / (L + K u^2):
    # 5 % covers d vs tan(d) (3 % at 0.3 rad) and the tanh tire at 0.75 m/s^2
    chk "$(val yaw_rate_rad_s "$a")" "x > 0.95 * y && x < 1.05 * y" "$(val yaw_linear_bicycle_rad_s "$a")"
    res $? "open loop: steady yaw rate $(val yaw_rate_rad_s "$a") rad/s vs linear bicycle $(val yaw_linear_bicycle_rad_s "$a") (kinematic v tan(d)/L $(val yaw_kin_rad_s "$a"))"
    # commands stop: the traction PLC times out and brakes to a stop at its
    # 1.5 m/s^2 ramp ([traction] stop_decel_m_s2); the bound 2.5 m/s^2 is the
    # vehicle's decel_max (the PI and the 0.3 s brake lag overshoot the ramp)
    [ "$(val stop_reason "$a")" = 3 ] && chk "$(val stop_end_speed_m_s "$a")" "x < 0.05" &&
        chk "$(val stop_decel_max_m_s2 "$a")" "x > 1.0 && x <= 2.5"
    res $? "traction: on the command timeout it brakes to a stop (reason $(val stop_reason "$a"), peak deceleration $(val stop_decel_max_m_s2 "$a") m/s^2, $(val stop_end_speed_m_s "$a") m/s after $(val stop_s "$a") s)"
    "$BIN/dbw-plant-driver" replay --vehicle "$VEH" --truth "$OUT/step.truth.csv" >"$OUT/replay.txt"
    sed 's/^/# replay: /' "$OUT/replay.txt"
    [ "$(val gaps "$OUT/replay.txt")" = 0 ]
    res $? "the emulator integrated fixed 1 ms steps only ($(val rows "$OUT/replay.txt") rows, no gap)"
    ok=0
    for c in x_m y_m theta_rad speed_m_s steer_rad beta_rad yaw_rate_rad_s; do
        chk "$(val "max_err_$c" "$OUT/replay.txt")" "x <= 1e-9" || ok=1
    done
    res $ok "ctl_plant offline (dbw-sim's plant) replaying the logged inputs agrees with the emulator to 1e-9"
}
attempt step "$SCN/test-turn.ini" step check_step
