#!/bin/sh
# tests/hil/test_operator.sh: the operator interface over Cyclone DDS (issue 6).
#
# Runs inside hil/vm (`hil/vm -- sh tests/hil/test_operator.sh`), or on a host
# (loopback works there too; the network-namespace test then SKIPs).
#
# THE VEHICLE HERE IS dbw-op-peer, a TEST STAND-IN (tests/op_peer_main.c): the
# real bridge and validation behind a tiny fake vehicle. The end-to-end tests
# against dbw-gatewayd are NOT done until the daemon exists; switch PEER below
# to the daemon then.
#
# Prints TAP lines. Every console call has a timeout; no absolute time is
# asserted (the lost-vehicle detection time is printed as a measurement).
set -u
BUILD=${BUILD:-build}
top=$(cd "$(dirname "$0")/../.." && pwd)
cd "$top"
B=$BUILD/bin
PEER=$B/dbw-op-peer
CON=$B/dbw-console
SEC=$BUILD/security
work=$(mktemp -d "${TMPDIR:-/tmp}/dbw-op-test.XXXXXX")
DOM=$((100 + $$ % 100))
export CYCLONEDDS_URI="file://$top/hil/dds/loopback.xml"
# The VM is emulated (TCG) and shares 2 cores with other runs: give answers
# more time and leases more slack there (a stall longer than the lease is,
# correctly, a lost peer).
if [ "${DBW_IN_VM:-0}" = 1 ]; then T=30 TN=10 LEASE=3; else T=5 TN=3 LEASE=1; fi
n=0
pids=""

ok() { n=$((n + 1)); echo "ok $n - $*"; }
nok() { n=$((n + 1)); echo "not ok $n - $*"; }
skip() { n=$((n + 1)); echo "ok $n - $1 # SKIP $2"; }
diag() { echo "# $*"; }

cleanup() {
    for p in $pids; do kill -CONT "$p" 2>/dev/null; kill "$p" 2>/dev/null; done
    wait 2>/dev/null
    for ns in dbwop_a dbwop_b; do ip netns del "$ns" 2>/dev/null; done
    rm -rf "$work"
}
trap cleanup EXIT INT TERM

# con ARGS...: run the console (secure, identity console); output in $work/out, status in $rc
con() {
    "$CON" --domain "$DOM" --timeout $T --lease $LEASE --sec-dir "$SEC" "$@" >"$work/out" 2>&1
    rc=$?
}
# expect RC WHAT ARGS...: con ARGS; TAP line WHAT with the status and output on failure
expect() {
    want=$1 what=$2; shift 2
    con "$@"
    if [ "$rc" -eq "$want" ]; then ok "$what"; else nok "$what (exit $rc, want $want)"; sed 's/^/#   /' "$work/out"; fi
}
has() { grep -q -- "$1" "$work/out"; }
# state: mode, path id and tuning id of the vehicle, one line
state() {
    "$CON" --domain "$DOM" --timeout $T --lease $LEASE --sec-dir "$SEC" status 2>/dev/null | grep -E '^(mode|path|tuning in use):' | tr '\n' ' '
}

start_peer() { # LOGNAME ARGS...
    log=$work/$1.log; shift
    "$PEER" --domain "$DOM" --lease $LEASE "$@" >"$log" 2>&1 &
    peer_pid=$!
    pids="$pids $peer_pid"
}
wait_peer() {
    i=0
    while [ $i -lt 30 ]; do
        "$CON" --domain "$DOM" --timeout $T --lease $LEASE "$@" status >/dev/null 2>&1 && return 0
        i=$((i + 1))
    done
    return 1
}
stop_peer() { kill "$1" 2>/dev/null; wait "$1" 2>/dev/null; }

for f in "$PEER" "$CON"; do
    if [ ! -x "$f" ]; then nok "$f is built"; exit 0; fi
done
diag "vehicle stand-in: dbw-op-peer (FAKE vehicle); domain $DOM; Cyclone config $CYCLONEDDS_URI"

# ---- PKI ----------------------------------------------------------------------
if hil/security/make-pki.sh "$SEC" >"$work/pki.log" 2>&1 && [ -f "$SEC/vehicle/permissions.p7s" ]; then
    ok "test PKI made (CA, governance, vehicle/console/observer permissions signed with openssl smime)"
