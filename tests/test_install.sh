#!/bin/sh
# tests/test_install.sh: `make install` and `make install-hil` into a DESTDIR
# (TAP). install: the daemon, the console and dbw-canprobe only, the unit and
# the .network file with nothing left to substitute, the config naming the
# installed vehicle file and CAN_IF, the vehicle file, the DBC and the docs;
# install-hil adds dbw-plant and the stand-ins. Every installed program
# answers --version with the same string.
set -u
BUILD=${BUILD:-build}
n=0
tap() { n=$((n + 1)); if [ "$1" -eq 0 ]; then echo "ok $n - $2"; else echo "not ok $n - $2"; fi; }
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
d=$tmp/dest
make --no-print-directory -s BUILD="$BUILD" install DESTDIR="$d" PREFIX=/opt/dbw SYSCONFDIR=/etc CAN_IF=can1 >"$tmp/install.out" 2>&1
rc=$?
tap $rc "make install DESTDIR=... PREFIX=/opt/dbw CAN_IF=can1 (rc $rc)"
[ $rc -eq 0 ] || sed 's/^/#   /' "$tmp/install.out" | tail -n 5
bins=$(cd "$d/opt/dbw/bin" 2>/dev/null && ls | tr '\n' ' ')
[ "$bins" = "dbw-canprobe dbw-console dbw-gatewayd " ]; tap $? "install puts the daemon, the console and dbw-canprobe in bin, nothing else (got: $bins)"
for f in opt/dbw/share/dbw/minibaja.dbc opt/dbw/share/dbw/minibaja.ini opt/dbw/share/doc/dbw/README.md \
    opt/dbw/share/doc/dbw/README-operator.md opt/dbw/lib/systemd/system/dbw-gatewayd.service \
    opt/dbw/lib/systemd/network/80-dbw-can1.network etc/dbw/dbw-gatewayd.ini; do
    [ -f "$d/$f" ]; tap $? "installed /$f"
done
u=$d/opt/dbw/lib/systemd/system/dbw-gatewayd.service
! grep -q "@[A-Z_]*@" "$u" "$d/opt/dbw/lib/systemd/network/80-dbw-can1.network" &&
    grep -q "^BindsTo=sys-subsystem-net-devices-can1.device$" "$u" &&
    grep -q "^ExecStart=/opt/dbw/bin/dbw-gatewayd --config /etc/dbw/dbw-gatewayd.ini$" "$u" &&
    grep -q "^Name=can1$" "$d/opt/dbw/lib/systemd/network/80-dbw-can1.network"
tap $? "unit and .network substituted (PREFIX, SYSCONFDIR, CAN_IF=can1)"
grep -q "^interface = can1$" "$d/etc/dbw/dbw-gatewayd.ini" && grep -q "^file = /opt/dbw/share/dbw/minibaja.ini" "$d/etc/dbw/dbw-gatewayd.ini"
tap $? "the installed config names CAN_IF and the installed vehicle file"
echo "; edited" >>"$d/etc/dbw/dbw-gatewayd.ini"
make --no-print-directory -s BUILD="$BUILD" install DESTDIR="$d" PREFIX=/opt/dbw CAN_IF=can1 >"$tmp/install.out" 2>&1 &&
    tail -n 1 "$d/etc/dbw/dbw-gatewayd.ini" | grep -q "^; edited$"
tap $? "a second make install keeps the edited config"
make --no-print-directory -s BUILD="$BUILD" install-hil DESTDIR="$d" PREFIX=/opt/dbw CAN_IF=can1 >"$tmp/install.out" 2>&1
rc=$?
bins=$(cd "$d/opt/dbw/bin" 2>/dev/null && ls | tr '\n' ' ')
[ $rc -eq 0 ] && [ "$bins" = "dbw-bench-ctl dbw-canprobe dbw-console dbw-gatewayd dbw-op-peer dbw-plant dbw-plant-driver dbw-sim dbw-truth-metrics " ]
tap $? "install-hil adds dbw-plant and the stand-ins (rc $rc; got: $bins)"
vers=""
for p in "$d"/opt/dbw/bin/*; do vers="$vers
$("$p" --version 2>&1 | sed 's/^[^ ]* //')"; done
nv=$(printf '%s\n' "$vers" | sed '/^$/d' | sort -u | wc -l)
[ "$nv" -eq 1 ]; tap $? "every installed program answers --version with one string ($(printf '%s\n' "$vers" | sed '/^$/d' | sort -u | tr '\n' ' '))"
echo "1..$n"
