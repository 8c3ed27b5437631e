#!/bin/sh
# tools/run-tests.sh MODE: run the test suite and print one summary line.
#   unit         every $BUILD/tests/test_* (cmocka, TAP output) and tests/test_*.sh
#   hil          tests/hil/test_*.sh inside one hil/vm boot, then tests/hil/check_*.sh
#                on the host (checks of what the HIL tests recorded)
#   hil-inside   (used by hil): the HIL scripts, run where vcan exists
#   all          unit + clang build + hil
# Every test reports TAP lines ("ok N - name", "not ok N - name"); a line with
# "# TODO" is an expected failure (a paper claim measured not to hold, with
# its numbers), "# SKIP" a skip. The last line is "N passed, N failed[, N skipped]".
set -u
BUILD=${BUILD:-build}
mode=${1:-all}
top=$(cd "$(dirname "$0")/.." && pwd)
cd "$top"
log=$BUILD/test-logs
mkdir -p "$log"

pass=0 fail=0 skip=0 xfail=0
failed_names=""

# count LOGFILE: add the TAP results in LOGFILE to the totals.
count() {
    # cmocka prints a skipped test as "not ok N # SKIP name"
    p=$(grep -cE '^ok [0-9]+' "$1" | tr -d ' ')
    s=$(grep -E '^(not )?ok [0-9]+' "$1" | grep -ci '# skip' | tr -d ' ')
    s_ok=$(grep -E '^ok [0-9]+' "$1" | grep -ci '# skip' | tr -d ' ')
    x=$(grep -E '^not ok [0-9]+' "$1" | grep -vi '# skip' | grep -ci '# todo' | tr -d ' ')
    f=$(grep -E '^not ok [0-9]+' "$1" | grep -vi '# todo' | grep -vci '# skip' | tr -d ' ')
    pass=$((pass + p - s_ok)); skip=$((skip + s)); xfail=$((xfail + x)); fail=$((fail + f))
    if [ "$f" -gt 0 ]; then
        failed_names="$failed_names
$(grep -E '^not ok [0-9]+' "$1" | grep -vi '# todo' | grep -vi '# skip' | sed "s|^|  $(basename "$1" .log): |")"
    fi
}

# one NAME EXPECTED_RC CMD...: run CMD as a single test; a crash or an exit
# status without TAP lines is a failure of its own.
run_tap() {
    name=$1; shift
    out=$log/$name.log
    "$@" >"$out" 2>&1
    rc=$?
    if ! grep -qE '^(not )?ok [0-9]+' "$out"; then
        echo "not ok 1 - $name produced no results (exit $rc)" >>"$out"
    elif [ $rc -ne 0 ] && ! grep -qE '^not ok [0-9]+' "$out"; then
        echo "not ok 999 - $name exited $rc" >>"$out"
    fi
    count "$out"
    printf '  %-34s %s\n' "$name" "$(grep -cE '^ok ' "$out") ok, $(grep -cE '^not ok ' "$out") not ok"
}

unit() {
    echo "== unit tests"
    for t in "$BUILD"/tests/test_*; do
        [ -x "$t" ] || continue
        CMOCKA_MESSAGE_OUTPUT=TAP run_tap "$(basename "$t")" "$t"
    done
    for t in tests/test_*.sh; do
        [ -f "$t" ] || continue
        BUILD=$BUILD run_tap "$(basename "$t" .sh)" sh "$t"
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
    count "$out"
    printf '  %-34s %s\n' clang-build "$(tail -n 1 "$out")"
}

hil_inside() {
    for t in tests/hil/test_*.sh; do
        [ -f "$t" ] || continue
        name=$(basename "$t" .sh)
        echo "# ---- $name"
        s0=$(date +%s)
        BUILD=$BUILD timeout 600 sh "$t" 2>&1 | sed 's/^/    /; s/^    \(\(not \)\{0,1\}ok [0-9]\)/\1/'
        echo "# ---- $name took $(($(date +%s) - s0)) s"
    done
}

hil() {
    echo "== HIL tests (hil/vm)"
    out=$log/hil.log
    hil/vm -- env BUILD="$BUILD" tools/run-tests.sh hil-inside >"$out" 2>&1
    rc=$?
    if ! grep -qE '^(not )?ok [0-9]+' "$out"; then
        echo "not ok 1 - hil/vm produced no results (exit $rc)" >>"$out"
    fi
    count "$out"
    printf '  %-34s %s\n' hil "$(grep -cE '^ok ' "$out") ok, $(grep -cE '^not ok ' "$out") not ok (log: $out)"
    # host-side checks of what the HIL tests recorded (decoding, plots, ...)
    for t in tests/hil/check_*.sh; do
        [ -f "$t" ] || continue
        BUILD=$BUILD run_tap "$(basename "$t" .sh)" sh "$t"
    done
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
[ "$xfail" -gt 0 ] && echo "expected failures (measured, see logs in $log): $xfail"
if [ "$skip" -gt 0 ]; then
    echo "$pass passed, $fail failed, $skip skipped"
else
    echo "$pass passed, $fail failed"
fi
[ "$fail" -eq 0 ]
