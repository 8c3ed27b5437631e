#!/bin/sh
# tests/test_ros_msgs.sh: the ROS 2 interface package dbw_msgs/ agrees with the
# operator IDL (tools/check_ros_msgs.py, field by field and every constant),
# and the check notices a drift (a copy with one field changed fails it).
set -u
top=$(cd "$(dirname "$0")/.." && pwd)
cd "$top"
tmp=$(mktemp -d "${TMPDIR:-/tmp}/dbw-rosmsg.XXXXXX")
trap 'rm -rf "$tmp"' EXIT
python3 tools/check_ros_msgs.py src/operator/dbw_msgs.idl dbw_msgs >"$tmp/main" 2>&1
rc=$?
grep -v '^1\.\.' "$tmp/main"
n=$(grep -cE '^(not )?ok [0-9]+' "$tmp/main")
k=$((n + 1))
cp -r dbw_msgs "$tmp/"
sed -i 's/^uint32 seq$/int32 seq/' "$tmp/dbw_msgs/msg/Telemetry.msg"
if python3 tools/check_ros_msgs.py src/operator/dbw_msgs.idl "$tmp/dbw_msgs" >"$tmp/out" 2>&1; then
    echo "not ok $k - the check fails a package whose Telemetry.seq is int32 (it passed)"
elif grep -q "field 2: IDL ('uint32', 'seq'), msg ('int32', 'seq')" "$tmp/out"; then
    echo "ok $k - the check fails a package whose Telemetry.seq is int32, naming the field"
else
    echo "not ok $k - the check fails a package whose Telemetry.seq is int32, naming the field"; sed 's/^/#   /' "$tmp/out"
fi
echo "1..$k"
exit $rc
