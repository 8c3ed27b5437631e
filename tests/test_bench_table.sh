#!/bin/sh
# tests/test_bench_table.sh: tools/bench_table.py, the one table of make bench:
# row files read in the documented order (the steps of tools/bench.sh, then
# others by name), one Markdown table of the good rows, a malformed line
# reported as FILE:LINE with its reason and exit status 1; the row writer the
# bench tools share writes the header once. TAP.
set -u
top=$(cd "$(dirname "$0")/.." && pwd)
cd "$top"
py=${PYTHON:-python3}
n=0
tap() { n=$((n + 1)); if [ "$1" -eq 0 ]; then echo "ok $n - $2"; else echo "not ok $n - $2"; fi; }
d=$(mktemp -d)
trap 'rm -rf "$d"' EXIT
T=$(printf '\t')
hdr="figure${T}ours${T}peer${T}peer_value${T}ratio${T}goal${T}verdict${T}command"
mkdir "$d/good" "$d/bad"
# written in the reverse of the order they must appear in
printf '%s\n%s\n' "$hdr" \
    "rx frames ${T}12 instr${T}-${T}-${T}-${T}-${T}-${T}build/bin/x --rx" >"$d/good/rx.tsv"
printf '%s\n%s\n' "$hdr" \
    "QP median |x| warm${T}4.48 us${T}DAQP warm${T}2.45 us${T}0.547x${T}ratio >= 1x${T}not met${T}tools/bench.sh --step qp" \
    >"$d/good/qp.tsv"
printf '%s\n%s\n' "$hdr" \
    "LGPC unconstrained${T}0.391 us${T}-${T}-${T}-${T}< 1 us${T}met${T}build/bin/dbw-bench-ctl --only lgpc-unc --reps 20000" \
    >"$d/good/ctl.tsv"

out=$("$py" tools/bench_table.py --raw build/bench/ "$d/good" 2>"$d/err"); rc=$?
[ $rc -eq 0 ] && [ ! -s "$d/err" ]; tap $? "three good row files: exit 0, nothing on stderr (rc $rc)"
[ "$(printf '%s\n' "$out" | grep -c '^| ')" -eq 4 ]
tap $? "one table: a header and 3 rows ($(printf '%s\n' "$out" | grep -c '^| ') lines starting '| ')"
[ "$(printf '%s\n' "$out" | grep -c '^|---|')" -eq 1 ]; tap $? "one separator line: one table"
order=$(printf '%s\n' "$out" | grep '^| ' | sed 1d | cut -d'|' -f2 | sed 's/^ *//; s/ .*//' | tr '\n' ' ')
[ "$order" = "LGPC QP rx " ]; tap $? "the documented order: ctl, then qp, then others by name (got '$order')"
cap=$(printf '%s\n' "$out" | head -n 1)
printf '%s\n' "$cap" | grep -q "git .*host nproc [0-9]" && printf '%s\n' "$cap" | grep -q "1 met, 1 not met" &&
    printf '%s\n' "$cap" | grep -q "raw output in build/bench/"
tap $? "a one-line caption: git, nproc, the goal counts, the raw output ($cap)"
printf '%s\n' "$out" | grep -qF '| QP median \|x\| warm | 4.48 us | DAQP warm | 2.45 us | 0.547x | ratio >= 1x | **not met** | `tools/bench.sh --step qp` |'
tap $? "cells in order, '|' escaped, a verdict not met in bold, the command as code"

# the malformed file: a line of 7 columns (line 3), one with an empty cell
# (line 4), one with a verdict that is not met / not met / - (line 5)
printf '%s\n%s\n%s\n%s\n%s\n' "$hdr" \
    "kept${T}1 us${T}-${T}-${T}-${T}-${T}-${T}cmd" \
    "seven columns${T}1 us${T}-${T}-${T}-${T}-${T}cmd" \
    "empty cell${T}${T}-${T}-${T}-${T}-${T}-${T}cmd" \
    "bad verdict${T}1 us${T}-${T}-${T}-${T}-${T}ok${T}cmd" >"$d/bad/osqp.tsv"
cp "$d/good/ctl.tsv" "$d/bad/ctl.tsv"
out=$("$py" tools/bench_table.py "$d/bad" 2>"$d/err"); rc=$?
[ $rc -eq 1 ]; tap $? "a malformed row file: exit 1 (rc $rc)"
grep -qF "$d/bad/osqp.tsv:3: 7 tab-separated columns, want 8" "$d/err"
tap $? "the wrong column count named by file and line: $(grep ':3:' "$d/err")"
grep -qF "$d/bad/osqp.tsv:4: empty cell in column ours" "$d/err" &&
    grep -qF "$d/bad/osqp.tsv:5: verdict 'ok'" "$d/err"
tap $? "an empty cell and a bad verdict named by file and line too ($(wc -l <"$d/err") errors)"
rows=$(printf '%s\n' "$out" | grep '^| ' | sed 1d | cut -d'|' -f2 | sed 's/^ *//; s/ *$//' | tr '\n' ',')
[ "$rows" = "LGPC unconstrained,kept," ]; tap $? "the table of the good lines is still printed (got '$rows')"

printf 'figure ours peer\n' >"$d/hdr.tsv"
"$py" tools/bench_table.py "$d/hdr.tsv" >/dev/null 2>"$d/err"; rc=$?
[ $rc -eq 1 ] && grep -qF "$d/hdr.tsv:1: not the row header" "$d/err"
tap $? "a wrong header: exit 1, FILE:1 named (rc $rc: $(cat "$d/err"))"

# the row writer of bench_osqp.py, bench_qp.py and bench_rt.py: header once, appends
"$py" -c "
import sys; sys.path.insert(0, 'tools'); import bench_table as b
for k in range(2):
    b.write_rows(sys.argv[1], [['f%d' % k, b.fmt_us(4.4789), 'p', b.fmt_us(123.4), b.fmt_ratio(123.4, 4.4789), 'g', b.verdict(k == 0), 'c']])
" "$d/w.tsv"
[ "$(grep -c '^figure' "$d/w.tsv")" -eq 1 ] && [ "$(wc -l <"$d/w.tsv")" -eq 3 ] &&
    grep -qF "f1${T}4.48 us${T}p${T}123 us${T}27.6x${T}g${T}not met${T}c" "$d/w.tsv" &&
    "$py" tools/bench_table.py "$d/w.tsv" >/dev/null
tap $? "write_rows: one header, rows appended, units and ratio formatted, read back clean"

sh tools/bench.sh --step nonesuch >/dev/null 2>"$d/err"; rc=$?
[ $rc -eq 2 ] && grep -q "one of: ctl osqp qp qp-growth callgrind rx auth rt" "$d/err"
tap $? "tools/bench.sh --step with an unknown step: exit 2 naming the steps (rc $rc)"
echo "1..$n"
