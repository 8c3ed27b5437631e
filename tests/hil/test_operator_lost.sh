#!/bin/sh
# tests/hil/test_operator_lost.sh: the operator interface over Cyclone DDS
# (issue 6), part 2: a killed console is lost (policy stop), clean exits are
# not; a hung vehicle is reported lost by the console; security off is a
# logged warning; console and vehicle in two network namespaces over veth
# (inside hil/vm only: SKIP on a host).
#
# The vehicle is dbw-gatewayd + dbw-plant on vcan0 inside hil/vm (PEER=gateway,
# the default where vcan0 exists; in the netns test both run in the vehicle's
# namespace on a vcan0 of their own), or the dbw-op-peer stand-in (PEER=fake;
# see tests/hil/op_common.sh). Prints TAP lines.
. "$(dirname "$0")/op_common.sh"

expect 0 "path load" path load "$work/path.csv"
expect 0 "speed 1.0" speed 1.0

# ---- lost console, lost vehicle ----------------------------------------------------
# await_line FILE: until the watch writing FILE has shown a telemetry line
# ("... | seq N"; not just any output: Cyclone's own warnings go there too), bounded
await_line() {
    i=0
    while ! grep -q '| seq [0-9]' "$1" 2>/dev/null && [ $i -lt $((T * 5)) ]; do sleep 0.2; i=$((i + 1)); done
    grep -q '| seq [0-9]' "$1" 2>/dev/null
}
# lost_try: start, a watch killed with -9 while running, then what the vehicle did
lost_try() {
    con start; srt=$rc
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
    cp "$work/out" "$work/lost_events.out"
    # every other console of this test exited cleanly: none of them was reported lost
    nlost=$(grep -c "console lost (liveliness lease" "$work/out")
    idle=""; wait_mode IDLE && idle=1
    cp "$work/out" "$work/lost_status.out"
    con events; reason=""; has "console lost (policy stop)" && reason=1
}
lost_try
attempt=1
# a stall of the whole VM that disengaged the PLCs before the console was lost:
# the daemon is restarted (its SAFE_STOP is latched) and the test repeated
while [ $attempt -lt 3 ] && { [ -z "$idle" ] || [ -z "$reason" ]; } && disturbed; do
    diag "RETRY lost-console: attempt $attempt failed, $stall: daemon restarted, test repeated"
    stop_gateway; start_gateway peer ""; wait_peer --sec-dir "$SEC"
    con path load "$work/path.csv"; con speed 1.0
    attempt=$((attempt + 1)); lost_try
done
# the five checks below read the same (last) attempt: one verdict (op_common.sh)
chk_hold=1
if [ "$srt" -eq 0 ]; then ok "start for the lost-console test (attempt $attempt)"; else nok "start for the lost-console test (exit $srt)"; fi
if [ -n "$lost" ]; then ok "a killed console is noticed as lost (event)"; else nok "a killed console is noticed as lost"; sed 's/^/#   /' "$work/lost_events.out" | tail -n 5; fi
if [ "$nlost" -eq 1 ]; then ok "consoles that exit cleanly are not reported lost (1 lost event, for the killed one)"
else nok "consoles that exit cleanly are not reported lost ($nlost lost events)"; fi
if [ -n "$idle" ]; then ok "lost-console policy 'stop' stopped the run"; else nok "lost-console policy 'stop' stopped the run"; sed 's/^/#   /' "$work/lost_status.out" | head -n 3; fi
if [ -n "$reason" ]; then ok "the stop names its reason (console lost, policy stop)"; else nok "the stop names its reason"; sed 's/^/#   /' "$work/out" | tail -n 5; fi
hold_end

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
if [ "$PEER" = gateway ]; then stop_gateway; else stop_peer "$peer_pid"; fi

# ---- security off: an explicit setting, logged as a warning --------------------------
if [ "$PEER" = gateway ]; then start_gateway insecure "" --set dds.security=false; else start_peer insecure --no-security; fi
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
if [ "$rc" -eq 3 ] && has "no path loaded"; then ok "start without a path is refused with its reason"; else nok "start without a path (exit $rc)"; sed 's/^/#   /' "$work/out"; fi
if [ "$PEER" = gateway ]; then stop_gateway; else stop_peer "$peer_pid"; fi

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
        if [ "$PEER" = gateway ]; then
            # the vehicle's namespace has its own vcan0 for the daemon and the plant
            ip -n dbwop_a link add vcan0 type vcan && ip -n dbwop_a link set vcan0 up
            NSURI="file://$work/ns_a.xml" start_gateway ns_peer dbwop_a
            nspeer=$peer_pid
        else
            ip netns exec dbwop_a env CYCLONEDDS_URI="file://$work/ns_a.xml" "$PEER_BIN" --domain "$DOM" --lease $LEASE --sec-dir "$SEC" >"$work/ns_peer.log" 2>&1 &
            nspeer=$!
            pids="$pids $nspeer"
        fi
        nscon() { ip netns exec dbwop_b env CYCLONEDDS_URI="file://$work/ns_b.xml" "$CON" --domain "$DOM" --timeout $T --lease $LEASE --sec-dir "$SEC" "$@" >"$work/out" 2>&1; rc=$?; }
        steps="path_load speed start watch stop idle log"
        good=1
        for s in $steps; do
            case $s in
                path_load) nscon path load "$work/path.csv" ;;
                speed) nscon speed 1.0 ;;
                start) nscon start ;;
                watch) nscon --count 5 watch ;;
                stop) sleep 1; nscon stop ;;
                idle) i=0; while [ $i -lt 40 ]; do nscon status; grep -q "mode: IDLE" "$work/out" && break; i=$((i + 1)); sleep 1; done
                      [ $i -lt 40 ] || rc=9; sleep 1 ;; # the run log goes out once the vehicle is quiet
                log) nscon log fetch "$work/ns_run.csv" ;;
            esac
            if [ "$rc" -ne 0 ]; then good=""; diag "netns step $s: exit $rc"; sed 's/^/#   /' "$work/out"; break; fi
        done
        if [ -n "$good" ] && [ "$(wc -l <"$work/ns_run.csv")" -gt 2 ]; then
            ok "console in one netns completes a secure run with the vehicle in another, over veth ($PEER; run log $(($(wc -l <"$work/ns_run.csv") - 1)) samples)"
        else
            nok "console in one netns completes a secure run with the vehicle in another"
        fi
        if [ "$PEER" = gateway ]; then stop_gateway; else stop_peer "$nspeer"; fi
    fi
fi
if [ "$PEER" = gateway ]; then diag "vehicle: dbw-gatewayd + dbw-plant on vcan0"; else diag "vehicle was the dbw-op-peer stand-in (PEER=fake)"; fi
echo "1..$n"
