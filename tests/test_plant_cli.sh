#!/bin/sh
# tests/test_plant_cli.sh (host, TAP): dbw-plant's command line: --wake-ms
# takes a whole number of milliseconds in [1, 10] and refuses anything else
# by name, before it opens a CAN interface (so this runs without vcan).
set -u
BUILD=${BUILD:-build}
P=$BUILD/bin/dbw-plant
n=0
tap() { n=$((n + 1)); if [ "$1" -eq 0 ]; then echo "ok $n - $2"; else echo "not ok $n - $2"; fi; }
tmp=$(mktemp -d); trap 'rm -rf "$tmp"' EXIT
for bad in 0 11 2.5 abc -3 ""; do
    "$P" --can nosuchcan0 --vehicle src/control/params/minibaja.ini --scenario hil/gateway/plant-exp2.ini --wake-ms "$bad" >"$tmp/out" 2>&1; rc=$?
    [ $rc -eq 2 ] && grep -q "^dbw-plant: --wake-ms '$bad': must be a whole number of milliseconds in \[1, 10\]" "$tmp/out"
    tap $? "--wake-ms '$bad' is refused by name, exit 2 (exit $rc: $(head -n 1 "$tmp/out"))"
done
"$P" --can nosuchcan0 --vehicle src/control/params/minibaja.ini --scenario hil/gateway/plant-exp2.ini --wake-ms 5 >"$tmp/out" 2>&1; rc=$?
[ $rc -eq 2 ] && ! grep -q -- "--wake-ms" "$tmp/out" && grep -q "nosuchcan0" "$tmp/out"
tap $? "--wake-ms 5 is taken: the next error is the missing interface (exit $rc: $(head -n 1 "$tmp/out"))"
"$P" --help | grep -q -- "\[--wake-ms N\]"
tap $? "--help shows --wake-ms N"
echo "1..$n"
