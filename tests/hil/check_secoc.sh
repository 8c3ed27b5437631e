#!/bin/sh
# check_secoc.sh (host, after the HIL boot): the authenticated exp2 run of
# tests/hil/test_secoc.sh.
#  - tracking: its lateral RMS (dbw-truth-metrics on dbw-plant's truth, from
#    the engagement to the path's end minus 0.5 m) within 20% of dbw-sim's for
#    the same scenario from rest, the claim check_gateway.sh makes for the
#    unauthenticated run (whose RMS is printed beside it when it ran);
#  - peer tools: cantools decodes every frame of the run's candump -L capture
#    against the DBC (the authenticated ones included: FRESHNESS and MAC are
#    plain unsigned signals to it), and the capture holds every authenticated
#    message.
set -u
BUILD=${BUILD:-build}
art=$BUILD/hil-artifacts/secoc/exp2
n=0
tap() { n=$((n + 1)); if [ "$1" -eq 0 ]; then echo "ok $n - $2"; else echo "not ok $n - $2"; fi; }
if [ ! -s "$art/truth.csv" ]; then
    echo "not ok 1 - no authenticated exp2 truth log in $art (did test_secoc.sh run?)"
    exit 0
fi
metrics() { "$BUILD/bin/dbw-truth-metrics" --path hil/paths/exp2-s-path.csv --truth "$1" --end-margin 0.5; }
m=$(metrics "$art/truth.csv")
val() { printf '%s\n' "$m" | sed -n "s/^$1=//p"; }
hil=$(val lateral_rms_m); done_=$(val completed)
if [ -s "$art/disturbed" ] && [ "$done_" != 1 ]; then
    echo "ok 1 - authenticated exp2 vs dbw-sim # SKIP the last attempt's failure was tied to a VM stall: $(head -n 1 "$art/disturbed")"
    exit 0
fi
[ "$done_" = 1 ]; tap $? "authenticated exp2 reached the end of the path"
js=$("$BUILD/bin/dbw-sim" hil/scenarios/exp2-s-path-r10.ini --set initial.speed_m_s=0 | tail -n 1)
sim=$(printf '%s\n' "$js" | sed -n 's/.*"lateral_rms_m":\([0-9.eE+-]*\).*/\1/p')
plain="not run"
if [ -s "$BUILD/hil-artifacts/gateway/exp2/truth.csv" ]; then
    plain="$(metrics "$BUILD/hil-artifacts/gateway/exp2/truth.csv" | sed -n 's/^lateral_rms_m=//p') m"
fi
rel=$(awk -v a="$hil" -v b="$sim" 'BEGIN { printf "%.1f", 100 * (a - b) / b }')
line="authenticated exp2 lateral RMS: HIL $hil m vs dbw-sim $sim m from rest ($rel%; the unauthenticated HIL run of test_gateway.sh: $plain)"
if [ "$done_" != 1 ]; then
    n=$((n + 1)); echo "not ok $n - $line: not comparable, the run did not reach the path's end"
elif awk -v a="$hil" -v b="$sim" 'BEGIN { d = a - b; if (d < 0) d = -d; exit !(b > 0 && d <= 0.2 * b) }'; then
    tap 0 "$line within 20%"
else
    n=$((n + 1)); echo "not ok $n - $line beyond 20% of dbw-sim's"
fi
out=$("$BUILD/venv/bin/python" - "$art/candump.log" can_dbc/minibaja.dbc <<'EOF'
import sys
from collections import Counter
import cantools
db = cantools.database.load_file(sys.argv[2])
seen, bad = Counter(), []
for line in open(sys.argv[1]):
    p = line.split()
    if len(p) < 3 or "#" not in p[2]:
        continue
    i, d = p[2].split("#", 1)
    try:
        m = db.get_message_by_frame_id(int(i, 16))
        m.decode(bytes.fromhex(d))
        seen[m.name] += 1
    except Exception as e:  # an unknown ID or a frame cantools cannot decode
        bad.append(f"{i}#{d}: {e}")
auth = [m.name for m in db.messages if m.name.endswith("_AUTH") or m.name == "GW_AUTH_SYNC"]
missing = [a for a in auth if seen[a] == 0 and a != "GW_SPEED_CMD_AUTH"]
print(sum(seen.values()), len(bad), " ".join(f"{a}={seen[a]}" for a in auth), ";".join(bad[:3]), "missing:" + ",".join(missing))
EOF
)
tot=$(echo "$out" | cut -d' ' -f1); nbad=$(echo "$out" | cut -d' ' -f2)
[ "${nbad:-1}" -eq 0 ] && [ "${tot:-0}" -gt 1000 ] && echo "$out" | grep -q "missing:$"
tap $? "cantools decodes all ${tot:-?} captured frames of the authenticated run (${nbad:-?} failed; $(echo "$out" | cut -d' ' -f3-9); GW_SPEED_CMD_AUTH is not sent: the HIL config drives throttle and brake)"
