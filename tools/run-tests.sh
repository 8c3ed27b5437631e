#!/bin/sh
# tools/run-tests.sh MODE: run the test suite and print one summary line.
#   unit         every $BUILD/tests/test_* (cmocka, TAP output) and tests/test_*.sh
#   hil          tests/hil/test_*.sh inside one hil/vm boot, then tests/hil/check_*.sh
#                on the host (checks of what the HIL tests recorded)
#   hil-inside   (used by hil): the HIL scripts, run where vcan exists
#   cross        cross builds (aarch64, 32-bit big-endian PowerPC), their unit
#                tests under qemu-user, control results against the host's
#   all          unit + format check + clang build + san + cross (CROSS_TARGETS,
#                default none) + hil
#   sanitized    unit + hil (make test SAN=..., on that sanitizer's tree)
#   san          (issue 13) the unit tests again under ASan+UBSan: the tree built
#                by `make SAN=$SAN_UNIT` (default address,undefined) in its own
#                $BUILD/san-address-undefined, its cmocka binaries and test_*.sh
#                run there (a sanitizer finding fails its test source)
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
    c_skip=$3 c_fail=$2
    f=$(printf '%s\n' "$r" | sed -n -e "s/^FAIL /  ${tag:-}/p" -e "s/^WHY /      | /p")
    [ -n "$f" ] && failed_names="$failed_names
$f"
    f=$(printf '%s\n' "$r" | sed -n "s/^RETRY /  ${tag:-}/p")
    [ -n "$f" ] && retried_names="$retried_names
$f"
    f=$(printf '%s\n' "$r" | sed -n "s/^NOTE /  ${tag:-}/p")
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

# Progress (issue 14): every test source prints one line as it ends (name,
# PASS/FAIL as the strict count reads it, seconds, its TAP counts); the HIL
# boot prints one such line per HIL script as it ends in the VM, and a
# heartbeat at least every HEARTBEAT_S seconds (default 30) while it runs.
clock() { date +%s.%N | cut -c1-14; }
since() { awk -v a="$1" -v b="$(clock)" 'BEGIN { printf "%.1f", b - a }'; }
verdict() { if [ "$1" -eq 0 ]; then echo PASS; else echo FAIL; fi; }
HEARTBEAT_S=${HEARTBEAT_S:-30}

# run_tap NAME NEED_PLAN CMD...: run CMD as one test source: its TAP lines
# count, and a non-zero exit status or death by signal is a failure of its
# own whatever it printed (so is printing no results at all).
run_tap() {
    name=$1 need_plan=$2; shift 2
    out=$log/$name.log
    t_start=$(clock)
    "$@" >"$out" 2>&1
    rc=$?
    t_took=$(since "$t_start")
    if ! grep -qE '^(not )?ok [0-9]+' "$out"; then
        echo "# runner: not ok: $name produced no TAP results ($(exit_line $rc))" >>"$out"
    fi
    if [ $rc -ne 0 ]; then
        echo "# runner: not ok: $name $(exit_line $rc)" >>"$out"
    fi
    count "$out" "$name" "$need_plan"
    printf '  %-34s %-4s %6s s  %s\n' "$name" "$(verdict "$c_fail")" "$t_took" "$(grep -E '^ok ' "$out" | grep -vci '# skip') ok, $(grep -E '^not ok ' "$out" | grep -vci '# skip') not ok$( [ "$c_skip" -gt 0 ] && echo ", $c_skip skipped")$( [ $rc -ne 0 ] && echo ", $(exit_line $rc)")"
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
        # under a sanitizer (make test's san stage, or make unit-test SAN=... on its
        # $BUILD/san-* tree): not the fuzz run (its own ASan+UBSan build), the
        # Python DDS client (the venv of the main tree) or the tracking suite
        # (time: make test < 25 min)
        st=""; case "$BUILD" in *san-*) st="san: " ;; esac
        case "${tag:-$st}$(basename "$t")" in "san: "test_fuzz.sh|"san: "test_dds_python.sh|"san: "test_track.sh) continue ;; esac
        BUILD=$BUILD run_tap "$(basename "$t" .sh)" 0 sh "$t"
    done
}

