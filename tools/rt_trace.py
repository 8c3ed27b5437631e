#!/usr/bin/env python3
"""rt_trace.py: where each periodic thread's release latency goes, from an ftrace text trace.

Reads the trace tools/rt-trace.sh saves (sched_switch, sched_wakeup,
hrtimer_start, hrtimer_expire_entry). A release is one expiry of a timer the
thread armed (hrtimer_wakeup: clock_nanosleep; timerfd_tmrproc: a timerfd);
its latency is split in two:
  timer part: the timer's expiry handling began `now - expires` after the
              requested expiry (both the kernel's monotonic clock);
  wait part:  from that handling to the thread's sched_switch in (the trace
              clock), during which the CPU ran other threads, each named with
              the time it ran (interrupts are counted under the thread they
              interrupted); for the daemon's CPU (--cpu) only: a thread switched in
              on another CPU shows its split, not who ran there.
Only the last --keep-s seconds are read (the trace's start may be cut by the
ring buffer). Prints one table per kind of release: all releases, and the
late ones (above the thread's own p90), with the threads that ran in the
wait, the largest first. Exit 1 when the trace holds no release of a dbw-
thread (a trace that does not prove anything is an error, not a table).
"""
import argparse
import collections
import re
import sys

LINE = re.compile(r"^\s*(?P<comm>.+?)-(?P<pid>\d+)\s+\[(?P<cpu>\d+)\]\s+\S+\s+(?P<ts>\d+\.\d+):\s+(?P<ev>\w+):\s+(?P<rest>.*)$")
KV = re.compile(r"(\w+)=(\S+)")
SWITCH = re.compile(r"prev_comm=(?P<pc>.+?) prev_pid=(?P<pp>\d+) .*==> next_comm=(?P<nc>.+?) next_pid=(?P<np>\d+)")


def pct(xs, q):
    if not xs:
        return float("nan")
    s = sorted(xs)
    i = min(len(s) - 1, max(0, int(q * (len(s) - 1))))  # the lower of the two nearest ranks
    return s[i]


def parse(path, keep_s):
    ev = []
    with open(path, errors="replace") as f:
        for line in f:
            m = LINE.match(line)
            if m:
                ev.append((float(m["ts"]), int(m["cpu"]), m["ev"], m["rest"], int(m["pid"]), m["comm"].strip()))
    if not ev:
        return []
    t_end = ev[-1][0]
    return [e for e in ev if e[0] >= t_end - keep_s]


def analyse(ev, cpu):
    timers = {}                 # hrtimer pointer -> (owner pid, requested expiry ns)
    waiting = {}                # pid -> (timer part us, trace time of the expiry handling)
    cur = {}                    # cpu -> (pid, comm, since)
    ran = collections.defaultdict(lambda: collections.defaultdict(float))  # pid -> comm -> us in the current wait
    releases = collections.defaultdict(list)  # comm -> [(total, timer, wait, {comm: us} or None)]
    for ts, c, kind, rest, pid, comm in ev:
        if kind == "hrtimer_start":
            kv = dict(KV.findall(rest))
            if kv.get("function") in ("hrtimer_wakeup", "timerfd_tmrproc") and "expires" in kv:
                timers[kv.get("hrtimer")] = (pid, int(kv["expires"]))
        elif kind == "hrtimer_expire_entry":
            kv = dict(KV.findall(rest))
            t = timers.get(kv.get("hrtimer"))
            if t:  # 'now': when the expiry was handled, the kernel's monotonic clock
                waiting[t[0]] = ((int(kv["now"]) - t[1]) / 1e3, ts)
                ran[t[0]].clear()
        elif kind == "sched_switch":
            m = SWITCH.search(rest)
            if not m:
                continue
            npid, ncomm = int(m["np"]), m["nc"]
            prev = cur.get(c)
            if prev and c == cpu:
                _ppid, pcomm, since = prev
                for w, (_t, t_exp) in waiting.items():
                    t0 = max(since, t_exp)
                    if ts > t0:
                        ran[w][pcomm] += (ts - t0) * 1e6
            cur[c] = (npid, ncomm, ts)
            if npid in waiting:
                timer_us, t_exp = waiting.pop(npid)
                wait_us = (ts - t_exp) * 1e6
                # what ran is known for the daemon's CPU only (a thread on another
                # CPU waited behind that CPU's threads, not traced here)
                releases[ncomm].append((timer_us + wait_us, timer_us, wait_us,
                                        dict(ran[npid]) if c == cpu else None))
                ran[npid].clear()
    return releases


