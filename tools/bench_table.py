#!/usr/bin/env python3
"""tools/bench_table.py [--raw DIR] [--note TEXT] [--version] DIR|FILE...: the one table of
`make bench` (issue 15): every row file of the run, as ONE Markdown table on
stdout, under a one-line caption naming the run (date, git describe, host
nproc, the ratio's direction, the count of goals met and not met; --raw: where
the raw output is; --note: a last remark, e.g. a step left out or failed).

Row files (one per step of tools/bench.sh, $BUILD/bench/rows/STEP.tsv) are
tab-separated, the first line exactly the header

    figure  ours  peer  peer_value  ratio  goal  verdict  command

then one line per figure; every cell non-empty ("-" for none). ours and
peer_value carry their unit ("4.48 us"), ratio is "-" or a number followed by
"x" ("1.82x"), verdict is "met", "not met" or "-", command is the narrowest
shell command that reproduces the figure. Which way the ratio goes is said in
the figure's text and in the caption: peer/ours for solver times (how many
times faster ours is), ours/peer for latencies and instruction counts.

A DIR is read in a fixed order: ORDER below (the steps of tools/bench.sh, in
the order they run), then any other *.tsv in name order (another step's rows,
same format). FILE arguments are read in the order given. A line with the
wrong number of columns, an empty cell, a bad ratio or verdict, or a wrong
header is reported on stderr as FILE:LINE: reason; the table of the good
lines is still printed, and the exit status is 1 (0 when every line was
good, 2 on usage errors). Standard library only; also the row writer the
other bench tools import (write_rows, fmt_us, fmt_ratio)."""
import datetime
import os
import re
import subprocess
import sys

HEADER = ["figure", "ours", "peer", "peer_value", "ratio", "goal", "verdict", "command"]
ORDER = ["ctl", "osqp", "qp", "qp-growth", "callgrind", "rx", "auth", "rt", "fleet"]
VERDICTS = ("met", "not met", "-")
TITLES = ["figure", "ours", "peer (same run)", "peer value", "ratio", "goal", "verdict",
          "command reproducing it"]


def fmt_num(v):
    """Three significant digits or so, no exponent for the sizes we print."""
    a = abs(v)
    if a < 1:
        return "%.3f" % v
    if a < 10:
        return "%.2f" % v
    if a < 100:
        return "%.1f" % v
    return "%.0f" % v


def fmt_us(v):
    return fmt_num(v) + " us"


def fmt_ratio(num, den):
    """num/den as "1.82x"; "-" when it cannot be formed."""
    try:
        if den is None or num is None or den == 0 or num != num or den != den:
            return "-"
        return fmt_num(num / den) + "x"
    except TypeError:
        return "-"


def clean(cell):
    s = "-" if cell is None else str(cell)
    s = s.replace("\t", " ").replace("\n", " ").strip()
    return s or "-"


def write_rows(path, rows):
    """Append rows (sequences of 8 cells) to the row file path, writing the
    header first when the file is new or empty."""
    new = not os.path.exists(path) or os.path.getsize(path) == 0
    with open(path, "a") as f:
        if new:
            f.write("\t".join(HEADER) + "\n")
        for r in rows:
            if len(r) != len(HEADER):
                raise ValueError("a row of %d cells, want %d: %r" % (len(r), len(HEADER), r))
            f.write("\t".join(clean(c) for c in r) + "\n")


def verdict(ok):
    return "met" if ok else "not met"


