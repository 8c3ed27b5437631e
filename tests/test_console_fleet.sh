#!/bin/sh
# tests/test_console_fleet.sh: a fleet on one DDS domain, against three
# secure dbw-op-peer stand-ins (host test, TAP; the real daemons are
# tests/hil/test_fleet.sh in hil/vm). Per-vehicle topics and permissions
# (hil/security/fleet-hil.txt): `dbw-console fleet` lists the three; a verb
# without --vehicle on a fleet, or with an unknown name, names the known ones
# (exit 2), and a command to a named vehicle needs --vehicle even when it is
# the only one found; `ops` commands baja1 but may only watch baja3 and `watcher`
# commands nothing (exit 6, DDS Security); a request written into baja1's
# topics for baja2 is ignored by baja1, counted and logged; make-pki.sh
# refuses a bad fleet file naming its line and makes nothing; `dbw-console
# session` runs many verbs on one participant with the same rules.
set -u
BUILD=${BUILD:-build}
n=0
tap() { n=$((n + 1)); if [ "$1" -eq 0 ]; then echo "ok $n - $2"; else echo "not ok $n - $2"; fi; }
top=$(pwd)
export CYCLONEDDS_URI="file://$top/hil/dds/loopback.xml"
DOM=$((100 + $$ % 50))
tmp=$(mktemp -d)
pids=""
trap 'for p in $pids; do kill $p 2>/dev/null; done; wait 2>/dev/null; rm -rf "$tmp"' EXIT
SEC=$tmp/pki
if hil/security/make-pki.sh --fleet hil/security/fleet-hil.txt "$SEC" >"$tmp/pki.log" 2>&1; then
    tap 0 "make-pki.sh --fleet makes the fleet's identities ($(sed 's/.*(CA, governance, //; s/)$//' "$tmp/pki.log"))"
else
    tap 1 "make-pki.sh --fleet makes the fleet's identities"; sed 's/^/#   /' "$tmp/pki.log"; exit 0
fi
grep -q "<topic>rt/baja3/dbw/command</topic>" "$SEC/ops/permissions.xml"
[ $? -ne 0 ] && grep -q "<topic>rt/baja1/dbw/command</topic>" "$SEC/ops/permissions.xml" &&
    grep -q "<topic>rt/baja3/dbw/telemetry</topic>" "$SEC/ops/permissions.xml" &&
    grep -q "<topic>rt/\*/dbw/telemetry</topic>" "$SEC/watcher/permissions.xml" &&
    ! grep -q "dbw/command<" "$SEC/watcher/permissions.xml"
tap $? "ops may publish baja1's commands and read baja3's telemetry, not command baja3; watcher reads rt/*/dbw/telemetry and commands nothing"
printf 'vehicle baja1\nconsole ops command baja9\n' >"$tmp/bad.txt"
hil/security/make-pki.sh --fleet "$tmp/bad.txt" "$tmp/bad" >"$tmp/out" 2>&1; rc=$?
[ "$rc" -eq 2 ] && grep -q "bad.txt:2: vehicle 'baja9' is not in the fleet" "$tmp/out" && [ ! -e "$tmp/bad" ]
tap $? "a fleet file naming an unknown vehicle is refused with its line, nothing made (exit $rc: $(head -c 160 "$tmp/out"))"
printf 'vehicle baja-1\n' >"$tmp/bad2.txt"
hil/security/make-pki.sh --fleet "$tmp/bad2.txt" "$tmp/bad" >"$tmp/out" 2>&1; rc=$?
[ "$rc" -eq 2 ] && grep -q "bad2.txt:1: vehicle name 'baja-1'" "$tmp/out"
tap $? "a fleet file with a bad vehicle name is refused with its line (exit $rc)"

for v in baja1 baja2 baja3; do
    "$BUILD/bin/dbw-op-peer" --domain "$DOM" --sec-dir "$SEC" --identity $v --vehicle $v --period-ms 50 >"$tmp/$v.log" 2>&1 &
    pids="$pids $!"
