#!/bin/sh
# tests/test_path_limits.sh: the entry points refuse the same bad path files
# with the same reasons (host test, TAP): dbw-gatewayd --check-config (the
# [path] file of the daemon, also what SIGHUP reloads), dbw-sim (a csv
# scenario path) and dbw-console `path load` (read before joining a domain:
# no vehicle needed). The one parser and builder behind them is
# src/config/dbw_cfg_path.c (unit tests: tests/test_cfg_path.c; the vehicle's
# DDS validation: tests/test_op_validate.c). Plus the config files' number
# rule and a directory given as a file.
set -u
BUILD=${BUILD:-build}
n=0
tap() { n=$((n + 1)); if [ "$1" -eq 0 ]; then echo "ok $n - $2"; else echo "not ok $n - $2"; fi; }
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
GW="$BUILD/bin/dbw-gatewayd --config hil/gateway-vcan.ini"
SIM="$BUILD/bin/dbw-sim hil/scenarios/exp2-s-path-r10.ini"
CON="$BUILD/bin/dbw-console --no-security --timeout 1"

# run CMD...: $rc and $out (stdout + stderr)
run() { out=$("$@" 2>&1); rc=$?; }
# refused WHAT WANT_RC PATTERN CMD...: exits WANT_RC and says PATTERN
refused() {
    what=$1 want=$2 pat=$3
    shift 3
    run "$@"
    if [ "$rc" -eq "$want" ] && printf '%s\n' "$out" | grep -qF -- "$pat"; then tap 0 "$what"
    else tap 1 "$what"; echo "#   exit $rc (want $want), output: $out"; echo "#   wanted: $pat"; fi
}
# every entry point on one file: the gateway's config, dbw-sim, the console
each() { # NAME FILE PATTERN
    refused "--check-config refuses $1" 2 "$3" $GW --set "path.file=$2" --check-config
    refused "dbw-sim refuses $1" 2 "$3" $SIM --set "path.file=$2" --set path.type=csv
    refused "dbw-console path load refuses $1" 1 "$3" $CON path load "$2"
}

printf 'x,y\n0,0\n99999,0\n' >"$tmp/long.csv"
each "the 99,999 m two-point path, naming the limit" "$tmp/long.csv" "path is 99999 m long: the limit is 1000 m"
printf '0,0\n1,0\n\0002,0\n3,0\n' >"$tmp/nul.csv"
each "a NUL byte" "$tmp/nul.csv" "contains a NUL byte"
printf '0,0\n1,0,1\n2,0\n' >"$tmp/mixed.csv"
each "lines mixing 2 and 3 fields" "$tmp/mixed.csv" "mixed.csv:2: 3 fields where the first point had 2"
printf '0,0\n0.0005,0\n1,0\n' >"$tmp/close.csv"
each "points 0.5 mm apart (the 1 mm rule)" "$tmp/close.csv" "close.csv:2: (0.0005, 0) repeats the previous point"
printf '0,0\n0x10,0\n' >"$tmp/hex.csv"
each "a hex number" "$tmp/hex.csv" "hex.csv:2: x '0x10' is not a decimal number"
each "a directory" "$tmp" "$tmp: is a directory, not a path file"

# the limit itself is fine everywhere (the console then looks for a vehicle: exit 4)
printf 'x,y\n0,0\n1000,0\n' >"$tmp/limit.csv"
run $GW --set "path.file=$tmp/limit.csv" --check-config
tap $rc "--check-config accepts a 1000 m path (the limit)"
run $SIM --set "path.file=$tmp/limit.csv" --set path.type=csv --set scenario.duration_max_s=1
tap $rc "dbw-sim accepts a 1000 m path (the limit)"
run $CON path load "$tmp/limit.csv"
[ "$rc" -eq 4 ]; tap $? "dbw-console path load reads a 1000 m path and looks for a vehicle (exit 4: none)"

# configs: decimal numbers only, a directory named as such
refused "--set lgpc.r=0x10 is refused naming key and value" 2 "--set lgpc.r: '0x10' is not a decimal number" \
    $GW --set lgpc.r=0x10 --check-config
top=$(pwd)
sed -e 's/^r = 10$/r = 0x10/' -e "s#^file = \.\./#file = $top/#" -e "s#^file = paths/#file = $top/hil/paths/#" \
    hil/gateway-vcan.ini >"$tmp/hex.ini"
refused "r = 0x10 in a config file is refused naming key and value" 2 "[lgpc] r: '0x10' is not a decimal number" \
    "$BUILD/bin/dbw-gatewayd" --config "$tmp/hex.ini" --check-config
refused "a directory as the config file is named as such" 2 "$tmp: is a directory, not a" \
    "$BUILD/bin/dbw-gatewayd" --config "$tmp" --check-config
refused "a directory as the scenario file is named as such" 2 "$tmp: is a directory, not a scenario file" \
    "$BUILD/bin/dbw-sim" "$tmp"
echo "1..$n"
