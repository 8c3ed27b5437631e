#!/bin/sh
# tests/test_track.sh: the fast subset of `make track` (TAP), run by the unit stage.
#  - hil/track/suite.tsv is well-formed: header, known splits and kinds, each kind
#    has a train and a heldout path, every scenario file exists and loads in dbw-sim
#    and names no controller and no tuning (controllers.tsv gives them);
#  - the committed path CSVs are what tools/track_paths.py generates, and no path
#    bends tighter than the Mini-Baja can steer (sin(0.5) / 1.6 m = 0.2996 1/m);
#  - every controller of hil/track/controllers.tsv that this dbw-sim accepts
#    (the others are reported as skips naming the reason), on three of the
#    hardest cases (the 3.5 m hairpin, the figure-eight's crossing, the 2 m +
#    60 deg offset) at 1 and 2.77 m/s: completes the path, commands within the
#    steering limits, no failed controller step, finite metrics.
set -u
BUILD=${BUILD:-build}
top=$(cd "$(dirname "$0")/.." && pwd)
cd "$top"
PY=$BUILD/venv/bin/python
[ -x "$PY" ] || PY=python3
SIM=$BUILD/bin/dbw-sim
out=$BUILD/test-track
rm -rf "$out"
mkdir -p "$out"

"$PY" - "$SIM" "$out" <<'EOF'
import json, os, subprocess, sys
sys.path.insert(0, "tools")
import track

sim, out = sys.argv[1], sys.argv[2]
n = 0
def tap(ok, name, extra=""):
    global n
    n += 1
    print(f"{'ok' if ok else 'not ok'} {n} - {name}" + (f" ({extra})" if extra else ""))
    sys.stdout.flush()

suite_file, ctl_file = "hil/track/suite.tsv", "hil/track/controllers.tsv"
try:
    suite = track.load_suite(suite_file)
    tap(True, f"{suite_file} parses: header, splits, kinds, scenario files exist", f"{len(suite)} paths")
except track.BadInput as e:
    tap(False, f"{suite_file} parses", str(e)); suite = []
probs = track.suite_problems(suite)
tap(not probs and bool(suite), "every kind has a train and a heldout path", "; ".join(probs))
geo = {}
for s in suite:
    geo.setdefault(s["kind"], set()).add(track.path_csv_of(s["scenario_path"]))
tap(all(len(v) >= 2 for v in geo.values()) and bool(geo),
    "each kind's paths differ in geometry (two path files per kind)",
    ", ".join(f"{k} {len(v)}" for k, v in geo.items() if len(v) < 2))

bad = []
for s in suite:
    p = subprocess.run([sim, "--dump", s["scenario_path"]], capture_output=True, text=True)
    if p.returncode != 0:
        bad.append(f"{s['name']}: {p.stderr.strip()}")
        continue
    txt = open(s["scenario_path"]).read()
    secs = [l.split(";")[0].strip() for l in txt.splitlines() if l.strip().startswith("[")]
    tuned = [x for x in secs if x not in ("[scenario]", "[path]", "[initial]", "[speed]")]
    if tuned:
        bad.append(f"{s['name']}: sections {' '.join(tuned)} (controller and tuning belong in {ctl_file})")
tap(not bad and bool(suite), "every scenario loads in dbw-sim and holds no controller or tuning",
    "; ".join(bad))

p = subprocess.run([sys.executable, "tools/track_paths.py", "--check"], capture_output=True, text=True)
tap(p.returncode == 0, "the path CSVs are tools/track_paths.py's output and within the steering limit",
    p.stderr.strip().replace("\n", "; "))

try:
    ctls = track.load_controllers(ctl_file)
    tap(True, f"{ctl_file} parses", ", ".join(c["name"] for c in ctls))
except track.BadInput as e:
    tap(False, f"{ctl_file} parses", str(e)); ctls = []

