# tests/hil/op_common.sh: sourced by tests/hil/test_operator*.sh (issue 6).
#
# The vehicle: PEER=gateway (the default where vcan0 exists, i.e. inside
# hil/vm) is the real dbw-gatewayd ([dds] enabled, secure) driving dbw-plant on
# vcan0; PEER=fake is dbw-op-peer (tests/op_peer_main.c), a TEST STAND-IN with
# the real bridge and validation behind a tiny fake vehicle (for hosts without
# SocketCAN).
#
# Sets up: TAP helpers, the console wrappers, the test PKI, a secure vehicle
# (under SCHED_FIFO where permitted, to check Cyclone's threads stay
# SCHED_OTHER) and a long path file. Every console call has a timeout; no
# absolute time is asserted. The vehicle's logs are kept in
# $BUILD/test-logs/operator/.
set -u
BUILD=${BUILD:-build}
top=$(cd "$(dirname "$0")/../.." && pwd) # $0: the sourcing test_*.sh
cd "$top"
B=$BUILD/bin
PEER_BIN=$B/dbw-op-peer
if [ -z "${PEER:-}" ]; then
    if ip link show vcan0 >/dev/null 2>&1; then PEER=gateway; else PEER=fake; fi
fi
[ "$PEER" = gateway ] && ! ip link show vcan0 >/dev/null 2>&1 && { echo "not ok 1 - PEER=gateway needs vcan0 (run inside hil/vm)"; exit 0; }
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

. tests/hil/stall.sh
# A failing check is a skip only when the vehicle is in a timeout-type
# SAFE_STOP whose first timeout fault on the bus came after the last failing
# check (byte $fail_from of the vehicle's bus capture, 0 at each start of the
# vehicle) and a VM stall is tied to it (see disturbed). A SAFE_STOP is
# latched until the daemon restarts, so the first check to fail after it is
# the one it made fail (checks in between, a "stop" command for one, pass in
# SAFE_STOP too); every later failure, and every other one, is a failure.
# (chk_hold set: several checks of one attempt read the same result and share
# one verdict: a failure among them moves $fail_from only at hold_end.)
busz() { z=0; [ -n "${busl:-}" ] && [ -f "$busl" ] && z=$(stat -c %s "$busl" 2>/dev/null || echo 0); echo "$z"; }
fail_from=0
ok() { n=$((n + 1)); echo "ok $n - $*"; }
nok() {
    n=$((n + 1))
    if disturbed; then echo "ok $n - $* # SKIP $stall"; else echo "not ok $n - $*"; [ -n "${nostall:-}" ] && echo "# $nostall"; fi
    if [ -n "${chk_hold:-}" ]; then held_fail=1; else fail_from=$(busz); fi
}
# hold_end: the end of a chk_hold group; a failure in it moves $fail_from
hold_end() { chk_hold=""; [ -n "${held_fail:-}" ] && fail_from=$(busz); held_fail=""; }
# disturbed: true when the daemon (PEER=gateway) is in a SAFE_STOP with a
# timeout-type reason, the first timeout-type fault on the bus came after the
# last failing check (byte $fail_from of the capture), and a STEERING_REPORT
# gap (dbw-plant: every 10 ms, SCHED_FIFO on CPU 0) longer than the tripped
# watchdog overlaps that fault's window, or the daemon's CPU alone stood still
# through it (stall_tied, tests/hil/stall.sh): the whole VM stalled, the PLCs
# disengaged through no fault of the daemon. Sets $stall to the numbers, or
# $nostall to why not.
disturbed() {
    nostall=""
    [ "$PEER" = gateway ] && [ -n "${glog:-}" ] || return 1
    f=$(grep -o 'mode SAFE_STOP: fault [a-z_]*' "$glog" | tail -n 1 | awk '{ print $4 }')
    case $f in plc_disengaged|plc_report|sensor_timeout|enable_timeout|gps_lost) ;; *) return 1 ;; esac
    # the latched SAFE_STOP's first fault does not move: measured once per
    # capture and fault (the capture is large, the TCG VM slow)
    if [ "${st_key:-}" != "$busl:$f" ]; then
        st_key="$busl:$f"
        STALL_POS_FILE=$work/stall.pos stall_tied "$busl" 0 >"$work/stall.txt"; st_rc=$?
        st_why=$(cat "$work/stall.txt"); st_pos=$(cat "$work/stall.pos" 2>/dev/null || echo -1)
        [ "$st_pos" -lt 0 ] && st_key="" # not on the bus yet (candump's buffer): measure again next time
    fi
    if [ "$st_pos" -lt 0 ]; then
        nostall="the vehicle is in SAFE_STOP $f, no stall tied to it: $st_why"; return 1
    elif [ "$st_pos" -lt "$fail_from" ]; then
        nostall="the vehicle is in SAFE_STOP $f, whose first timeout fault on the bus came before the last failing check (byte $st_pos < $fail_from of the capture): that check was its failure, not this one"; return 1
    elif [ "$st_rc" -ne 0 ]; then
        nostall="the vehicle is in SAFE_STOP $f, no stall tied to it: $st_why"; return 1
    fi
    stall="the vehicle is in SAFE_STOP $f after a stall of the TCG VM since the last failing check: $st_why"
    return 0
}
skip() { n=$((n + 1)); echo "ok $n - $1 # SKIP $2"; }
diag() { echo "# $*"; }

