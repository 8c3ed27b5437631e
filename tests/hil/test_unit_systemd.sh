#!/bin/sh
# tests/hil/test_unit_systemd.sh: dbw-gatewayd.service under a real systemd
# (TAP). Runs as the one command of `hil/vm --systemd` (the host's systemd 252
# booted as PID 1 in the TCG VM, on a throwaway overlay root, udev running);
# tools/run-tests.sh hil gives it that boot of its own. It follows the README
# ("Running on a real vehicle"): make install, the test PKI in /etc/dbw/dds,
# systemctl enable --now, with a vcan named can0 standing for the vehicle's
# CAN controller, and checks:
#  - systemd-networkd takes can0 with the shipped 80-dbw-can0.network;
#  - the unit reaches READY (active/running, STATUS=IDLE) as its DynamicUser,
#    with the DDS identity from LoadCredential= and security on: a console with
#    the console identity reads its status;
#  - systemctl reload = SIGHUP = J3: the edited [path] file is re-read;
#  - with dbw-plant on can0 and the vehicle RUNNING, systemctl stop ends in a
#    controlled stop (SIGTERM: stop, then exit 0, Result=success);
#  - systemd-analyze security (online) of the running unit <= 2.0.
set -u
BUILD=${BUILD:-build}
n=0
tap() { n=$((n + 1)); if [ "$1" -eq 0 ]; then echo "ok $n - $2"; else echo "not ok $n - $2"; fi; }
diag() { printf '%s\n' "$@" | sed 's/^/# /'; }
U=dbw-gatewayd.service
P=/usr/local
work=$(mktemp -d)
pids=""
trap 'for p in $pids; do kill $p 2>/dev/null; done; rm -rf "$work"' EXIT
jsince() { journalctl -q -o cat -u $U --since "@$1" --no-pager 2>/dev/null; }

pid1=$(ps -p 1 -o comm= 2>/dev/null)
if [ "$pid1" != systemd ]; then
    echo "not ok 1 - PID 1 is systemd (it is '$pid1'): run under hil/vm --systemd"
    echo "1..1"
    exit 0
fi
tap 0 "PID 1 is systemd ($(systemctl --version | head -n 1)), system state $(systemctl is-system-running 2>&1)"

# ---- the README's set-up --------------------------------------------------------
make --no-print-directory -s BUILD="$BUILD" install >"$work/install.log" 2>&1
tap $? "make install (PREFIX=$P)"
[ -x $P/bin/dbw-gatewayd ] && [ ! -e $P/bin/dbw-plant ] && [ ! -e $P/bin/dbw-op-peer ]
tap $? "make install: the daemon, not the HIL programs ($(cd $P/bin && ls dbw-* | tr "\\n" " "))"
hil/security/make-pki.sh /etc/dbw/dds >"$work/pki.log" 2>&1
tap $? "sudo hil/security/make-pki.sh /etc/dbw/dds (files $(stat -c %a /etc/dbw/dds/vehicle/key.pem), dirs $(stat -c %a /etc/dbw/dds/vehicle), root's)"
# the bench edits of /etc/dbw/dbw-gatewayd.ini: a [path] file; lo has no
# multicast in hil/vm, so Cyclone gets unicast discovery (hil/dds/loopback.xml)
head -n 120 hil/paths/exp2-s-path.csv >/etc/dbw/route.csv
cp hil/dds/loopback.xml /etc/dbw/cyclonedds.xml
# (and the TCG VM's allowances of every other HIL test, hil/gateway-vcan.ini:
# a 3 s liveliness lease; compass and speed inputs 0.55 s, 250 ms of input
# grace, the hard-miss policy off. Without them the installed defaults, made
# for a vehicle computer, end the run in SAFE_STOP sensor_timeout in the VM:
# session 4's run of this test)
sed -i -e 's|^file = *; no initial path.*|file = /etc/dbw/route.csv|' -e 's|^lease = 1 |lease = 3 |' \
    -e '/^\[dds\]/a config = file:///etc/dbw/cyclonedds.xml' \
    -e '/^\[estimation\]/a compass_timeout_s = 0.55\nspeed_timeout_s = 0.55' \
    -e 's|^hard_miss_limit = 3|hard_miss_limit = 0|' /etc/dbw/dbw-gatewayd.ini
