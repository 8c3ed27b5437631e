#!/bin/sh
# tools/fuzz.sh: run the libFuzzer targets of tests/fuzz/ (make fuzz; README "Fuzzing").
#
#   BUILD=build FUZZ_S=300 tools/fuzz.sh            every target for FUZZ_S s, in turn
#   FUZZ_TARGETS="fuzz_can fuzz_path" tools/fuzz.sh  only those
#   FUZZ_TAP=1 tools/fuzz.sh                         TAP lines (tests/test_fuzz.sh)
#   FUZZ_FORK_TARGETS="fuzz_path" tools/fuzz.sh      those in libFuzzer's fork mode
#       (-fork=1 -ignore_timeouts=1 -ignore_ooms=1): a timeout or OOM is saved
#       and counted as a finding but does not end the run, so a target with a
#       known slow input still gets its FUZZ_S of exploration (crashes still stop it)
#
# The targets are $BUILD/fuzz/fuzzers/fuzz_* (make fuzz-build). Each runs under
# nice -n 19 from the repository's top with:
#   its committed seeds tests/fuzz/corpus/TARGET (read only) and the growing
#   corpus $BUILD/fuzz/corpus/TARGET (new inputs go there, never into the repo);
#   tests/fuzz/TARGET.dict when it exists;
#   -timeout=$FUZZ_TIMEOUT_S (default 10 s of wall clock, the stall detector:
#   an input running longer is a finding, saved as $BUILD/fuzz/artifacts/TARGET/timeout-*), -rss_limit_mb=$FUZZ_RSS_MB
#   (default 2048: a bigger one is a finding, oom-*), crashes and sanitizer
#   reports as crash-* / leak-*.
# Then every input of both corpora is replayed once, timed by libFuzzer
# ("Executed FILE in N ms"): the slowest must stay within the target's stated
# per-input bound (below; README; CPU time, see the replay); one over it is a
# finding ("slow").
# Prints one row per target: runs, exec/s, cov, ft, corpus, slowest, findings;
# logs in $BUILD/fuzz/logs/TARGET.log. Exit status 1 if any target had a finding.
set -u
BUILD=${BUILD:-build}
FUZZ_S=${FUZZ_S:-300}
FUZZ_TIMEOUT_S=${FUZZ_TIMEOUT_S:-10}
FUZZ_RSS_MB=${FUZZ_RSS_MB:-2048}
FUZZ_TAP=${FUZZ_TAP:-0}
top=$(cd "$(dirname "$0")/.." && pwd)
cd "$top"
fz=$BUILD/fuzz
# per-input bound, ms, of each target in the ASan+UBSan -O1 fuzz build (README "Fuzzing")
bound_ms() {
    case $1 in
        fuzz_can) echo 50 ;;
        fuzz_gw_config|fuzz_vehicle) echo 100 ;;
        fuzz_sim_scenario|fuzz_plant_scenario) echo 500 ;;
        fuzz_path|fuzz_op_validate) echo 1000 ;;
        *) echo 100 ;;
    esac
}
# cpu_ms BIN FILE...: user + system CPU time, ms, of BIN running the FILEs once
# each (empty if it failed)
cpu_ms() {
    /usr/bin/time -f 'CPU %U %S' nice -n 19 "$@" -timeout="$FUZZ_TIMEOUT_S" -rss_limit_mb="$FUZZ_RSS_MB" \
        2>&1 >/dev/null | awk '/^CPU / { printf "%d\n", ($2 + $3) * 1000 }' | tail -n 1
}
targets=${FUZZ_TARGETS:-$(for f in tests/fuzz/fuzz_*.c; do basename "$f" .c; done)}
mkdir -p "$fz/logs"
n=0 bad=0
[ "$FUZZ_TAP" = 1 ] || printf '%-20s %9s %8s %6s %7s %7s %9s  %s\n' target runs exec/s cov ft corpus slowest findings
for t in $targets; do
    n=$((n + 1))
    bin=$fz/fuzzers/$t
    log=$fz/logs/$t.log
    corpus=$fz/corpus/$t
    art=$fz/artifacts/$t
    seeds=tests/fuzz/corpus/$t
    mkdir -p "$corpus" "$art"
    if [ ! -x "$bin" ]; then
        echo "not ok $n - $t: $bin missing (make fuzz-build)"; bad=1; continue
    fi
    dict=
    [ -f "tests/fuzz/$t.dict" ] && dict=-dict=tests/fuzz/$t.dict
    before=$(ls "$art" | wc -l)
    fork=
    case " ${FUZZ_FORK_TARGETS:-} " in *" $t "*) fork="-fork=1 -ignore_timeouts=1 -ignore_ooms=1" ;; esac
    # shellcheck disable=SC2086
    seed=
    [ -n "${FUZZ_SEED:-}" ] && seed=-seed=$FUZZ_SEED # make test's run: a fixed seed (tests/test_fuzz.sh)
    nice -n 19 "$bin" -max_total_time="$FUZZ_S" -timeout="$FUZZ_TIMEOUT_S" -rss_limit_mb="$FUZZ_RSS_MB" \
        -print_final_stats=1 -artifact_prefix="$art/" $fork $seed $dict "$corpus" "$seeds" >"$log" 2>&1
    rc=$?
    # libFuzzer's last status line: "#N DONE cov: C ft: F corp: K/SIZE exec/s: E rss: R Mb"
    # (fork mode: "#N: cov: C ft: F corp: K exec/s E oom/timeout/crash: O/T/C time: Ss job: J")
    last=$(grep -E '^#[0-9]+' "$log" | tail -n 1)
    cov=$(printf '%s\n' "$last" | sed -n 's/.* cov: \([0-9]*\).*/\1/p')
    ft=$(printf '%s\n' "$last" | sed -n 's/.* ft: \([0-9]*\).*/\1/p')
    if [ -n "$fork" ]; then
        runs=$(printf '%s\n' "$last" | sed -n 's/^#\([0-9]*\):.*/\1/p')
        secs=$(printf '%s\n' "$last" | sed -n 's/.* time: \([0-9]*\)s.*/\1/p')
        eps=$([ -n "$runs" ] && [ "${secs:-0}" -gt 0 ] && echo $((runs / secs)))
        corp=$(printf '%s\n' "$last" | sed -n 's/.* corp: \([0-9]*\) .*/\1/p')
        otc=$(printf '%s\n' "$last" | sed -n 's/.* oom\/timeout\/crash: \([0-9\/]*\).*/\1/p')
    else
        runs=$(sed -n 's/^stat::number_of_executed_units: *//p' "$log" | tail -n 1)
        eps=$(sed -n 's/^stat::average_exec_per_sec: *//p' "$log" | tail -n 1)
        corp=$(printf '%s\n' "$last" | sed -n 's/.* corp: \([0-9]*\/[0-9a-zA-Z]*\).*/\1/p')
        otc=
    fi
    # replay every input once, timed (libFuzzer runs files given as arguments)
    slow_ms=0 slow_file=-
    tlog=$fz/logs/$t.times
    : >"$tlog"
    find "$corpus" "$seeds" -type f |
        xargs -r -n 200 nice -n 19 "$bin" -timeout="$FUZZ_TIMEOUT_S" -rss_limit_mb="$FUZZ_RSS_MB" \
            -runs=1 >>"$tlog" 2>&1
    rrc=$?
    b=$(bound_ms "$t")
    # The replay's times are wall clock, and the 2 cores are shared (a niced
    # process on a loaded host waits): the 5 slowest inputs, when over the
    # bound, are measured again in CPU time, the process's user + system time
    # running the input 11 times less running it once, over 10 (so the
    # process's start and the sanitizer's warm-up do not count; the lower of
    # two); any other input over the bound stays a finding.
    sed -n 's/^Executed \(.*\) in \([0-9]*\) ms$/\2 \1/p' "$tlog" | sort -n >"$tlog.sorted"
    head -n -5 "$tlog.sorted" >"$tlog.retimed"
    tail -n 5 "$tlog.sorted" | while read -r ms f; do
        if [ "$ms" -gt "$b" ]; then
            best=
            for _ in 1 2; do # the lower of two such measurements
                c1=$(cpu_ms "$bin" "$f")
                c11=$(cpu_ms "$bin" "$f" "$f" "$f" "$f" "$f" "$f" "$f" "$f" "$f" "$f" "$f")
                [ -n "$c1" ] && [ -n "$c11" ] || continue
                c=$(((c11 - c1) / 10))
                [ "$c" -lt 0 ] && c=0
                if [ -z "$best" ] || [ "$c" -lt "$best" ]; then best=$c; fi
            done
            echo "${best:-$ms} $f"
        else
            echo "$ms $f"
        fi
    done >>"$tlog.retimed"
    line=$(sort -n "$tlog.retimed" | tail -n 1)
    if [ -n "$line" ]; then slow_ms=${line%% *}; slow_file=${line#* }; fi
    new=$(ls "$art" | wc -l)
    findings=""
    [ "$rc" -ne 0 ] && findings="fuzzer exit $rc ($(grep -m1 -oE 'ERROR: libFuzzer: [a-z-]+|ERROR: AddressSanitizer: [a-z-]+|runtime error: .*|fuzz oracle failed: .*' "$log" | head -n 1))"
    [ "$new" -gt "$before" ] && findings="$findings${findings:+; }$((new - before)) new file(s) in $art"
    [ "$rrc" -ne 0 ] && findings="$findings${findings:+; }corpus replay exit $rrc (see $tlog)"
    [ "$slow_ms" -gt "$b" ] && findings="$findings${findings:+; }slow: $slow_file took $slow_ms ms > bound $b ms"
    [ -n "$otc" ] && [ "$otc" != 0/0/0 ] && findings="$findings${findings:+; }fork mode oom/timeout/crash $otc"
    [ -z "$runs" ] && findings="$findings${findings:+; }no final stats in $log"
    if [ "$FUZZ_TAP" = 1 ]; then
        msg="$t: ${FUZZ_S} s, ${runs:-?} runs (${eps:-?}/s), cov ${cov:-?} ft ${ft:-?}, corpus ${corp:-?}, slowest input $slow_ms ms (bound $b ms, timeout ${FUZZ_TIMEOUT_S} s)"
        if [ -z "$findings" ]; then echo "ok $n - $msg"; else echo "not ok $n - $msg: $findings"; fi
    else
        printf '%-20s %9s %8s %6s %7s %7s %6s ms  %s\n' "$t" "${runs:-?}" "${eps:-?}" "${cov:-?}" "${ft:-?}" \
            "${corp:-?}" "$slow_ms" "${findings:-none (bound $b ms)}"
    fi
    [ -n "$findings" ] && bad=1
done
[ "$FUZZ_TAP" = 1 ] && echo "1..$n"
exit $bad
