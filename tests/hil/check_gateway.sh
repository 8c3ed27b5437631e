#!/bin/sh
# check_gateway.sh (host, after the HIL boot): the daemon's exp2 run against
# dbw-sim. The lateral error of the guiding point is computed from dbw-plant's
# ground truth (100 Hz) against the S-path with the control library's own
# projection (dbw-truth-metrics), from the PLCs' engagement to the path's end
# (minus exp2's end_margin_m = 0.5 m), and compared with dbw-sim's
# lateral_rms_m for the same scenario started like the HIL run: at rest
# (--set initial.speed_m_s=0; the PLCs engage at standstill). The issue's
# claim: within 20% (past it: not ok). The HIL loop adds what dbw-sim leaves out (sensor noise,
# GPS latency, the estimator, CAN, real threads on a TCG VM).
set -u
BUILD=${BUILD:-build}
art=$BUILD/hil-artifacts/gateway/exp2
n=0
tap() { n=$((n + 1)); if [ "$1" -eq 0 ]; then echo "ok $n - $2"; else echo "not ok $n - $2"; fi; }
if [ ! -s "$art/truth.csv" ]; then
    echo "not ok 1 - no exp2 truth log in $art (did test_gateway.sh run?)"
    exit 0
fi
m=$("$BUILD/bin/dbw-truth-metrics" --path hil/paths/exp2-s-path.csv --truth "$art/truth.csv" --end-margin 0.5)
val() { printf '%s\n' "$m" | sed -n "s/^$1=//p"; }
hil=$(val lateral_rms_m); hmax=$(val lateral_max_m); done_=$(val completed); ns=$(val samples)
if [ -s "$art/disturbed" ] && [ "$done_" != 1 ]; then
    # test_gateway.sh tied the last attempt's failure to a VM stall (the gap and
    # the failure window are in the file: tests/hil/stall.sh)
    echo "ok 1 - HIL exp2 vs dbw-sim # SKIP the last attempt's failure was tied to a VM stall: $(head -n 1 "$art/disturbed")"
    exit 0
fi
[ "$done_" = 1 ]; tap $? "HIL exp2 reached the end of the path ($ns truth samples, lateral max $hmax m)"
js=$("$BUILD/bin/dbw-sim" hil/scenarios/exp2-s-path-r10.ini --set initial.speed_m_s=0 | tail -n 1)
sim=$(printf '%s\n' "$js" | sed -n 's/.*"lateral_rms_m":\([0-9.eE+-]*\).*/\1/p')
js1=$("$BUILD/bin/dbw-sim" hil/scenarios/exp2-s-path-r10.ini | tail -n 1)
sim1=$(printf '%s\n' "$js1" | sed -n 's/.*"lateral_rms_m":\([0-9.eE+-]*\).*/\1/p')
att=$(cat "$BUILD/hil-artifacts/gateway/exp2/attempts" 2>/dev/null || echo "?")
rel=$(awk -v a="$hil" -v b="$sim" 'BEGIN { printf "%.1f", 100 * (a - b) / b }')
line="exp2 lateral RMS: HIL $hil m vs dbw-sim $sim m from rest ($rel%; dbw-sim as shipped, at 1 m/s from t = 0: $sim1 m; HIL attempt $att)"
if [ "$done_" != 1 ]; then
    n=$((n + 1)); echo "not ok $n - $line: not comparable, the HIL run did not reach the path's end"
elif awk -v a="$hil" -v b="$sim" 'BEGIN { d = a - b; if (d < 0) d = -d; exit !(b > 0 && d <= 0.2 * b) }'; then
    tap 0 "$line within 20%"
else
    n=$((n + 1)); echo "not ok $n - $line beyond 20% of dbw-sim's"
fi