def read_rows(path, errors):
    """The good rows of one file; each bad line appended to errors."""
    rows = []
    try:
        lines = open(path, encoding="utf-8", errors="replace").read().splitlines()
    except OSError as e:
        errors.append("%s: cannot read (%s)" % (path, e.strerror))
        return rows
    if not lines:
        errors.append("%s:1: empty file (want the header line)" % path)
        return rows
    if lines[0].split("\t") != HEADER:
        errors.append("%s:1: not the row header (want '%s' separated by tabs)"
                      % (path, " ".join(HEADER)))
        return rows
    for k, line in enumerate(lines[1:], start=2):
        if not line.strip():
            continue
        f = line.split("\t")
        if len(f) != len(HEADER):
            errors.append("%s:%d: %d tab-separated columns, want %d (%s)"
                          % (path, k, len(f), len(HEADER), " ".join(HEADER)))
            continue
        bad = [HEADER[i] for i, c in enumerate(f) if not c.strip()]
        if bad:
            errors.append("%s:%d: empty cell in column %s (write '-' for none)"
                          % (path, k, ", ".join(bad)))
            continue
        if f[4] != "-" and not re.fullmatch(r"[0-9]+(\.[0-9]+)?(e[-+]?[0-9]+)?x", f[4]):
            errors.append("%s:%d: ratio '%s' is not '-' or a number followed by x" % (path, k, f[4]))
            continue
        if f[6] not in VERDICTS:
            errors.append("%s:%d: verdict '%s' is not one of %s"
                          % (path, k, f[6], ", ".join("'%s'" % v for v in VERDICTS)))
            continue
        rows.append([c.strip() for c in f])
    return rows


def files_of(args):
    out = []
    for a in args:
        if os.path.isdir(a):
            names = sorted(n for n in os.listdir(a) if n.endswith(".tsv"))
            known = [n + ".tsv" for n in ORDER if n + ".tsv" in names]
            out += [os.path.join(a, n) for n in known + [n for n in names if n not in known]]
        else:
            out.append(a)
    return out


def describe():
    try:
        here = os.path.dirname(os.path.abspath(__file__))
        r = subprocess.run(["git", "-C", here, "describe", "--tags", "--always", "--dirty"],
                           capture_output=True, text=True, timeout=10)
        return r.stdout.strip() or "unknown"
    except (OSError, subprocess.SubprocessError):
        return "unknown"


def nproc():
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:
        return os.cpu_count() or 0


def md(cell, code=False):
    s = cell.replace("|", "\\|")
    if code and s != "-":
        return "`" + s + "`"
    return s


def main(argv):
    args, note, raw = [], None, None
    i = 0
    while i < len(argv):
        a = argv[i]
        if a == "--version":
            print("bench_table.py " + describe())
            return 0
        if a in ("--note", "--raw") and i + 1 < len(argv):
            if a == "--note":
                note = argv[i + 1]
            else:
                raw = argv[i + 1]
            i += 2
            continue
        if a.startswith("-"):
            args = []
            break
        args.append(a)
        i += 1
    if not args:
        print("usage: bench_table.py [--raw DIR] [--note TEXT] DIR|FILE...", file=sys.stderr)
        return 2
    errors, rows = [], []
    for f in files_of(args):
        rows += read_rows(f, errors)
    met = sum(1 for r in rows if r[6] == "met")
    notmet = sum(1 for r in rows if r[6] == "not met")
    when = datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%d %H:%M UTC")
    cap = ("**make bench, %s, git %s, host nproc %d**: peer = measured beside ours in the same run; "
           "ratio = peer/ours for solver times (times faster), ours/peer for latencies and "
           "instruction counts; goals of issue 15: %d met, %d not met"
           % (when, describe(), nproc(), met, notmet))
    if raw:
        cap += "; raw output in " + raw
    if note:
        cap += "; " + note
    print(cap)
    print()
    print("| " + " | ".join(TITLES) + " |")
    print("|" + "|".join("---" for _ in TITLES) + "|")
    for r in rows:
        cells = [md(c) for c in r[:7]] + [md(r[7], code=True)]
        if r[6] == "not met":
            cells[6] = "**not met**"
        print("| " + " | ".join(cells) + " |")
    for e in errors:
        print("bench_table.py: " + e, file=sys.stderr)
    return 1 if errors else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
