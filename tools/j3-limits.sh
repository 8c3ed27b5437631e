#!/bin/sh
# tools/j3-limits.sh [RELOADS]: J3 (the path job) of a running dbw-gatewayd at
# the path limits, from the daemon's own job statistics (not a test: times on
# a machine are never asserted). Run where vcan0 exists, e.g.
#     hil/vm -- sh tools/j3-limits.sh 20
# dbw-plant and dbw-gatewayd (DDS on, no security, loopback) start on vcan0
# with the [path] file the worst case of the limits (4096 points, 1000 m,
# data lines of 128 characters, written by dbw-bench-ctl --j3); the daemon is
# sent RELOADS SIGHUPs (J3 reads and builds the file again each time, 0.5 s
# apart) and dbw-console tasks prints the task statistics: the J3 row's
# exec p50/p99/max against its budget (src/sched/tasks.tbl). Then the host
# bench (dbw-bench-ctl --j3) runs on the same machine for comparison.
set -u
BUILD=${BUILD:-build}
B=$BUILD/bin
reloads=${1:-20}
top=$(pwd)
tmp=$(mktemp -d)
export CYCLONEDDS_URI="file://$top/hil/dds/loopback.xml"
DOM=$((120 + $$ % 50))
"$B/dbw-bench-ctl" --j3 "$tmp" --reps 5 >/dev/null || { echo "j3-limits: dbw-bench-ctl --j3 failed" >&2; exit 1; }
worst=$tmp/j3-2.csv # 4096 points, 1000 m, lines of 128 characters
"$B/dbw-plant" --can vcan0 --vehicle src/control/params/minibaja.ini --scenario hil/gateway/plant-exp2.ini \
    >/dev/null 2>"$tmp/plant.err" &
plant=$!
sleep 0.5
"$B/dbw-gatewayd" --config hil/gateway-vcan.ini --set run.autostart=false --set "path.file=$worst" \
    --set dds.domain=$DOM --set dds.security=false --set dds.enabled=true >"$tmp/gw.log" 2>&1 &
gw=$!
trap 'kill $gw $plant 2>/dev/null; wait $gw $plant 2>/dev/null; rm -rf "$tmp"' EXIT
CON="$B/dbw-console --no-security --domain $DOM --timeout 20"
i=0
until $CON status >/dev/null 2>&1; do
    i=$((i + 1))
    [ $i -lt 30 ] || { echo "j3-limits: the daemon did not come up"; cat "$tmp/gw.log"; exit 1; }
    sleep 1
done
k=0
while [ $k -lt "$reloads" ]; do
    kill -HUP $gw
    sleep 0.5
    k=$((k + 1))
done
sleep 1
echo "# dbw-gatewayd, path file $(grep -c . "$worst") lines ($(wc -c <"$worst") bytes), $reloads SIGHUP reloads:"
grep "J3" "$tmp/gw.log" | tail -n 2 | sed 's/^/#   /'
refused=$(grep -c "J3 already pending\|path reload refused" "$tmp/gw.log")
echo "# reloads refused as pending: $refused"
$CON tasks | grep -E "^(task|J3|tau1|tau8) "
grep -E "^task +J3 " src/sched/tasks.tbl
echo "# the host bench on this machine (CPU time of load + build + free):"
"$B/dbw-bench-ctl" --j3 "$tmp" --reps 50
