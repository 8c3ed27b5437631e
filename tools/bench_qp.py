#!/usr/bin/env python3
"""bench_qp.py DUMP OURS.json [DUMP OURS.json ...] [--label NAME] [--brief NAME]
[--rows FILE --command CMD]: the QP sequences of closed loops
(dbw-sim --dump-qp DUMP), which dbw-bench-qp solved with our solver (OURS.json:
per step the median time cold and warm-started, the active set, our solution),
solved again by DAQP and OSQP, each set up once per distinct Hessian and then
updated step by step (gradient and bounds), cold and warm-started:

  DAQP (dual active set for small dense QPs): cold = every solve from the
      empty working set (sense reset to 0); warm = the previous solve's
      working set (DAQP's default after an update);
  OSQP (ADMM): at its default tolerances with polish, and at eps_abs =
      eps_rel = 1e-6 with polish; cold = warm_starting off; warm = the previous
      solution and multipliers (OSQP's default).

Times are each solver's own C timer (DAQP info solve_time plus the update's
setup_time; OSQP info update_time + solve_time + polish_time), so Python's call
overhead is not counted against them. Prints one Markdown table: per solver and
start, the median over all steps and over the steps with active constraints,
p99 and max, the largest difference from our solution, and the ratio of the
median (steps with active constraints) to our warm-started median. --brief N:
one row of the growth table instead (N is its first cell). --rows: also append
the figures as rows of tools/bench_table.py's format to FILE (the medians over
the steps with active constraints against each peer, the ratio peer/ours, the
goal and its verdict; the accuracy against DAQP), CMD being the command that
reproduces them (tools/bench.sh passes it). Only numbers measured in this run
are printed."""
import contextlib
import json
import os
import statistics
import sys
import time

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import bench_table  # noqa: E402  (the row format)
from bench_table import fmt_ratio, fmt_us  # noqa: E402


def load_dump(path):
    blocks, H = [], None
    with open(path) as f:
        cur = None
        for line in f:
            if line.startswith("#"):
                continue
            t = line.split()
            if t[0] == "qp":
                cur = {"step": int(t[1]), "n": int(t[3]), "m": int(t[4])}
                blocks.append(cur)
            elif t[0] == "H":
                if len(t) > 1 and t[1] != "=":
                    n = cur["n"]
                    H = np.array([float(v) for v in t[1:]]).reshape(n, n)
                cur["H"] = H
            elif t[0] == "A":
                n = cur["n"]
                cur["A"] = np.tril(np.ones((n, n)))
            else:
                cur[t[0]] = np.array([float(v) for v in t[1:]])
    return blocks


def pct(v, q):
    s = sorted(v)
    return s[min(len(s) - 1, int(q * (len(s) - 1)))]


def run_daqp(blocks, warm):
    import daqp
    times, xs = [], []
    model, H_cur = None, None
    for b in blocks:
        n = b["n"]
        bu = np.concatenate([b["ub"], b["ubA"]])
        bl = np.concatenate([b["lb"], b["lbA"]])
        setup_t = 0.0
        if model is None or b["H"] is not H_cur:
            model = daqp.Model()
            flag, setup_t = model.setup(np.ascontiguousarray(b["H"]), b["g"], b["A"], bu, bl)
            if flag < 0:
                raise RuntimeError("daqp setup failed (%d) at step %d" % (flag, b["step"]))
            H_cur = b["H"]
        else:
            sense = None if warm else np.zeros(2 * n, dtype=np.int32)
            t0 = time.perf_counter()
            flag = model.update(f=b["g"], bupper=bu, blower=bl, sense=sense)
            setup_t = time.perf_counter() - t0  # the update's own cost (includes Python's call)
            if flag < 0:
                raise RuntimeError("daqp update failed (%d) at step %d" % (flag, b["step"]))
        x, _, flag, info = model.solve()
        if flag < 0:
            raise RuntimeError("daqp failed (%d) at step %d" % (flag, b["step"]))
        times.append((info["solve_time"] + (info.get("setup_time", 0.0) or 0.0)) * 1e6)
        xs.append(np.array(x))
    return times, xs