# san: the unit stage once more on the ASan+UBSan tree (make SAN=..., its own
# build directory, -O1); names in the summary are tagged "san: ". Not run in
# parallel with anything (make test's stages run one after the other).
SAN_UNIT=${SAN_UNIT-address,undefined}
san() {
    [ -n "$SAN_UNIT" ] || return 0
    sb=$BUILD/san-$(printf '%s' "$SAN_UNIT" | tr , -)
    echo "== unit tests under -fsanitize=$SAN_UNIT ($sb)"
    mkdir -p "$sb/test-logs"
    out=$sb/test-logs/san-build.log
    s0=$(date +%s)
    if make --no-print-directory -j"${JOBS:-2}" SAN="$SAN_UNIT" BUILD="$BUILD" all >"$out" 2>&1; then
        echo "ok 1 - the tree builds with -fsanitize=$SAN_UNIT -Werror" >>"$out"
    else
        echo "not ok 1 - the tree builds with -fsanitize=$SAN_UNIT -Werror" >>"$out"
    fi
    tag="san: "
    count "$out" san-build 0
    printf '  %-34s %s (%d s)\n' san-build "$(tail -n 1 "$out")" $(($(date +%s) - s0))
    s0=$(date +%s)
    if grep -q '^ok 1' "$out"; then
        saved_build=$BUILD saved_log=$log
        BUILD=$sb log=$sb/test-logs
        unit
        BUILD=$saved_build log=$saved_log
    fi
    tag=""
    echo "  (unit tests under -fsanitize=$SAN_UNIT took $(($(date +%s) - s0)) s)"
}

# format_check (issue 14): the C/C++ sources against .clang-format (make
# format-check: clang-format --dry-run -Werror; `make format` mends them)
format_check() {
    echo "== format check"
    out=$log/format-check.log
    t_start=$(clock)
    if command -v clang-format >/dev/null 2>&1; then
        if make --no-print-directory format-check BUILD="$BUILD" >"$out" 2>&1; then
            echo "ok 1 - every C/C++ file is formatted with .clang-format ($(tail -n 1 "$out"))" >>"$out"
        else
            echo "not ok 1 - every C/C++ file is formatted with .clang-format (make format mends it; $(grep '^format-check:' "$out"))" >>"$out"
        fi
    else
        echo "ok 1 - .clang-format check # SKIP clang-format is not installed (make deps installs it)" >>"$out"
    fi
    count "$out" format-check 0
    printf '  %-34s %-4s %6s s  %s\n' format-check "$(verdict "$c_fail")" "$(since "$t_start")" "$(tail -n 1 "$out")"
}

clang_build() {
    echo "== clang build"
    out=$log/clang-build.log
    t_start=$(clock)
    if make --no-print-directory clang-build BUILD="$BUILD" >"$out" 2>&1; then
        echo "ok 1 - the tree builds with clang -Wall -Wextra -Werror" >>"$out"
    else
        echo "not ok 1 - the tree builds with clang -Wall -Wextra -Werror" >>"$out"
    fi
    count "$out" clang-build 0
    printf '  %-34s %-4s %6s s  %s\n' clang-build "$(verdict "$c_fail")" "$(since "$t_start")" "$(tail -n 1 "$out")"
}

