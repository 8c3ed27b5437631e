#!/bin/sh
# tools/run-tests.sh MODE: run the test suite and print one summary line.
#   unit         every $BUILD/tests/test_* (cmocka, TAP output) and tests/test_*.sh
#   hil          tests/hil/test_*.sh inside one hil/vm boot, then tests/hil/check_*.sh
#                on the host (checks of what the HIL tests recorded)
#   hil-inside   (used by hil): the HIL scripts, run where vcan exists
#   all          unit + clang build + hil
# Every test reports TAP lines ("ok N - name", "not ok N - name"); the runner
# is strict (tools/tap-count.awk): a "not ok" is a failure unless it is a
# "# SKIP" or a "# TODO" listed in tests/expected-failures.txt (source, exact
# name, measured numbers, why); an unlisted TODO fails, and so does a listed
# one that now passes or no longer appears (mend the list). A test source's
# non-zero exit status, death by signal or HIL timeout is a failure whatever
# it printed; its TAP plans "1..N" must match its results (cmocka binaries
# must print one). HIL skips beyond HIL_SKIP_BUDGET (default 3) fail the run;
# "# RETRY" lines are counted and listed. The last line is
# "N passed, N failed[, N skipped]" (CI reads it).
set -u
BUILD=${BUILD:-build}
mode=${1:-all}
top=$(cd "$(dirname "$0")/.." && pwd)
cd "$top"
log=$BUILD/test-logs
mkdir -p "$log"

pass=0 fail=0 skip=0 xfail=0 retry=0 hil_skip=0
failed_names="" retried_names="" notes=""
XFAIL_LIST=${XFAIL_LIST:-tests/expected-failures.txt}
# HIL_SKIP_BUDGET: the most HIL skips (in the VM's log and the host-side
# check_* scripts together) a run may have before it fails; each skip must
# name a measured VM stall tied to that check (see README, Testing).
HIL_SKIP_BUDGET=${HIL_SKIP_BUDGET:-3}
[ -f "$XFAIL_LIST" ] || { echo "run-tests.sh: no expected-failure list $XFAIL_LIST" >&2; exit 2; }

# count LOGFILE SOURCE NEED_PLAN: add the TAP results in LOGFILE to the totals
# (tools/tap-count.awk: plans, TODOs against $XFAIL_LIST, skips, retries,
# the runner's own "# runner: not ok:" lines). Sets $c_skip to its skips.
count() {
    r=$(awk -v src="$2" -v need_plan="$3" -v list="$XFAIL_LIST" -f tools/tap-count.awk "$1")
    c=$(printf '%s\n' "$r" | sed -n 's/^COUNT //p')
    [ -n "$c" ] || { c="0 1 0 0 0"; r="FAIL $2: tools/tap-count.awk could not read $1"; }
    set -- $c
    pass=$((pass + $1)); fail=$((fail + $2)); skip=$((skip + $3)); xfail=$((xfail + $4)); retry=$((retry + $5))
    c_skip=$3
    f=$(printf '%s\n' "$r" | sed -n 's/^FAIL /  /p')
    [ -n "$f" ] && failed_names="$failed_names
$f"
    f=$(printf '%s\n' "$r" | sed -n 's/^RETRY /  /p')
    [ -n "$f" ] && retried_names="$retried_names
$f"
    f=$(printf '%s\n' "$r" | sed -n 's/^NOTE /  /p')
    [ -n "$f" ] && notes="$notes
$f"
    return 0
}

# exit_line RC: the runner's line for a non-zero exit status RC of a test
exit_line() {
    if [ "$1" -eq 124 ]; then echo "timed out (exit 124 of timeout)"
    elif [ "$1" -gt 128 ] && [ "$1" -lt 160 ]; then echo "killed by signal $(($1 - 128)) ($(kill -l $(($1 - 128)) 2>/dev/null || echo '?'), exit $1)"
    else echo "exited $1"; fi
}

# run_tap NAME NEED_PLAN CMD...: run CMD as one test source: its TAP lines
# count, and a non-zero exit status or death by signal is a failure of its
# own whatever it printed (so is printing no results at all).
run_tap() {
    name=$1 need_plan=$2; shift 2
    out=$log/$name.log
    "$@" >"$out" 2>&1
    rc=$?
    if ! grep -qE '^(not )?ok [0-9]+' "$out"; then
        echo "# runner: not ok: $name produced no TAP results ($(exit_line $rc))" >>"$out"
    fi
    if [ $rc -ne 0 ]; then
        echo "# runner: not ok: $name $(exit_line $rc)" >>"$out"
    fi
    count "$out" "$name" "$need_plan"
    printf '  %-34s %s\n' "$name" "$(grep -cE '^ok ' "$out") ok, $(grep -cE '^not ok ' "$out") not ok$( [ $rc -ne 0 ] && echo ", $(exit_line $rc)")"
}

unit() {
    echo "== unit tests"
    for t in "$BUILD"/tests/test_*; do
        [ -x "$t" ] || continue
        # cmocka prints a plan; test_sim_claims prints its own
        CMOCKA_MESSAGE_OUTPUT=TAP run_tap "$(basename "$t")" 1 "$t"
    done
    for t in tests/test_*.sh; do
        [ -f "$t" ] || continue
        BUILD=$BUILD run_tap "$(basename "$t" .sh)" 0 sh "$t"
    done
}

clang_build() {
    echo "== clang build"
    out=$log/clang-build.log
    if make --no-print-directory clang-build BUILD="$BUILD" >"$out" 2>&1; then
        echo "ok 1 - the tree builds with clang -Wall -Wextra -Werror" >>"$out"
    else
        echo "not ok 1 - the tree builds with clang -Wall -Wextra -Werror" >>"$out"
    fi
    count "$out" clang-build 0
    printf '  %-34s %s\n' clang-build "$(tail -n 1 "$out")"
}

