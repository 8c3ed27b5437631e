#!/bin/sh
# tests/hil/test_operator.sh: the operator interface over Cyclone DDS (issue 6),
# part 1: a secure run (path, speed, start, tune applied, watch, stop, run log),
# every kind of rejection with its reason and nothing changed, and DDS Security
# (no credentials, another CA, the observer). Part 2: test_operator_lost.sh.
#
# Runs inside hil/vm (`hil/vm -- sh tests/hil/test_operator.sh`) or on a host.
# The vehicle is dbw-gatewayd + dbw-plant on vcan0 (PEER=gateway, the default
# where vcan0 exists) or the dbw-op-peer stand-in (PEER=fake); see
# tests/hil/op_common.sh. Prints TAP lines.
. "$(dirname "$0")/op_common.sh"

# ---- the run: path, speed, start, tune, watch, stop, log --------------------------
# op_run: the run and every rejection against one daemon. When a check of it
# is a skip because a stall of the whole TCG VM disengaged the PLCs
# (disturbed, op_common.sh: the stall measured on the bus and tied to the
# SAFE_STOP that made it fail), the daemon's SAFE_STOP is latched and every
# later check of the run would fail for it: the daemon is restarted and the
# run repeated, at most OP_ATTEMPTS times in all (3, as test_gateway.sh's
# closed-loop cases), each retry a "# RETRY" line with its measured stall;
# the earlier attempts' lines stay in the log as comments.
op_run() {
    expect 0 "path load accepted" path load "$work/path.csv"
    expect 0 "path show returns the active path" path show
    if has "5 points" && has "^200,20,1.2$"; then ok "active path is the loaded one (5 points, speeds kept)"; else nok "active path is the loaded one"; sed 's/^/#   /' "$work/out"; fi
    expect 0 "speed 1.0 accepted" speed 1.0
    expect 0 "start accepted" start
    con status
    if has "mode: RUNNING"; then ok "status shows RUNNING"; else nok "status shows RUNNING"; sed 's/^/#   /' "$work/out"; fi
    expect 0 "tasks shows the task statistics" tasks
    if has "^fake_tau1 " || has "^tau1 "; then ok "task statistics list the vehicle's tasks"; else nok "task statistics list the vehicle's tasks"; sed 's/^/#   /' "$work/out"; fi
    # the release latency (start minus release) of each task: a column of its own
    # (the stand-in publishes 120/450 us for fake_tau1; the daemon its measured ones)
    if has "release p99/max us" && { has "^fake_tau1 .* 120/450 " ||
        awk '$1 == "tau1" { for (i = 2; i <= NF; i++) if ($i ~ /^[0-9]+\/[0-9]+$/) n++; found = 1 }
             END { exit !(found && n == 1) }' "$work/out"; }; then
        ok "task statistics carry each task's release latency p99/max"
    else nok "task statistics carry each task's release latency p99/max"; sed 's/^/#   /' "$work/out"; fi
    expect 0 "tune r=40 lookahead_max_m=5 accepted and applied" tune r=40 lookahead_max_m=5
    if has "applied: " && has " r=40 " && has "lookahead_max_m=5"; then ok "applied tuning has r=40 and lookahead_max_m=5"; else nok "applied tuning has r=40 and lookahead_max_m=5"; sed 's/^/#   /' "$work/out"; fi
    tid=$(sed -n 's/^applied: tuning id \([0-9]*\).*/\1/p' "$work/out")
    con status
    if [ -n "$tid" ] && has "tuning in use: id $tid"; then ok "telemetry reports the applied tuning id $tid"; else nok "telemetry reports the applied tuning id ($tid)"; sed 's/^/#   /' "$work/out"; fi
    expect 0 "watch shows 3 refreshed lines" --count 3 watch
    if [ "$(tr '\r' '\n' <"$work/out" | grep -c 'RUNNING')" -ge 3 ]; then ok "watch lines show RUNNING"; else nok "watch lines show RUNNING"; fi
    diag "watch screen: $(tr '\r' '\n' <"$work/out" | grep RUNNING | tail -n 1)"
    sleep 1
    expect 0 "stop accepted" stop
    if wait_mode IDLE; then ok "status shows IDLE after stop"; else nok "status shows IDLE after stop"; sed 's/^/#   /' "$work/out"; fi
    [ "$PEER" = gateway ] && sleep 1 # the run log goes out on the next operator poll once quiet
    expect 0 "log fetch writes the run log" log fetch "$work/run.csv"
    lines=$(($(wc -l <"$work/run.csv" 2>/dev/null || echo 1) - 1))
    if head -n 1 "$work/run.csv" 2>/dev/null | grep -q '^t_s,x_m,y_m,theta_rad,speed_m_s,steer_cmd_rad,steer_act_rad,lateral_err_m$' && [ "$lines" -ge 5 ]; then
        ok "run log CSV has its header and $lines samples"
    else
        nok "run log CSV has its header and samples ($lines)"
    fi

    # ---- rejections: each returns its reason and changes nothing ----------------------
    before=$(state)
    rej() { # WHAT REASON_PATTERN ARGS...
        what=$1 pat=$2; shift 2
        con "$@"
        if [ "$rc" -eq 3 ] && has "$pat"; then ok "$what: refused with its reason"
        else nok "$what: refused with its reason (exit $rc, want 3 and '$pat')"; sed 's/^/#   /' "$work/out"; fi
    }
    # unchanged WHAT: the vehicle's mode, path id and tuning id are what they were
    # before the group of rejections WHAT (one status call per group: the VM is slow)
    unchanged() {
        now=$(state)
        if [ -n "$now" ] && [ "$now" = "$before" ]; then ok "$1: nothing changed ($now)"
        else nok "$1: nothing changed"; diag "before: $before"; diag "after:  $now"; fi
    }
    # the console reads a path file with the vehicle's own parser and rules
    # (src/config/dbw_cfg_path.h): a bad file is refused before it is sent (exit 1,
    # FILE:LINE); the vehicle's validation of the same rules is
    # tests/test_op_validate.c's. The vehicle's speed limit is the vehicle's.
    local_rej() { # WHAT REASON_PATTERN ARGS...
        what=$1 pat=$2; shift 2
        con "$@"
        if [ "$rc" -eq 1 ] && has "$pat"; then ok "$what: refused by the console with its reason (exit 1)"
        else nok "$what: refused by the console with its reason (exit $rc, want 1 and '$pat')"; sed 's/^/#   /' "$work/out"; fi
    }
    printf '0,0\n1,0\nnan,2\n3,3\n' >"$work/nan.csv"
    local_rej "path with NaN" "nan.csv:3: x 'nan' is not a finite number" path load "$work/nan.csv"
    printf '0,0\n' >"$work/one.csv"
    local_rej "path with one point" "a path needs at least 2" path load "$work/one.csv"
    printf '0,0\n1,0\n1,0\n2,0\n' >"$work/rep.csv"
    local_rej "path with a repeated point" "rep.csv:3: (1, 0) repeats the previous point" path load "$work/rep.csv"
    printf '0,0\n99999,0\n' >"$work/long.csv"
    local_rej "path 99,999 m long" "path is 99999 m long: the limit is 1000 m" path load "$work/long.csv"
    printf '0,0,1\n1,0,1\n2,0,9\n' >"$work/fast.csv"
    rej "path with a speed over vmax" "path point 2: speed 9 m/s outside" path load "$work/fast.csv"
    unchanged "the rejected paths"
    rej "tune r out of bounds" "tuning key r = 4e+07 outside" tune r=4e7
    rej "tune nu out of bounds" "tuning key nu = 60 outside" tune nu=60
    rej "tune lookahead min above max" "lookahead_min_m" tune lookahead_min_m=20
    if [ "$PEER" = gateway ]; then
        rej "tune a key this vehicle does not apply (horizon)" "tuning key nu is not applied by this vehicle" tune nu=20
    fi
    unchanged "the rejected tunings"
    rej "speed over vmax" "command speed: 9 m/s outside" speed 9
    unchanged "the rejected speeds"
    expect 0 "start again" start
    before=$(state)
    rej "start while running" "already running" start
    rej "path while running" "only accepted while stopped" path load "$work/path.csv"
    unchanged "the rejected start and path while running"
    expect 0 "stop again" stop
    wait_mode IDLE >/dev/null
    before=$(state)
    printf 'x,y\n0,0\n1,zz\n' >"$work/bad.csv"
    con path load "$work/bad.csv"
    if [ "$rc" -eq 1 ] && has "bad.csv:3:"; then ok "CSV syntax error names file:line (exit 1)"; else nok "CSV syntax error names file:line (exit $rc)"; sed 's/^/#   /' "$work/out"; fi
    con tune bogus=1
    if [ "$rc" -eq 1 ] && has "unknown key 'bogus'"; then ok "unknown tuning key refused locally (exit 1)"; else nok "unknown tuning key refused locally (exit $rc)"; fi
    con events
    if has "rejected (out-of-range): tuning key r = 4e+07" && has "start .* rejected (state)"; then ok "rejections are in the vehicle's events"; else nok "rejections are in the vehicle's events"; sed 's/^/#   /' "$work/out" | tail -n 5; fi
}
OP_ATTEMPTS=${OP_ATTEMPTS:-3}
n0=$n attempt=1
while :; do
    n=$n0
    op_run >"$work/run$attempt.tap" 2>&1
    why=$(sed -n 's/^ok [0-9]* - .* # SKIP \(the vehicle is in SAFE_STOP .* after a stall of the TCG VM .*\)$/\1/p' "$work/run$attempt.tap" | head -n 1)
    if [ -n "$why" ] && [ $attempt -lt "$OP_ATTEMPTS" ]; then
        echo "# RETRY operator-run: attempt $attempt: $why; the daemon restarted, the run and its rejections repeated"
        sed "s/^/#   attempt $attempt: /" "$work/run$attempt.tap"
        stop_gateway
        st_key=""
        start_gateway "peer-a$((attempt + 1))" ""
        log=$glog
        wait_peer --sec-dir "$SEC" || diag "the restarted vehicle does not answer yet"
        attempt=$((attempt + 1))
        continue
    fi
    cat "$work/run$attempt.tap"
    break
done

# ---- security ---------------------------------------------------------------------
before=$(state)
"$CON" --domain "$DOM" --timeout $TN --lease $LEASE --no-security status >"$work/out" 2>&1; rc=$?
if [ "$rc" -eq 4 ]; then ok "a participant without credentials does not see the vehicle (exit 4)"; else nok "no-credentials status (exit $rc, want 4)"; sed 's/^/#   /' "$work/out"; fi
"$CON" --domain "$DOM" --timeout $TN --lease $LEASE --no-security start >"$work/out" 2>&1; rc=$?
if [ "$rc" -eq 4 ] && [ "$(state)" = "$before" ]; then ok "a participant without credentials cannot command it (exit 4, nothing changed)"; else nok "no-credentials start (exit $rc, want 4)"; fi
"$CON" --domain "$DOM" --timeout $TN --lease $LEASE --ca "$SEC/rogue-ca/ca.pem" --cert "$SEC/rogue/cert.pem" --key "$SEC/rogue/key.pem" \
    --perm-ca "$SEC/ca.pem" --governance "$SEC/governance.p7s" --permissions "$SEC/rogue/permissions.p7s" start >"$work/out" 2>&1; rc=$?
if [ "$rc" -eq 4 ] && [ "$(state)" = "$before" ]; then ok "an identity from another CA is not authenticated (exit 4, nothing changed)"; else nok "rogue-CA start (exit $rc, want 4)"; sed 's/^/#   /' "$work/out" | tail -n 3; fi
con --identity observer status
if [ "$rc" -eq 0 ] && has "mode: IDLE"; then ok "the observer reads telemetry"; else nok "the observer reads telemetry (exit $rc)"; sed 's/^/#   /' "$work/out"; fi
for c in start "tune r=20"; do
    # shellcheck disable=SC2086
    con --identity observer $c
    if [ "$rc" -eq 6 ] && has "refused by DDS Security: identity 'observer' may not publish" && [ "$(state)" = "$before" ]; then
        ok "the observer's '$c' is refused by DDS Security (exit 6, nothing changed)"
    else
        nok "the observer's '$c' is refused (exit $rc, want 6)"; sed 's/^/#   /' "$work/out"
    fi
done
con --identity observer path load "$work/path.csv"
if [ "$rc" -eq 6 ]; then ok "the observer's path is refused by DDS Security (exit 6)"; else nok "the observer's path is refused (exit $rc)"; fi

if [ "$PEER" = gateway ]; then diag "end-to-end against dbw-gatewayd + dbw-plant on vcan0"; grep -E 'dds|operator|J2: tuning|J3: operator|run log' "$log" | head -n 20 | sed 's/^/#   daemon: /'
else diag "vehicle was the dbw-op-peer stand-in (PEER=fake)"; fi
echo "1..$n"