# cross (issue 17): for each target of CROSS_TARGETS whose cross g++ and
# qemu-user are installed (make deps installs them; a missing one is a skip):
# build it (make CROSS=TRIPLET- all, niced, -j2: one result), run each of its
# unit tests (the Makefile's CROSS_TESTS) under qemu-user -L /usr/TRIPLET (for
# powerpc its copy build/cross-powerpc/sysroot, tools/cross/ppc-sysroot.py) as a
# test source of its own, then compare its dbw-ctl-xcheck with the host's
# (tools/xcheck-compare.awk: every value within XCHECK_REL of the host's,
# relative, or XCHECK_ABS absolute; one result naming the largest difference).
CROSS_TARGETS=${CROSS_TARGETS-"aarch64-linux-gnu powerpc-linux-gnu"}   # empty: none
XCHECK_REL=${XCHECK_REL:-1e-12}
XCHECK_ABS=${XCHECK_ABS:-1e-13}
cross() {
    echo "== cross builds, unit tests under qemu-user"
    hostref=$log/xcheck-x86_64.txt
    if ! make --no-print-directory BUILD="$BUILD" "$BUILD/bin/dbw-ctl-xcheck" >"$log/xcheck-host-build.log" 2>&1 ||
        ! "$BUILD/bin/dbw-ctl-xcheck" >"$hostref" 2>&1; then
        hostref=
    fi
    for t in $CROSS_TARGETS; do
        arch=${t%%-*}
        case $arch in powerpc) q=qemu-ppc ;; *) q=qemu-$arch ;; esac
        cb=$BUILD/cross-$arch
        out=$log/cross-$arch-build.log
        if ! command -v "$t-g++" >/dev/null 2>&1 || ! command -v "$q" >/dev/null 2>&1; then
            echo "ok 1 - $arch cross build # SKIP no $t-g++ or $q (make deps installs them)" >"$out"
            count "$out" "cross-$arch-build" 0
            printf '  %-34s %s\n' "cross-$arch-build" "skipped: no $t-g++ or $q"
            continue
        fi
        start=$(date +%s)
        if nice -n 15 make --no-print-directory -j2 CROSS="$t-" BUILD="$BUILD" all >"$out" 2>&1; then
            echo "ok 1 - the $arch tree builds with $t-gcc/g++ -Wall -Wextra -Werror" >>"$out"
        else
            echo "not ok 1 - the $arch tree builds with $t-gcc/g++ -Wall -Wextra -Werror" >>"$out"
        fi
        count "$out" "cross-$arch-build" 0
        printf '  %-34s %s (%ss)\n' "cross-$arch-build" "$(tail -n 1 "$out")" "$(($(date +%s) - start))"
        root=/usr/$t
        [ -f "$cb/sysroot/.complete" ] && root=$cb/sysroot   # powerpc: see tools/cross/ppc-sysroot.py
        for tb in "$cb"/tests/test_*; do
            [ -x "$tb" ] || continue
            CMOCKA_MESSAGE_OUTPUT=TAP run_tap "cross-$arch-$(basename "$tb")" 1 "$q" -L "$root" "$tb"
        done
        out=$log/cross-$arch-xcheck.log
        : >"$out"
        if [ -z "$hostref" ]; then
            echo "not ok 1 - $arch dbw-ctl-xcheck agrees with x86-64 (no host reference: see $log/xcheck-host-build.log)" >>"$out"
        elif ! "$q" -L "$root" "$cb/bin/dbw-ctl-xcheck" >"$log/xcheck-$arch.txt" 2>>"$out"; then
            echo "not ok 1 - $arch dbw-ctl-xcheck agrees with x86-64 (it failed to run)" >>"$out"
        else
            awk -v rel="$XCHECK_REL" -v abs="$XCHECK_ABS" -v what="$arch dbw-ctl-xcheck agrees with x86-64" \
                -f tools/xcheck-compare.awk "$hostref" "$log/xcheck-$arch.txt" >>"$out"
        fi
        count "$out" "cross-$arch-xcheck" 0
        printf '  %-34s %s\n' "cross-$arch-xcheck" "$(grep -E '^(not )?ok' "$out" | head -n 1 | cut -c1-60)"
    done
}

