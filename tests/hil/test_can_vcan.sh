#!/bin/sh
# test_can_vcan.sh: SocketCAN over real vcan (run inside hil/vm).
# Two processes exchange every message of the contract over vcan0; kernel
# filters drop foreign IDs; a missing or down interface gives its clear error.
# The candump -L capture and what was sent are kept in
# $BUILD/hil-artifacts/can_vcan/ for tests/hil/check_can_vcan.sh, which decodes
# them with cantools on the host (Python under TCG is too slow). TAP output.
set -u
BUILD=${BUILD:-build}
P=$BUILD/bin/dbw-canprobe
art=$BUILD/hil-artifacts/can_vcan
rm -rf "$art"; mkdir -p "$art"
tmp=$(mktemp -d)
trap 'kill $(jobs -p) 2>/dev/null; rm -rf "$tmp"' EXIT
n=0
ok() { n=$((n + 1)); echo "ok $n - $1"; }
nok() { n=$((n + 1)); echo "not ok $n - $1"; }
check() { if [ "$1" = 0 ]; then ok "$2"; else nok "$2"; fi; }

nmsg=$($P send --can vcan0 --rounds 1 --gap-us 0 | grep -c '"values"')
[ "$nmsg" -gt 10 ]; check $? "the contract has $nmsg messages and all encode and send"

# every message, three rounds, received and decoded by a second process
rounds=3
total=$((nmsg * rounds))
candump -L vcan0 >"$tmp/candump.log" &
cdpid=$!
$P recv --can vcan0 --ids all --count $total --timeout-ms 20000 >"$tmp/recv.jsonl" 2>"$tmp/recv.err" &
rpid=$!
i=0; while ! grep -q ready "$tmp/recv.jsonl" 2>/dev/null && [ $i -lt 100 ]; do sleep 0.05; i=$((i + 1)); done
sleep 0.2
$P send --can vcan0 --rounds $rounds --seed 7 >"$tmp/sent.jsonl"
wait $rpid; rrc=$?
sleep 0.3; kill $cdpid 2>/dev/null; wait $cdpid 2>/dev/null
check $rrc "a second process receives all $total frames"
sent_vals=$(grep '"values"' "$tmp/sent.jsonl" | md5sum)
recv_vals=$(grep '"values"' "$tmp/recv.jsonl" | md5sum)
[ "$sent_vals" = "$recv_vals" ]; check $? "every received frame decodes to exactly the values sent"
grep -q '"reject"' "$tmp/recv.jsonl"; [ $? -ne 0 ]; check $? "no frame was rejected"

cp "$tmp/candump.log" "$tmp/sent.jsonl" "$art/"

# kernel filters: a receiver of one message sees nothing else, foreign IDs included
one=GW_STEERING_CMD
$P recv --can vcan0 --ids $one --count 2 --timeout-ms 8000 >"$tmp/one.jsonl" &
rpid=$!
i=0; while ! grep -q ready "$tmp/one.jsonl" 2>/dev/null && [ $i -lt 100 ]; do sleep 0.05; i=$((i + 1)); done
$P raw --can vcan0 --id 7ff --data 0011223344556677
$P raw --can vcan0 --id 123 --data 00
$P send --can vcan0 --rounds 2 >/dev/null
wait $rpid
others=$(grep '"id"' "$tmp/one.jsonl" | grep -vc "\"name\":\"$one\"")
mine=$(grep -c "\"name\":\"$one\"" "$tmp/one.jsonl")
[ "$others" -eq 0 ] && [ "$mine" -eq 2 ]; check $? "a filter for $one delivers its 2 frames and drops every other ID ($mine mine, $others foreign)"

# corrupted frames are rejected with their reason
$P recv --can vcan0 --ids $one --count 1 --timeout-ms 8000 >"$tmp/bad.jsonl" &
rpid=$!
i=0; while ! grep -q ready "$tmp/bad.jsonl" 2>/dev/null && [ $i -lt 100 ]; do sleep 0.05; i=$((i + 1)); done
$P send --can vcan0 --only $one --bad-crc >/dev/null
wait $rpid
grep -q '"reject":"crc"' "$tmp/bad.jsonl"; check $? "a frame with a bad CRC is rejected as crc ($(tail -n 2 "$tmp/bad.jsonl" | head -n 1))"

# a missing interface and a down interface: clear errors, exit 2
$P recv --can vcan9 --count 1 2>"$tmp/missing.err"; rc=$?
[ $rc -eq 2 ] && grep -q "'vcan9' does not exist" "$tmp/missing.err"; check $? "a missing interface is named in the error (exit $rc: $(cat "$tmp/missing.err"))"
ip link add dev vcandown type vcan 2>/dev/null
$P recv --can vcandown --count 1 2>"$tmp/down.err"; rc=$?
[ $rc -eq 2 ] && grep -q "is down" "$tmp/down.err"; check $? "a down interface is reported as down (exit $rc)"
ip link del dev vcandown 2>/dev/null
exit 0
