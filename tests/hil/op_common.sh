# tests/hil/op_common.sh: sourced by tests/hil/test_operator*.sh (issue 6).
#
# THE VEHICLE IN THESE TESTS IS dbw-op-peer, a TEST STAND-IN
# (tests/op_peer_main.c): the real bridge and validation behind a tiny fake
# vehicle. The end-to-end tests against dbw-gatewayd are NOT done until the
# daemon exists; switch PEER below to the daemon then.
#
# Sets up: TAP helpers, the console wrappers, the test PKI, a secure vehicle
# (under SCHED_FIFO where permitted, to check Cyclone's threads stay
# SCHED_OTHER) and a long path file. Every console call has a timeout; no
# absolute time is asserted.
set -u
BUILD=${BUILD:-build}
top=$(cd "$(dirname "$0")/../.." && pwd) # $0: the sourcing test_*.sh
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

# long enough (about 450 m) that no run reaches its end during a test, even in a slow VM
printf 'x,y,speed\n0,0\n100,0\n200,20,1.2\n300,60\n400,120\n' >"$work/path.csv"

