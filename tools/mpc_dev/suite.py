#!/usr/bin/env python3
"""Run the official tracking suite's scenarios (READ from another branch:
SUITE=/work/wt-track/hil/track/suite.tsv) with mpc (this branch's dbw-sim,
extra --set arguments from the command line) and the project baselines
pure_pursuit / stanley (a dbw-sim built from the baselines' branch,
BASE_SIM=/tmp/ctlsrc/build/bin/dbw-sim), at 1 and 2.77 m/s; metrics of
every CSV by tools/mpc_dev/metrics.py (the same for all controllers).
  suite.py [--split train|heldout|all] [section.key=value ...]"""
import csv, json, math, os, subprocess, sys
from concurrent.futures import ThreadPoolExecutor

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from metrics import metrics

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
SUITE = os.environ.get("SUITE", "/work/wt-track/hil/track/suite.tsv")
BASE = os.environ.get("BASE_SIM", "/tmp/ctlsrc/build/bin/dbw-sim")
MPC = os.path.join(ROOT, "build/bin/dbw-sim")
args = sys.argv[1:]
split = "train"
if "--split" in args:
    split = args[args.index("--split") + 1]
sets = [a for a in args if "=" in a]
CACHE = "/tmp/mpc_suite_cache"
os.makedirs(CACHE, exist_ok=True)
rows = [r for r in csv.DictReader(open(SUITE), delimiter="\t") if split == "all" or r["split"] == split]
d = os.path.dirname(SUITE)


def run(sim, ini, ctl, v, extra, out):
    cmd = [sim, ini, "--set", "control.controller=" + ctl, "--set", "speed.setpoint_m_s=%g" % v,
           "--set", "initial.speed_m_s=%g" % v, "--csv", out]
    for s in extra:
        cmd += ["--set", s]
    p = subprocess.run(cmd, capture_output=True, text=True)
    if p.returncode != 0:
        raise RuntimeError(p.stderr)
    j = json.loads(p.stdout.strip().splitlines()[-1])
    m = metrics(out)
    m["viol"] = j["constraint_violations"]
    m["done"] = j["path_completed"]
    return m


jobs = []
for r in rows:
    ini = os.path.join(d, r["scenario"])
    for v in (1.0, 2.77):
        tag = "%s-%g" % (r["name"], v)
        jobs.append((r["name"], v, "mpc", MPC, ini, "mpc", sets, os.path.join(CACHE, tag + "-mpc.csv")))
        for c in ("pure_pursuit", "stanley"):
            jobs.append((r["name"], v, c, BASE, ini, c, [], os.path.join(CACHE, tag + "-" + c + ".csv")))
with ThreadPoolExecutor(2) as ex:
    res = list(ex.map(lambda j: (j[0], j[1], j[2], run(j[3], j[4], j[5], j[1], j[6], j[7])), jobs))
R = {}
for n, v, c, m in res:
    R.setdefault((n, v), {})[c] = m
print("| path | v | mpc lat | pp lat | st lat | mpc rate | pp rate | st rate | mpc conv s | pp conv | st conv | win |")
print("|---|---|---|---|---|---|---|---|---|---|---|---|")
wins = 0
for (n, v), r in R.items():
    m, p, s = r["mpc"], r["pure_pursuit"], r["stanley"]
    bl, br = min(p["lat_rms"], s["lat_rms"]), min(p["rate_rms"], s["rate_rms"])
    w = m["lat_rms"] <= bl and m["rate_rms"] <= br
    wins += w
    print("| %s | %g | %.4f | %.4f | %.4f | %.4f | %.4f | %.4f | %.1f | %.1f | %.1f | %s (%.2f, %.2f)%s |" % (
        n, v, m["lat_rms"], p["lat_rms"], s["lat_rms"], m["rate_rms"], p["rate_rms"], s["rate_rms"],
        m["conv_s"], p["conv_s"], s["conv_s"], "yes" if w else "no", m["lat_rms"] / bl, m["rate_rms"] / br,
        "" if m["done"] else " NOT DONE"))
print("\nwins %d / %d (split %s)" % (wins, len(R), split))
