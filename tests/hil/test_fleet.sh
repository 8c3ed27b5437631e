#!/bin/sh
# tests/hil/test_fleet.sh: a fleet on one DDS domain (issue 18), inside hil/vm.
#
# Three vehicles, each dbw-gatewayd + dbw-plant on a vcan0 of its own in its
# own network namespace (dbwfl_1..3, 10.79.K.1), and the console in a fourth
# (dbwfl_c, 10.79.9.1), joined over veth through the VM's root namespace
# (it routes): one secure DDS domain. Discovery is unicast, the vehicles'
# peer the console's host only (a hub: in the TCG VM the secure handshakes
# of a full mesh, 6 instead of 3 per console, starved the vehicles' first
# seconds), the console's peers the three vehicles.
# The fleet's identities are hil/security/fleet-hil.txt: `ops` commands baja1
# and baja2 and may only observe baja3; `watcher` observes all. Checks: the
# fleet console lists the three; a verb without --vehicle or with an unknown
# name is refused naming the known ones; ops drives baja1 (the paper's exp2
# S-path, LGPC) and baja2 (a single lane change, pure pursuit) at once; a
# request written into baja1's topics for baja2 is ignored, counted and logged
# by baja1; ops commanding baja3 and watcher commanding anyone are refused by
# DDS Security; stopping baja2 leaves baja1 driving; baja1 drives to the end
# of its path; a daemon that exits leaves the other two on the domain.
#
# The TCG VM is nearly full with three vehicles (session 11, measured inside
# it, all idle: CPU 0 92 % busy with the three plants at SCHED_FIFO waking
# every 1 ms, CPU 1 68 % with the three daemons, 26 % each), and each
# console process is a new secure participant whose handshakes take 10 to
# 20 s per vehicle there. So: the plants wake every 5 ms (dbw-plant
# --wake-ms 5: the same 1 ms physics steps, their frames up to 4 ms late);
# the daemons keep their RT threads (at SCHED_OTHER two driving daemons
# missed their steering commands while a console handshook: PLC CMD_TIMEOUT,
# SAFE_STOP); ops drives through one `dbw-console session` (one participant,
# one handshake per vehicle for every verb of the test) and the watcher
# through one `fleet` table for the whole test plus one refused start.
#
# A check about a driving vehicle may skip only when that vehicle's daemon is
# in a timeout-type SAFE_STOP tied to a measured VM stall (tests/hil/stall.sh
# on its own bus capture). Prints TAP lines.
set -u
BUILD=${BUILD:-build}
top=$(cd "$(dirname "$0")/../.." && pwd)
cd "$top"
B=$BUILD/bin
n=0
ok() { n=$((n + 1)); echo "ok $n - $*"; }
nok() { n=$((n + 1)); echo "not ok $n - $*"; }
skip() { n=$((n + 1)); echo "ok $n - $1 # SKIP $2"; }
diag() { echo "# $*"; }
. tests/hil/stall.sh

if [ "${DBW_IN_VM:-0}" != 1 ] && ! ip netns add dbwfl_probe 2>/dev/null; then
    skip "a fleet of three vehicles in network namespaces" "needs network namespaces (runs inside hil/vm)"
    echo "1..$n"; exit 0
