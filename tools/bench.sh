#!/bin/sh
# tools/bench.sh: the benchmarks of `make bench` (not part of the tests).
#   BUILD=dir tools/bench.sh [--step NAME] [reps]
# Prints ONE Markdown table on stdout (tools/bench_table.py): every figure,
# the peer measured beside it in the same run, the ratio, the goal of issue 15
# and its verdict, and the command that reproduces it. Each step writes its
# detailed output to $BUILD/bench/STEP.txt and its figures as rows to
# $BUILD/bench/rows/STEP.tsv (the row format of tools/bench_table.py); one
# progress line per step (and per QP sequence) goes to stderr. A failing step
# stops the run: the table of the steps that ran is printed, then the reason
# (and the end of STEP.txt) on stderr, and the exit status is the step's.
# --step NAME: that step alone (its table only); BENCH_QP_N="10 20" chooses
# the horizons of qp-growth (default 10 20 30 40 50). The steps, in order:
# ctl. dbw-bench-ctl: per-step timing of LGPC (unconstrained, constrained
#    with active constraints, delay compensation), E-SSPC, dynamic GPC and
#    the J2 designs.
# osqp. The constrained LGPC step's QP (dbw-bench-ctl --only lgpc-con --json
#    $BUILD/bench/lgpc_qp.json) solved by OSQP (tools/bench_osqp.py, Python
#    package from the pinned venv), solutions compared, time ratio.
# qp. QP sequences from closed loops: dbw-sim --dump-qp records the QP of
#    every constrained LGPC step on each path of the track suite
#    (hil/track/suite.tsv); dbw-bench-qp solves each sequence with ours cold
#    and warm-started, tools/bench_qp.py with DAQP and OSQP (cold and warm);
#    one table over all 12 paths. Raw data in $BUILD/bench/qp/.
# qp-growth. The same at N2 = Nu = 10 .. 50 on three of the paths.
# callgrind. If valgrind is installed: instructions per step (callgrind,
#    collected inside the step function only), the machine-independent cost.
# rx. If valgrind is installed: tools/bench-rx.sh, instructions per received
#    CAN frame through the daemon's typed receive path (dbw-bench-rx), the
#    descriptor-table decode beside it.
# auth. tools/bench-auth.sh: the authenticated command frames (issue 16)
#    against the unauthenticated ones, per frame on the sender's and the
#    receiver's side (instructions under valgrind when installed, and time),
#    the time added to a cantx cycle and the CPU share at the DBC rates.
# rt. tools/bench-rt.sh (BENCH_RT=0 leaves it out): in one hil/vm boot, each
#    task's release latency as a ratio to cyclictest's, and the heap
#    allocations per thread after READY=1; exit 1 when a real-time thread
#    (periodic task, canrx, cantx, the server) allocated (or the step could
#    not run).
# fleet. tools/bench-fleet.sh (BENCH_FLEET=0 leaves it out): 1, 10, 50 and
#    100 secure stand-in vehicles (dbw-op-peer, one process each) and one
#    fleet console on the host: discovery time, telemetry rate per vehicle,
#    latency p50/p99, console CPU, as ratios against N = 1 of the same run.
#    Star topology by default (FLEET_TOPOLOGY=mesh: every participant
#    discovers every other, which at 100 vehicles on 2 cores does not finish:
#    see the script); several minutes.
set -eu
BUILD=${BUILD:-build}
only=""
if [ "${1:-}" = --step ]; then
    only=${2:-}
    shift 2 || true
fi
reps=${1:-20000}
top=$(cd "$(dirname "$0")/.." && pwd)
cd "$top"
out=$BUILD/bench
rows=$out/rows
py=$BUILD/venv/bin/python
bin=$BUILD/bin/dbw-bench-ctl
steps="ctl osqp qp qp-growth callgrind rx auth rt fleet"
case " $steps " in
*" ${only:-ctl} "*) ;;
*) echo "bench: --step: one of: $steps" >&2; exit 2 ;;
esac
mkdir -p "$out"
[ -n "$only" ] || rm -rf "$rows" # the table is of this run only
mkdir -p "$rows"
exec 3>&2 # progress lines (the steps' own stderr goes to STEP.txt)
say() { echo "bench: $*" >&3; }

step_ctl() {
    "$bin" --reps "$reps" --rows "$rows/ctl.tsv"
}

step_osqp() {
    json=$out/lgpc_qp.json
    c1="$bin --only lgpc-con --reps $reps --json $json"
    c2="$py tools/bench_osqp.py $json 200"
    $c1
    $c2 --rows "$rows/osqp.tsv" --command "$c1 && $c2"
}

