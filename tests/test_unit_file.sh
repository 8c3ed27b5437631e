#!/bin/sh
# tests/test_unit_file.sh: the systemd unit of dbw-gatewayd (host test, TAP).
# The unit is generated from src/gateway/dbw-gatewayd.service.in as make install
# does, with @PREFIX@ = the build dir (so ExecStart names the built binary) and
# @SYSCONFDIR@ = a temporary dir holding the default config; then
# `systemd-analyze verify` and `systemd-analyze security --offline=yes
# --threshold=30` (the 0-100 scale: exposure 3.0 displayed; systemd 252
# rejects "3.0").
set -u
BUILD=${BUILD:-build}
n=0
tap() { n=$((n + 1)); if [ "$1" -eq 0 ]; then echo "ok $n - $2"; else echo "not ok $n - $2"; fi; }
if ! command -v systemd-analyze >/dev/null; then
    echo "ok 1 - systemd-analyze not installed # SKIP"
    exit 0
fi
prefix=$(cd "$BUILD" && pwd)
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
mkdir -p "$tmp/etc/dbw" "$tmp/unit"
cp src/gateway/dbw-gatewayd.ini "$tmp/etc/dbw/"
sed -e "s#@PREFIX@#$prefix#g" -e "s#@SYSCONFDIR@#$tmp/etc#g" src/gateway/dbw-gatewayd.service.in \
    >"$tmp/unit/dbw-gatewayd.service"
[ -x "$prefix/bin/dbw-gatewayd" ] && grep -q "^ExecStart=$prefix/bin/dbw-gatewayd --config $tmp/etc/dbw/dbw-gatewayd.ini$" "$tmp/unit/dbw-gatewayd.service"
tap $? "the unit is generated with ExecStart = the built binary"
! grep -q "@[A-Z]*@" "$tmp/unit/dbw-gatewayd.service"; tap $? "no @VAR@ left in the generated unit"
out=$(systemd-analyze verify --man=no "$tmp/unit/dbw-gatewayd.service" 2>&1); rc=$?
# verify also lints the units it pulls in (network-online.target etc.): only
# lines about our unit count
ours=$(printf '%s\n' "$out" | grep "dbw-gatewayd" || true)
[ $rc -eq 0 ] && [ -z "$ours" ]; tap $? "systemd-analyze verify: clean (rc $rc${ours:+: $ours})"
sec=$(systemd-analyze security --offline=yes --threshold=30 "$tmp/unit/dbw-gatewayd.service" 2>&1); rc=$?
score=$(printf '%s\n' "$sec" | sed -n 's/.*Overall exposure level for [^:]*: \([0-9.]*\).*/\1/p')
[ $rc -eq 0 ] && [ -n "$score" ]; tap $? "systemd-analyze security --offline=yes --threshold=30: exposure $score (rc $rc)"
for k in "Type=notify" "WatchdogSec=" "Restart=on-failure" "LimitRTPRIO=" "LimitMEMLOCK="; do
    grep -q "^$k" "$tmp/unit/dbw-gatewayd.service"; tap $? "unit has $k"
done
# the shipped config is secure: without its DDS credentials it refuses, naming the file
"$prefix/bin/dbw-gatewayd" --config "$tmp/etc/dbw/dbw-gatewayd.ini" --set "vehicle.file=$(pwd)/src/control/params/minibaja.ini" --check-config >"$tmp/check.out" 2>&1
rc=$?
[ $rc -ne 0 ] && grep -q "\[dds\] identity_ca = $tmp/etc/dbw/dds/ca.pem: No such file" "$tmp/check.out"
tap $? "--check-config of the default config without DDS credentials fails naming the file (rc $rc: $(grep -o '\[dds\] identity_ca[^(]*' "$tmp/check.out" | head -n 1))"
# with the README's test PKI in /etc/dbw/dds (here under $tmp)
hil/security/make-pki.sh "$tmp/etc/dbw/dds" >"$tmp/pki.out" 2>&1
"$prefix/bin/dbw-gatewayd" --config "$tmp/etc/dbw/dbw-gatewayd.ini" --set "vehicle.file=$(pwd)/src/control/params/minibaja.ini" --check-config >"$tmp/check.out" 2>&1
rc=$?
[ $rc -eq 0 ]; tap $? "ExecStartPre's --check-config accepts the default config (with the tree's vehicle file and a PKI made by hil/security/make-pki.sh /etc/dbw/dds; rc $rc)"
[ $rc -eq 0 ] || sed 's/^/#   /' "$tmp/check.out" | tail -n 3