# hil_inside (in the VM): every HIL script under `timeout $HIL_TIMEOUT_S`; its
# TAP lines go through (other lines indented), then one "# ---- NAME took"
# line; a non-zero exit status or the timeout is a "# runner: not ok:" line
# naming the script (its remaining checks are lost: that is a failure).
HIL_TIMEOUT_S=${HIL_TIMEOUT_S:-900}
# HIL_TESTS: the HIL scripts to run, by name (test_* in the VM, check_* on the
# host), e.g. HIL_TESTS="test_sched"; default: all of them.
HIL_TESTS=${HIL_TESTS:-}
selected() { [ -z "$HIL_TESTS" ] && return 0; case " $HIL_TESTS " in *" $1 "*) return 0 ;; esac; return 1; }
# HIL scripts that need systemd as PID 1 (issue 14) run in a boot of their own
# (hil/vm --systemd), HIL_SYSTEMD=1 inside it; the other boot leaves them out.
systemd_test() { case $(basename "$1") in test_unit_systemd.sh) return 0 ;; esac; return 1; }
in_this_boot() { if [ "${HIL_SYSTEMD:-0}" = 1 ]; then systemd_test "$1"; else ! systemd_test "$1"; fi; }
hil_inside() {
    # the daemon CPU witness (tests/hil/stall.sh) for the whole boot: on the
    # last CPU (the daemon's), above every daemon thread, into tmpfs (a write to
    # the shared 9p tree could hold it off); copied next to the artifacts at the end
    wit=/dev/shm/dbw-witness.txt wit_pid=""
    mkdir -p "$BUILD/hil-artifacts"
    if [ -x "$BUILD/bin/dbw-timer-witness" ]; then
        "$BUILD/bin/dbw-timer-witness" --cpu $(($(nproc) - 1)) --priority 70 --gap-ms 20 --out "$wit" &
        wit_pid=$!
        STALL_WITNESS=$wit
        export STALL_WITNESS
    fi
    for t in tests/hil/test_*.sh; do
        [ -f "$t" ] || continue
        selected "$(basename "$t" .sh)" || continue
        in_this_boot "$t" || continue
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
    # what the guest kernel said about scheduling during the scripts (RT
    # throttling, soft lockups, RCU stalls, hung tasks): the evidence for or
    # against a stall inside the guest when a check names a VM stall
    echo "# ---- guest kernel: sched_rt_runtime_us $(cat /proc/sys/kernel/sched_rt_runtime_us 2>/dev/null)/$(cat /proc/sys/kernel/sched_rt_period_us 2>/dev/null)"
    dmesg 2>/dev/null | grep -iE 'throttl|lockup|rcu.*stall|hung task|blocked for more' | head -n 20 | sed 's/^/# guest kernel: /'
    if [ -n "$wit_pid" ]; then
        kill -TERM "$wit_pid" 2>/dev/null; wait "$wit_pid" 2>/dev/null
        cp "$wit" "$BUILD/hil-artifacts/witness.txt"
        awk '$1 == "late" { n++; if ($5 > 100) m++ } $1 == "end" { printf "# ---- daemon CPU witness (dbw-timer-witness, CPU %s, SCHED_FIFO 70, every 5 ms): %s wake-ups, max %s ms late; %d wake-ups over 20 ms late, %d over 100 ms (%s)\n", $2, $3, $4, n, m, FILENAME }' "$BUILD/hil-artifacts/witness.txt"
    fi
}

