#!/usr/bin/env python3
"""Metrics of a dbw-sim CSV (or tools/mpc_dev/baselines.c's): lateral RMS
and max, heading RMS, steering-rate RMS from the actual steering differenced
sample to sample (not the drive's instantaneous rate), time to come within
0.2 m and stay there for 2 s."""
import csv, math, sys


def metrics(fn):
    rows = list(csv.DictReader(open(fn)))
    t = [float(r["t_s"]) for r in rows]
    e = [float(r["lateral_err_m"]) for r in rows]
    h = [float(r["heading_err_rad"]) for r in rows]
    d = [float(r["steer_rad"]) for r in rows]
    n = len(rows)
    rate = [(d[i + 1] - d[i]) / (t[i + 1] - t[i]) for i in range(n - 1)]
    conv = float("nan")
    for i in range(n):
        j = i
        while j < n and abs(e[j]) < 0.2 and t[j] - t[i] < 2.0:
            j += 1
        if j == n or t[j] - t[i] >= 2.0:
            conv = t[i]
            break
    rms = lambda a: math.sqrt(sum(x * x for x in a) / len(a)) if a else float("nan")
    return dict(lat_rms=rms(e), lat_max=max(abs(x) for x in e), head_rms=rms(h), rate_rms=rms(rate),
                conv_s=conv, t_end=t[-1])


if __name__ == "__main__":
    for fn in sys.argv[1:]:
        m = metrics(fn)
        print(fn, " ".join("%s=%.4f" % kv for kv in m.items()))
