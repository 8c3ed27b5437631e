#!/usr/bin/env python3
"""tools/track.py: the tracking suite (make track): every controller x path x speed.

    tools/track.py --sim build/bin/dbw-sim --suite hil/track/suite.tsv \\
        --controllers hil/track/controllers.tsv --out build/track \\
        [--split train|heldout|all] [--only NAME,NAME] [--ctl NAME,NAME] \\
        [--speeds 1,2.77] [--jobs 2] [--no-plots]

suite.tsv: header, then name<TAB>scenario<TAB>split<TAB>kind (scenario relative to
the suite file's directory; split train | heldout; kind hairpin | offset |
self_crossing | lane_change | curvature_step | mixed). controllers.tsv: header,
then name<TAB>overrides (space-separated section.key=value, given to dbw-sim as
--set). Each case is run as

    dbw-sim SCENARIO --set OVERRIDE... --set speed.setpoint_m_s=V
            --set initial.speed_m_s=V --csv OUT/csv/PATH__CTL__V.csv

A controller whose overrides the dbw-sim binary rejects (an unknown
control.controller name, an unknown key: dbw-sim --dump exits 2) is skipped
with a printed note, never silently. Prints one Markdown table (best lateral
RMS per path and speed in bold) and a summary against the baselines
pure_pursuit and stanley, writes OUT/track.md, OUT/results.json and
OUT/plots/PATH.png (xy, all controllers over the path, one panel per speed).
Exit status: 0 all ran, 1 a run failed (its row says why), 2 bad input.
Standard library, plus matplotlib for the plots (the venv: tools/requirements.txt).
"""
import argparse
import concurrent.futures
import csv
import json
import math
import os
import subprocess
import sys

KINDS = ("hairpin", "offset", "self_crossing", "lane_change", "curvature_step", "mixed")
SPLITS = ("train", "heldout")
BASELINES = ("pure_pursuit", "stanley")


class BadInput(Exception):
    pass


def read_tsv(path, columns):
    """rows of a TSV with exactly these header columns (dicts), '#' lines and blank lines skipped"""
    try:
        with open(path) as f:
            lines = [(i + 1, l.rstrip("\n")) for i, l in enumerate(f)]
    except OSError as e:
        raise BadInput(f"{path}: {e.strerror}")
    lines = [(n, l) for n, l in lines if l.strip() and not l.startswith("#")]
    if not lines:
        raise BadInput(f"{path}: empty (needs the header {'<TAB>'.join(columns)})")
    n0, head = lines[0]
    if head.split("\t") != list(columns):
        raise BadInput(f"{path}:{n0}: header must be {'<TAB>'.join(columns)}, found {head!r}")
    rows = []
    for n, l in lines[1:]:
        f = l.split("\t")
        if len(f) != len(columns) or any(not x.strip() for x in f):
            raise BadInput(f"{path}:{n}: {len(columns)} non-empty tab-separated columns "
                           f"({', '.join(columns)}) expected, found {len(f)}: {l!r}")
        rows.append(dict(zip(columns, [x.strip() for x in f]), line=n))
    return rows


def load_suite(path):
    rows = read_tsv(path, ("name", "scenario", "split", "kind"))
    base = os.path.dirname(os.path.abspath(path))
    seen = set()
    for r in rows:
        where = f"{path}:{r['line']}"
        if r["name"] in seen:
            raise BadInput(f"{where}: name {r['name']!r} twice")
        seen.add(r["name"])
        if r["split"] not in SPLITS:
            raise BadInput(f"{where}: split {r['split']!r} is not one of {', '.join(SPLITS)}")
        if r["kind"] not in KINDS:
            raise BadInput(f"{where}: kind {r['kind']!r} is not one of {', '.join(KINDS)}")
        r["scenario_path"] = os.path.join(base, r["scenario"])
        if not os.path.isfile(r["scenario_path"]):
            raise BadInput(f"{where}: scenario {r['scenario']!r}: no such file {r['scenario_path']}")
    return rows


def suite_problems(rows):
    """what a well-formed suite lacks: every kind needs a train and a heldout path"""
    out = []
    for k in KINDS:
        for s in SPLITS:
            if not any(r["kind"] == k and r["split"] == s for r in rows):
                out.append(f"kind {k} has no {s} path")
    return out


def load_controllers(path):
    rows = read_tsv(path, ("name", "overrides"))
    seen = set()
    for r in rows:
        if r["name"] in seen:
            raise BadInput(f"{path}:{r['line']}: controller {r['name']!r} twice")
        seen.add(r["name"])
        r["sets"] = r["overrides"].split()
        for s in r["sets"]:
            k = s.split("=", 1)[0]
            if "=" not in s or "." not in k:
                raise BadInput(f"{path}:{r['line']}: override {s!r} is not section.key=value")
    return rows


