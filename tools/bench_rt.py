#!/usr/bin/env python3
"""tools/bench_rt.py: the summary of tools/bench-rt.sh (make bench, issue 15).

Reads DIR/cyclictest.hist and DIR/cyclictest-run.hist (the peer's latency
histograms, 1 us bins: alone before the run, and beside it) and
DIR/run/gw.err (the daemon's exit table: rel_p50, rel_p99, rel_max per task) and
DIR/run/alloc.txt (tests/alloc_count_preload.c). Prints the release latency of
each task as a ratio to the peer's p99 and max of the same VM boot, and the
heap allocations after READY=1 per thread. Exit 1 when the peer or the run
left nothing to compare, or when a real-time thread of the daemon allocated
after READY (a SCHED_FIFO or SCHED_RR thread: the periodic tasks, canrx,
cantx and the aperiodic server dbw-server, whose jobs J2-J7 allocate nothing
since J3 rebuilds a preallocated path; its count is also on a line of its
own); 0 otherwise. The count runs from READY=1 to STOPPING=1.
--rows FILE: also append the figures as rows of tools/bench_table.py's format
to FILE (each task's p99 against the peer's p99 beside it, goal <= 1.2x for the
periodic and sporadic tasks of src/sched/tasks.tbl; the allocations of the
SCHED_FIFO threads, goal 0; the DDS threads' allocation rate), CMD
(--command) being the command that reproduces them; the rows are written
whatever failed, with what is missing said in them.
Standard library only."""
import argparse
import os
import re
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import bench_table  # noqa: E402  (the row format)
from bench_table import fmt_ratio, fmt_us  # noqa: E402


def peer_stats(path):
    """(samples, p50_us, p99_us, max_us, overflows) of a cyclictest --histfile."""
    bins, over, mx = [], 0, None
    for line in open(path, errors="replace"):
        m = re.match(r"^(\d+)\s+(\d+)\s*$", line)
        if m:
            bins.append((int(m.group(1)), int(m.group(2))))
            continue
        m = re.match(r"^# Histogram Overflows:\s*(\d+)", line)
        if m:
            over = int(m.group(1))
        m = re.match(r"^# Max Latencies:\s*(\d+)", line)
        if m:
            mx = int(m.group(1))
    n = sum(c for _, c in bins) + over
    if n == 0:
        return None

    def q(p):
        want, acc = p * n, 0
        for us, c in bins:
            acc += c
            if acc >= want:
                return us
        return None  # in the overflow (beyond the histogram)

    return n, q(0.5), q(0.99), mx, over


def task_table(path):
    """{task: {column: float}} from the daemon's exit table (by its header)."""
    lines = open(path, errors="replace").read().splitlines()
    head, rows = None, {}
    for l in lines:
        body = re.sub(r"^<\d>dbw-gatewayd:\s*", "", l)
        if body.startswith("task ") and "rel_p99" in body:
            head = body.split()
            continue
        if head:
            f = body.split()
            if len(f) != len(head):
                if rows:
                    break
                continue
            try:
                rows[f[0]] = {k: float(v) for k, v in zip(head[1:], f[1:])}
            except ValueError:
                break
    return rows


def allocs(path):
    ready, threads, total = None, [], None
    for l in open(path, errors="replace"):
        f = l.split()
        if f[:1] == ["ready"]:
            ready = int(f[1])
        elif f[:1] == ["thread"] and len(f) == 9:
            threads.append((f[2], int(f[1]), f[3], int(f[4]), int(f[6]), int(f[8])))
        elif f[:1] == ["total"]:
            total = l.strip()
    return ready, threads, total


def task_kinds(path):
    """{task: (kind, period_s or None)} from src/sched/tasks.tbl."""
    unit = {"us": 1e-6, "ms": 1e-3, "s": 1.0}
    out = {}
    for line in open(path, errors="replace"):
        f = line.split("#", 1)[0].split()
        if len(f) >= 4 and f[0] == "task":
            m = re.fullmatch(r"(\d+)(us|ms|s)", f[3])
            out[f[1]] = (f[2], int(m.group(1)) * unit[m.group(2)] if m else None)
    return out