done
CON="$BUILD/bin/dbw-console --domain $DOM --timeout 20 --sec-dir $SEC"
$CON --identity watcher --expect 3 --count 1 --stats fleet >"$tmp/fleet.out" 2>&1; rc=$?
[ "$rc" -eq 0 ] && grep -q "^baja1 *IDLE" "$tmp/fleet.out" && grep -q "^baja2 *IDLE" "$tmp/fleet.out" &&
    grep -q "^baja3 *IDLE" "$tmp/fleet.out" && grep -q "^fleet: vehicles 3, telemetry from 3" "$tmp/fleet.out"
r=$?; tap $r "fleet lists the three vehicles with mode, pose, speed, health and age (exit $rc)"
[ $r -ne 0 ] && sed 's/^/#   /' "$tmp/fleet.out"
$CON --identity ops status >"$tmp/out" 2>&1; rc=$?
[ "$rc" -eq 2 ] && grep -q "3 vehicles on domain $DOM: give --vehicle NAME (known: .*baja1" "$tmp/out"
tap $? "a verb without --vehicle on a fleet is refused naming the known vehicles (exit $rc: $(cat "$tmp/out"))"
$CON --identity ops --vehicle baja7 --timeout 3 status >"$tmp/out" 2>&1; rc=$?
[ "$rc" -eq 2 ] && grep -q "no vehicle 'baja7' on domain $DOM (known: " "$tmp/out"
tap $? "an unknown --vehicle is refused naming the known ones (exit $rc: $(cat "$tmp/out"))"
$CON --identity ops --vehicle 'baja 7' status >"$tmp/out" 2>&1; rc=$?
[ "$rc" -eq 2 ] && grep -q "vehicle name 'baja 7'" "$tmp/out"
tap $? "a malformed --vehicle is refused before joining (exit $rc)"
$CON --identity ops --vehicle baja1 speed 1.5 >"$tmp/out" 2>&1; rc=$?
[ "$rc" -eq 0 ] && grep -q "speed: accepted" "$tmp/out"
tap $? "ops commands baja1 (exit $rc)"
$CON --identity ops --vehicle baja3 speed 1.5 >"$tmp/out" 2>&1; rc=$?
[ "$rc" -eq 6 ] && grep -q "identity 'ops' may not publish rt/baja3/dbw/command (not allowed to command vehicle baja3)" "$tmp/out"
tap $? "ops may not command baja3, which it only observes: refused by DDS Security (exit $rc: $(cat "$tmp/out"))"
$CON --identity ops --vehicle baja3 status >"$tmp/out" 2>&1; rc=$?
[ "$rc" -eq 0 ] && grep -q "^vehicle: baja3" "$tmp/out"
tap $? "ops reads baja3's status (exit $rc)"
$CON --identity watcher --vehicle baja1 start >"$tmp/out" 2>&1; rc=$?
[ "$rc" -eq 6 ] && grep -q "identity 'watcher' may not publish rt/baja1/dbw/command" "$tmp/out"
tap $? "watcher may not command baja1: refused by DDS Security (exit $rc)"
$CON --identity ops --vehicle baja1 --request-vehicle baja2 --timeout 3 stop >"$tmp/out" 2>&1; rc=$?
[ "$rc" -eq 4 ] && grep -q "no answer from the vehicle" "$tmp/out"
tap $? "a stop written into baja1's topics for baja2 gets no answer from baja1 (exit $rc)"
$CON --identity ops --vehicle baja1 events >"$tmp/out" 2>&1
grep -q "command [0-9]* from console-.* ignored: it is for vehicle 'baja2', this is 'baja1' (1 ignored so far)" "$tmp/out"
tap $? "baja1 logs the ignored request (event) with both names"
$CON --identity ops --vehicle baja1 status >"$tmp/out" 2>&1
grep -q "^requests for other vehicles (ignored): 1" "$tmp/out" && grep -q "^speed: .*(set 1.500 m/s)" "$tmp/out"
tap $? "baja1 counts it in its telemetry and kept the speed ops set ($(grep -E '^(speed|requests)' "$tmp/out" | tr '\n' ' '))"
$CON --identity ops --vehicle baja2 status >"$tmp/out" 2>&1
grep -q "^requests for other vehicles (ignored): 0" "$tmp/out" && grep -q "^speed: .*(set 0.000 m/s)" "$tmp/out"
tap $? "baja2 got nothing of it ($(grep -E '^(speed|requests)' "$tmp/out" | tr '\n' ' '))"
# a session: many verbs on one participant, each line's exit status after it
printf '%s\n' '# a comment: skipped' 'status' '--vehicle baja2 speed 0.5' '--vehicle baja3 speed 0.5' \
    '--vehicle baja2 status' '--vehicle baja2 fleet' '--bogus 1 status' \
    '--vehicle baja2 --timeout 2 --request-vehicle baja1 stop' |
    $CON --identity ops session >"$tmp/sess.out" 2>&1
