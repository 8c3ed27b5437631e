#!/usr/bin/env python3
"""bench_osqp.py QP.json: solve the constrained LGPC QP exported by
dbw-bench-ctl with OSQP (eps_abs = eps_rel = 1e-9, polish on), time it, and
print the comparison with our solver (max abs difference of the solutions,
time ratios). Only numbers measured in this run are printed."""
import json
import statistics
import sys
import time

import numpy as np
import osqp
from scipy import sparse


def main():
    if len(sys.argv) < 2:
        print("usage: bench_osqp.py QP.json [reps]", file=sys.stderr)
        return 2
    d = json.load(open(sys.argv[1]))
    reps = int(sys.argv[2]) if len(sys.argv) > 2 else 200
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
    u = d["ours_unconstrained_median_us"]
    print("| %-44s | %10.3f | %s" % ("ours: unconstrained LGPC step median us", u, "goal < 1 us: %s" % ("met" if u < 1.0 else "NOT met")))
    return 0


if __name__ == "__main__":
    sys.exit(main())
