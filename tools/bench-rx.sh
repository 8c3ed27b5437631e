#!/bin/sh
# tools/bench-rx.sh: instructions per received CAN frame (issue 15), on the
# host, under valgrind's callgrind:
#   BUILD=dir tools/bench-rx.sh
# Runs $BUILD/bin/dbw-bench-rx (tests/bench_rx_main.c: a fixed mix of 464
# valid frames, 1.6 s of the seven messages the gateway receives at their DBC
# cycle times, fed BENCH_RX_REPS times, default 100) twice:
#   typed: the daemon's per-frame receive path, dbw_gw_canrx_frame
#          (dbw_can_decode's E2E and range checks, the generated typed decode,
#          the sensor mailboxes), collected with --toggle-collect on it;
#   table: the peer, bench_rx_table_frame: the same dbw_can_decode, then every
#          signal of the message through the descriptor table's get().
# Instructions per frame = the collected Ir / frames fed (callgrind counts
# are exact for a given binary: no repeats needed). The second figure is what
# each path costs beyond dbw_can_decode (its inclusive Ir from
# callgrind_annotate), the part where the two differ.
# Writes $BUILD/bench/rows/rx.tsv (header, then one line per figure:
# figure ours peer peer_value ratio goal verdict command; ratio = ours / peer,
# "0.96x": the format of tools/bench_table.py)
# and prints it; the callgrind files stay in $BUILD/bench/rx/.
# Without valgrind: says so, writes no row (and removes an old one), exits 0.
set -eu
BUILD=${BUILD:-build}
top=$(cd "$(dirname "$0")/.." && pwd)
cd "$top"
reps=${BENCH_RX_REPS:-100}
bin=$BUILD/bin/dbw-bench-rx
out=$BUILD/bench/rx
rows=$BUILD/bench/rows
mkdir -p "$out" "$rows"
if ! command -v valgrind >/dev/null 2>&1; then
    rm -f "$rows/rx.tsv"
    echo "bench-rx: valgrind is not installed (apt-get install valgrind): skipped"
    exit 0
fi
[ -x "$bin" ] || { echo "bench-rx: $bin missing (make $bin)" >&2; exit 1; }

# run MODE FUNCTION: sets frames, ir (collected) and dec (dbw_can_decode's share)
run() {
    cg=$out/callgrind.$1
    rc=0
    info=$(valgrind --tool=callgrind --toggle-collect="$2" --callgrind-out-file="$cg" \
               "$bin" --reps "$reps" --decode "$1" 2>"$out/valgrind.$1.log") || rc=$?
    [ $rc -eq 0 ] || { echo "bench-rx: dbw-bench-rx --decode $1 failed (exit $rc): $info" >&2; exit 1; }
    echo "$info"
    frames=$(echo "$info" | sed -n 's/.*: \([0-9]*\) frames (.*/\1/p')
    mix=$(echo "$info" | sed -n 's/.* a mix of \([0-9]*\):.*/\1/p')
    ir=$(sed -n 's/^summary: *\([0-9]*\).*/\1/p' "$cg" | head -n 1)
    dec=$(callgrind_annotate --inclusive=yes "$cg" 2>/dev/null |
              sed -n 's/^ *\([0-9,]*\) .*:dbw_can_decode .*/\1/p' | head -n 1 | tr -d ,)
    [ -n "$frames" ] && [ -n "$mix" ] && [ -n "$ir" ] && [ "$ir" -gt 0 ] && [ -n "$dec" ] ||
        { echo "bench-rx: no count for $2 in $cg" >&2; exit 1; }
}
run typed dbw_gw_canrx_frame
t_frames=$frames t_ir=$ir t_dec=$dec
run table bench_rx_table_frame
[ "$frames" = "$t_frames" ] || { echo "bench-rx: the two runs fed different frames" >&2; exit 1; }

cmd="BUILD=$BUILD tools/bench-rx.sh"
awk -v f="$frames" -v mix="$mix" -v ti="$t_ir" -v td="$t_dec" -v pi="$ir" -v pd="$dec" -v cmd="$cmd" 'BEGIN {
    OFS = "\t"
    print "figure", "ours", "peer", "peer_value", "ratio", "goal", "verdict", "command"
    print "instructions per received CAN frame (typed decode, mix of " mix " frames)",
          sprintf("%.0f Ir", ti / f), "descriptor-table decode of every signal",
          sprintf("%.0f Ir", pi / f), sprintf("%.2fx", ti / pi), "-", "-", cmd
    print "instructions per received CAN frame beyond dbw_can_decode (signals, mailboxes)",
          sprintf("%.0f Ir", (ti - td) / f), "descriptor-table get() of every signal",
          sprintf("%.0f Ir", (pi - pd) / f), sprintf("%.2fx", (ti - td) / (pi - pd)), "-", "-", cmd
}' >"$rows/rx.tsv"
cat "$rows/rx.tsv"