# hil_watch_once LOG: one line for each HIL script that has ended in LOG
# (its "# ---- NAME took S s (exit RC)" line) since the last call: name,
# PASS/FAIL by tools/tap-count.awk on its section, the seconds it took in the
# VM, its TAP counts.
hil_seen=0
hil_watch_once() {
    wlog=$1
    ended=$(grep -c '^# ---- .* took [0-9]* s (exit ' "$wlog" 2>/dev/null)
    while [ "$hil_seen" -lt "${ended:-0}" ]; do
        hil_seen=$((hil_seen + 1))
        sec=$(mktemp)
        awk -v k="$hil_seen" '/^# ---- [^ ]*$/ { cur = $0; buf = $0 "\n"; next }
            /^# ---- .* took [0-9]* s \(exit / { if (++n == k) { printf "%s%s\n", buf, $0; exit } buf = ""; next }
            { buf = buf $0 "\n" }' "$wlog" >"$sec"
        nm=$(sed -n '1s/^# ---- //p' "$sec")
        took=$(sed -n 's/^# ---- .* took \([0-9]*\) s (exit \(.*\))$/\1 s, exit \2/p' "$sec")
        r=$(awk -v src=hil -v need_plan=0 -v list="$XFAIL_LIST" -f tools/tap-count.awk "$sec" | sed -n 's/^COUNT //p')
        set -- $r
        printf '  %-34s %-4s %6s s  %s\n' "hil/$nm" "$(verdict "${2:-1}")" "${took%% s,*}" \
            "$(grep -cE '^ok ' "$sec") ok, $(grep -cE '^not ok |^# runner: not ok' "$sec") not ok (${took#* s, })"
        rm -f "$sec"
    done
    return 0
}
# hil_watch PID LOG: while PID runs, the per-script lines and a heartbeat
# ("still running: SCRIPT for N s, its results so far") every HEARTBEAT_S s.
hil_watch() {
    w0=$(date +%s) last=$(date +%s)
    while kill -0 "$1" 2>/dev/null; do
        sleep 5
        before=$hil_seen
        hil_watch_once "$2"
        now=$(date +%s)
        if [ "$hil_seen" -ne "$before" ]; then last=$now
        elif [ $((now - last)) -ge "$HEARTBEAT_S" ]; then
            cur=$(grep '^# ---- ' "$2" 2>/dev/null | tail -n 1)
            case $cur in
                "") lastl=$(grep -v '^ *$' "$2" 2>/dev/null | tail -n 1 | cut -c1-70)
                    what="before the first script (${lastl:-booting the VM})" ;;
                *" took "*) what="between scripts (${cur#\# ---- })" ;;
                *) nm=${cur#\# ---- }
                   what="in $nm: $(awk -v h="$cur" '$0 == h { on = 1; o = 0; f = 0; next } on && /^ok / { o++ } on && /^not ok / { f++ } END { printf "%d ok, %d not ok so far", o, f }' "$2")" ;;
            esac
            printf '  ... hil/vm running %d s, %s\n' $((now - w0)) "$what"
            last=$now
        fi
    done
}

# hil_systemd: the systemd_test scripts in one boot of `hil/vm --systemd`
# (systemd as PID 1); log $log/hil-systemd.log, counted as "hil-systemd".
hil_systemd() {
    list=""
    for t in tests/hil/test_*.sh; do
        [ -f "$t" ] && systemd_test "$t" && selected "$(basename "$t" .sh)" && list="$list $t"
    done
    [ -n "$list" ] || return 0
    out=$log/hil-systemd.log
    hil/vm --systemd -- env BUILD="$BUILD" HIL_TIMEOUT_S="$HIL_TIMEOUT_S" HIL_TESTS="$HIL_TESTS" HIL_SYSTEMD=1 \
        tools/run-tests.sh hil-inside >"$out" 2>&1
    rc=$?
    if ! grep -qE '^(not )?ok [0-9]+' "$out"; then
        echo "# runner: not ok: hil/vm --systemd produced no results ($(exit_line $rc))" >>"$out"
    elif [ $rc -ne 0 ]; then
        echo "# runner: not ok: hil/vm --systemd $(exit_line $rc)" >>"$out"
    fi
    for t in $list; do
        grep -q "^# ---- $(basename "$t" .sh) took " "$out" ||
            echo "# runner: not ok: $t did not run to its end in the VM (no '# ---- $(basename "$t" .sh) took' line)" >>"$out"
    done
    count "$out" hil-systemd 0
    hil_skip=$((hil_skip + c_skip))
    printf '  %-34s %s\n' hil-systemd "$(grep -E '^ok ' "$out" | grep -vci '# skip') ok, $(grep -cE '^not ok |^# runner: not ok' "$out") not ok, $c_skip skipped (log: $out)"
}