@contextlib.contextmanager
def c_stdout_silenced():
    """OSQP's C library prints to stdout ("Polishing not needed ..."):
    fd 1 goes to /dev/null while it runs."""
    sys.stdout.flush()
    saved = os.dup(1)
    null = os.open(os.devnull, os.O_WRONLY)
    os.dup2(null, 1)
    try:
        yield
    finally:
        os.dup2(saved, 1)
        os.close(saved)
        os.close(null)


def run_osqp(blocks, eps, warm):
    with c_stdout_silenced():
        return run_osqp_quiet(blocks, eps, warm)


def run_osqp_quiet(blocks, eps, warm):
    import osqp
    from scipy import sparse
    times, xs, worst_status = [], [], set()
    prob, H_cur = None, None
    for b in blocks:
        n = b["n"]
        lo = np.concatenate([b["lb"], b["lbA"]])
        hi = np.concatenate([b["ub"], b["ubA"]])
        if prob is None or b["H"] is not H_cur:
            prob = osqp.OSQP()
            kw = dict(polish=True, verbose=False, warm_starting=warm, max_iter=200000)
            if eps is not None:
                kw.update(eps_abs=eps, eps_rel=eps)
            prob.setup(sparse.csc_matrix(np.triu(b["H"])), b["g"],
                       sparse.csc_matrix(np.vstack([np.eye(n), b["A"]])), lo, hi, **kw)
            H_cur = b["H"]
        else:
            prob.update(q=b["g"], l=lo, u=hi)
        r = prob.solve()
        worst_status.add(str(r.info.status))
        times.append((r.info.update_time + r.info.solve_time + r.info.polish_time) * 1e6)
        xs.append(np.array(r.x))
    return times, xs, worst_status


def solve_all(pairs):
    """Every (dump, ours.json) pair: ours from the JSON, DAQP and OSQP solved
    here; returns rows (name, start, times, dx list, note) over all steps and
    the indices of the steps with active constraints, concatenated."""
    ours, blocks_all = [], []
    seqs = []
    for dump, js in pairs:
        b = load_dump(dump)
        o = json.load(open(js))["steps"]
        if len(o) != len(b):
            raise SystemExit("bench_qp.py: %s has %d steps, %s %d" % (js, len(o), dump, len(b)))
        seqs.append((b, o))
    rows = {}
    def add(key, t, xs, note=""):
        r = rows.setdefault(key, [[], [], note])
        r[0].extend(t)
        r[1].extend(xs)
        if note and note not in r[2]:
            r[2] = (r[2] + " " + note).strip()
    for b, o in seqs:
        xo = [np.array(s["x"]) for s in o]
        add(("ours (ctl_qp_solve)", "cold"), [s["cold_us"] for s in o], [0.0] * len(o))
        add(("ours (ctl_qp_solve)", "warm (previous active set)"), [s["warm_us"] for s in o], [0.0] * len(o))
        for warm in (False, True):
            t, xs = run_daqp(b, warm)
            add(("DAQP", "warm (previous working set)" if warm else "cold"), t,
                [float(np.max(np.abs(xs[i] - xo[i]))) for i in range(len(xs))])
        for eps in (None, 1e-6):
            for warm in (False, True):
                t, xs, st = run_osqp(b, eps, warm)
                add(("OSQP %s + polish" % ("default eps" if eps is None else "eps 1e-6"),
                     "warm (previous x, y)" if warm else "cold"), t,
                    [float(np.max(np.abs(xs[i] - xo[i]))) for i in range(len(xs))],
                    "status " + "/".join(sorted(st)))
        ours.extend(o)
        blocks_all.extend(b)
    con = [i for i, s in enumerate(ours) if s["active"] > 0]
    return rows, ours, con, blocks_all


def med(v):
    return statistics.median(v) if v else float("nan")


