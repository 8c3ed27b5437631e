#!/usr/bin/env python3
"""bench_osqp.py QP.json [reps] [--rows FILE --command CMD]: solve the
constrained LGPC QP exported by dbw-bench-ctl --json with OSQP (eps_abs =
eps_rel = 1e-9, polish on), time it, and print the comparison with our solver
(max abs difference of the solutions, time ratios). --rows: also append the
time and the accuracy figures as rows of tools/bench_table.py's format to
FILE, CMD being the command that reproduces them (tools/bench.sh passes it).
Only numbers measured in this run are printed."""
import argparse
import json
import os
import statistics
import sys
import time

import numpy as np
import osqp
from scipy import sparse

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import bench_table  # noqa: E402  (the row format)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("qp_json")
    ap.add_argument("reps", nargs="?", type=int, default=200)
    ap.add_argument("--rows")
    ap.add_argument("--command", default="-")
    a = ap.parse_args()
    d = json.load(open(a.qp_json))
    reps = a.reps
    n, m = d["n"], d["m"]
    H = np.array(d["H"]).reshape(n, n)
    A = np.array(d["A"]).reshape(m, n)
    P = sparse.csc_matrix(np.triu(H))
    Aall = sparse.csc_matrix(np.vstack([np.eye(n), A]))
    lo = np.concatenate([d["lb"], d["lbA"]])
    hi = np.concatenate([d["ub"], d["ubA"]])
    q = np.array(d["g"])
    prob = osqp.OSQP()
    prob.setup(P, q, Aall, lo, hi, eps_abs=1e-9, eps_rel=1e-9, polish=True, verbose=False,
               max_iter=200000, warm_starting=False)
    solve_t, wall_t, iters = [], [], 0
    res = None
    for _ in range(reps):
        t0 = time.perf_counter()
        res = prob.solve()
        wall_t.append((time.perf_counter() - t0) * 1e6)
        solve_t.append(res.info.solve_time * 1e6)
        iters = res.info.iter
    status = res.info.status
    polished = getattr(res.info, "status_polish", None)
    x = np.array(res.x)
    diff_step = float(np.max(np.abs(x - np.array(d["x_step"]))))
    diff_qp = float(np.max(np.abs(x - np.array(d["x_qp"]))))
    med_solve = statistics.median(solve_t)
    med_wall = statistics.median(wall_t)
    ours = d["ours_step_median_us"]
    print()
    print("# OSQP %s on the same constrained LGPC QP (n = %d, %d box + %d rows, %d active in ours), "
          "eps_abs = eps_rel = 1e-9, polish on, %d solves, no warm start"
          % (osqp.__version__, n, n, m, d["active"], reps))
    print("| %-44s | %10s | %s" % ("comparison", "value", "note"))
    print("|----------------------------------------------|------------|------")
    print("| %-44s | %10s | %s" % ("OSQP status", status, "polish status %s, %d iterations" % (polished, iters)))
    print("| %-44s | %10.3f | %s" % ("OSQP solve time median (info.solve_time) us", med_solve, "p99 %.3f" % sorted(solve_t)[int(0.99 * (reps - 1))]))
    print("| %-44s | %10.3f | %s" % ("OSQP solve() wall time median us", med_wall, "includes Python call overhead"))
    print("| %-44s | %10.3f | %s" % ("ours: constrained LGPC step median us", ours, "free response + QP, C"))
    print("| %-44s | %10.2e | %s" % ("max |x_osqp - x_ours_step|", diff_step, "goal <= 1e-6: %s" % ("met" if diff_step <= 1e-6 else "NOT met")))
    print("| %-44s | %10.2e | %s" % ("max |x_osqp - x_ctl_qp_solve|", diff_qp, ""))
    r = med_solve / ours
    print("| %-44s | %10.1f | %s" % ("ratio OSQP solve / ours (constrained, N=30)", r, "goal >= 10x: %s" % ("met" if r >= 10 else "NOT met")))
    u = d.get("ours_unconstrained_median_us")
    if u is not None:
        print("| %-44s | %10.3f | %s" % ("ours: unconstrained LGPC step median us", u, "goal < 1 us: %s" % ("met" if u < 1.0 else "NOT met")))
    if a.rows:
        peer = "OSQP %s, eps 1e-9, polish, cold (%s, %d iterations)" % (osqp.__version__, status, iters)
        what = ("hand-made bench QP (N2 = Nu = 30, %d of %d active, degenerate; one QP)"
                % (d["active"], n))
        bench_table.write_rows(a.rows, [
            ["Constrained LGPC step, %s: our whole step vs OSQP's solve (median of %d); ratio OSQP/ours"
             % (what, reps), bench_table.fmt_us(ours), peer, bench_table.fmt_us(med_solve),
             bench_table.fmt_ratio(med_solve, ours), "ratio >= 10x", bench_table.verdict(r >= 10),
             a.command],
            ["Same solution, %s: max |x_OSQP - x_ours|" % what, "%.1e" % diff_step, peer, "-", "-",
             "<= 1e-6", bench_table.verdict(diff_step <= 1e-6), a.command],
        ])
    return 0


if __name__ == "__main__":
    sys.exit(main())