cases = ["hairpin_r3p5", "figure_eight", "offset_lat2_h60"]
p = subprocess.run([sys.executable, "tools/track.py", "--sim", sim, "--suite", suite_file,
                    "--controllers", ctl_file, "--out", out, "--only", ",".join(cases),
                    "--no-plots"], capture_output=True, text=True)
print("# " + "\n# ".join((p.stdout + p.stderr).strip().splitlines()))
try:
    res = json.load(open(os.path.join(out, "results.json")))
except (OSError, ValueError) as e:
    tap(False, "tools/track.py wrote results.json", f"exit {p.returncode}: {e}")
    res = None
if res is not None:
    tap(p.returncode == 0, "tools/track.py ran every case", f"exit {p.returncode}")
    for note in res["skipped_controllers"]:
        n += 1
        print(f"ok {n} # SKIP {note}")
    for c in ctls:
        rs = [r for r in res["results"] if r["controller"] == c["name"]]
        if not rs:
            continue
        prob = []
        for r in rs:
            m = r["metrics"]
            tag = f"{r['path']}@{r['speed']:g}"
            if r["status"] != "ok":
                prob.append(f"{tag}: {r['error']}")
                continue
            if not m["path_completed"]:
                prob.append(f"{tag}: path not completed in {m['sim_time_s']} s")
            if m["constraint_violations"]:
                prob.append(f"{tag}: {m['constraint_violations']} commands outside the steering limits")
            if m["step_failures"]:
                prob.append(f"{tag}: {m['step_failures']} failed controller steps")
            for k in ("lateral_rms_m", "lateral_max_m", "heading_rms_rad", "steer_rate_rms_rad_s"):
                if not isinstance(m.get(k), (int, float)) or m[k] != m[k] or abs(m[k]) == float("inf"):
                    prob.append(f"{tag}: {k} = {m.get(k)}")
            if m["lateral_samples"] <= 0:
                prob.append(f"{tag}: no lateral sample counted")
        tap(not prob and len(rs) == 2 * len(cases),
            f"{c['name']}: {len(rs)} runs complete, within the steering limits, finite metrics",
            "; ".join(prob))
# the runner's contract: a controller this dbw-sim rejects is skipped with a note naming it
bogus = os.path.join(out, "ctl-bogus.tsv")
with open(bogus, "w") as f:
    f.write("name\toverrides\nlgpc\tcontrol.controller=lgpc\nbogus\tcontrol.controller=no_such_law\n")
p = subprocess.run([sys.executable, "tools/track.py", "--sim", sim, "--suite", suite_file,
                    "--controllers", bogus, "--out", os.path.join(out, "bogus"), "--only",
                    "lane_change_single", "--speeds", "2.77", "--no-plots"],
                   capture_output=True, text=True)
r = json.load(open(os.path.join(out, "bogus", "results.json"))) if p.returncode == 0 else None
tap(p.returncode == 0 and "controller bogus skipped" in p.stdout and "no_such_law" in p.stdout
    and r is not None and {x["controller"] for x in r["results"]} == {"lgpc"},
    "a controller the binary rejects is skipped with a printed note naming it and the reason",
    f"exit {p.returncode}")
# bad input: a suite row with an unknown kind is refused whole, naming file, line and kind
badsuite = os.path.join(out, "bad-suite.tsv")
with open(badsuite, "w") as f:
    f.write(f"name\tscenario\tsplit\tkind\nx\t{os.path.abspath('hil/track/hairpin_r5.ini')}\ttrain\tspiral\n")
p = subprocess.run([sys.executable, "tools/track.py", "--sim", sim, "--suite", badsuite,
                    "--controllers", ctl_file, "--out", os.path.join(out, "bad")],
                   capture_output=True, text=True)
tap(p.returncode == 2 and "bad-suite.tsv:2" in p.stderr and "spiral" in p.stderr
    and not os.path.exists(os.path.join(out, "bad", "results.json")),
    "a suite row with an unknown kind: exit 2 naming file, line and kind, nothing run",
    p.stderr.strip())
print(f"1..{n}")
EOF
