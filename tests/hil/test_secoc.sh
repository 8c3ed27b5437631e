#!/bin/sh
# tests/hil/test_secoc.sh: the authenticated bus (issue 16) on vcan0, inside
# hil/vm. TAP output.
#
#  - a missing key file or one that others may read is refused at start,
#    naming the file (daemon and dbw-plant, exit 2);
#  - issue 16's probe (dbw-plant-driver attack: an attacker's laptop sends
#    DISABLE, ENABLE, heartbeat, steering 0.3 rad and throttle 0.3 with the
#    right counters and CRCs, no daemon): an unkeyed dbw-plant engages and
#    moves (the control: the attack works without keys), a keyed one neither
#    engages nor moves and disengages with AUTH;
#  - a MAC-forging sender (dbw-plant-driver forge: the authenticated frames
#    and syncs with counting freshness and random MACs): nothing engages or
#    moves;
#  - exp2 with authentication on (daemon keyed, dbw-plant keyed with its
#    epoch kept in a state file): driven to the end of the path and a
#    controlled stop; the truth goes to $BUILD/hil-artifacts/secoc/exp2 for
#    tests/hil/check_secoc.sh (tracking against dbw-sim, cantools decoding
#    the capture, on the host);
#  - a replay of that captured drive (canplayer, 14 s of it from the first
#    sync) into the power-cycled keyed dbw-plant (the same state file): it
#    neither engages nor moves;
#  - a daemon restart: the second start (a new freshness block) engages the
#    same running keyed dbw-plant again.
# A closed-loop case whose attempt failed is repeated only when a VM stall is
# tied to that failure (tests/hil/stall.sh), as in test_gateway.sh.
set -u
ATT_MAX=${DBW_GW_ATTEMPTS:-3}
BUILD=${BUILD:-build}
BIN=$BUILD/bin
IF=vcan0
VEH=src/control/params/minibaja.ini
CFG=hil/gateway-vcan.ini
SCN=hil/gateway/plant-exp2.ini
ART=$BUILD/hil-artifacts/secoc
rm -rf "$ART"; mkdir -p "$ART"
PLANT_RT=""
if chrt -f 60 true 2>/dev/null && taskset -c 0 true 2>/dev/null; then PLANT_RT="chrt -f 60 taskset -c 0"; fi
n=0
. tests/hil/stall.sh
. tests/hil/gw_common.sh
PIDS=""
KEYS=$(mktemp -d)
trap 'for p in $PIDS; do kill -9 $p 2>/dev/null; done; rm -rf "$KEYS"' EXIT
# the HIL test key (never a vehicle's), as systemd would hand it over: 0400
cp hil/security/secoc-test.key "$KEYS/secoc.key"; chmod 0400 "$KEYS/secoc.key"
GWSTATE=$KEYS/gw-epoch
PLCSTATE=$KEYS/plc-epoch
AUTH_GW="--set secoc.state=$GWSTATE --set secoc.key=$KEYS/secoc.key"
AUTH_PLANT="--secoc-key $KEYS/secoc.key --secoc-state $PLCSTATE"
val() { sed -n "s/^$1=//p" "$2"; }

# ---- 1. key errors ----------------------------------------------------------
$BIN/dbw-gatewayd --config $CFG --set secoc.state="$GWSTATE" --set secoc.key="$KEYS/none.key" 2>"$ART/nokey.err"; rc=$?
[ $rc -eq 2 ] && grep -q "$KEYS/none.key" "$ART/nokey.err"
tap $? "the daemon refuses a missing key file by name (exit $rc: $(head -c 160 "$ART/nokey.err" | tr -d '\n'))"
cp hil/security/secoc-test.key "$KEYS/open.key"; chmod 0644 "$KEYS/open.key"
$BIN/dbw-gatewayd --config $CFG --set secoc.state="$GWSTATE" --set secoc.key="$KEYS/open.key" 2>"$ART/openkey.err"; rc=$?
[ $rc -eq 2 ] && grep -q "$KEYS/open.key: mode 0644" "$ART/openkey.err"
tap $? "the daemon refuses a key file that others may read (exit $rc)"
$BIN/dbw-gatewayd --config $CFG --set secoc.key="$KEYS/secoc.key" 2>"$ART/nostate.err"; rc=$?
[ $rc -eq 2 ] && grep -q "\[secoc\] key needs \[secoc\] state" "$ART/nostate.err"
tap $? "the daemon refuses a key without a freshness state file (exit $rc)"
$BIN/dbw-plant --can $IF --vehicle $VEH --scenario $SCN --secoc-key "$KEYS/open.key" 2>"$ART/plant-openkey.err"; rc=$?
[ $rc -eq 2 ] && grep -q "$KEYS/open.key" "$ART/plant-openkey.err"
tap $? "dbw-plant refuses the same key file by name (exit $rc)"
[ ! -e "$GWSTATE" ]; tap $? "no refused start wrote the freshness state"
$BIN/dbw-gatewayd --config $CFG $AUTH_GW --check-config >"$ART/check.out" 2>&1; rc=$?
[ $rc -eq 0 ] && [ ! -e "$GWSTATE" ]
tap $? "--check-config with the key validates it and takes no freshness block (exit $rc)"
# the key as a systemd credential (LoadCredential=secoc.key:FILE puts a 0400 copy there)
mkdir -p "$KEYS/cred"; install -m 0400 hil/security/secoc-test.key "$KEYS/cred/secoc.key"
CREDENTIALS_DIRECTORY=$KEYS/cred $BIN/dbw-gatewayd --config $CFG --set secoc.state="$GWSTATE" \
    --set secoc.key=cred:secoc.key --check-config >"$ART/cred.out" 2>&1; rc=$?