else
    nok "test PKI made"; sed 's/^/#   /' "$work/pki.log"; exit 0
fi

# ---- a secure vehicle, its Cyclone threads in the normal class ---------------------
rt=""
if chrt -f 5 true 2>/dev/null; then rt="chrt -f 5"; fi
log=$work/peer.log
$rt "$PEER" --domain "$DOM" --lease $LEASE --sec-dir "$SEC" --lost-console stop >"$log" 2>&1 &
peer_pid=$!
pids="$pids $peer_pid"
if wait_peer --sec-dir "$SEC"; then ok "secure vehicle answers a secure console"; else nok "secure vehicle answers"; sed 's/^/#   /' "$log"; exit 0; fi
if [ -n "$rt" ]; then
    bad=""
    for t in /proc/$peer_pid/task/*; do
        [ "$(basename "$t")" = "$peer_pid" ] && continue
        pol=$(awk '{print $41}' "$t/stat")
        [ "$pol" = 0 ] || bad="$bad $(cat "$t/comm")=$pol"
    done
    names=$(for t in /proc/$peer_pid/task/*; do cat "$t/comm"; done | tr '\n' ' ')
    if [ -z "$bad" ]; then ok "Cyclone threads SCHED_OTHER although the process runs SCHED_FIFO ($names)"
    else nok "Cyclone threads SCHED_OTHER (not:$bad)"; fi
else
    skip "Cyclone threads SCHED_OTHER under an RT process" "chrt -f not permitted here"
fi

# ---- the run: path, speed, start, tune, watch, stop, log --------------------------
# long enough (about 450 m) that no run reaches its end during the test, even in a slow VM
printf 'x,y,speed\n0,0\n100,0\n200,20,1.2\n300,60\n400,120\n' >"$work/path.csv"
expect 0 "path load accepted" path load "$work/path.csv"
expect 0 "path show returns the active path" path show
if has "5 points" && has "^200,20,1.2$"; then ok "active path is the loaded one (5 points, speeds kept)"; else nok "active path is the loaded one"; sed 's/^/#   /' "$work/out"; fi
expect 0 "speed 1.0 accepted" speed 1.0
expect 0 "start accepted" start
con status
if has "mode: RUNNING"; then ok "status shows RUNNING"; else nok "status shows RUNNING"; sed 's/^/#   /' "$work/out"; fi
expect 0 "tasks shows the task statistics" tasks
if has "^fake_tau1 "; then ok "task statistics list the vehicle's tasks"; else nok "task statistics list the vehicle's tasks"; sed 's/^/#   /' "$work/out"; fi
expect 0 "tune r=40 accepted and applied" tune r=40
if has "applied: " && has " r=40 "; then ok "applied tuning has r=40"; else nok "applied tuning has r=40"; sed 's/^/#   /' "$work/out"; fi
tid=$(sed -n 's/^applied: tuning id \([0-9]*\).*/\1/p' "$work/out")
con status
if [ -n "$tid" ] && has "tuning in use: id $tid"; then ok "telemetry reports the applied tuning id $tid"; else nok "telemetry reports the applied tuning id ($tid)"; sed 's/^/#   /' "$work/out"; fi
expect 0 "watch shows 3 refreshed lines" --count 3 watch
if [ "$(tr '\r' '\n' <"$work/out" | grep -c 'RUNNING')" -ge 3 ]; then ok "watch lines show RUNNING"; else nok "watch lines show RUNNING"; fi
diag "watch screen: $(tr '\r' '\n' <"$work/out" | grep RUNNING | tail -n 1)"
sleep 1
expect 0 "stop accepted" stop
con status
if has "mode: IDLE"; then ok "status shows IDLE after stop"; else nok "status shows IDLE after stop"; fi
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
printf '0,0\n1,0\nnan,2\n3,3\n' >"$work/nan.csv"
rej "path with NaN" "path point 2: coordinate is not finite" path load "$work/nan.csv"
printf '0,0\n' >"$work/one.csv"
rej "path with one point" "at least 2" path load "$work/one.csv"
printf '0,0\n1,0\n1,0\n2,0\n' >"$work/rep.csv"
rej "path with a repeated point" "point 2 repeats point 1" path load "$work/rep.csv"
printf '0,0\n1,0,1\n2,0,9\n' >"$work/fast.csv"
rej "path with a speed over vmax" "path point 2: speed 9 m/s outside" path load "$work/fast.csv"
unchanged "the rejected paths"
rej "tune r out of bounds" "tuning key r = 4e+07 outside" tune r=4e7
rej "tune nu out of bounds" "tuning key nu = 60 outside" tune nu=60
rej "tune lookahead min above max" "lookahead_min_m" tune lookahead_min_m=20
unchanged "the rejected tunings"
rej "speed over vmax" "command speed: 9 m/s outside" speed 9
unchanged "the rejected speeds"
expect 0 "start again" start
before=$(state)
rej "start while running" "already running" start
rej "path while running" "only accepted while stopped" path load "$work/path.csv"
unchanged "the rejected start and path while running"
expect 0 "stop again" stop
before=$(state)
printf 'x,y\n0,0\n1,zz\n' >"$work/bad.csv"
con path load "$work/bad.csv"
if [ "$rc" -eq 1 ] && has "bad.csv:3:"; then ok "CSV syntax error names file:line (exit 1)"; else nok "CSV syntax error names file:line (exit $rc)"; sed 's/^/#   /' "$work/out"; fi
con tune bogus=1
if [ "$rc" -eq 1 ] && has "unknown key 'bogus'"; then ok "unknown tuning key refused locally (exit 1)"; else nok "unknown tuning key refused locally (exit $rc)"; fi
con events
if has "rejected (out-of-range): tuning key r = 4e+07" && has "start .* rejected (state)"; then ok "rejections are in the vehicle's events"; else nok "rejections are in the vehicle's events"; sed 's/^/#   /' "$work/out" | tail -n 5; fi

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