hil() {
    echo "== HIL tests (hil/vm)"
    out=$log/hil.log
    hil/vm -- env BUILD="$BUILD" HIL_TIMEOUT_S="$HIL_TIMEOUT_S" HIL_TESTS="$HIL_TESTS" tools/run-tests.sh hil-inside >"$out" 2>&1 &
    vm_pid=$!
    hil_watch "$vm_pid" "$out"
    wait "$vm_pid"
    rc=$?
    hil_watch_once "$out" # the scripts that ended since the last look
    if ! grep -qE '^(not )?ok [0-9]+' "$out"; then
        echo "# runner: not ok: hil/vm produced no results ($(exit_line $rc))" >>"$out"
    elif [ $rc -ne 0 ]; then
        echo "# runner: not ok: hil/vm $(exit_line $rc)" >>"$out"
    fi
    # every HIL script must have run to its end line (a VM that died midway loses the rest)
    for t in tests/hil/test_*.sh; do
        [ -f "$t" ] || continue
        selected "$(basename "$t" .sh)" || continue
        systemd_test "$t" && continue
        grep -q "^# ---- $(basename "$t" .sh) took " "$out" ||
            echo "# runner: not ok: $t did not run to its end in the VM (no '# ---- $(basename "$t" .sh) took' line)" >>"$out"
    done
    count "$out" hil 0
    hil_skip=$((hil_skip + c_skip))
    printf '  %-34s %s\n' hil "$(grep -E '^ok ' "$out" | grep -vci '# skip') ok, $(grep -cE '^not ok |^# runner: not ok' "$out") not ok, $c_skip skipped (log: $out)"
    # The systemd boot (tests/hil/test_unit_systemd.sh, issue 14) is not part of
    # make test: one more VM boot (about 2 min) would take make test past its
    # 25 min (README, "systemd"). HIL_WITH_SYSTEMD=1, or HIL_TESTS naming it, runs it.
    case " $HIL_TESTS " in
        *" test_unit_systemd "*) hil_systemd ;;
        *) if [ "${HIL_WITH_SYSTEMD:-0}" = 1 ]; then hil_systemd
           else printf '  %-34s %s\n' hil-systemd "not run (opt-in: HIL_WITH_SYSTEMD=1, one more VM boot of about 2 min)"; fi ;;
    esac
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
    cross) cross ;;
    all) unit; format_check; clang_build; san; CROSS_TARGETS=${MAKE_TEST_CROSS_TARGETS-}; cross; hil ;;
    san) san ;;
    sanitized) unit; hil ;;
    *) echo "usage: $0 unit|hil|cross|san|sanitized|all" >&2; exit 2 ;;
esac

if [ -n "$failed_names" ]; then
    echo "failed:$failed_names"
fi
[ -n "$notes" ] && echo "expected failures measured with other numbers than $XFAIL_LIST says (re-measure and mend it):$notes"
[ "$xfail" -gt 0 ] && echo "expected failures (listed in $XFAIL_LIST, logs in $log): $xfail"
case $mode in hil|all|sanitized) echo "HIL skips: $hil_skip (budget HIL_SKIP_BUDGET=$HIL_SKIP_BUDGET)" ;; esac
if [ "$retry" -gt 0 ]; then echo "retries: $retry$retried_names"; fi
if [ "$skip" -gt 0 ]; then
    echo "$pass passed, $fail failed, $skip skipped"
else
    echo "$pass passed, $fail failed"
fi
[ "$fail" -eq 0 ]