printf '\n[supervisor]\ninput_grace_s = 0.25\n' >>/etc/dbw/dbw-gatewayd.ini
grep -q "^file = /etc/dbw/route.csv" /etc/dbw/dbw-gatewayd.ini && grep -q "^config = file:///etc/dbw/cyclonedds.xml" /etc/dbw/dbw-gatewayd.ini &&
    grep -q "^lease = 3 " /etc/dbw/dbw-gatewayd.ini && grep -q "^compass_timeout_s = 0.55" /etc/dbw/dbw-gatewayd.ini &&
    grep -q "^hard_miss_limit = 0" /etc/dbw/dbw-gatewayd.ini && grep -q "^input_grace_s = 0.25" /etc/dbw/dbw-gatewayd.ini
tap $? "the installed config edited: [path] file, [dds] config, lease; the VM's input allowances of hil/gateway-vcan.ini"
export CYCLONEDDS_URI=file:///etc/dbw/cyclonedds.xml

# ---- the CAN link: systemd-networkd with the shipped .network ---------------------
ip link add dev can0 type vcan
systemctl enable --now systemd-networkd.service >"$work/networkd.out" 2>&1
# the VM's DDS network is lo, which networkd does not manage: nothing for
# systemd-networkd-wait-online (pulled in by the unit's network-online.target)
# to wait for but its 2 min timeout (a vehicle has its Ethernet link)
systemctl mask --runtime systemd-networkd-wait-online.service >/dev/null 2>&1
i=0
while [ $i -lt 30 ]; do
    networkctl status can0 >"$work/net.out" 2>&1
    grep -q "Network File: $P/lib/systemd/network/80-dbw-can0.network" "$work/net.out" &&
        grep -Eq "State: .*(configured|carrier)" "$work/net.out" && break
    i=$((i + 1)); sleep 1
done
grep -q "Network File: $P/lib/systemd/network/80-dbw-can0.network" "$work/net.out" &&
    ip link show can0 | grep -q "state UP\|,UP"
tap $? "systemd-networkd brings can0 up with 80-dbw-can0.network ($(sed -n 's/^ *State: //p' "$work/net.out"); vcan: no bitrate to set)"
systemctl show -p ActiveState --value sys-subsystem-net-devices-can0.device >"$work/dev.out" 2>&1
grep -q "^active$" "$work/dev.out"; tap $? "udev: sys-subsystem-net-devices-can0.device $(cat "$work/dev.out")"

# ---- enable --now: READY with the console on and security on -----------------------
t0=$(date +%s)
timeout 90 systemctl enable --now $U >"$work/enable.out" 2>&1
rc=$?
tap $rc "systemctl enable --now $U (rc $rc; returns once READY=1 came)"
[ $rc -eq 0 ] || diag "$(cat "$work/enable.out")" "$(systemctl status --no-pager -n 20 $U 2>&1)"
st=$(systemctl show -p ActiveState -p SubState -p StatusText -p MainPID $U)
mpid=$(printf '%s\n' "$st" | sed -n 's/^MainPID=//p')
printf '%s\n' "$st" | grep -q "^ActiveState=active$" && printf '%s\n' "$st" | grep -q "^SubState=running$" &&
    printf '%s\n' "$st" | grep -q "^StatusText=IDLE"
tap $? "the unit is active/running with STATUS=IDLE ($(printf '%s\n' "$st" | tr '\n' ' '))"
uid=$(awk '/^Uid:/ {print $2}' /proc/"$mpid"/status 2>/dev/null)
[ -n "$uid" ] && [ "$uid" -ge 61184 ] && [ "$uid" -le 65519 ]
tap $? "the daemon runs as its DynamicUser (uid ${uid:-?}: 61184-65519 is systemd's dynamic range)"
jsince "$t0" >"$work/j1"
grep -q "ready on can0" "$work/j1" && grep -q "\[dds\] private_key: /run/credentials/$U/vehicle-key.pem readable" "$work/j1" &&
    ! grep -q "security = false" "$work/j1"
