#!/usr/bin/env python3
"""xy plot of one suite path with several controllers' runs (CSV of dbw-sim):
  plot_xy.py OUT.png PATH.csv TITLE label=run.csv [label=run.csv ...]
XMAX=15 in the environment: x up to 15 m, axes not equal (an offset start)."""
import csv, os, sys
import matplotlib
matplotlib.use("Agg")
import matplotlib.pyplot as plt

out, path, title = sys.argv[1:4]
fig, ax = plt.subplots(figsize=(8, 6))
px, py = [], []
for row in open(path):
    if row[0].isdigit() or row[0] == "-":
        x, y = row.split(",")[:2]
        px.append(float(x)); py.append(float(y))
ax.plot(px, py, "k--", lw=1, label="path")
for a in sys.argv[4:]:
    lab, fn = a.split("=", 1)
    r = list(csv.DictReader(open(fn)))
    ax.plot([float(q["x_m"]) for q in r], [float(q["y_m"]) for q in r], lw=1.2, label=lab)
if os.environ.get("XMAX"):
    ax.set_xlim(right=float(os.environ["XMAX"]))
else:
    ax.set_aspect("equal")
ax.set_xlabel("x m"); ax.set_ylabel("y m"); ax.set_title(title)
ax.legend(); ax.grid(True, lw=0.3)
fig.tight_layout()
fig.savefig(out, dpi=110)
