#!/bin/sh
# tests/hil/test_sched.sh: the schedule checker and the priority ceilings on
# the HIL kernel (issue 5). The checker accepts the shipped table and rejects
# an unschedulable one with its report (nothing generated, exit 1); every
# shipped mutex holder runs at its ceiling (sched_getparam), via the runtime
# unit test filtered to its ceiling cases (a cmocka skip when RT is refused).
set -u
BUILD=${BUILD:-build}
PY=${PYTHON:-python3}
OUT=$BUILD/test-logs/sched
mkdir -p "$OUT"
n=0
tap() { # tap OK(0/1) TEXT
    n=$((n + 1))
    if [ "$1" -eq 0 ]; then echo "ok $n - $2"; else echo "not ok $n - $2"; fi
}

$PY tools/schedgen.py --table src/sched/tasks.tbl --check >"$OUT/shipped.txt" 2>&1
rc=$?
[ $rc -eq 0 ] && grep -q '^verdict: SCHEDULABLE' "$OUT/shipped.txt"
tap $? "schedgen accepts the shipped table (exit $rc)"

cat >"$OUT/unschedulable.tbl" <<'TBL'
resource s "shared"
task a periodic 7ms  0ms = 30 3ms hard any s:1ms
task b periodic 12ms 0ms = 20 3ms hard any -
task c periodic 20ms 0ms = 10 6ms hard any s:2ms
TBL
rm -f "$OUT/gen.c" "$OUT/gen.h"
$PY tools/schedgen.py --table "$OUT/unschedulable.tbl" --out-c "$OUT/gen.c" --out-h "$OUT/gen.h" \
    --report "$OUT/unschedulable-report.txt" >"$OUT/unschedulable.txt" 2>&1
rc=$?
[ $rc -eq 1 ] && grep -q 'UNSCHEDULABLE (c)' "$OUT/unschedulable.txt" && [ ! -e "$OUT/gen.c" ] &&
    grep -q 'UNSCHEDULABLE' "$OUT/unschedulable-report.txt"
tap $? "schedgen rejects an unschedulable table with its report (exit $rc)"

t=$BUILD/tests/test_sched_runtime
if [ -x "$t" ]; then
    DBW_TEST_FILTER='*ceiling*' CMOCKA_MESSAGE_OUTPUT=TAP "$t" >"$OUT/ceilings.txt" 2>&1
    rc=$?
    sed -n 's/^# \(.*holding.*\)$/# \1/p; s/^# SKIP: /# /p' "$OUT/ceilings.txt"
    if grep -q '# SKIP' "$OUT/ceilings.txt"; then
        n=$((n + 1)); echo "ok $n - mutex holders run at their ceilings # SKIP RT scheduling refused here"
    else
        [ $rc -eq 0 ] && [ "$(grep -c '^ok ' "$OUT/ceilings.txt")" -ge 2 ]
        tap $? "every mutex holder runs at its ceiling (sched_getparam; exit $rc)"
    fi
else
    tap 1 "every mutex holder runs at its ceiling: $t not built"
fi