keep=$BUILD/test-logs/operator
mkdir -p "$keep"
cleanup() {
    for p in $pids; do kill -CONT "$p" 2>/dev/null; kill "$p" 2>/dev/null; done
    wait 2>/dev/null
    for f in "$work"/*.log "$work"/*.err "$work"/*.bus; do [ -f "$f" ] && cp "$f" "$keep/$(basename "$0" .sh).$(basename "$f")"; done
    for ns in dbwop_a dbwop_b; do ip netns del "$ns" 2>/dev/null; done
    rm -rf "$work"
}
# a TERM (the runner's timeout) or INT ends the script (the EXIT trap cleans up)
trap cleanup EXIT
trap 'exit 143' TERM
trap 'exit 130' INT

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
    "$PEER_BIN" --domain "$DOM" --lease $LEASE "$@" >"$log" 2>&1 &
    peer_pid=$!
    pids="$pids $peer_pid"
}
wait_peer() {
    i=0
    while [ $i -lt 30 ]; do
        kill -0 "$peer_pid" 2>/dev/null || return 1 # the vehicle exited
        "$CON" --domain "$DOM" --timeout $T --lease $LEASE "$@" status >/dev/null 2>&1 && return 0
        i=$((i + 1))
    done
    return 1
}
stop_peer() { kill "$1" 2>/dev/null; wait "$1" 2>/dev/null; }

# start_gateway LOGNAME [NETNS] [--set K=V...]: dbw-plant and dbw-gatewayd on
# vcan0 (of network namespace NETNS when given, "" for none; its CYCLONEDDS_URI
# is $NSURI); peer_pid = the daemon, plant_pid = the plant. Secure unless a
# --set says dds.security=false.
start_gateway() {
    glog=$work/$1.log; gname=$1; nsx=""; [ -n "$2" ] && nsx="ip netns exec $2 env CYCLONEDDS_URI=$NSURI"; shift 2
    busl=$work/$gname.bus; fail_from=0
    $nsx candump -L vcan0 >"$busl" 2>/dev/null &
    cd_pid=$!
    pids="$pids $cd_pid"
    # the emulated nodes stand for separate hardware (as in test_gateway.sh)
    prt=""; chrt -f 60 taskset -c 0 true 2>/dev/null && prt="chrt -f 60 taskset -c 0"
    $nsx $prt $B/dbw-plant --can vcan0 --vehicle src/control/params/minibaja.ini --scenario hil/gateway/plant-exp2.ini \
        >/dev/null 2>"$work/$gname.plant.err" &
    plant_pid=$!
    pids="$pids $plant_pid"
    sleep 0.5
    V=$SEC/vehicle
    $nsx $B/dbw-gatewayd --config hil/gateway-vcan.ini --set run.autostart=false --set path.file= \
        --set dds.domain=$DOM --set dds.lease=$LEASE --set dds.lost_console=stop \
        --set dds.identity_ca=$top/$SEC/ca.pem --set dds.permissions_ca=$top/$SEC/ca.pem \
        --set dds.governance=$top/$SEC/governance.p7s --set dds.identity_cert=$top/$V/cert.pem \
        --set dds.private_key=$top/$V/key.pem --set dds.permissions=$top/$V/permissions.p7s \
        "$@" --set dds.enabled=true >"$glog" 2>&1 & # enabled last: each --set is checked whole
    peer_pid=$!
    pids="$pids $peer_pid"
}
stop_gateway() { stop_peer "$peer_pid"; stop_peer "$plant_pid"; stop_peer "$cd_pid"; glog=""; }

for f in "$PEER_BIN" "$CON" $B/dbw-gatewayd $B/dbw-plant; do
    if [ ! -x "$f" ]; then nok "$f is built"; exit 0; fi
done
if [ "$PEER" = gateway ]; then
    diag "vehicle: dbw-gatewayd + dbw-plant on vcan0; domain $DOM; Cyclone config $CYCLONEDDS_URI"
else
    diag "vehicle stand-in: dbw-op-peer (FAKE vehicle); domain $DOM; Cyclone config $CYCLONEDDS_URI"
fi
# wait_mode MODE: poll status until the vehicle reports MODE (a stop takes the
# braking time); a latched SAFE_STOP (left only by a restart) ends the wait at
# once when MODE is another one (40 polls of a console in the TCG VM took the
# op test past the runner's 600 s timeout). The console names the daemon's
# SAFE_STOP "FAULT" (dbw_msgs.idl's modes): both end the wait.
wait_mode() {
    i=0
    while [ $i -lt 40 ]; do
        con status
        has "mode: $1" && return 0
        [ "$1" != SAFE_STOP ] && [ "$1" != FAULT ] && { has "mode: SAFE_STOP" || has "mode: FAULT"; } && return 1
        i=$((i + 1)); sleep 1
    done
    return 1
}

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
if [ "$PEER" = gateway ]; then
    # the daemon picks its own RT policy ([schedule] rt = auto); its operator
    # thread (dbw-op) and Cyclone's threads must stay SCHED_OTHER; its own RT
    # threads (dbw-TASK, dbw-server, dbw-canrx, dbw-cantx) and the main thread
    # (dbw-gatewayd) are left out of the check
    start_gateway peer ""
else
    $rt "$PEER_BIN" --domain "$DOM" --lease $LEASE --sec-dir "$SEC" --lost-console stop >"$log" 2>&1 &
    peer_pid=$!
    pids="$pids $peer_pid"
fi
if wait_peer --sec-dir "$SEC"; then ok "secure vehicle answers a secure console"; else nok "secure vehicle answers"; sed 's/^/#   /' "$log"; exit 0; fi
if [ -n "$rt" ]; then
    bad=""
    for t in /proc/$peer_pid/task/*; do
        [ "$(basename "$t")" = "$peer_pid" ] && continue
        c=$(cat "$t/comm")
        [ "$PEER" = gateway ] && [ "$c" != dbw-op ] && case $c in dbw-*) true ;; *) false ;; esac && continue
        pol=$(awk '{print $41}' "$t/stat")
        [ "$pol" = 0 ] || bad="$bad $(cat "$t/comm")=$pol"
    done
    [ "$PEER" = gateway ] && diag "daemon threads: $(for t in /proc/$peer_pid/task/*; do printf '%s=%s ' "$(cat "$t/comm")" "$(awk '{print $41}' "$t/stat")"; done)"
    names=$(for t in /proc/$peer_pid/task/*; do cat "$t/comm"; done | tr '\n' ' ')
    if [ "$PEER" = gateway ] && ! echo "$names" | grep -q dbw-op; then bad="$bad (no dbw-op thread)"; fi
    if [ -z "$bad" ]; then ok "Cyclone threads SCHED_OTHER although the process runs SCHED_FIFO ($names)"
    else nok "Cyclone threads SCHED_OTHER (not:$bad)"; fi
else
    skip "Cyclone threads SCHED_OTHER under an RT process" "chrt -f not permitted here"
fi

# long enough (about 430 m) that no run reaches its end during a test, even in a
# slow VM; every point has its speed (a file mixing 2 and 3 fields is refused)
printf 'x,y,speed\n0,0,1\n100,0,1\n200,20,1.2\n300,60,1\n400,120,1\n' >"$work/path.csv"

