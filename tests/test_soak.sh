#!/bin/sh
# tests/test_soak.sh: the fault soak's own parts, on the host (make soak itself runs
# minutes in hil/vm and is not a test). TAP output.
#  - hil/soak/faults.ini loads with tools/soak.py's loader, and the README's soak
#    table names every fault in it;
#  - a fault table entry without its bound is refused by name;
#  - the events comparison finds a mode change the console missed and a sequence gap;
#  - the time to safe state is the start of the last stretch at rest and disengaged;
#  - the corrupted-frame injector refuses a rate outside (0, 1] by its value.
set -u
cd "$(dirname "$0")/.." || exit 2
PY=${PYTHON:-python3}
n=0
tap() { n=$((n + 1)); if [ "$1" -eq 0 ]; then echo "ok $n - $2"; else echo "not ok $n - $2"; fi; }
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT

cat >"$tmp/t.py" <<'EOF'
import importlib.util, sys
spec = importlib.util.spec_from_file_location("soak", "tools/soak.py")
m = importlib.util.module_from_spec(spec)
spec.loader.exec_module(m)
what = sys.argv[1]
if what == "names":
    faults, soak = m.load_faults(m.FAULTS)
    print(" ".join(faults))
elif what == "bad":
    m.load_faults(sys.argv[2])
elif what == "events":
    log = "\n".join(["<6>dbw-gatewayd: ready", "<5>dbw-gatewayd: mode STARTING: start",
                     "<5>dbw-gatewayd: mode RUNNING: both PLCs enabled: running",
                     "<3>dbw-gatewayd: mode SAFE_STOP: fault gps_lost: gps lost",
                     "<5>dbw-gatewayd: SIGTERM: stopping the vehicle, then exiting",
                     "<5>dbw-gatewayd: mode IDLE: after the signal"])
    ev = "\n".join(["09:00:00.000 #1 info    kind 1 (ok): mode STARTING: start",
                    "09:00:01.000 #3 error   kind 2 (state): mode SAFE_STOP: fault gps_lost: gps lost"])
    print(*m.events_lost(log, ev))
elif what == "safe":
    # (t, speed, steer_enabled, trac_enabled, steer_reason, trac_reason)
    rows = [(t / 10, 1.0, 1, 1, 0, 0) for t in range(0, 30)]
    rows += [(3.0, 0.01, 0, 0, 1, 1), (3.1, 0.3, 0, 0, 1, 1)]          # at rest for one row only
    rows += [(t / 10, 0.02, 0, 0, 1, 1) for t in range(32, 60)]
    print(round(m.time_to_safe(rows, 2.0), 3), m.time_to_safe(rows[:32], 2.0))
EOF

names=$($PY "$tmp/t.py" names 2>"$tmp/err"); rc=$?
[ $rc -eq 0 ] && [ -n "$names" ]; tap $? "hil/soak/faults.ini loads ($names)"
miss=""
for f in $names; do grep -q "^| \`$f\` |" README.md || miss="$miss $f"; done
[ -z "$miss" ] && [ -n "$names" ]; tap $? "the README's fault soak table names every fault${miss:+ (missing:$miss)}"

printf '[gps_loss]\ninject = gps_dropout\nduration_s = 0\nend = safe\nmode = SAFE_STOP\nreason = gps_lost\ndetect = none\n' >"$tmp/bad.ini"
$PY "$tmp/t.py" bad "$tmp/bad.ini" >/dev/null 2>"$tmp/bad.err"; rc=$?
[ $rc -eq 2 ] && grep -q "\[gps_loss\] end = safe needs bound_s" "$tmp/bad.err"
tap $? "a fault that must reach a safe state without a bound is refused by name ($(head -c 100 "$tmp/bad.err"))"

r=$($PY "$tmp/t.py" events)
# logged before the SIGTERM: STARTING, RUNNING, SAFE_STOP (3); received: 2 of them, seq 1 and 3
[ "$r" = "1 3 2 1" ]; tap $? "events: one mode change missing at the console and one sequence gap are found (lost, logged, received, gaps = $r)"

r=$($PY "$tmp/t.py" safe)
[ "$r" = "1.2 None" ]; tap $? "time to safe state: from the fault to the last stretch at rest with both PLCs off (got $r, want 1.2 None)"

$PY hil/soak/inject_corrupt.py vcan0 --rate 0 --duration 1 --seed 1 --log "$tmp/l" 2>"$tmp/r0"; r0=$?
$PY hil/soak/inject_corrupt.py vcan0 --rate 2 --duration 1 --seed 1 --log "$tmp/l" 2>"$tmp/r2"; r2=$?
[ $r0 -ne 0 ] && [ $r2 -ne 0 ] && grep -q -- "--rate 0.0: must be in (0, 1]" "$tmp/r0" && grep -q -- "--rate 2.0" "$tmp/r2"
tap $? "the injector refuses a rate outside (0, 1] by its value ($(cat "$tmp/r0"))"
echo "1..$n"