def versions():
    from importlib import metadata
    out = {}
    for p in ("daqp", "osqp"):
        try:
            out[p] = metadata.version(p)
        except metadata.PackageNotFoundError:
            out[p] = "?"
    return out


def table_rows(rows, ours, con, label, brief, command):
    """The rows of tools/bench_table.py for this run (full or --brief)."""
    v = versions()
    K, S = len(con), len(ours)
    amed = med([ours[i]["active"] for i in con])

    def m(key):
        return med([rows[key][0][i] for i in con])

    def ok(good):
        return bench_table.verdict(good) if K else "-"

    cold, warm = ("ours (ctl_qp_solve)", "cold"), ("ours (ctl_qp_solve)", "warm (previous active set)")
    dcold, dwarm = ("DAQP", "cold"), ("DAQP", "warm (previous working set)")
    ow, oc = m(warm), m(cold)
    daqp_name = "DAQP %s" % v["daqp"]
    out = []
    if brief:
        what = ("Growth with N: constrained QP, N2 = Nu = %s, %s (%d QPs with active constraints, "
                "median %g active; medians over those)" % (brief, label or "", K, amed))
        dq = m(dwarm)
        out.append(["%s: ours warm (cold %s) vs DAQP warm; ratio DAQP/ours" % (what, fmt_us(oc)),
                    fmt_us(ow), daqp_name + " warm (previous working set)",
                    fmt_us(dq), fmt_ratio(dq, ow), "ratio >= 1x", ok(ow <= dq), command])
        k = ("OSQP eps 1e-6 + polish", "warm (previous x, y)")
        oq = m(k)
        out.append(["%s: ours warm vs OSQP eps 1e-6 warm; ratio OSQP/ours" % what,
                    fmt_us(ow), "OSQP %s eps 1e-6 + polish, warm (previous x, y)" % v["osqp"],
                    fmt_us(oq), fmt_ratio(oq, ow), "ratio >= 10x", ok(oq >= 10 * ow), command])
        return out
    what = ("Constrained QP, %s (%d of %d QPs with active constraints, median %g active; medians "
            "over those)" % (label or "", K, S, amed))
    dq, dqc = m(dwarm), m(dcold)
    out.append(["%s: ours warm (previous active set) vs DAQP warm; ratio DAQP/ours" % what,
                fmt_us(ow), daqp_name + " warm (previous working set)", fmt_us(dq),
                fmt_ratio(dq, ow), "ratio >= 1x (at or below DAQP's)", ok(ow <= dq), command])
    out.append(["%s: ours cold vs DAQP cold (no goal: it is warm-started where the interface "
                "allows); ratio DAQP/ours" % what, fmt_us(oc), daqp_name + " cold (empty working set)",
                fmt_us(dqc), fmt_ratio(dqc, oc), "-", "-", command])
    for key in rows:
        if not key[0].startswith("OSQP"):
            continue
        t, dx, note = rows[key]
        oq = m(key)
        extra = "" if note == "status solved" else "; " + note
        out.append(["%s: ours warm vs OSQP %s, %s (x within %.1e of ours%s); ratio OSQP/ours"
                    % (what, key[0][5:], key[1].split(" (")[0], max(dx), extra), fmt_us(ow),
                    "OSQP %s %s, %s" % (v["osqp"], key[0][5:], key[1]), fmt_us(oq),
                    fmt_ratio(oq, ow), "ratio >= 10x", ok(oq >= 10 * ow), command])
    acc = max(max(rows[k][1]) for k in rows if k[0] == "DAQP")
    out.append(["Same solution, constrained QP, %s: max |x_DAQP - x_ours| over all %d QPs, "
                "DAQP cold and warm" % (label or "", S), "%.1e" % acc, daqp_name + " cold and warm",
                "-", "-", "<= 1e-6", bench_table.verdict(acc <= 1e-6), command])
    return out


