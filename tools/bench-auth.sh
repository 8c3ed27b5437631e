#!/bin/sh
# tools/bench-auth.sh: the cost of the authenticated command frames (issue 16)
# against the unauthenticated ones, on the host:
#   BUILD=dir tools/bench-auth.sh
# Runs $BUILD/bin/dbw-bench-auth (tests/bench_auth_main.c: 1 s of what cantx
# sends, 160 frames plain, 165 authenticated with the 5 syncs) for each mode
# (plain, auth) and side (tx: dbw_can_encode as cantx; rx: dbw_can_decode as a
# PLC):
#   - under valgrind's callgrind (BENCH_AUTH_REPS_CG repetitions, default 20),
#     collecting inside bench_auth_tx / bench_auth_rx: instructions per frame
#     (exact for a given binary);
#   - natively (BENCH_AUTH_REPS, default 2000): the median time per frame
#     and per cantx cycle, and from it the added time per cantx cycle against
#     cantx's declared execution time (src/sched/tasks.tbl) and the CPU share
#     of the authenticated frames at the DBC rates (frames per second x time
#     per frame).
# Writes $BUILD/bench/rows/auth.tsv (tools/bench_table.py's format; ratio =
# ours / peer: authenticated over plain) and prints it. Without valgrind the
# instruction rows are left out (said in the table's rows: none).
set -eu
BUILD=${BUILD:-build}
top=$(cd "$(dirname "$0")/.." && pwd)
cd "$top"
bin=$BUILD/bin/dbw-bench-auth
out=$BUILD/bench/auth
rows=$BUILD/bench/rows
mkdir -p "$out" "$rows"
[ -x "$bin" ] || { echo "bench-auth: $bin missing (make $bin)" >&2; exit 1; }
cg_reps=${BENCH_AUTH_REPS_CG:-20}
reps=${BENCH_AUTH_REPS:-2000}
cmd="BUILD=$BUILD tools/bench-auth.sh"
wcet=$(awk '$1 == "task" && $2 == "cantx" { print $8 }' src/sched/tasks.tbl)
wcet_us=$(echo "$wcet" | sed -n 's/us$//p')
[ -n "$wcet_us" ] || { echo "bench-auth: cantx's execution time in src/sched/tasks.tbl is '$wcet', not N us" >&2; exit 1; }
# field NAME LINE: the number before NAME in dbw-bench-auth's line
nsf() { echo "$2" | sed -n "s/.* median \([0-9]*\) ns per frame, \([0-9]*\) ns per cantx cycle.*/$1/p"; }
printf 'figure\tours\tpeer\tpeer_value\tratio\tgoal\tverdict\tcommand\n' >"$rows/auth.tsv.tmp"
for side in tx rx; do
    lp=$("$bin" --mode plain --side $side --reps "$reps")
    la=$("$bin" --mode auth --side $side --reps "$reps")
    echo "$lp"; echo "$la"
    nfa=$(echo "$la" | sed -n 's/.*: \([0-9]*\) frames per second.*/\1/p')
    fp=$(nsf '\1' "$lp"); fa=$(nsf '\1' "$la"); cp=$(nsf '\2' "$lp"); ca=$(nsf '\2' "$la")
    [ -n "$fp" ] && [ -n "$fa" ] && [ -n "$cp" ] && [ -n "$ca" ] || { echo "bench-auth: no timing in: $lp / $la" >&2; exit 1; }
    who=$([ $side = tx ] && echo "sender (cantx: dbw_can_encode)" || echo "receiver (a PLC: dbw_can_decode)")
    if command -v valgrind >/dev/null 2>&1; then
        for m in plain auth; do
            cg=$out/callgrind.$m.$side
            valgrind --tool=callgrind --toggle-collect="bench_auth_$side*" --callgrind-out-file="$cg" \
                "$bin" --mode $m --side $side --reps "$cg_reps" >"$out/$m.$side.txt" 2>"$out/valgrind.$m.$side.log"
            eval "ir_$m=\$(sed -n 's/^summary: *\([0-9]*\).*/\1/p' \"$cg\" | head -n 1)"
            eval "n_$m=\$(sed -n 's/.* \([0-9]*\) frames fed.*/\1/p' \"$out/$m.$side.txt\")"
        done
        awk -v ia="$ir_auth" -v na="$n_auth" -v ip="$ir_plain" -v np="$n_plain" -v who="$who" -v cmd="$cmd" 'BEGIN {
            OFS = "\t"
            print "instructions per command frame, " who ": authenticated (28-bit AES-128-CMAC, freshness) vs unauthenticated (CRC-8, counter); ratio ours/peer",
                  sprintf("%.0f Ir", ia / na), "the unauthenticated frames, same mix", sprintf("%.0f Ir", ip / np),
                  sprintf("%.2fx", (ia / na) / (ip / np)), "-", "-", cmd }' >>"$rows/auth.tsv.tmp"
    fi
    awk -v fa="$fa" -v fp="$fp" -v who="$who" -v reps="$reps" -v cmd="$cmd" 'BEGIN {
        OFS = "\t"
        print "time per command frame, " who ", median over " reps " repetitions of 1 s of traffic; ratio ours/peer",
              sprintf("%d ns", fa), "the unauthenticated frames", sprintf("%d ns", fp), sprintf("%.2fx", fa / fp), "-", "-", cmd }' >>"$rows/auth.tsv.tmp"
    if [ $side = tx ]; then
        awk -v ca="$ca" -v cp="$cp" -v w="$wcet_us" -v cmd="$cmd" 'BEGIN {
            OFS = "\t"; add = (ca - cp) / 1000.0
            print "time added to a cantx cycle by authentication (its frames and one fifth of a sync), against cantx'"'"'s declared execution time",
                  sprintf("%.2f us", add), "cantx declared execution time (src/sched/tasks.tbl)", sprintf("%d us", w),
                  sprintf("%.3fx", add / w), "ratio <= 0.1x", add / w <= 0.1 ? "met" : "not met", cmd }' >>"$rows/auth.tsv.tmp"
    fi
    awk -v fa="$fa" -v n="$nfa" -v who="$who" -v cmd="$cmd" 'BEGIN {
        OFS = "\t"
        print "CPU share of the authenticated command frames at the DBC rates (" n " frames/s), " who,
              sprintf("%.4f %%", 100 * n * fa / 1e9), "-", "-", "-", "-", "-", cmd }' >>"$rows/auth.tsv.tmp"
done
mv "$rows/auth.tsv.tmp" "$rows/auth.tsv"
cat "$rows/auth.tsv"