env -u CREDENTIALS_DIRECTORY $BIN/dbw-gatewayd --config $CFG --set secoc.state="$GWSTATE" \
    --set secoc.key=cred:secoc.key --check-config >"$ART/nocred.out" 2>&1; rc2=$?
[ $rc -eq 0 ] && [ $rc2 -eq 2 ] && grep -q '\[secoc\] key = cred:secoc.key: \$CREDENTIALS_DIRECTORY is not set' "$ART/nocred.out"
tap $? "key = cred:secoc.key reads \$CREDENTIALS_DIRECTORY/secoc.key (exit $rc), and without systemd's variable is refused naming it (exit $rc2)"

# ---- 2. the attack of the issue, and a forger -------------------------------
# drive NAME SCRIPT [plant args]: dbw-plant (at rest) and dbw-plant-driver SCRIPT
drive() {
    d=$ART/$1; mkdir -p "$d"; scr=$2; shift 2
    $PLANT_RT $BIN/dbw-plant --can $IF --vehicle $VEH --scenario $SCN --truth "$d/truth.csv" "$@" \
        >/dev/null 2>"$d/plant.err" &
    pl=$!; PIDS="$pl"
    sleep 0.3
    $BIN/dbw-plant-driver --can $IF "$scr" >"$d/driver.out" 2>"$d/driver.err"
    kill -TERM $pl 2>/dev/null; wait $pl 2>/dev/null; PIDS=""
}
drive attack-unkeyed attack
o=$ART/attack-unkeyed/driver.out
e=$(val enabled_ever "$o"); v=$(val max_speed "$o")
[ "$e" = 1 ] && awk -v v="$v" 'BEGIN { exit !(v > 0.3) }'
tap $? "control: without keys the probe engages the PLCs and moves the car (enabled $e, max speed $v m/s)"
drive attack attack $AUTH_PLANT
o=$ART/attack/driver.out
e=$(val enabled_ever "$o"); v=$(val max_speed "$o"); r=$(val reason_last_name "$o")
[ "$e" = 0 ] && awk -v v="$v" 'BEGIN { exit !(v < 0.01) }'
tap $? "keyed PLCs: the probe engages nothing and the car does not move (enabled $e, max speed $v m/s)"
[ "$r" = auth ]; tap $? "keyed PLCs: the refused commands are a burst: disengage reason $r"
grep "authentication:" "$ART/attack/plant.err" | sed 's/^/# /'
drive forge forge $AUTH_PLANT
o=$ART/forge/driver.out
e=$(val enabled_ever "$o"); v=$(val max_speed "$o")
st=$(grep -m1 "authentication:" "$ART/forge/plant.err")
sok=$(echo "$st" | sed -n 's/.*syncs accepted \([0-9]*\) rejected \([0-9]*\).*/\1/p')
srej=$(echo "$st" | sed -n 's/.*syncs accepted \([0-9]*\) rejected \([0-9]*\).*/\2/p')
[ "$e" = 0 ] && awk -v v="$v" 'BEGIN { exit !(v < 0.01) }' && [ "${sok:-1}" -eq 0 ] && [ "${srej:-0}" -gt 10 ]
tap $? "a MAC forger engages nothing and moves nothing (enabled $e, max speed $v m/s; forged syncs: $sok accepted, $srej rejected)"

