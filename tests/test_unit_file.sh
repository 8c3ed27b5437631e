#!/bin/sh
# tests/test_unit_file.sh: the systemd unit of dbw-gatewayd (host test, TAP).
# The unit is generated from src/gateway/dbw-gatewayd.service.in as make install
# does, with @PREFIX@ = the build dir (so ExecStart names the built binary) and
# @SYSCONFDIR@ = a temporary dir holding the default config; then
# `systemd-analyze verify` and `systemd-analyze security --offline=yes
# --threshold=30` (the 0-100 scale: exposure 3.0 displayed; systemd 252
# rejects "3.0"). The DDS identity comes in with LoadCredential= (the shipped
# config's cred:NAME values): checked by copying the sources into a
# $CREDENTIALS_DIRECTORY as PID 1 does (the real systemd: tests/hil/test_unit_systemd.sh).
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
sed -e "s#@PREFIX@#$prefix#g" -e "s#@SYSCONFDIR@#$tmp/etc#g" -e "s#@CAN_IF@#can0#g" src/gateway/dbw-gatewayd.service.in \
    >"$tmp/unit/dbw-gatewayd.service"
unit=$tmp/unit/dbw-gatewayd.service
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
for k in "Type=notify" "WatchdogSec=" "Restart=on-failure" "LimitRTPRIO=" "LimitMEMLOCK=" "DynamicUser=yes"; do
    grep -q "^$k" "$unit"; tap $? "unit has $k"
done
grep -q "^BindsTo=sys-subsystem-net-devices-can0.device$" "$unit" &&
    grep "^After=" "$unit" | grep -q "sys-subsystem-net-devices-can0.device"
tap $? "the unit BindsTo= and is After= the CAN device (sys-subsystem-net-devices-can0.device)"
grep -q '^ExecReload=/bin/kill -HUP \$MAINPID$' "$unit"; tap $? "ExecReload= sends SIGHUP to the daemon (J3: path reload)"
# the .network file of the CAN link
net=$(sed -e "s#@CAN_IF@#can0#g" src/gateway/80-dbw-can.network.in)
printf '%s\n' "$net" | grep -q '^Name=can0$' && printf '%s\n' "$net" | grep -q '^BitRate=500K$' &&
    printf '%s\n' "$net" | grep -q '^RestartSec=100ms$' && ! printf '%s\n' "$net" | grep -q "@[A-Z_]*@"
tap $? "80-dbw-can.network.in: [Match] Name=can0, [CAN] BitRate=500K, RestartSec=100ms"

# every cred:NAME of the shipped config is a LoadCredential=NAME:SYSCONFDIR/dbw/dds/... of the unit
creds=$(sed -n 's/^[a-z_]* *= *cred:\([^ ;]*\).*/\1/p' "$tmp/etc/dbw/dbw-gatewayd.ini" | sort -u)
missing=""
for c in $creds; do grep -q "^LoadCredential=$c:$tmp/etc/dbw/dds/" "$unit" || missing="$missing $c"; done
[ -n "$creds" ] && [ -z "$missing" ]
tap $? "every cred: name of the shipped config is loaded by the unit (names: $(echo $creds); missing:${missing:- none})"

# the shipped config is secure: outside systemd (no $CREDENTIALS_DIRECTORY) it
# refuses, naming the key, the credential and the variable
VEH="vehicle.file=$(pwd)/src/control/params/minibaja.ini"
env -u CREDENTIALS_DIRECTORY "$prefix/bin/dbw-gatewayd" --config "$tmp/etc/dbw/dbw-gatewayd.ini" --set "$VEH" --check-config >"$tmp/check.out" 2>&1
rc=$?
[ $rc -ne 0 ] && grep -q '\[dds\] identity_ca = cred:ca.pem: \$CREDENTIALS_DIRECTORY is not set' "$tmp/check.out"
tap $? "--check-config of the default config outside systemd fails naming the credential and \$CREDENTIALS_DIRECTORY (rc $rc: $(grep -o '\[dds\] identity_ca[^(]*' "$tmp/check.out" | head -n 1))"
! grep -q "security = false" "$tmp/check.out"; tap $? "its hint points at the credentials, not at security = false"
# an empty credentials directory (the unit without /etc/dbw/dds): the file is named
mkdir -p "$tmp/cred"
CREDENTIALS_DIRECTORY=$tmp/cred "$prefix/bin/dbw-gatewayd" --config "$tmp/etc/dbw/dbw-gatewayd.ini" --set "$VEH" --check-config >"$tmp/check.out" 2>&1
rc=$?
[ $rc -ne 0 ] && grep -q "\[dds\] identity_ca = cred:ca.pem -> $tmp/cred/ca.pem: No such file" "$tmp/check.out"
tap $? "--check-config with an empty \$CREDENTIALS_DIRECTORY fails naming the file (rc $rc)"
# with the README's test PKI in /etc/dbw/dds (here under $tmp), copied as
# PID 1 does for LoadCredential= (0400, the credential names)
hil/security/make-pki.sh "$tmp/etc/dbw/dds" >"$tmp/pki.out" 2>&1
bad=""
for l in $(sed -n 's/^LoadCredential=//p' "$unit"); do
    name=${l%%:*}; src=${l#*:}
    install -m 0400 "$src" "$tmp/cred/$name" 2>/dev/null || bad="$bad $src"
done
[ -z "$bad" ]; tap $? "every LoadCredential= source is a file hil/security/make-pki.sh writes (missing:${bad:- none})"
CREDENTIALS_DIRECTORY=$tmp/cred "$prefix/bin/dbw-gatewayd" --config "$tmp/etc/dbw/dbw-gatewayd.ini" --set "$VEH" --check-config >"$tmp/check.out" 2>&1
rc=$?
[ $rc -eq 0 ] && grep -q "$tmp/cred/vehicle-key.pem" "$tmp/check.out"
tap $? "ExecStartPre's --check-config accepts the default config with the credentials in \$CREDENTIALS_DIRECTORY (rc $rc)"
[ $rc -eq 0 ] || sed 's/^/#   /' "$tmp/check.out" | tail -n 3