def set_args(sets):
    out = []
    for s in sets:
        out += ["--set", s]
    return out


def speed_tag(v):
    return f"{v:g}".replace(".", "p")


def probe(sim, scenario, ctl):
    """None when dbw-sim accepts the controller's overrides, else its message"""
    p = subprocess.run([sim, "--dump", scenario] + set_args(ctl["sets"]), capture_output=True,
                       text=True)
    if p.returncode == 0:
        return None
    msg = (p.stderr.strip() or p.stdout.strip()).splitlines()
    return msg[-1] if msg else f"exit status {p.returncode}"


def run_case(sim, case, outdir):
    csv_path = os.path.join(outdir, "csv",
                            f"{case['path']}__{case['controller']}__{speed_tag(case['speed'])}.csv")
    v = f"{case['speed']:g}"
    cmd = ([sim, case["scenario_path"]] + set_args(case["sets"]) +
           ["--set", f"speed.setpoint_m_s={v}", "--set", f"initial.speed_m_s={v}", "--csv", csv_path])
    p = subprocess.run(cmd, capture_output=True, text=True)
    res = dict(case, command=" ".join(cmd), csv=csv_path, status="ok", metrics=None, error=None)
    res.pop("scenario_path", None)
    lines = [l for l in p.stdout.splitlines() if l.startswith("{")]
    if p.returncode != 0 or not lines:
        res["status"] = "failed"
        res["error"] = (p.stderr.strip().splitlines() or [f"exit status {p.returncode}"])[-1]
        return res
    try:
        res["metrics"] = json.loads(lines[-1])
    except ValueError as e:
        res["status"] = "failed"
        res["error"] = f"unreadable JSON line: {e}"
    return res


def fnum(x, nd=3):
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return "-"
    return f"{x:.{nd}f}"


def table(results):
    head = ["path", "kind", "split", "speed m/s", "controller", "lateral RMS m", "lateral max m",
            "heading RMS rad", "steer rate RMS rad/s", "converge s (0.2 m)", "completed"]
    best = {}
    for r in results:
        m = r["metrics"]
        if r["status"] == "ok" and m["path_completed"]:
            key = (r["path"], r["speed"])
            if key not in best or m["lateral_rms_m"] < best[key]:
                best[key] = m["lateral_rms_m"]
    lines = ["| " + " | ".join(head) + " |", "|" + "|".join(["---"] * len(head)) + "|"]
    for r in results:
        m = r["metrics"]
        if r["status"] != "ok":
            cells = [r["path"], r["kind"], r["split"], f"{r['speed']:g}", r["controller"],
                     f"run failed: {r['error']}", "", "", "", "", "no"]
        else:
            lat = fnum(m["lateral_rms_m"])
            if best.get((r["path"], r["speed"])) == m["lateral_rms_m"] and m["path_completed"]:
                lat = f"**{lat}**"
            conv = "-"
            if r["kind"] == "offset":
                if "converge_time_s" not in m:
                    conv = "n/a"  # a dbw-sim without the metric
                elif m["converge_time_s"] is None:
                    conv = "never"
                else:
                    conv = fnum(m["converge_time_s"], 2)
            cells = [r["path"], r["kind"], r["split"], f"{r['speed']:g}", r["controller"], lat,
                     fnum(m["lateral_max_m"]), fnum(m["heading_rms_rad"]),
                     fnum(m["steer_rate_rms_rad_s"]), conv,
                     "yes" if m["path_completed"] else "no"]
        lines.append("| " + " | ".join(cells) + " |")
    return lines


def summary(results, controllers):
    """per controller: (path, speed) cases with lateral RMS at or below both baselines'
    and steering-rate RMS at or below that of the better baseline (lower lateral RMS)"""
    ok = {(r["path"], r["speed"], r["controller"]): r["metrics"] for r in results
          if r["status"] == "ok" and r["metrics"]["path_completed"]}
    cases = sorted({(r["path"], r["speed"]) for r in results})
    have = {c for (_, _, c) in ok}
    lines = []
    missing = [b for b in BASELINES if b not in have]
    if missing:
        lines.append(f"- no comparison with the baselines: {', '.join(missing)} not run "
                     f"(not in the controllers file or rejected by this dbw-sim)")
        return lines, {}
    counts = {}
    for ctl in controllers:
        if ctl in BASELINES or ctl not in have:
            continue
        won, lost, wins = 0, [], []
        n = 0
        for (p, v) in cases:
            bs = [ok.get((p, v, b)) for b in BASELINES]
            if any(b is None for b in bs):
                continue
            n += 1
            m = ok.get((p, v, ctl))
            better = min(bs, key=lambda b: b["lateral_rms_m"])
            if (m is not None and all(m["lateral_rms_m"] <= b["lateral_rms_m"] for b in bs) and
                    m["steer_rate_rms_rad_s"] <= better["steer_rate_rms_rad_s"]):
                won += 1
                wins.append(f"{p}@{v:g}")
            else:
                lost.append(f"{p}@{v:g}")
        counts[ctl] = {"won": won, "cases": n, "won_cases": wins, "lost_cases": lost}
        lines.append(f"- {ctl}: {won} of {n} (path, speed) cases at or below both baselines' "
                     f"lateral RMS with no more steering-rate RMS than the better baseline"
                     + (f": {', '.join(wins)}" if wins else ""))
    return lines, counts