# ---- lost console, lost vehicle ----------------------------------------------------
expect 0 "start for the lost-console test" start
# await_line FILE: until FILE has output (the watch got telemetry), bounded
await_line() { i=0; while [ ! -s "$1" ] && [ $i -lt $((T * 5)) ]; do sleep 0.2; i=$((i + 1)); done; [ -s "$1" ]; }
"$CON" --domain "$DOM" --timeout $T --lease $LEASE --sec-dir "$SEC" watch >"$work/watch1.out" 2>&1 &
wpid=$!
await_line "$work/watch1.out"
sleep $((LEASE + 1))
kill -9 "$wpid" 2>/dev/null; wait "$wpid" 2>/dev/null
i=0; lost=""
while [ $i -lt 20 ]; do
    con events
    if has "console lost (liveliness lease"; then lost=1; break; fi
    sleep 0.5; i=$((i + 1))
done
if [ -n "$lost" ]; then ok "a killed console is noticed as lost (event)"; else nok "a killed console is noticed as lost"; sed 's/^/#   /' "$work/out" | tail -n 5; fi
# every other console of this test exited cleanly: none of them was reported lost
nlost=$(grep -c "console lost (liveliness lease" "$work/out")
if [ "$nlost" -eq 1 ]; then ok "consoles that exit cleanly are not reported lost (1 lost event, for the killed one)"
else nok "consoles that exit cleanly are not reported lost ($nlost lost events)"; fi
con status
if has "mode: IDLE"; then ok "lost-console policy 'stop' stopped the run"; else nok "lost-console policy 'stop' stopped the run"; sed 's/^/#   /' "$work/out" | head -n 3; fi
con events
if has "mode RUNNING -> IDLE: console lost (policy stop)"; then ok "the stop names its reason (console lost, policy stop)"; else nok "the stop names its reason"; fi

"$CON" --domain "$DOM" --timeout $T --lease $LEASE --sec-dir "$SEC" watch >"$work/watch.out" 2>&1 &
wpid=$!
await_line "$work/watch.out"
t0=$(date +%s%N)
kill -STOP "$peer_pid"
wait "$wpid"; wrc=$?
t1=$(date +%s%N)
kill -CONT "$peer_pid"
if [ "$wrc" -eq 5 ] && grep -q "vehicle lost" "$work/watch.out"; then
    ok "a hung vehicle is reported lost by watch (exit 5)"
else
    nok "a hung vehicle is reported lost by watch (exit $wrc, want 5)"; tail -c 300 "$work/watch.out" | sed 's/^/#   /'
fi
diag "measured: lost vehicle reported $(( (t1 - t0) / 1000000 )) ms after SIGSTOP (liveliness lease and telemetry deadline $LEASE s)"
stop_peer "$peer_pid"

