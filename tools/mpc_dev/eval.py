#!/usr/bin/env python3
"""Run the dev set (hil/scenarios/dev-*.ini) with mpc (dbw-sim, extra --set
arguments from the command line) and the dev baselines (/tmp/baselines,
built from tools/mpc_dev/baselines.c); print a Markdown table. Columns:
lateral RMS (m), steering-rate RMS (rad/s, differenced), convergence time
for offset cases.
  eval.py [--only mpc] [--glob dev-*] [section.key=value ...]"""
import glob, json, os, subprocess, sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from metrics import metrics

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
args = sys.argv[1:]
only_mpc = "--only" in args
pat = "dev-*"
if "--glob" in args:
    pat = args[args.index("--glob") + 1]
sets = [a for a in args if "=" in a]
BL = os.environ.get("BASELINES", "/tmp/baselines")
CACHE = "/tmp/mpc_dev_cache"
os.makedirs(CACHE, exist_ok=True)
rows = []
tot = {"mpc": 0, "pp": 0, "st": 0}
wins = 0
for ini in sorted(glob.glob(os.path.join(ROOT, "hil/scenarios", pat + ".ini"))):
    name = os.path.basename(ini)[:-4]
    out = os.path.join(CACHE, name + "-mpc.csv")
    cmd = [os.path.join(ROOT, "build/bin/dbw-sim"), ini, "--csv", out]
    for s in sets:
        cmd += ["--set", s]
    j = json.loads(subprocess.run(cmd, capture_output=True, text=True, check=True).stdout)
    r = {"mpc": metrics(out)}
    r["mpc"]["viol"] = j["constraint_violations"]
    r["mpc"]["fail"] = j["step_failures"]
    r["mpc"]["done"] = j["path_completed"]
    if not only_mpc:
        for c, k in (("pp", "pp"), ("stanley", "st")):
            o = os.path.join(CACHE, name + "-" + k + ".csv")
            if not os.path.exists(o) or os.path.getmtime(o) < os.path.getmtime(ini):
                subprocess.run([BL, c, ini, o], check=True)
            r[k] = metrics(o)
    rows.append((name, r))
cols = ["mpc"] if only_mpc else ["mpc", "pp", "st"]
print("| case | " + " | ".join("%s lat RMS | %s rate RMS" % (c, c) for c in cols) + " | mpc conv s | win |")
print("|---" * (2 + 2 * len(cols) + 1) + "|")
import math
score = 0.0
for name, r in rows:
    cells = []
    for c in cols:
        cells += ["%.4f" % r[c]["lat_rms"], "%.4f" % r[c]["rate_rms"]]
    win = ""
    if not only_mpc:
        best = min(r["pp"]["lat_rms"], r["st"]["lat_rms"])
        rbest = min(r["pp"]["rate_rms"], r["st"]["rate_rms"])
        w = r["mpc"]["lat_rms"] <= best and r["mpc"]["rate_rms"] <= rbest
        wins += w
        win = ("yes" if w else "no") + " (%.2f, %.2f)" % (r["mpc"]["lat_rms"] / best, r["mpc"]["rate_rms"] / rbest)
        score += math.log(r["mpc"]["lat_rms"] / best)
    extra = ""
    if r["mpc"]["viol"] or r["mpc"]["fail"] or not r["mpc"]["done"]:
        extra = " viol %d fail %d done %s" % (r["mpc"]["viol"], r["mpc"]["fail"], r["mpc"]["done"])
    print("| %s | %s | %.1f | %s%s |" % (name, " | ".join(cells), r["mpc"]["conv_s"], win, extra))
    for c in cols:
        tot[c] += math.log(r[c]["lat_rms"])
if not only_mpc:
    print("\nwins %d / %d; mean log(mpc / best lat) = %.3f" % (wins, len(rows), score / len(rows)))
print("geo-mean lat RMS: " + ", ".join("%s %.4f" % (c, math.exp(tot[c] / len(rows))) for c in cols))