def read_xy(path):
    xs, ys = [], []
    try:
        with open(path) as f:
            rd = csv.reader(l for l in f if not l.startswith("#"))
            head = next(rd)
            ix, iy = (head.index("x_m"), head.index("y_m")) if "x_m" in head else (0, 1)
            for row in rd:
                if len(row) > max(ix, iy):
                    xs.append(float(row[ix]))
                    ys.append(float(row[iy]))
    except (OSError, StopIteration, ValueError):
        pass
    return xs, ys


def path_csv_of(scenario_path):
    """the [path] file of a csv scenario (None for generated paths)"""
    sec, typ, fil = None, None, None
    with open(scenario_path) as f:
        for l in f:
            l = l.split(";", 1)[0].strip()
            if l.startswith("["):
                sec = l.strip("[]").strip()
            elif "=" in l and sec == "path":
                k, v = (x.strip() for x in l.split("=", 1))
                typ = v if k == "type" else typ
                fil = v if k == "file" else fil
    if typ == "csv" and fil:
        return os.path.join(os.path.dirname(scenario_path), fil)
    return None


def plots(sim, results, suite, speeds, outdir):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    os.makedirs(os.path.join(outdir, "plots"), exist_ok=True)
    out = []
    for s in suite:
        rs = [r for r in results if r["path"] == s["name"]]
        if not rs:
            continue
        pfile = path_csv_of(s["scenario_path"])
        if pfile is None:  # a generated path: ask dbw-sim for it
            pfile = os.path.join(outdir, "csv", s["name"] + "__path.csv")
            subprocess.run([sim, "--dump-path", pfile, s["scenario_path"]], capture_output=True)
        px, py = read_xy(pfile)
        sp = [v for v in speeds if any(r["speed"] == v for r in rs)]
        fig, axs = plt.subplots(1, len(sp), figsize=(6.5 * len(sp), 5.5), squeeze=False)
        for ax, v in zip(axs[0], sp):
            ax.plot(px, py, "k--", lw=1.2, label="path")
            if px:
                ax.plot(px[0], py[0], "ko", ms=4)
            for r in rs:
                if r["speed"] != v:
                    continue
                x, y = read_xy(r["csv"])
                if r["status"] == "ok":
                    m = r["metrics"]
                    lab = (f"{r['controller']}: lat RMS {m['lateral_rms_m']:.3f} m"
                           + ("" if m["path_completed"] else " (not completed)"))
                else:
                    lab = f"{r['controller']}: run failed"
                ax.plot(x, y, "-", lw=1.0, label=lab)
            ax.set_title(f"{s['name']} ({s['kind']}, {s['split']}) at {v:g} m/s")
            ax.set_xlabel("x [m]")
            ax.set_ylabel("y [m]")
            ax.axis("equal")
            ax.grid(alpha=0.3)
            ax.legend(fontsize=7, loc="best")
        fig.tight_layout()
        png = os.path.join(outdir, "plots", s["name"] + ".png")
        fig.savefig(png, dpi=80)
        plt.close(fig)
        out.append(png)
    return out