qd=$out/qp
# qp_seq NAME SCENARIO [--set ...]: record and solve one sequence; prints its two files
qp_seq() {
    name=$1 scn=$2
    shift 2
    say "  $name: dbw-sim --dump-qp, dbw-bench-qp"
    "$BUILD/bin/dbw-sim" "$scn" --set control.controller=lgpc --set control.constrained=true "$@" \
        --dump-qp "$qd/$name.txt" >"$qd/$name.sim.json" ||
        { echo "bench: dbw-sim $scn --dump-qp failed" >&2; exit 1; }
    "$BUILD/bin/dbw-bench-qp" "$qd/$name.txt" --json "$qd/$name.json" >"$qd/$name.ours.txt" ||
        { echo "bench: dbw-bench-qp $qd/$name.txt failed: $(tail -n 1 "$qd/$name.ours.txt")" >&2; exit 1; }
    echo "$qd/$name.txt $qd/$name.json"
}

step_qp() {
    mkdir -p "$qd"
    pairs=""
    while IFS="$(printf '\t')" read -r name scn _split _kind; do
        [ "$name" = name ] && continue
        pairs="$pairs $(qp_seq "$name" "hil/track/$scn")"
    done <hil/track/suite.tsv
    say "  DAQP and OSQP on the 12 sequences (tools/bench_qp.py)"
    # shellcheck disable=SC2086
    "$py" tools/bench_qp.py $pairs \
        --label "the 12 track paths (hil/track/suite.tsv), lgpc constrained, N2 = Nu = 30" \
        --rows "$rows/qp.tsv" --command "BUILD=$BUILD tools/bench.sh --step qp"
}

step_qp_growth() {
    mkdir -p "$qd"
    echo "# growth with the horizon N2 = Nu = N: medians over the steps with active constraints of"
    echo "# hairpin_r3p5, figure_eight and mixed_b (us; ratios to ours warm-started)"
    echo "| N      | con. QPs | active | ours cold | ours warm | DAQP cold | DAQP warm | OSQP 1e-6 | DAQP/ours | OSQP/ours |"
    echo "|--------|----------|--------|-----------|-----------|-----------|-----------|-----------|-----------|-----------|"
    for N in ${BENCH_QP_N:-10 20 30 40 50}; do
        gp=""
        for name in hairpin_r3p5 figure_eight mixed_b; do
            # each --set is checked whole: nu <= n2 at every step
            if [ "$N" -lt 30 ]; then hz="--set lgpc.nu=$N --set lgpc.n2_y=$N --set lgpc.n2_theta=$N"
            else hz="--set lgpc.n2_y=$N --set lgpc.n2_theta=$N --set lgpc.nu=$N"; fi
            # shellcheck disable=SC2086
            gp="$gp $(qp_seq "$name.N$N" "hil/track/$name.ini" $hz)"
        done
        say "  N = $N: DAQP and OSQP (tools/bench_qp.py)"
        # shellcheck disable=SC2086
        "$py" tools/bench_qp.py $gp --brief "$N" --label "hairpin_r3p5, figure_eight and mixed_b" \
            --rows "$rows/qp-growth.tsv" --command "BENCH_QP_N=$N BUILD=$BUILD tools/bench.sh --step qp-growth"
    done
}

step_callgrind() {
    n=200
    echo "# instructions per step (valgrind callgrind, $n steps, N2 = Nu = 30; dynamic GPC N2 = [10 10], Nu = 10)"
    printf '| %-34s | %14s | %s\n' "step" "instructions" "flops counted by the step"
    echo "|------------------------------------|----------------|------"
    tab=$(printf '\t')
    ir_lgpc_unc="" ir_lgpc_con=""
    for case in lgpc-unc:ctl_lgpc_step lgpc-con:ctl_lgpc_step essp-unc:ctl_essp_step \
                essp-con:ctl_essp_step dyn:ctl_dyn_step; do
        name=${case%%:*}
        fn=${case#*:}
        cg=$out/callgrind.$name
        cmd="valgrind --tool=callgrind --toggle-collect=$fn --callgrind-out-file=$cg $bin --only $name --reps $n"
        say "  $name"
        info=$($cmd 2>/dev/null)
        ir=$(sed -n 's/^totals: *\([0-9]*\).*/\1/p; s/^summary: *\([0-9]*\).*/\1/p' "$cg" | head -n 1)
        [ -n "$ir" ] || { echo "bench: no instruction total in $cg" >&2; exit 1; }
        per=$((ir / n))
        flops=$(printf '%s\n' "$info" | sed -n 's/.*flops \([0-9]*\).*/\1/p')
        printf '| %-34s | %14d | %s\n' "$name" "$per" "$info"
        case $name in
        lgpc-unc) ir_lgpc_unc=$per peer="-" pv="-" ratio="-" ;;
        lgpc-con) ir_lgpc_con=$per peer="-" pv="-" ratio="-" ;;
        essp-unc) peer="LGPC unconstrained step (ours, same run)" pv="$ir_lgpc_unc instructions"
                  ratio=$(awk -v a="$per" -v b="$ir_lgpc_unc" 'BEGIN { r = a / b; printf(r < 10 ? "%.2fx" : r < 100 ? "%.1fx" : "%.0fx", r) }') ;;
        essp-con) peer="LGPC constrained step (ours, same run)" pv="$ir_lgpc_con instructions"
                  ratio=$(awk -v a="$per" -v b="$ir_lgpc_con" 'BEGIN { r = a / b; printf(r < 10 ? "%.2fx" : r < 100 ? "%.1fx" : "%.0fx", r) }') ;;
        *) peer="-" pv="-" ratio="-" ;;
        esac
        what="Instructions per step, $name (callgrind inside $fn: total / $n steps; ${flops:-?} flops counted by the step)"
        [ "$ratio" = - ] || what="$what; ratio ours/peer"
        [ -s "$rows/callgrind.tsv" ] ||
            printf 'figure\tours\tpeer\tpeer_value\tratio\tgoal\tverdict\tcommand\n' >"$rows/callgrind.tsv"
        printf '%s\n' "$what$tab$per instructions$tab$peer$tab$pv$tab$ratio$tab-$tab-$tab$cmd" >>"$rows/callgrind.tsv"
    done
}

