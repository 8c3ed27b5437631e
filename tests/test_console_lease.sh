#!/bin/sh
# tests/test_console_lease.sh: a console whose --lease is shorter than the
# vehicle's names the mismatch (host test, TAP). The vehicle is dbw-op-peer
# (the stand-in of tests/hil) with a 2 s lease, on loopback DDS without
# security. Its telemetry offers a 2 s deadline; a console asking for 1 s is
# never matched by DDS and used to say "no telemetry". It now says which
# values disagree, with both, and exits 2 (usage) at once; a console with the
# vehicle's lease, or a longer one, sees the telemetry. The fleet table says
# it in that vehicle's row.
set -u
BUILD=${BUILD:-build}
n=0
tap() { n=$((n + 1)); if [ "$1" -eq 0 ]; then echo "ok $n - $2"; else echo "not ok $n - $2"; fi; }
top=$(pwd)
export CYCLONEDDS_URI="file://$top/hil/dds/loopback.xml"
DOM=$((150 + $$ % 50))
tmp=$(mktemp -d)
"$BUILD/bin/dbw-op-peer" --no-security --domain "$DOM" --lease 2 >"$tmp/peer.log" 2>&1 &
peer=$!
trap 'kill $peer 2>/dev/null; wait $peer 2>/dev/null; rm -rf "$tmp"' EXIT
CON="$BUILD/bin/dbw-console --no-security --domain $DOM --timeout 10"
# the peer is up when a console with its lease sees telemetry
i=0
until $CON --lease 2 status >"$tmp/out" 2>&1; do
    i=$((i + 1))
    if [ $i -ge 5 ]; then break; fi
    sleep 1
done
grep -q "^mode: IDLE" "$tmp/out"; tap $? "a console with the vehicle's lease (2 s) sees its telemetry"
$CON --lease 3 status >"$tmp/out" 2>&1
grep -q "^mode: IDLE" "$tmp/out"; tap $? "a console with a longer lease (3 s) sees its telemetry"
for cmd in status watch; do
    $CON --lease 1 $cmd >"$tmp/out" 2>&1; rc=$?
    want="this console's --lease 1.00 s is shorter than the vehicle's lease 2.00 s"
    if [ "$rc" -eq 2 ] && grep -qF "$want" "$tmp/out" && grep -qF "give --lease 2.00 or more" "$tmp/out"; then
        tap 0 "$cmd with --lease 1 against a 2 s vehicle names both leases (exit 2)"
    else
        tap 1 "$cmd with --lease 1 against a 2 s vehicle names both leases (exit $rc)"
        sed 's/^/#   /' "$tmp/out"
    fi
done
# the fleet table cannot exit on it (other vehicles may match): the row says it
$CON --lease 1 --timeout 3 --expect 1 fleet >"$tmp/out" 2>&1; rc=$?
[ "$rc" -eq 4 ] && grep -q "^(unnamed: rt/dbw) .*(no telemetry: its lease is longer than this console's --lease)" "$tmp/out"
r=$?; tap $r "fleet with --lease 1 against a 2 s vehicle says so in the vehicle's row (exit $rc)"
[ $r -ne 0 ] && sed 's/^/#   /' "$tmp/out"
echo "1..$n"