def main(argv):
    ap = argparse.ArgumentParser(description="the tracking suite (make track)")
    ap.add_argument("--sim", required=True, help="the dbw-sim binary")
    ap.add_argument("--suite", required=True, help="suite.tsv")
    ap.add_argument("--controllers", required=True, help="controllers.tsv")
    ap.add_argument("--out", required=True, help="output directory")
    ap.add_argument("--split", default="all", choices=("train", "heldout", "all"))
    ap.add_argument("--only", default="", help="comma-separated suite names (default: all)")
    ap.add_argument("--ctl", default="", help="comma-separated controller names (default: all)")
    ap.add_argument("--speeds", default="1,2.77",
                    help="comma-separated speeds, m/s (default 1 and the Mini-Baja's top 2.77)")
    ap.add_argument("--jobs", type=int, default=2, help="parallel dbw-sim runs (default 2)")
    ap.add_argument("--no-plots", action="store_true")
    a = ap.parse_args(argv)
    try:
        if not (os.path.isfile(a.sim) and os.access(a.sim, os.X_OK)):
            raise BadInput(f"--sim {a.sim}: not an executable file")
        suite = load_suite(a.suite)
        ctls = load_controllers(a.controllers)
        try:
            speeds = [float(x) for x in a.speeds.split(",") if x.strip()]
        except ValueError:
            raise BadInput(f"--speeds {a.speeds!r}: comma-separated numbers expected")
        if not speeds or any(not (v > 0) for v in speeds):
            raise BadInput(f"--speeds {a.speeds!r}: positive speeds expected")
        only = [x for x in a.only.split(",") if x]
        unknown = [x for x in only if x not in {s["name"] for s in suite}]
        if unknown:
            raise BadInput(f"--only: not in {a.suite}: {', '.join(unknown)}")
        want = [x for x in a.ctl.split(",") if x]
        unknown = [x for x in want if x not in {c["name"] for c in ctls}]
        if unknown:
            raise BadInput(f"--ctl: not in {a.controllers}: {', '.join(unknown)}")
    except BadInput as e:
        print(f"track: {e}", file=sys.stderr)
        return 2
    for p in suite_problems(suite):
        print(f"track: note: {a.suite}: {p}", file=sys.stderr)
    sel = [s for s in suite if (a.split == "all" or s["split"] == a.split) and
           (not only or s["name"] in only)]
    ctls = [c for c in ctls if not want or c["name"] in want]
    if not sel:
        print("track: no path selected", file=sys.stderr)
        return 2
    os.makedirs(os.path.join(a.out, "csv"), exist_ok=True)

    notes = []
    runnable = []
    for c in ctls:
        why = probe(a.sim, sel[0]["scenario_path"], c)
        if why is None:
            runnable.append(c)
        else:
            n = f"controller {c['name']} skipped: {a.sim} rejects its overrides ({why})"
            notes.append(n)
            print(f"track: {n}", file=sys.stderr)
    cases = [dict(path=s["name"], kind=s["kind"], split=s["split"], scenario=s["scenario"],
                  scenario_path=s["scenario_path"], speed=v, controller=c["name"], sets=c["sets"])
             for s in sel for v in speeds for c in runnable]
    with concurrent.futures.ThreadPoolExecutor(max_workers=max(1, a.jobs)) as ex:
        results = list(ex.map(lambda c: run_case(a.sim, c, a.out), cases))

    tab = table(results)
    summ, counts = summary(results, [c["name"] for c in runnable])
    pngs = [] if a.no_plots else plots(a.sim, results, sel, speeds, a.out)
    failed = [r for r in results if r["status"] != "ok"]

    md = ["# Tracking suite", "",
          f"`{' '.join(['tools/track.py'] + argv)}`", "",
          f"{len(sel)} paths x {len(speeds)} speeds x {len(runnable)} controllers = {len(results)} "
          f"runs of {a.sim}; dynamic plant, the Mini-Baja (steering 0.04 s delay, 0.25 s lag, "
          f"0.4 rad/s). Bold: the best lateral RMS of a path and speed (completed runs). "
          f"Steering-rate RMS: the actual drive, every 1 ms tick. Converge: the first time from "
          f"which |lateral error| stays below 0.2 m (offset paths). Heading: body heading minus "
          f"the path's heading at the front axle's projection (-delta in a turn followed "
          f"exactly).", ""]
    md += [f"- {n}" for n in notes]
    if notes:
        md.append("")
    md += tab + ["", "Summary (the goal of issue 12: lateral RMS at or below both baselines', "
                     "steering-rate RMS at or below the better baseline's, the better = the lower "
                     "lateral RMS):", ""] + summ
    if pngs:
        md += ["", "Plots (xy, every controller over the path):", ""]
        md += [f"- [{os.path.basename(p)}](plots/{os.path.basename(p)})" for p in pngs]
    with open(os.path.join(a.out, "track.md"), "w") as f:
        f.write("\n".join(md) + "\n")
    with open(os.path.join(a.out, "results.json"), "w") as f:
        json.dump({"command": ["tools/track.py"] + argv, "sim": a.sim, "speeds": speeds,
                   "skipped_controllers": notes, "summary": counts, "results": results}, f,
                  indent=1)

    for n in notes:
        print(f"note: {n}")
    print("\n".join(tab))
    print()
    print("\n".join(summ))
    print(f"\n(written: {os.path.join(a.out, 'track.md')}, {os.path.join(a.out, 'results.json')}"
          + (f", {len(pngs)} plots in {os.path.join(a.out, 'plots')}" if pngs else "") + ")")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
