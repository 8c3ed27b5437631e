#!/bin/sh
# tools/bench.sh: the benchmarks of `make bench` (not part of the tests).
#   BUILD=dir tools/bench.sh [reps]
# 1. dbw-bench-ctl: per-step timing of LGPC (unconstrained, constrained with
#    active constraints, delay compensation), E-SSPC, dynamic GPC and the J2
#    designs; writes the constrained LGPC QP to $BUILD/bench/lgpc_qp.json.
# 2. tools/bench_osqp.py: the same QP solved by OSQP (Python package from the
#    pinned venv), solutions compared, time ratios printed.
# 2b. QP sequences from closed loops: dbw-sim --dump-qp records the QP of
#    every constrained LGPC step on each path of the track suite
#    (hil/track/suite.tsv); dbw-bench-qp solves each sequence with ours cold
#    and warm-started, tools/bench_qp.py with DAQP and OSQP (cold and warm);
#    one table over all 12 paths, then the growth with N (N2 = Nu = 10 .. 50)
#    on three of them. Raw data in $BUILD/bench/qp/.
# 3. If valgrind is installed: instructions per step (callgrind, collected
#    inside the step function only), the machine-independent cost measure.
# 4. tools/bench-rt.sh (BENCH_RT=0 leaves it out): in one hil/vm boot, each
#    task's release latency as a ratio to cyclictest's, and the heap
#    allocations per thread after READY=1; exit 1 when a real-time thread
#    (periodic task, canrx, cantx, the server) allocated (or the step could
#    not run).
set -eu
BUILD=${BUILD:-build}
reps=${1:-20000}
top=$(cd "$(dirname "$0")/.." && pwd)
cd "$top"
out=$BUILD/bench
mkdir -p "$out"
bin=$BUILD/bin/dbw-bench-ctl
"$bin" --reps "$reps" --json "$out/lgpc_qp.json" | tee "$out/ctl.txt"
"$BUILD/venv/bin/python" tools/bench_osqp.py "$out/lgpc_qp.json" 200 | tee "$out/osqp.txt"

qd=$out/qp
mkdir -p "$qd"
# qp_seq NAME SCENARIO [--set ...]: record and solve one sequence; prints its two files
qp_seq() {
    name=$1 scn=$2
    shift 2
    "$BUILD/bin/dbw-sim" "$scn" --set control.controller=lgpc --set control.constrained=true "$@" \
        --dump-qp "$qd/$name.txt" >"$qd/$name.sim.json" ||
        { echo "bench: dbw-sim $scn --dump-qp failed" >&2; exit 1; }
    "$BUILD/bin/dbw-bench-qp" "$qd/$name.txt" --json "$qd/$name.json" >"$qd/$name.ours.txt" ||
        { echo "bench: dbw-bench-qp $qd/$name.txt failed: $(tail -n 1 "$qd/$name.ours.txt")" >&2; exit 1; }
    echo "$qd/$name.txt $qd/$name.json"
}
pairs=""
while IFS="$(printf '\t')" read -r name scn _split _kind; do
    [ "$name" = name ] && continue
    pairs="$pairs $(qp_seq "$name" "hil/track/$scn")"
done <hil/track/suite.tsv
# shellcheck disable=SC2086
"$BUILD/venv/bin/python" tools/bench_qp.py $pairs \
    --label "of the 12 track paths (hil/track/suite.tsv), lgpc constrained, N2 = Nu = 30" | tee "$out/qp.txt"
echo
echo "# growth with the horizon N2 = Nu = N: medians over the steps with active constraints of"
echo "# hairpin_r3p5, figure_eight and mixed_b (us; ratios to ours warm-started)"
echo "| N      | con. QPs | active | ours cold | ours warm | DAQP cold | DAQP warm | OSQP 1e-6 | DAQP/ours | OSQP/ours |"
echo "|--------|----------|--------|-----------|-----------|-----------|-----------|-----------|-----------|-----------|"
: >"$out/qp-growth.txt"
for N in 10 20 30 40 50; do
    gp=""
    for name in hairpin_r3p5 figure_eight mixed_b; do
        # each --set is checked whole: nu <= n2 at every step
        if [ "$N" -lt 30 ]; then hz="--set lgpc.nu=$N --set lgpc.n2_y=$N --set lgpc.n2_theta=$N"
        else hz="--set lgpc.n2_y=$N --set lgpc.n2_theta=$N --set lgpc.nu=$N"; fi
        # shellcheck disable=SC2086
        gp="$gp $(qp_seq "$name.N$N" "hil/track/$name.ini" $hz)"
    done
    # shellcheck disable=SC2086
    "$BUILD/venv/bin/python" tools/bench_qp.py $gp --brief "$N" >>"$out/qp-growth.txt"
    tail -n 1 "$out/qp-growth.txt"
done

if command -v valgrind >/dev/null 2>&1; then
    n=200
    echo
    echo "# instructions per step (valgrind callgrind, $n steps, N2 = Nu = 30; dynamic GPC N2 = [10 10], Nu = 10)"
    printf '| %-34s | %14s | %s\n' "step" "instructions" "flops counted by the step"
    echo "|------------------------------------|----------------|------"
    for case in lgpc-unc:ctl_lgpc_step lgpc-con:ctl_lgpc_step essp-unc:ctl_essp_step \
                essp-con:ctl_essp_step dyn:ctl_dyn_step; do
        name=${case%%:*}
        fn=${case#*:}
        cg=$out/callgrind.$name
        info=$(valgrind --tool=callgrind --toggle-collect="$fn" --callgrind-out-file="$cg" \
                   "$bin" --only "$name" --reps "$n" 2>/dev/null)
        ir=$(sed -n 's/^totals: *\([0-9]*\).*/\1/p; s/^summary: *\([0-9]*\).*/\1/p' "$cg" | head -n 1)
        printf '| %-34s | %14d | %s\n' "$name" $((ir / n)) "$info"
    done
fi

if [ "${BENCH_RT:-1}" = 1 ]; then
    rc=0
    BUILD=$BUILD tools/bench-rt.sh >"$out/rt.txt" 2>&1 || rc=$?
    grep -v '^hil/run: \|^hil/vm: ' "$out/rt.txt" || true
    [ $rc -eq 0 ] || { echo "bench: tools/bench-rt.sh failed (exit $rc; $out/rt.txt)" >&2; exit $rc; }
fi
