#!/bin/sh
# tests/hil/test_operator_lost.sh: the operator interface over Cyclone DDS
# (issue 6), part 2: a killed console is lost (policy stop), clean exits are
# not; a hung vehicle is reported lost by the console; security off is a
# logged warning; console and vehicle in two network namespaces over veth
# (inside hil/vm only: SKIP on a host).
#
# The vehicle is dbw-op-peer, a FAKE stand-in until dbw-gatewayd exists (see
# tests/hil/op_common.sh). Prints TAP lines.
PEER=fake # lost consoles/vehicle: the stand-in (it can be stopped and started quickly)
. "$(dirname "$0")/op_common.sh"

expect 0 "path load" path load "$work/path.csv"
expect 0 "speed 1.0" speed 1.0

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
        ip netns exec dbwop_a env CYCLONEDDS_URI="file://$work/ns_a.xml" "$PEER_BIN" --domain "$DOM" --lease $LEASE --sec-dir "$SEC" >"$work/ns_peer.log" 2>&1 &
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