tap $? "journal: ExecStartPre found the identity in \$CREDENTIALS_DIRECTORY, security on, ready on can0"
S="--sec-dir /etc/dbw/dds --domain 0 --timeout 60 --lease 3"
$P/bin/dbw-console $S status >"$work/status.out" 2>&1
rc=$?
[ $rc -eq 0 ] && grep -q "mode: IDLE" "$work/status.out"
tap $? "dbw-console with the console identity reads the vehicle's status over secure DDS (rc $rc: $(grep -m 1 'mode:' "$work/status.out"))"
[ $rc -eq 0 ] || diag "$(tail -n 5 "$work/status.out")" "$(journalctl -q -o cat -u $U -n 15 --no-pager)"
diag "systemctl status $U:" "$(systemctl status --no-pager -n 0 $U 2>&1)"

# ---- systemctl reload: SIGHUP = J3 reloads the [path] file --------------------------
head -n 60 hil/paths/exp2-s-path.csv >/etc/dbw/route.csv
want=$($P/bin/dbw-gatewayd --config /etc/dbw/dbw-gatewayd.ini --set dds.enabled=false --check-config 2>&1 |
    sed -n 's|^# path /etc/dbw/route.csv: ok (\([0-9]*\) points.*|\1|p')
t1=$(date +%s)
systemctl reload $U
rc=$?
i=0
while [ $i -lt 20 ] && ! jsince "$t1" | grep -q "J3: path /etc/dbw/route.csv"; do i=$((i + 1)); sleep 0.5; done
got=$(jsince "$t1" | sed -n 's|.*J3: path /etc/dbw/route.csv: \([0-9]*\) points.*|\1|p' | tail -n 1)
[ $rc -eq 0 ] && [ -n "$want" ] && [ "$got" = "$want" ] && [ "$(systemctl show -p MainPID --value $U)" = "$mpid" ]
tap $? "systemctl reload: J3 re-read the edited path ($got points, --check-config of the file: $want; same MainPID)"

# ---- systemctl stop while RUNNING: a controlled stop --------------------------------
prt=""; chrt -f 60 taskset -c 0 true 2>/dev/null && prt="chrt -f 60 taskset -c 0"
$prt "$BUILD/bin/dbw-plant" --can can0 --vehicle src/control/params/minibaja.ini --scenario hil/gateway/plant-exp2.ini \
    >/dev/null 2>"$work/plant.err" &
pids="$pids $!"
sleep 1
$P/bin/dbw-console $S start >"$work/start.out" 2>&1
rc=$?
i=0
while [ $i -lt 3 ]; do
    $P/bin/dbw-console $S status >"$work/status.out" 2>&1
    grep -q "mode: RUNNING" "$work/status.out" && break
    i=$((i + 1)); sleep 1
done
grep -q "mode: RUNNING" "$work/status.out"
tap $? "with dbw-plant on can0 the console starts the vehicle (rc $rc: $(grep -m 1 'mode:' "$work/status.out"))"
sleep 2
t2=$(date +%s)
timeout 60 systemctl stop $U
rc=$?
res=$(systemctl show -p Result -p ExecMainStatus -p ActiveState $U | tr '\n' ' ')
jsince "$t2" >"$work/j2"
grep -q "SIGTERM: stopping the vehicle, then exiting" "$work/j2" && grep -q "SIGTERM/SIGINT" "$work/j2" &&
    ! grep -q "vehicle not stopped at exit" "$work/j2"
tap $? "systemctl stop: SIGTERM brings the vehicle to a controlled stop before the exit"
[ $rc -eq 0 ] && printf '%s' "$res" | grep -q "Result=success" && printf '%s' "$res" | grep -q "ExecMainStatus=0" &&
    printf '%s' "$res" | grep -q "ActiveState=inactive"
tap $? "systemctl stop: exit 0, inactive ($res)"
diag "journal of the stop:" "$(grep -E 'SIGTERM|mode |exit|stopped' "$work/j2" | head -n 8)"
diag "systemctl status $U after the stop:" "$(systemctl status --no-pager -n 0 $U 2>&1)"

# ---- systemd-analyze security of the installed unit (online) ------------------------
sec=$(systemd-analyze security --threshold=20 $U 2>&1); rc=$?
score=$(printf '%s\n' "$sec" | sed -n 's/.*Overall exposure level for [^:]*: \([0-9.]*\).*/\1/p')
[ $rc -eq 0 ] && [ -n "$score" ]
tap $? "systemd-analyze security $U under PID 1: exposure $score <= 2.0 (rc $rc)"
echo "1..$n"