# ---- 3. exp2 authenticated ------------------------------------------------------
# run NAME SECONDS UNTIL_REGEX: gw_run (tests/hil/gw_common.sh) with a keyed
# plant and a keyed daemon, candump of everything
run() {
    GW_CANDUMP_FILTER=$IF GW_PLANT_ARGS=$AUTH_PLANT
    # shellcheck disable=SC2086 # AUTH_GW: words
    gw_run "$1" $SCN "$2" "$3" $AUTH_GW
}
att=0; good=1; tied=""
while [ $att -lt $ATT_MAX ]; do
    att=$((att + 1))
    run exp2 75 "mode IDLE|SAFE_STOP"
    if grep -q "mode IDLE: stopped" "$ART/exp2/gw.err" && ! grep -q SAFE_STOP "$ART/exp2/gw.err"; then good=0; break; fi
    cp "$ART/exp2/gw.err" "$ART/exp2-attempt$att.err"
    failed_attempt exp2 $att "$ART/exp2/candump.log" || break
done
case_end exp2 $good
[ -n "$SKIPNOTE" ] && echo "$tied" >"$ART/exp2/disturbed"
echo "$att" >"$ART/exp2/attempts"
tap_s $good "exp2 authenticated: handshake, path driven to its end, controlled stop to IDLE (attempt $att of $ATT_MAX$( [ $good -ne 0 ] && echo ": $(grep -m1 SAFE_STOP "$ART/exp2/gw.err")"))"
al=$(grep -m1 "CAN authentication: on" "$ART/exp2/gw.err" | sed 's/^<[0-9]>dbw-gatewayd: //')
pl=$(grep -m1 "authentication:" "$ART/exp2/plant.err" | sed 's/^dbw-plant: //')
sok=$(echo "$pl" | sed -n 's/.*syncs accepted \([0-9]*\).*/\1/p')
rauth=$(echo "$pl" | sed -n 's/.*rejected auth steering \([0-9]*\) traction \([0-9]*\).*/\1 \2/p')
[ -n "$al" ] && echo "$al" | grep -q ", 0 frames not authenticated" && [ "${sok:-0}" -gt 100 ] && [ "$rauth" = "0 0" ]
tap_s $? "exp2 authenticated: every command went out authenticated and every frame passed ($al; $pl)"
nplain=$(grep -cE ' (010|011|100|101|102)#' "$ART/exp2/candump.log")
nauth=$(grep -cE ' (012|013|014|110|111|112)#' "$ART/exp2/candump.log")
[ "$nplain" -eq 0 ] && [ "$nauth" -gt 1000 ]
tap $? "exp2 authenticated: the bus carried $nauth authenticated frames and $nplain unauthenticated commands"

# ---- 4. replay of the captured drive into the power-cycled PLCs -------------------
SKIPNOTE=""
d=$ART/replay; mkdir -p "$d"
# from the first sync on, the commands and syncs only, 14 s of them
awk 'BEGIN { on = 0 } $3 ~ /^012#/ { on = 1 } on && $3 ~ /^(012|013|014|110|111|112)#/ { print }' \
    "$ART/exp2/candump.log" | awk 'NR == 1 { split($1, a, /[()]/); t0 = a[2] } { split($1, a, /[()]/); if (a[2] - t0 <= 14) print }' >"$d/capture.log"
ncap=$(wc -l <"$d/capture.log")
$PLANT_RT $BIN/dbw-plant --can $IF --vehicle $VEH --scenario $SCN --truth "$d/truth.csv" $AUTH_PLANT \
    >/dev/null 2>"$d/plant.err" &
pl=$!; PIDS="$pl"
sleep 0.3
canplayer -I "$d/capture.log" "$IF=$IF" 2>"$d/canplayer.err"; cprc=$?
sleep 0.3
kill -TERM $pl 2>/dev/null; wait $pl 2>/dev/null; PIDS=""
vmax=$(awk -F, 'NR == 1 { for (i = 1; i <= NF; i++) if ($i == "speed_m_s") k = i; next } $k > m { m = $k } END { print m + 0 }' "$d/truth.csv")
pl=$(grep -m1 "authentication:" "$d/plant.err" | sed 's/^dbw-plant: //')
eng=$(grep -m1 "steering engaged" "$d/plant.err" | sed -n 's/.*steering engaged \([0-9]*\).*/\1/p')
[ "$cprc" -eq 0 ] && [ "$ncap" -gt 1000 ] && [ "${eng:-1}" -eq 0 ] && awk -v v="$vmax" 'BEGIN { exit !(v < 0.01) }'
tap $? "a replay of $ncap captured authenticated frames (14 s of exp2) into the power-cycled keyed PLCs engages nothing, the car does not move (max speed $vmax m/s; $pl)"