fi
ip netns del dbwfl_probe 2>/dev/null
work=$(mktemp -d "${TMPDIR:-/tmp}/dbw-fleet.XXXXXX")
keep=$BUILD/test-logs/fleet
mkdir -p "$keep"
pids=""
cleanup() {
    for p in $pids; do kill "$p" 2>/dev/null; done
    wait 2>/dev/null
    for f in "$work"/*.log "$work"/*.err "$work"/*.out; do [ -f "$f" ] && cp "$f" "$keep/"; done
    for ns in dbwfl_1 dbwfl_2 dbwfl_3 dbwfl_c; do ip netns del "$ns" 2>/dev/null; done
    rm -rf "$work"
}
trap cleanup EXIT
trap 'exit 143' TERM
trap 'exit 130' INT
DOM=$((60 + $$ % 40))
# the TCG VM: answers and leases get slack (a stall longer than the lease is a lost peer)
T=240 LEASE=3
SEC=$BUILD/security-fleet

# ---- the network: four namespaces routed through the root one ----------------------
{
    for k in 1 2 3 c; do
        a=$k; [ "$k" = c ] && a=9
        ip netns add dbwfl_$k &&
            ip link add dbwfl_v$k type veth peer name dbwfl_r$k &&
            ip link set dbwfl_v$k netns dbwfl_$k &&
            ip -n dbwfl_$k addr add 10.79.$a.1/24 dev dbwfl_v$k &&
            ip -n dbwfl_$k link set dbwfl_v$k up && ip -n dbwfl_$k link set lo up &&
            ip addr add 10.79.$a.254/24 dev dbwfl_r$k && ip link set dbwfl_r$k up &&
            ip -n dbwfl_$k route add default via 10.79.$a.254 || exit 1
    done
    echo 1 >/proc/sys/net/ipv4/ip_forward
} >"$work/ns.log" 2>&1
if [ $? -ne 0 ]; then
    nok "four network namespaces routed over veth"; sed 's/^/#   /' "$work/ns.log"; echo "1..$n"; exit 0
fi
ok "four network namespaces routed over veth (vehicles 10.79.1-3.1, console 10.79.9.1)"
# mkcfg SELF PEER...: Cyclone on SELF's veth, unicast discovery to the PEERs
mkcfg() {
    printf '<CycloneDDS><Domain Id="any"><General><Interfaces><NetworkInterface address="%s"/></Interfaces>' "$1"
    printf '<AllowMulticast>false</AllowMulticast></General><Discovery><ParticipantIndex>auto</ParticipantIndex>'
    printf '<MaxAutoParticipantIndex>8</MaxAutoParticipantIndex><SPDPInterval>2s</SPDPInterval><Peers>'
    shift
    for a in "$@"; do printf '<Peer Address="%s"/>' "$a"; done
    printf '</Peers></Discovery></Domain></CycloneDDS>\n'
}
for k in 1 2 3; do
    mkcfg 10.79.$k.1 10.79.9.1 >"$work/dds_$k.xml"
    mkcfg 10.79.9.1 10.79.$k.1 >"$work/dds_c$k.xml"
done
mkcfg 10.79.9.1 10.79.1.1 10.79.2.1 10.79.3.1 >"$work/dds_c.xml"

# ---- the fleet's PKI ----------------------------------------------------------------
if hil/security/make-pki.sh --fleet hil/security/fleet-hil.txt "$SEC" >"$work/pki.log" 2>&1; then
    ok "fleet PKI made ($(tail -n 1 "$work/pki.log" | sed 's/^make-pki: //'))"
else
    nok "fleet PKI made"; sed 's/^/#   /' "$work/pki.log"; echo "1..$n"; exit 0
fi

# ---- three vehicles -------------------------------------------------------------------
prt=""; chrt -f 60 taskset -c 0 true 2>/dev/null && prt="chrt -f 60 taskset -c 0"
# start_vehicle K [--set ...]: dbw-plant and dbw-gatewayd (vehicle bajaK, its
# identity) on vcan0 of namespace dbwfl_K; its bus in $work/busK.log
start_vehicle() {
    k=$1; shift
    nsx="ip netns exec dbwfl_$k env CYCLONEDDS_URI=file://$work/dds_$k.xml"
    $nsx ip link add vcan0 type vcan && $nsx ip link set vcan0 up
    $nsx candump -L vcan0,200:7FF,210:7FF,700:7FF,011:7FF >"$work/bus$k.log" 2>/dev/null &
    pids="$pids $!"
    # shellcheck disable=SC2086 # prt: words
    $nsx $prt $B/dbw-plant --can vcan0 --vehicle src/control/params/minibaja.ini \
        --scenario hil/gateway/plant-exp2.ini --wake-ms 5 >/dev/null 2>"$work/plant$k.err" &
    pids="$pids $!"
    sleep 0.3
    V=$top/$SEC/baja$k
    $nsx $B/dbw-gatewayd --config hil/gateway-vcan.ini --set run.autostart=false --set path.file= \
        --set dds.domain=$DOM --set dds.lease=$LEASE --set dds.lost_console=ignore \
        --set dds.vehicle=baja$k \
        --set dds.identity_ca=$top/$SEC/ca.pem --set dds.permissions_ca=$top/$SEC/ca.pem \
        --set dds.governance=$top/$SEC/governance.p7s --set dds.identity_cert=$V/cert.pem \
        --set dds.private_key=$V/key.pem --set dds.permissions=$V/permissions.p7s \
        "$@" --set dds.enabled=true >"$work/gw$k.log" 2>&1 &
    eval "gw$k=\$!"
    pids="$pids $!"
    # one at a time: each secure participant's start-up is heavy in the TCG VM
    i=0
    while [ $i -lt 120 ] && ! grep -q "operator bridge up" "$work/gw$k.log"; do sleep 0.5; i=$((i + 1)); done
}
start_vehicle 1
start_vehicle 2 --set control.controller=pure_pursuit
start_vehicle 3

# conv K IDENTITY ARGS...: a one-shot console for vehicle bajaK (--vehicle
# bajaK, discovery of that vehicle's host only: one security handshake, not
# three); output in $work/out, status in $rc.
# A call that found no vehicle while DDS Security refused the vehicles'
# discovery (the console names it: Cyclone's start-up race, see README "A
# fleet on one domain") is repeated, at most twice, with a RETRY line: nothing
# was sent by it (the console sends only to a vehicle it found).
conv() { k=$1; id=$2; shift 2; con_in "dds_c$k" "$id" --vehicle "baja$k" "$@"; }
con_in() {
    cfg=$1 id=$2; shift 2
    try=1
    while :; do
        ip netns exec dbwfl_c env CYCLONEDDS_URI="file://$work/$cfg.xml${FLEET_TRACE:+,file://$FLEET_TRACE}" $B/dbw-console --domain $DOM \
            --timeout $T --lease $LEASE --sec-dir "$SEC" --identity "$id" "$@" >"$work/out" 2>&1
        rc=$?
        [ "$rc" -eq 4 ] && [ $try -le 2 ] && grep -q "^dbw-console: no vehicle" "$work/out" &&
            grep -q "DDS Security refused [0-9]* discovery message" "$work/out" || break
        diag "RETRY console $*: $(grep -m 1 'DDS Security refused' "$work/out" | sed 's/^dbw-console: //') and then: $(tail -n 1 "$work/out")"
        try=$((try + 1))
    done
}
has() { grep -q -- "$1" "$work/out"; }
show() { sed 's/^/#   /' "$work/out" | head -n "${1:-12}"; }
# the watcher's fleet table, refreshed every second for the whole test: the
# vehicles' modes come from it (one participant, not a console per poll)
monitor() {
    ip netns exec dbwfl_c env CYCLONEDDS_URI="file://$work/dds_c.xml" $B/dbw-console --domain $DOM \
        --timeout 400 --lease $LEASE --sec-dir "$SEC" --identity watcher --expect 3 fleet >"$work/mon.out" 2>&1 &
    mon=$!
    pids="$pids $mon"
}
# mode_of VEHICLE: its mode in the monitor's last table
mode_of() { awk -v v="$1" '$1 == v { m = $2 } END { print m }' "$work/mon.out"; }
# row_of VEHICLE: its row in the last table
row_of() { awk -v v="$1" '$1 == v { r = $0 } END { print r }' "$work/mon.out"; }
# wait_mode VEHICLE MODE [SECONDS]: until VEHICLE reports MODE (FAULT ends the wait)
wait_mode() {
    i=0
    while [ $i -lt "${3:-60}" ]; do
        m=$(mode_of "$1")
        [ "$m" = "$2" ] && return 0
        [ "$m" = FAULT ] && [ "$2" != FAULT ] && return 1
        i=$((i + 1)); sleep 1
    done
    return 1
}
# tied K: the daemon of bajaK is in a timeout-type SAFE_STOP tied to a VM stall
# on its own bus (sets $why)
tied() {
    f=$(grep -o 'mode SAFE_STOP: fault [a-z_]*' "$work/gw$1.log" | tail -n 1 | awk '{ print $4 }')
    case $f in plc_disengaged|plc_report|sensor_timeout|enable_timeout|gps_lost) ;; *) why="no timeout-type fault (${f:-none})"; return 1 ;; esac
    why=$(stall_tied "$work/bus$1.log" 0) && { why="baja$1 in SAFE_STOP $f: $why"; return 0; }
    why="baja$1 in SAFE_STOP $f, no stall tied to it: $why"; return 1
}
# check_drive OK TEXT K...: a TAP line about driving vehicles K...: a failure
# is a skip only when one of them is in a SAFE_STOP tied to a VM stall
check_drive() {
    good=$1 text=$2; shift 2
    if [ "$good" -eq 0 ]; then ok "$text"; return; fi
    for k in "$@"; do if tied "$k"; then skip "$text" "$why"; return; fi; done
    nok "$text"; for k in "$@"; do tied "$k"; diag "$why"; done
}

# ---- the watcher's fleet table; ops's session ---------------------------------------------
monitor
i=0
while [ $i -lt 400 ] && ! { [ "$(mode_of baja1)" = IDLE ] && [ "$(mode_of baja2)" = IDLE ] && [ "$(mode_of baja3)" = IDLE ]; }; do
    sleep 1; i=$((i + 1))
    kill -0 "$mon" 2>/dev/null || break
done
if [ "$(mode_of baja1)" = IDLE ] && [ "$(mode_of baja2)" = IDLE ] && [ "$(mode_of baja3)" = IDLE ]; then
    ok "fleet: the watcher's table lists the three vehicles, IDLE (after about $i s)"
    tail -n 5 "$work/mon.out" | sed 's/^/#   /'
else
    nok "fleet: the watcher's table lists the three vehicles, IDLE (after $i s)"; tail -n 20 "$work/mon.out" | sed 's/^/#   /'
    for k in 1 2 3; do tail -n 5 "$work/gw$k.log" | sed "s/^/#   gw$k: /"; done
    echo "1..$n"; exit 0
fi
# ops: one session for the whole test (dbw-console session, verbs on a FIFO)
mkfifo "$work/ops.in"
ip netns exec dbwfl_c env CYCLONEDDS_URI="file://$work/dds_c.xml" $B/dbw-console --domain $DOM \
    --timeout $T --lease $LEASE --sec-dir "$SEC" --identity ops session <"$work/ops.in" >"$work/ops.out" 2>&1 &
sess_pid=$!
pids="$pids $sess_pid"
exec 3>"$work/ops.in"
lines=0
# sess LINE: one verb in ops's session; its output in $work/out, its exit status in $rc
sess() {
    lines=$((lines + 1))
    from=$(wc -c <"$work/ops.out")
    echo "$*" >&3
    i=0
    while [ "$(grep -c '^session: line [0-9]* exit' "$work/ops.out")" -lt $lines ]; do
        if ! kill -0 "$sess_pid" 2>/dev/null || [ $i -ge $((T * 5 + 50)) ]; then
            tail -c +$((from + 1)) "$work/ops.out" >"$work/out"; rc=99
            diag "the ops session ended or did not answer '$*' (waited $((i / 5)) s)"; return
        fi
        sleep 0.2; i=$((i + 1))
    done
    tail -c +$((from + 1)) "$work/ops.out" >"$work/out"
    rc=$(sed -n 's/^session: line [0-9]* exit \([0-9]*\)$/\1/p' "$work/out" | tail -n 1)
}
sess start
if [ "$rc" -eq 2 ] && has "give --vehicle"; then
    ok "a start without --vehicle on a fleet is refused, naming the vehicles found ($(grep -m 1 'give --vehicle' "$work/out"))"
else nok "a start without --vehicle on a fleet is refused (exit $rc)"; show; fi
# ---- paths: baja1 the exp2 S-path (LGPC), baja2 a lane change from its start pose (pure pursuit)
awk -F, 'NR <= 2 || /^#/ { if ($0 ~ /^x/) print "x,y"; next } { printf "%.4f,%.4f\n", $1 + 1, $2 + 1.5 }' \
    hil/track/paths/lane_change_single.csv >"$work/lane.csv"
good=0
# (the speed: [run] speed_m_s, 1 m/s)
sess --vehicle baja1 path load hil/paths/exp2-s-path.csv; [ "$rc" -eq 0 ] || { good=1; show; }
sess --vehicle baja2 path load "$work/lane.csv"; [ "$rc" -eq 0 ] || { good=1; show; }
if [ $good -eq 0 ]; then ok "ops loads a different path into baja1 and into baja2"
else nok "ops loads a different path into baja1 and into baja2"; fi

# ---- refusals -----------------------------------------------------------------------------
sess --vehicle baja1 --request-vehicle baja2 --timeout 10 start # no ack comes: 10 s (the session has matched baja1 already)
r1=$rc
sess --vehicle baja1 events
if [ "$r1" -eq 4 ] && has "ignored: it is for vehicle 'baja2', this is 'baja1' (1 ignored so far)" &&
    [ "$(mode_of baja1)" = IDLE ]; then
    ok "a start written into baja1's topics for baja2 is ignored by baja1 (it stays IDLE), counted and logged ($(grep -o "command [0-9]* from [^ ]* ignored.*" "$work/out" | head -n 1))"
else nok "a start for baja2 on baja1's topics is ignored, counted and logged (exit $r1, baja1 $(mode_of baja1))"; show; fi
sess --vehicle baja3 start
if [ "$rc" -eq 6 ] && has "identity 'ops' may not publish rt/baja3/dbw/command"; then
    ok "ops may only observe baja3: its start is refused by DDS Security ($(grep -m 1 'refused by DDS Security' "$work/out"))"
else nok "ops may only observe baja3: its start is refused (exit $rc)"; show; fi
conv 1 watcher start
if [ "$rc" -eq 6 ] && has "identity 'watcher' may not publish rt/baja1/dbw/command"; then ok "the watcher's start is refused by DDS Security"
else nok "the watcher's start is refused (exit $rc)"; show; fi
m3=$(mode_of baja3)
if [ "$m3" = IDLE ]; then ok "baja3 is IDLE (it obeyed nothing)"; else nok "baja3 is IDLE (mode '$m3')"; fi

# ---- two vehicles driving at once ------------------------------------------------------------
sess --vehicle baja1 start; s1=$rc
sess --vehicle baja2 start; s2=$rc
sleep 4
good=1
[ "$s1" -eq 0 ] && [ "$s2" -eq 0 ] && [ "$(mode_of baja1)" = RUNNING ] && [ "$(mode_of baja2)" = RUNNING ] &&
    [ "$(mode_of baja3)" = IDLE ] && good=0
check_drive $good "ops drives baja1 and baja2 at once (starts exit $s1 $s2), the fleet shows both RUNNING and baja3 IDLE" 1 2
for k in 1 2 3; do diag "$(row_of baja$k)"; done
sleep 4
sess --vehicle baja2 stop; st2=$rc
good=1; [ "$st2" -eq 0 ] && wait_mode baja2 IDLE 30 && good=0
check_drive $good "stop of baja2 accepted and baja2 brakes to IDLE" 2
diag "$(row_of baja2)"
m1=$(mode_of baja1)
good=1; [ "$m1" = RUNNING ] && good=0
check_drive $good "baja1 still drives while baja2 stopped (mode $m1)" 1
good=1; wait_mode baja1 IDLE 120 && grep -q "end of the path: controlled stop" "$work/gw1.log" && good=0
check_drive $good "baja1 drove its S-path to the end and stopped (IDLE)" 1
for k in 1 2; do
    if grep -q "mode SAFE_STOP" "$work/gw$k.log"; then diag "baja$k: $(grep -o 'mode SAFE_STOP: .*' "$work/gw$k.log" | head -n 1)"; fi
done
exec 3>&-
i=0
while [ $i -lt 50 ] && kill -0 "$sess_pid" 2>/dev/null; do sleep 0.2; i=$((i + 1)); done
if grep -q "^session: end: $lines verbs, 3 failed$" "$work/ops.out"; then
    ok "ops's session ends at the end of its input: $lines verbs on one participant, the 3 refusals its only failures"
else nok "ops's session ends at the end of its input with $lines verbs, 3 failed ($(tail -n 1 "$work/ops.out"))"; fi

# ---- a vehicle leaves: the others stay ------------------------------------------------------
# shellcheck disable=SC2154 # gw3: set by start_vehicle's eval
kill "$gw3"; wait "$gw3" 2>/dev/null
i=0
while [ $i -lt 30 ] && ! row_of baja3 | grep -q "(gone)"; do sleep 1; i=$((i + 1)); done
sleep 2
r1=$(row_of baja1) r2=$(row_of baja2) r3=$(row_of baja3)
if echo "$r3" | grep -q "(gone)" && echo "$r1" | grep -q " [0-9]\.[0-9]  dbw-gatewayd$" &&
    echo "$r2" | grep -q " [0-9]\.[0-9]  dbw-gatewayd$"; then
    ok "baja3's daemon exited: the fleet shows it gone, baja1 and baja2 fresh"
else nok "baja3's daemon exited: the fleet shows it gone, baja1 and baja2 fresh"; fi
for r in "$r1" "$r2" "$r3"; do diag "$r"; done
echo "1..$n"