# ---- security off: an explicit setting, logged as a warning --------------------------
start_peer insecure --no-security
if wait_peer --no-security; then
    "$CON" --domain "$DOM" --timeout $T --lease $LEASE --no-security events >"$work/out" 2>&1
    if grep -q "DDS Security is OFF" "$work/insecure.log" && has "DDS Security is off by configuration"; then
        ok "security off is logged and published as a warning event"
    else
        nok "security off is logged and published as a warning event"
    fi
else
    nok "insecure vehicle answers"
fi
"$CON" --domain "$DOM" --timeout $T --lease $LEASE --no-security start >"$work/out" 2>&1; rc=$?
if [ "$rc" -eq 3 ] && has "no path loaded"; then ok "start without a path is refused with its reason"; else nok "start without a path (exit $rc)"; fi
stop_peer "$peer_pid"

# ---- two network namespaces over veth (inside hil/vm only) ---------------------------
if [ "${DBW_IN_VM:-0}" != 1 ]; then
    skip "console and vehicle in two network namespaces over veth" "runs only inside hil/vm"
else
    nsok=1
    { ip netns add dbwop_a && ip netns add dbwop_b &&
      ip link add dbwop_va type veth peer name dbwop_vb &&
      ip link set dbwop_va netns dbwop_a && ip link set dbwop_vb netns dbwop_b &&
      ip -n dbwop_a addr add 10.77.0.1/24 dev dbwop_va && ip -n dbwop_b addr add 10.77.0.2/24 dev dbwop_vb &&
      ip -n dbwop_a link set dbwop_va up && ip -n dbwop_b link set dbwop_vb up &&
      ip -n dbwop_a link set lo up && ip -n dbwop_b link set lo up; } >"$work/ns.log" 2>&1 || nsok=""
    if [ -z "$nsok" ]; then
        nok "network namespaces and veth made"; sed 's/^/#   /' "$work/ns.log"
    else
        ok "network namespaces and veth made (10.77.0.1 <-> 10.77.0.2)"
        mkcfg() { # SELF PEER
            cat <<X
<CycloneDDS><Domain Id="any"><General><Interfaces><NetworkInterface address="$1"/></Interfaces>
<AllowMulticast>false</AllowMulticast></General><Discovery><ParticipantIndex>auto</ParticipantIndex>
<MaxAutoParticipantIndex>32</MaxAutoParticipantIndex><Peers><Peer Address="$2"/></Peers></Discovery></Domain></CycloneDDS>
X
        }
        mkcfg 10.77.0.1 10.77.0.2 >"$work/ns_a.xml"
        mkcfg 10.77.0.2 10.77.0.1 >"$work/ns_b.xml"
        ip netns exec dbwop_a env CYCLONEDDS_URI="file://$work/ns_a.xml" "$PEER" --domain "$DOM" --lease $LEASE --sec-dir "$SEC" >"$work/ns_peer.log" 2>&1 &
        nspeer=$!
        pids="$pids $nspeer"
        nscon() { ip netns exec dbwop_b env CYCLONEDDS_URI="file://$work/ns_b.xml" "$CON" --domain "$DOM" --timeout $T --lease $LEASE --sec-dir "$SEC" "$@" >"$work/out" 2>&1; rc=$?; }
        steps="path_load speed start watch stop log"
        good=1
        for s in $steps; do
            case $s in
                path_load) nscon path load "$work/path.csv" ;;
                speed) nscon speed 1.0 ;;
                start) nscon start ;;
                watch) nscon --count 5 watch ;;
                stop) sleep 1; nscon stop ;;
                log) nscon log fetch "$work/ns_run.csv" ;;
            esac
            if [ "$rc" -ne 0 ]; then good=""; diag "netns step $s: exit $rc"; sed 's/^/#   /' "$work/out"; break; fi
        done
        if [ -n "$good" ] && [ "$(wc -l <"$work/ns_run.csv")" -gt 2 ]; then
            ok "console in one netns completes a secure run with the vehicle in another, over veth"
        else
            nok "console in one netns completes a secure run with the vehicle in another"
        fi
        stop_peer "$nspeer"
    fi
fi
diag "end-to-end with dbw-gatewayd: NOT DONE (the daemon does not exist yet; these tests use dbw-op-peer)"
echo "1..$n"