def table(releases, late):
    rows = []
    for comm in sorted(releases):
        rs = releases[comm]
        if not (comm.startswith("dbw-") or comm == "cyclictest"):
            continue
        tot = [r[0] for r in rs]
        p90 = pct(tot, 0.90)
        sel = [r for r in rs if r[0] > p90] if late else rs
        if not sel:
            continue
        by = collections.defaultdict(float)
        for r in sel:
            for k, v in (r[3] or {}).items():
                by[k] += v
        n = len(sel)
        top = sorted(by.items(), key=lambda kv: -kv[1])[:4]
        on_cpu = sum(1 for r in sel if r[3] is not None)
        who = ", ".join(f"{k} {v / n:.0f}" for k, v in top) if on_cpu else "- (on another CPU)"
        rows.append((comm, len(rs), n, pct(tot, 0.5), pct(tot, 0.99), max(tot),
                     sum(r[1] for r in sel) / n, sum(r[2] for r in sel) / n, who))
    return rows


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--trace", required=True)
    ap.add_argument("--cpu", type=int, required=True, help="the daemon's CPU (the waits counted there)")
    ap.add_argument("--gw-log", help="the daemon's log: its own exit table, printed beside")
    ap.add_argument("--keep-s", type=float, default=20.0)
    a = ap.parse_args()
    ev = parse(a.trace, a.keep_s)
    rel = analyse(ev, a.cpu)
    if not any(k.startswith("dbw-") for k in rel):
        print(f"rt_trace: no release of a dbw- thread in {a.trace} ({len(ev)} events read)", file=sys.stderr)
        return 1
    span = (ev[-1][0] - ev[0][0]) if ev else 0.0
    print(f"# release latency split (tools/rt-trace.sh; {len(ev)} trace events over {span:.1f} s, CPU {a.cpu};"
          " us; the trace's own cost is in every figure)")
    for late in (False, True):
        print()
        print("## " + ("late releases (above the thread's own p90): means" if late else "all releases: means"))
        print("| thread         | releases | counted | p50 total | p99 total | max total | timer part | wait part | ran in the wait (mean us each) |")
        print("|----------------|----------|---------|-----------|-----------|-----------|------------|-----------|-------------------------------|")
        for r in table(rel, late):
            print(f"| {r[0]:<14} | {r[1]:8d} | {r[2]:7d} | {r[3]:9.1f} | {r[4]:9.1f} | {r[5]:9.1f} | {r[6]:10.1f} | {r[7]:9.1f} | {r[8]} |")
    # a lower-priority daemon thread running in a higher one's wait holds a
    # resource whose ceiling is at least the waiter's priority (or is in the
    # kernel, not preemptible): the blocking that the schedule's analysis bounds
    prio = {}
    for _ts, _c, kind, rest, _pid, _comm in ev:
        if kind == "sched_switch":
            m = re.search(r"next_comm=(.+?) next_pid=\d+ next_prio=(\d+)", rest)
            if m:
                prio[m.group(1)] = int(m.group(2))  # the kernel's: smaller is more urgent
    print()
    print("## lower-priority dbw- threads in the wait (blocking: a held ceiling or a kernel section)")
    print("| thread         | releases | with blocking | blocking max us | by (us in all) |")
    print("|----------------|----------|---------------|-----------------|----------------|")
    for comm in sorted(rel):
        if not comm.startswith("dbw-") or comm not in prio:
            continue
        rs = [x for x in rel[comm] if x[3] is not None]
        if not rs:
            continue
        by = collections.defaultdict(float)
        hit, worst = 0, 0.0
        for x in rs:
            b = {k: v for k, v in x[3].items() if k.startswith("dbw-") and k in prio and prio[k] > prio[comm]}
            if b:
                hit += 1
                worst = max(worst, sum(b.values()))
                for k, v in b.items():
                    by[k] += v
        who = ", ".join(f"{k} {v:.0f}" for k, v in sorted(by.items(), key=lambda kv: -kv[1])) or "-"
        print(f"| {comm:<14} | {len(rs):8d} | {hit:13d} | {worst:15.1f} | {who} |")
    if a.gw_log:
        try:
            with open(a.gw_log, errors="replace") as f:
                lines = [l.rstrip() for l in f if "dbw-gatewayd:   " in l and "histogram" not in l]
            print()
            print("# the daemon's own exit table of the same run (rel_p99, rel_max: start minus release)")
            for l in lines[:14]:
                print(l.split("dbw-gatewayd:", 1)[1])
        except OSError as e:
            print(f"rt_trace: no daemon log {a.gw_log} ({e})", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