def table_rows(a, peer, alone, tasks, kinds, threads, have_alloc, rt_alloc, server):
    """The rows of tools/bench_table.py for this run."""
    out, cmd = [], a.command
    if peer:
        pn, pp50, pp99, pmx, _ = peer
        pname = ("cyclictest beside the run (SCHED_FIFO 46, the daemon's CPU, 5 ms; %d samples, max %s us%s)"
                 % (pn, pmx, "; alone before it p99 %s us" % alone[2] if alone and alone[2] else ""))
    else:
        pp50 = pp99 = pmx = None
        pname = "cyclictest beside the run: no samples"
    for t, r in tasks.items():
        rp, rm = r.get("rel_p99", 0), r.get("rel_max", 0)
        if rp == 0 and rm == 0:
            continue  # event-driven (canrx): no release time of its own
        kind = kinds.get(t, ("?", None))[0]
        goal = kind in ("periodic", "sporadic")
        r50 = r.get("rel_p50")
        what = ("Release latency p99 (start - release, the daemon's exit table), %s (%s, %d jobs; "
                "p50 %s, the peer's %s; max %s, %s the peer's)%s; ratio ours/peer"
                % (t, kind, int(r.get("jobs", 0)), fmt_us(r50) if r50 is not None else "-",
                   fmt_us(pp50) if pp50 is not None else "-", fmt_us(rm), fmt_ratio(rm, pmx),
                   "" if goal else ", aperiodic: run by the background server, no goal"))
        ok = pp99 is not None and pp99 > 0 and rp / pp99 <= 1.2
        out.append([what, fmt_us(rp), pname, fmt_us(pp99) if pp99 is not None else "-",
                    fmt_ratio(rp, pp99), "ratio <= 1.2x" if goal else "-",
                    bench_table.verdict(ok) if goal else "-", cmd])
    if not tasks:
        out.append(["Release latency p99 per task: no task statistics in run/gw.err", "-", pname, "-",
                    "-", "ratio <= 1.2x", "not met", cmd])
    counter = "LD_PRELOAD tests/alloc_count_preload.c, READY=1 to STOPPING=1"
    n_rt = sum(n for _, _, pol, _, n, _ in threads if pol in ("fifo", "rr"))
    out.append(["Heap allocations after READY in the daemon's SCHED_FIFO threads (periodic tasks, canrx, "
                "cantx, the aperiodic server; %s): %s"
                % (counter, ("allocating: " + ", ".join(rt_alloc)) if rt_alloc else
                   "none allocated" if have_alloc else "no allocation report"),
                str(n_rt) if have_alloc else "-", "-", "-", "-", "0 in every SCHED_FIFO thread",
                bench_table.verdict(have_alloc and not rt_alloc), cmd])
    out.append(["Heap allocations after READY, the aperiodic server dbw-server (SCHED_FIFO; its jobs J2-J7)",
                "%d (%d bytes)" % server if have_alloc else "-", "-", "-", "-", "0",
                bench_table.verdict(have_alloc and server[0] == 0), cmd])
    dds = [(name, n) for name, _, pol, _, n, _ in threads
           if pol not in ("fifo", "rr") and name != "dbw-gatewayd"]
    main_n = sum(n for name, _, pol, _, n, _ in threads if name == "dbw-gatewayd")
    span = max((r.get("jobs", 0) * kinds[t][1] for t, r in tasks.items()
                if t in kinds and kinds[t][0] == "periodic" and kinds[t][1]), default=0)
    total = sum(n for _, n in dds)
    op = sum(n for name, n in dds if name == "dbw-op")
    over = "over the daemon's %.1f s (a periodic task's jobs x its period)" % span
    if have_alloc and span > 0:
        out.append(["Heap allocation rate after READY, the DDS thread dbw-op (SCHED_OTHER: the daemon's "
                    "operator thread), %s" % over, "%.0f /s" % (op / span), "-", "-", "-", "reported (no bound)",
                    "-", cmd])
        out.append(["Heap allocation rate after READY, all DDS threads (SCHED_OTHER: %s; the main thread "
                    "%d in all), %s"
                    % (", ".join("%s %d" % d for d in sorted(dds, key=lambda d: -d[1])) or "none", main_n,
                       over), "%.0f /s" % (total / span), "-", "-", "-", "reported (no bound)", "-", cmd])
    else:
        out.append(["Heap allocation rate after READY, the DDS threads: no allocation report or task table",
                    "-", "-", "-", "-", "reported (no bound)", "-", cmd])
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--dir", required=True)
    ap.add_argument("--scenario", default="?")
    ap.add_argument("--peer-s", default="?")
    ap.add_argument("--rows")
    ap.add_argument("--command", default="-")
    ap.add_argument("--tasks", default="src/sched/tasks.tbl")
    a = ap.parse_args()
    bad = []
    peers = {}
    for k, f in (("alone", "cyclictest.hist"), ("beside", "cyclictest-run.hist")):
        try:
            peers[k] = peer_stats(a.dir + "/" + f)
        except OSError as e:
            peers[k] = None
            bad.append(f"no peer histogram {f} ({e})")
    peer, alone = peers["beside"], peers["alone"]
    try:
        tasks = task_table(a.dir + "/run/gw.err")
    except OSError as e:
        tasks = {}
        bad.append(f"no daemon log ({e})")
    if not tasks:
        bad.append("no task statistics table in run/gw.err (the daemon's exit table)")
    print()
    print(f"# release latency against cyclictest, same VM boot (tools/bench-rt.sh; scenario {a.scenario})")
    for k, what in (("alone", f"{a.peer_s} s alone before the run"), ("beside", "beside the run, for its whole length")):
        pk = peers[k]
        if pk:
            n, p50, p99, mx, over = pk
            print(f"peer {k}: cyclictest SCHED_FIFO 46 on the daemon's CPU, 5 ms interval, {what}:"
                  f" {n} samples, p50 {p50} us, p99 {p99 if p99 is not None else '>100000'} us, max {mx} us,"
                  f" {over} beyond 100 ms")
        else:
            bad.append(f"the peer ({k}) left no samples")
    print("| task       | jobs  | rel_p50 us | rel_p99 us | rel_max us | p50 / beside p50 | p99 / beside p99 | max / beside max | p99 / alone p99 |")
    print("|------------|-------|------------|------------|------------|------------------|------------------|------------------|-----------------|")
    if peer:  # the peer's own line: its p50/p99/max beside the run
        n, p50, p99, mx, _ = peer
        p50s = f"{p50:10.1f}" if p50 is not None else "   >100000"
        p99s = f"{p99:10.1f}" if p99 is not None else "   >100000"
        print(f"| cyclictest | {n:5d} | {p50s} | {p99s} | {mx:10.1f} | {'(the peer)':>16} | {'':>16} | {'':>16} | {'':>15} |")
    for t, r in tasks.items():
        if r.get("rel_max", 0) == 0 and r.get("rel_p99", 0) == 0:
            continue  # event-driven (canrx): no release time of its own
        r50, rp, rm = r.get("rel_p50"), r.get("rel_p99"), r.get("rel_max")
        q50 = f"{r50 / peer[1]:.2f}" if peer and peer[1] and r50 is not None else "-"
        q99 = f"{rp / peer[2]:.2f}" if peer and peer[2] else "-"
        qmx = f"{rm / peer[3]:.2f}" if peer and peer[3] else "-"
        qa = f"{rp / alone[2]:.2f}" if alone and alone[2] else "-"
        s50 = f"{r50:10.1f}" if r50 is not None else f"{'-':>10}"
        print(f"| {t:<10} | {int(r.get('jobs', 0)):5d} | {s50} | {rp:10.1f} | {rm:10.1f} | {q50:>16} | {q99:>16} | {qmx:>16} | {qa:>15} |")
    print()
    print("# heap allocations from READY=1 to STOPPING=1 per thread (LD_PRELOAD tests/alloc_count_preload.c)")
    try:
        ready, threads, total = allocs(a.dir + "/run/alloc.txt")
    except OSError as e:
        ready, threads, total = None, [], None
        bad.append(f"no allocation report ({e})")
    if ready == 0:
        bad.append("the daemon never sent READY=1 under the counter")
    rt_alloc, server = [], (0, 0)
    print("| thread           | policy    | allocs | bytes      |")
    print("|------------------|-----------|--------|------------|")
    for name, tid, pol, prio, n, b in sorted(threads, key=lambda x: -x[4]):
        is_rt = pol in ("fifo", "rr")  # the real-time threads: SCHED_FIFO (the daemon's own)
        if is_rt and name == "dbw-server":
            server = (n, b)  # the aperiodic server's jobs: also on their own line
        if is_rt and n:
            rt_alloc.append(f"{name} (SCHED_{pol.upper()} {prio}) {n}")
        print(f"| {name:<16} | {pol + ' ' + str(prio):<9} | {n:6d} | {b:10d} |")
    if total:
        print(total)
    names = {t[0] for t in threads}
    print("real-time threads (SCHED_FIFO: periodic tasks, canrx, cantx, the aperiodic server) allocating"
          " after READY: " + (", ".join(rt_alloc) if rt_alloc else "none")
          + f" (threads seen allocating: {len(names)}; a thread that never allocated is not listed)")
    print(f"aperiodic server dbw-server (SCHED_FIFO, its jobs J2-J7): {server[0]} allocations, {server[1]} bytes"
          + (" (DBW_ALLOC_TRACE=dbw-server names them)" if server[0] else ""))
    if rt_alloc:
        bad.append("a real-time thread allocated after READY: " + ", ".join(rt_alloc))
    if a.rows:
        try:
            kinds = task_kinds(a.tasks)
        except OSError as e:
            kinds = {}
            bad.append(f"no task table {a.tasks} ({e})")
        have_alloc = ready is not None and ready != 0
        bench_table.write_rows(a.rows, table_rows(a, peer, alone, tasks, kinds, threads, have_alloc,
                                                  rt_alloc, server))
    for b in bad:
        print("bench-rt: " + b, file=sys.stderr)
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