# hil_inside (in the VM): every HIL script under `timeout $HIL_TIMEOUT_S`; its
# TAP lines go through (other lines indented), then one "# ---- NAME took"
# line; a non-zero exit status or the timeout is a "# runner: not ok:" line
# naming the script (its remaining checks are lost: that is a failure).
HIL_TIMEOUT_S=${HIL_TIMEOUT_S:-600}
# HIL_TESTS: the HIL scripts to run, by name (test_* in the VM, check_* on the
# host), e.g. HIL_TESTS="test_sched"; default: all of them.
HIL_TESTS=${HIL_TESTS:-}
selected() { [ -z "$HIL_TESTS" ] && return 0; case " $HIL_TESTS " in *" $1 "*) return 0 ;; esac; return 1; }
hil_inside() {
    for t in tests/hil/test_*.sh; do
        [ -f "$t" ] || continue
        selected "$(basename "$t" .sh)" || continue
        name=$(basename "$t" .sh)
        echo "# ---- $name"
        s0=$(date +%s)
        rcf=$(mktemp)
        { BUILD=$BUILD timeout -k 10 "$HIL_TIMEOUT_S" sh "$t" 2>&1; echo $? >"$rcf"; } |
            sed 's/^/    /; s/^    \(\(not \)\{0,1\}ok [0-9]\)/\1/; s/^    \(1\.\.[0-9]\)/\1/'
        rc=$(cat "$rcf"); rm -f "$rcf"
        if [ "${rc:-1}" -eq 124 ]; then
            echo "# runner: not ok: $t timed out after $HIL_TIMEOUT_S s (timeout exit 124): its remaining checks did not run"
        elif [ "${rc:-1}" -eq 137 ]; then
            echo "# runner: not ok: $t killed by signal 9 (timed out after $HIL_TIMEOUT_S s and killed 10 s after timeout's TERM, or killed otherwise): its remaining checks did not run"
        elif [ "${rc:-1}" -ne 0 ]; then
            echo "# runner: not ok: $t $(exit_line "${rc:-1}") (timed out: no)"
        fi
        echo "# ---- $name took $(($(date +%s) - s0)) s (exit ${rc:-?})"
    done
}

hil() {
    echo "== HIL tests (hil/vm)"
    out=$log/hil.log
    hil/vm -- env BUILD="$BUILD" HIL_TIMEOUT_S="$HIL_TIMEOUT_S" HIL_TESTS="$HIL_TESTS" tools/run-tests.sh hil-inside >"$out" 2>&1
    rc=$?
    if ! grep -qE '^(not )?ok [0-9]+' "$out"; then
        echo "# runner: not ok: hil/vm produced no results ($(exit_line $rc))" >>"$out"
    elif [ $rc -ne 0 ]; then
        echo "# runner: not ok: hil/vm $(exit_line $rc)" >>"$out"
    fi
    # every HIL script must have run to its end line (a VM that died midway loses the rest)
    for t in tests/hil/test_*.sh; do
        [ -f "$t" ] || continue
        selected "$(basename "$t" .sh)" || continue
        grep -q "^# ---- $(basename "$t" .sh) took " "$out" ||
            echo "# runner: not ok: $t did not run to its end in the VM (no '# ---- $(basename "$t" .sh) took' line)" >>"$out"
    done
    count "$out" hil 0
    hil_skip=$((hil_skip + c_skip))
    printf '  %-34s %s\n' hil "$(grep -E '^ok ' "$out" | grep -vci '# skip') ok, $(grep -cE '^not ok |^# runner: not ok' "$out") not ok, $c_skip skipped (log: $out)"
    # host-side checks of what the HIL tests recorded (decoding, plots, ...)
    for t in tests/hil/check_*.sh; do
        [ -f "$t" ] || continue
        selected "$(basename "$t" .sh)" || continue
        BUILD=$BUILD run_tap "$(basename "$t" .sh)" 0 sh "$t"
        hil_skip=$((hil_skip + c_skip))
    done
    if [ "$hil_skip" -gt "$HIL_SKIP_BUDGET" ]; then
        out=$log/hil-skip-budget.log
        echo "# runner: not ok: $hil_skip HIL skips exceed the budget HIL_SKIP_BUDGET=$HIL_SKIP_BUDGET (each names its stall: see the SKIP lines)" >"$out"
        count "$out" hil-skip-budget 0
    fi
}

case $mode in
    hil-inside) hil_inside; exit 0 ;;
    unit) unit ;;
    hil) hil ;;
    all) unit; clang_build; hil ;;
    *) echo "usage: $0 unit|hil|all" >&2; exit 2 ;;
esac

if [ -n "$failed_names" ]; then
    echo "failed:$failed_names"
fi
[ -n "$notes" ] && echo "expected failures measured with other numbers than $XFAIL_LIST says (re-measure and mend it):$notes"
[ "$xfail" -gt 0 ] && echo "expected failures (listed in $XFAIL_LIST, logs in $log): $xfail"
case $mode in hil|all) echo "HIL skips: $hil_skip (budget HIL_SKIP_BUDGET=$HIL_SKIP_BUDGET)" ;; esac
if [ "$retry" -gt 0 ]; then echo "retries: $retry$retried_names"; fi
if [ "$skip" -gt 0 ]; then
    echo "$pass passed, $fail failed, $skip skipped"
else
    echo "$pass passed, $fail failed"
fi
[ "$fail" -eq 0 ]