step_rx() {
    BUILD=$BUILD tools/bench-rx.sh
}

step_auth() {
    BUILD=$BUILD tools/bench-auth.sh
}

step_rt() {
    BUILD=$BUILD tools/bench-rt.sh
}

step_fleet() {
    FLEET_TOPOLOGY=${FLEET_TOPOLOGY:-star} BUILD=$BUILD tools/bench-fleet.sh
}

notes=""
note() { notes="${notes:+$notes; }$*"; }

# table: the one table of the steps that ran (stdout; also $out/table.md)
table() {
    if [ -n "$only" ]; then
        [ -f "$rows/$only.tsv" ] || { say "no rows of step $only"; return 0; }
        set -- "$rows/$only.tsv"
    else
        set -- "$rows"
    fi
    trc=0
    "${PYTHON:-python3}" tools/bench_table.py --raw "$out/" ${notes:+--note "$notes"} "$@" >"$out/table.md" || trc=$?
    cat "$out/table.md"
    [ $trc -eq 0 ] || echo "bench: tools/bench_table.py: a row file is malformed (above)" >&2
    return $trc
}

# run_step NAME DESCRIPTION: step_NAME with its output in $out/NAME.txt; on
# failure the table of what ran, the reason, and the step's exit status
run_step() {
    name=$1
    [ -z "$only" ] || [ "$only" = "$name" ] || return 0
    rm -f "$rows/$name.tsv"
    say "$name: $2 (output in $out/$name.txt)"
    t0=$(date +%s)
    rc=0
    # in the background so that set -e holds inside the step (it does not in an if or ||)
    "step_$(echo "$name" | tr - _)" >"$out/$name.txt" 2>&1 &
    wait $! || rc=$?
    if [ $rc -ne 0 ]; then
        note "step $name FAILED (exit $rc), later steps not run"
        table || true
        echo "bench: step $name failed (exit $rc); the end of $out/$name.txt:" >&2
        tail -n 8 "$out/$name.txt" | sed 's/^/bench:   /' >&2
        exit $rc
    fi
    say "$name: done in $(($(date +%s) - t0)) s"
}

run_step ctl "dbw-bench-ctl, $reps repetitions per row"
run_step osqp "one constrained LGPC QP by OSQP"
run_step qp "QP sequences of the 12 track paths: ours, DAQP, OSQP (about 2 min)"
run_step qp-growth "the growth with N = ${BENCH_QP_N:-10 20 30 40 50} (several minutes)"
if command -v valgrind >/dev/null 2>&1; then
    run_step callgrind "instructions per step (valgrind)"
    run_step rx "instructions per received CAN frame (valgrind, tools/bench-rx.sh)"
elif [ -z "$only" ] || [ "$only" = callgrind ]; then
    say "callgrind, rx: left out (no valgrind)"
    note "callgrind and rx left out (no valgrind)"
fi
run_step auth "authenticated command frames against plain ones (tools/bench-auth.sh)"
if [ "${BENCH_RT:-1}" = 1 ] || [ "$only" = rt ]; then
    run_step rt "tools/bench-rt.sh in one hil/vm boot (about 3 min)"
elif [ -z "$only" ]; then
    say "rt: left out (BENCH_RT=0)"
    note "rt (release latency, allocations) left out: BENCH_RT=0"
fi
if [ "${BENCH_FLEET:-1}" = 1 ] || [ "$only" = fleet ]; then
    run_step fleet "tools/bench-fleet.sh: 1 to 100 secure vehicles and one console (several minutes)"
elif [ -z "$only" ]; then
    say "fleet: left out (BENCH_FLEET=0)"
    note "fleet (vehicles at scale) left out: BENCH_FLEET=0"
fi
table