# ---- 5. daemon restart: a new freshness block, the same running PLCs ----------------
d=$ART/restart; mkdir -p "$d"
$PLANT_RT $BIN/dbw-plant --can $IF --vehicle $VEH --scenario $SCN $AUTH_PLANT >/dev/null 2>"$d/plant.err" &
pl=$!; PIDS="$pl"
sleep 0.3
ok_runs=0
for k in 1 2; do
    e0=$(sed -n 's/^dbw-auth-epoch //p' "$GWSTATE")
    $BIN/dbw-gatewayd --config $CFG --set run.autostart=true $AUTH_GW 2>"$d/gw$k.err" &
    gw=$!; PIDS="$pl $gw"
    t_end=$(($(date +%s) + 25)); while [ "$(date +%s)" -lt $t_end ] && ! grep -q "mode RUNNING" "$d/gw$k.err"; do sleep 0.2; done
    grep -q "mode RUNNING" "$d/gw$k.err" && ok_runs=$((ok_runs + 1))
    kill -TERM $gw 2>/dev/null; wait $gw 2>/dev/null
    e1=$(sed -n 's/^dbw-auth-epoch //p' "$GWSTATE")
    echo "# start $k: state epoch $e0 -> $e1"
    sleep 1
done
kill -TERM $pl 2>/dev/null; wait $pl 2>/dev/null; PIDS=""
[ $ok_runs -eq 2 ]; tap_s $? "two daemon starts in a row (a new freshness block each) both engage the same keyed PLCs ($ok_runs of 2 reached RUNNING)"

# ---- 6. a forger while the car drives: the PLC disengages AUTH, the daemon stops ------
SKIPNOTE=""
att=0; good=1; tied=""
while [ $att -lt $ATT_MAX ]; do
    att=$((att + 1))
    d=$ART/forge-running; rm -rf "$d"; mkdir -p "$d"
    candump -L "$IF" >"$d/candump.log" 2>/dev/null &
    cdp=$!
    $PLANT_RT $BIN/dbw-plant --can $IF --vehicle $VEH --scenario $SCN --truth "$d/truth.csv" $AUTH_PLANT \
        >/dev/null 2>"$d/plant.err" &
    pl=$!; PIDS="$cdp $pl"
    sleep 0.3
    # shellcheck disable=SC2086 # AUTH_GW: words
    $BIN/dbw-gatewayd --config $CFG $AUTH_GW 2>"$d/gw.err" &
    gw=$!; PIDS="$PIDS $gw"
    t_end=$(($(date +%s) + 25)); while [ "$(date +%s)" -lt $t_end ] && ! grep -q "mode RUNNING" "$d/gw.err"; do sleep 0.2; done
    sleep 2
    # forged GW_STEERING_CMD_AUTH frames (random FRESHNESS and MAC: dbw-canprobe has no key), 2 ms apart
    $BIN/dbw-canprobe send --can $IF --only GW_STEERING_CMD_AUTH --rounds 8 --gap-us 2000 >/dev/null 2>"$d/probe.err"
    t_end=$(($(date +%s) + 10)); while [ "$(date +%s)" -lt $t_end ] && ! grep -q "mode SAFE_STOP" "$d/gw.err"; do sleep 0.2; done
    sleep 1
    kill -TERM $gw 2>/dev/null; wait $gw 2>/dev/null
    kill -TERM $pl 2>/dev/null; wait $pl 2>/dev/null
    kill $cdp 2>/dev/null; wait $cdp 2>/dev/null; PIDS=""
    grep -q "mode RUNNING" "$d/gw.err" && grep -q "mode SAFE_STOP: fault auth: the steering PLC disengaged: AUTH" "$d/gw.err" && { good=0; break; }
    cp "$d/gw.err" "$ART/forge-running-attempt$att.err"
    failed_attempt forge-running $att "$d/candump.log" || break
done
case_end forge-running $good
tap_s $good "a forger while the car drives: the steering PLC disengages AUTH and the daemon stops ($(grep -m1 'mode SAFE_STOP' "$d/gw.err" | sed 's/^<[0-9]>dbw-gatewayd: //' | cut -c1-150); attempt $att)"
echo "1..$n"