rc=$?
ex=$(sed -n 's/^session: line \([0-9]*\) exit \([0-9]*\)$/\1:\2/p' "$tmp/sess.out" | tr '\n' ' ')
[ "$rc" -eq 2 ] && [ "$ex" = "2:2 3:0 4:6 5:0 6:2 7:2 8:4 " ] &&
    grep -q "^session: end: 7 verbs, 5 failed$" "$tmp/sess.out"
r=$?; tap $r "a session runs one verb per line and ends each with its exit status (line:exit $ex; session exit $rc, the first failure)"
[ $r -ne 0 ] && sed 's/^/#   /' "$tmp/sess.out"
grep -q "3 vehicles on domain $DOM: give --vehicle NAME" "$tmp/sess.out" &&
    grep -q "identity 'ops' may not publish rt/baja3/dbw/command" "$tmp/sess.out" &&
    grep -q "^speed: .*(set 0.500 m/s)" "$tmp/sess.out" && grep -q "fleet is not a session verb" "$tmp/sess.out" &&
    grep -q "unknown line option --bogus" "$tmp/sess.out" && grep -q "stop: no answer from the vehicle" "$tmp/sess.out"
tap $? "in a session the fleet rules, DDS Security and the vehicle's answers are those of one-shot consoles"
# a session's malformed lines: each refused with its reason (exit 2), nothing
# sent, the next line still runs; an over-long line counts as one failed verb
{ printf '%s\n' '--timeout' '--timeout nan status' '--vehicle bad-name status' '--vehicle baja1' 'status a b'
    head -c 9000 /dev/zero | tr '\0' x; printf '\n--vehicle baja1 status\n'; } |
    $CON --identity ops session >"$tmp/sess2.out" 2>&1
rc=$?
ex=$(sed -n 's/^session: line \([0-9]*\) exit \([0-9]*\)$/\1:\2/p' "$tmp/sess2.out" | tr '\n' ' ')
[ "$rc" -eq 2 ] && [ "$ex" = "1:2 2:2 3:2 4:2 5:2 6:2 7:0 " ] && grep -q "^session: end: 7 verbs, 6 failed$" "$tmp/sess2.out" &&
    grep -q "session: --timeout needs a value" "$tmp/sess2.out" && grep -q "got 'nan'" "$tmp/sess2.out" &&
    grep -q "vehicle name 'bad-name'" "$tmp/sess2.out" && grep -q "a line with options and no verb" "$tmp/sess2.out" &&
    grep -q "status takes no arguments" "$tmp/sess2.out" && grep -q "line 6 is longer than 8190 bytes" "$tmp/sess2.out" &&
    grep -q "^vehicle: baja1" "$tmp/sess2.out"
r=$?; tap $r "a session refuses each malformed line with its reason and runs the next (line:exit $ex)"
[ $r -ne 0 ] && sed 's/^/#   /' "$tmp/sess2.out" | head -n 20
# one named vehicle left: read-only verbs use it, commands need --vehicle
set -- $pids
kill "$2" "$3" 2>/dev/null; wait "$2" "$3" 2>/dev/null
sleep 1
$CON --identity ops status >"$tmp/out" 2>&1; rc=$?
[ "$rc" -eq 0 ] && grep -q "^vehicle: baja1" "$tmp/out"
tap $? "with baja1 alone on the domain, status without --vehicle reads it (exit $rc)"
$CON --identity ops speed 1.0 >"$tmp/out" 2>&1; rc=$?
[ "$rc" -eq 2 ] && grep -q "vehicle 'baja1' is one of a fleet (its topics are named): give --vehicle baja1 to command it" "$tmp/out"
tap $? "but a command without --vehicle to that named vehicle is refused (exit $rc: $(cat "$tmp/out"))"
echo "1..$n"