def main():
    args = sys.argv[1:]
    label, brief, rows_file, command = None, None, None, "-"
    for opt in ("--rows", "--command"):
        if opt in args:
            k = args.index(opt)
            if k + 1 >= len(args):
                args = []
                break
            if opt == "--rows":
                rows_file = args[k + 1]
            else:
                command = args[k + 1]
            del args[k:k + 2]
    if "--label" in args:
        k = args.index("--label")
        label = args[k + 1]
        del args[k:k + 2]
    if "--brief" in args:
        k = args.index("--brief")
        brief = args[k + 1]
        del args[k:k + 2]
    if len(args) < 2 or len(args) % 2:
        print("usage: bench_qp.py DUMP OURS.json [DUMP OURS.json ...] [--label NAME] [--brief NAME]"
              " [--rows FILE --command CMD]", file=sys.stderr)
        return 2
    pairs = [(args[i], args[i + 1]) for i in range(0, len(args), 2)]
    rows, ours, con, blocks = solve_all(pairs)
    wkey = ("ours (ctl_qp_solve)", "warm (previous active set)")
    ref = med([rows[wkey][0][i] for i in con])
    if rows_file:
        bench_table.write_rows(rows_file, table_rows(rows, ours, con, label, brief, command))
    if brief:  # one row: the growth table of make bench
        dq = med([rows[("DAQP", "warm (previous working set)")][0][i] for i in con])
        dqc = med([rows[("DAQP", "cold")][0][i] for i in con])
        oq = med([rows[("OSQP eps 1e-6 + polish", "warm (previous x, y)")][0][i] for i in con])
        oc = med([rows[("ours (ctl_qp_solve)", "cold")][0][i] for i in con])
        amed = med([ours[i]["active"] for i in con])
        print("| %-6s | %8d | %6g | %9.2f | %9.2f | %9.2f | %9.2f | %9.2f | %9.2f | %9.1f |" % (
            brief, len(con), amed, oc, ref, dqc, dq, oq, dq / ref, oq / ref))
        return 0
    amax = max((ours[i]["active"] for i in con), default=0)
    amed = med([ours[i]["active"] for i in con])
    nguess = sum(1 for i in con if ours[i]["warm_start"] == 1)
    print()
    print("# QP sequences of %s: %d QPs, n = %d, %d with active constraints (median %g, max %d active), "
          "ours warm-started solved %d of those from the guess; times in us, each solver's own timer"
          % (label or " ".join(p[0] for p in pairs), len(ours), blocks[0]["n"], len(con), amed, amax, nguess))
    print("| %-26s | %-27s | %8s | %11s | %9s | %9s | %9s | %8s | %s" % (
        "solver", "start", "median", "median con.", "p99 con.", "max con.", "max |dx|", "/ ours", "note"))
    print("|----------------------------|-----------------------------|----------|-------------|-----------|-----------|-----------|----------|------")
    for (name, start), (t, dx, note) in rows.items():
        tc = [t[i] for i in con] or [float("nan")]
        print("| %-26s | %-27s | %8.2f | %11.2f | %9.2f | %9.2f | %9.1e | %8.2f | %s" % (
            name, start, med(t), med(tc), pct(tc, 0.99), max(tc), max(dx), med(tc) / ref, note))
    dq = med([rows[("DAQP", "warm (previous working set)")][0][i] for i in con])
    best_osqp = min(med([rows[k][0][i] for i in con]) for k in rows if k[0].startswith("OSQP"))
    acc = max(max(rows[k][1]) for k in rows if k[0] == "DAQP")
    print("# goal: median (active constraints) at or below DAQP warm-started: ours %.2f us, DAQP %.2f us: %s"
          % (ref, dq, "met" if ref <= dq else "NOT met (%.2fx DAQP's)" % (ref / dq)))
    print("# goal: >= 10x faster than OSQP's best setting here: %.1fx: %s"
          % (best_osqp / ref, "met" if best_osqp / ref >= 10 else "NOT met"))
    print("# goal: same solution as DAQP to 1e-6: max |x_daqp - x_ours| %.1e: %s"
          % (acc, "met" if acc <= 1e-6 else "NOT met"))
    return 0


if __name__ == "__main__":
    sys.exit(main())
