#!/usr/bin/env python3
"""hil_report.py: the report of one hil/run (phase 2, on the host).

    hil_report.py --out DIR --hil hil/scenarios/NAME.hil.ini

Reads what phase 1 left in DIR (run.env, path.csv, truth.csv from dbw-plant,
run.csv = the daemon's J5 run log, gw.err = the daemon's log with its mode and
event lines and per-task statistics, plant.err, bus.log = candump -L) and what
hil/run made on the host (sim.json = dbw-sim's metrics of the same scenario,
sim.csv, truth-metrics.txt = dbw-truth-metrics on the truth), and writes
report.md (plots embedded), metrics.json and the PNGs into DIR. Prints the
metrics table and the report's path. Exit 0 when the run ended in the
scenario's documented end state, 1 when not.
"""
import argparse
import configparser
import csv
import json
import os
import re
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

CAN_BITRATE = 500000


def read_csv(path):
    if not os.path.exists(path) or os.path.getsize(path) == 0:
        return {}
    with open(path) as f:
        rows = [r for r in csv.reader(line for line in f if not line.startswith("#"))]
    if not rows:
        return {}
    head, body = rows[0], rows[1:]
    cols = {h: [] for h in head}
    for r in body:
        if len(r) != len(head):
            continue
        for h, v in zip(head, r):
            try:
                cols[h].append(float(v))
            except ValueError:
                cols[h].append(v)
    return cols


def kv_file(path, sep="="):
    d = {}
    if os.path.exists(path):
        for line in open(path):
            if sep in line:
                k, v = line.strip().split(sep, 1)
                d[k.strip()] = v.strip()
    return d


def frame_bits(dlc, ext):
    """Bits of one classic CAN data frame on the wire, worst-case stuffing
    (Davis et al. 2007): 8n + 44 + floor((34 + 8n - 1) / 4) for 11-bit IDs
    (54 + 8n + floor((54 + 8n - 1) / 4) for 29-bit), 3 bits of interframe space
    included; unstuffed: 8n + 47 (11-bit), 8n + 67 (29-bit)."""
    if ext:
        return 8 * dlc + 67, 8 * dlc + 67 + (54 + 8 * dlc - 1) // 4
    return 8 * dlc + 47, 8 * dlc + 47 + (34 + 8 * dlc - 1) // 4


def bus_stats(path):
    """Frames, bits and load of a candump -L log, and per-ID counts."""
    t, per_id, nbits_min, nbits_max = [], {}, 0, 0
    if os.path.exists(path):
        for line in open(path):
            p = line.split()
            if len(p) < 3 or "#" not in p[2]:
                continue
            ts = float(p[0].strip("()"))
            fid, data = p[2].split("#", 1)
            dlc = len(data) // 2 if not data.startswith("R") else 0
            lo, hi = frame_bits(dlc, len(fid) > 3)
            nbits_min += lo
            nbits_max += hi
            t.append(ts)
            per_id[fid] = per_id.get(fid, 0) + 1
    if len(t) < 2:
        return {"frames": len(t)}, t
    dur = t[-1] - t[0]
    # busiest 1 s window (frames counted, bits at the no-stuffing estimate)
    return {
        "frames": len(t),
        "duration_s": round(dur, 3),
        "bits_per_s_unstuffed": round(nbits_min / dur, 1),
        "bits_per_s_worst_stuffing": round(nbits_max / dur, 1),
        "load_unstuffed": round(nbits_min / dur / CAN_BITRATE, 4),
        "load_worst_stuffing": round(nbits_max / dur / CAN_BITRATE, 4),
        "frames_per_id": dict(sorted(per_id.items())),
    }, t


def task_stats(lines):
    """The daemon's per-task statistics table at stop (times in us)."""
    tasks, head = {}, None
    for line in lines:
        m = re.match(r"^<\d>dbw-gatewayd:\s{3}(\S.*)$", line)
        if not m:
            continue
        f = m.group(1).split()
        if f[0] == "task":
            head = f
            continue
        if head and len(f) == len(head):
            tasks[f[0]] = {h: float(v) for h, v in zip(head[1:], f[1:])}
    return tasks


def resp_hists(lines):
    """The daemon's response-time histograms at stop: {task: [(upper edge us, jobs), ...]}."""
    out = {}
    for line in lines:
        m = re.match(r"^<\d>dbw-gatewayd: response histogram (\S+) \(bin upper edge ns:jobs\):(.*)$", line)
        if m:
            out[m.group(1)] = [(int(e), int(c)) for e, c in re.findall(r"(\d+):(\d+)", m.group(2))]
    return out


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--out", required=True)
    ap.add_argument("--hil", required=True)
    a = ap.parse_args()
    out = a.out
    hil = configparser.ConfigParser(inline_comment_prefixes=(";",), interpolation=None)
    hil.read(a.hil)
    h = hil["hil"]
    env = kv_file(os.path.join(out, "run.env"))
    sim = json.load(open(os.path.join(out, "sim.json")))
    try:
        sim_shipped = json.load(open(os.path.join(out, "sim-shipped.json")))
    except (OSError, ValueError):
        sim_shipped = {}
    tm = kv_file(os.path.join(out, "truth-metrics.txt"))
    path = read_csv(os.path.join(out, "path.csv"))
    truth = read_csv(os.path.join(out, "truth.csv"))
    runlog = read_csv(os.path.join(out, "run.csv"))
    # the run log as dbw-console fetched it over DDS (J5's RunLog), when console-driven
    conlog = read_csv(os.path.join(out, "run-console.csv")) if os.path.exists(os.path.join(out, "run-console.csv")) else None
    simcsv = read_csv(os.path.join(out, "sim.csv"))
    gw_lines = open(os.path.join(out, "gw.err"), errors="replace").read().splitlines() \
        if os.path.exists(os.path.join(out, "gw.err")) else []
    plant_err = open(os.path.join(out, "plant.err"), errors="replace").read() \
        if os.path.exists(os.path.join(out, "plant.err")) else ""
    bus, _ = bus_stats(os.path.join(out, "bus.log"))
    tasks = task_stats(gw_lines)

    # ---- mode / event log ------------------------------------------------------------
    events = [re.sub(r"^<\d>", "", l) for l in gw_lines
              if re.match(r"^<[0-5]>", l) and "task statistics" not in l]
    # collapse the repeated GPS gap / back pairs into a count
    gps_gaps = sum(1 for l in events if "GPS fixes missing" in l and "dead reckoning" in l)
    ev_short = []
    for l in events:
        if ("GPS fixes missing" in l or "GPS fixes back" in l) and len(ev_short) > 40:
            continue
        ev_short.append(l)
    modes = re.findall(r"mode ([A-Z_]+)", "\n".join(gw_lines))
    last_mode = modes[-1] if modes else "-"
    # the mode before hil/run's SIGTERM (the SIGTERM's own controlled stop is not the run's end)
    pre = []
    for l in gw_lines:
        if "SIGTERM" in l:
            break
        pre += re.findall(r"mode ([A-Z_]+)", l)
    end_mode = pre[-1] if pre else last_mode
    if env.get("end") == "kill9":
        end_mode = "KILLED"
    fault = re.findall(r"mode SAFE_STOP: fault (\w+)", "\n".join(gw_lines))
    reason = fault[0] if fault else "none"

    # ---- frames rejected --------------------------------------------------------------
    rej = {}
    for node in ("steering", "traction"):
        m = re.search(node + r" engaged \d+, rejected crc (\d+) counter (\d+) dlc (\d+) range (\d+)", plant_err)
        if m:
            rej[node] = dict(zip(("crc", "counter", "dlc", "range"), map(int, m.groups())))
    can_line = next((l for l in gw_lines if "CAN: rx" in l), "")
    m = re.search(r"rx (\d+) frames, tx (\d+) frames, tx dropped (\d+), (?:tx refused \(range\) (\d+), )?"
                  r"bus-off (\d+)", can_line)
    gw_can = ({k: int(v) for k, v in zip(("rx", "tx", "tx_dropped", "tx_refused", "bus_off"), m.groups())
               if v is not None} if m else {})
    auth_gw = next((l.split("dbw-gatewayd: ", 1)[-1] for l in gw_lines if "CAN authentication:" in l), "")
    auth_plant = next((l.split("dbw-plant: ", 1)[-1] for l in plant_err.splitlines()
                       if "dbw-plant: authentication:" in l), "")
    rej_line = next((l for l in gw_lines if "CAN rx rejected:" in l), "")
    gw_rej = {k: int(v) for k, v in re.findall(r"([a-z-]+) (\d+)", rej_line.split("CAN rx rejected:", 1)[1])} \
        if rej_line else None

    # ---- metrics --------------------------------------------------------------------
    def f(k):
        try:
            return float(tm[k])
        except (KeyError, ValueError):
            return None

    # the state when hil/run sent SIGTERM (the daemon's own controlled stop on
    # SIGTERM comes after the run's end): the last truth row before it
    k_end = len(truth.get("t_s", [])) - 1
    sig = env.get("sigterm_at_s")
    if sig and truth.get("t_s"):
        lim = float(sig) - 0.1
        while k_end > 0 and truth["t_s"][k_end] > lim:
            k_end -= 1
    t_last = {k: (v[k_end] if v else None) for k, v in truth.items()}
    engaged_end = int(bool(t_last.get("steer_enabled")) and bool(t_last.get("trac_enabled"))) \
        if truth else None
    speed_end = t_last.get("speed_m_s")
    hilm = {
        "lateral_rms_m": f("lateral_rms_m"), "lateral_max_m": f("lateral_max_m"),
        "heading_rms_rad": f("heading_rms_rad"), "speed_mean_m_s": f("speed_mean_m_s"),
        "path_completed": int(f("completed") or 0), "samples": int(f("samples") or 0),
        "speed_final_m_s": speed_end, "speed_max_m_s": f("speed_max_m_s"),
        "t_engaged_s": f("t_engaged_s"), "t_disengaged_s": f("t_disengaged_s"),
        "steer_reason_final": tm.get("steer_reason_final"),
        "trac_reason_final": tm.get("trac_reason_final"),
        "obstacle_dist_min_m": min(truth["obstacle_dist_m"]) if truth.get("obstacle_dist_m") else None,
    }
    misses = {k: int(v["misses"]) for k, v in tasks.items()}
    expected = {
        "mode": h.get("expect_mode", "IDLE"), "reason": h.get("expect_reason", "none"),
        "engaged": int(h.get("expect_engaged", "0")), "stopped": int(h.get("expect_stopped", "1")),
        "log": h.get("expect_log", ""),
    }
    got = {"mode": end_mode, "reason": reason, "engaged": engaged_end,
           "stopped": int(speed_end is not None and speed_end < 0.05),
           "log": bool(expected["log"]) and any(re.search(expected["log"], l) for l in gw_lines)}
    checks = {
        "mode": got["mode"] == expected["mode"],
        "reason": re.fullmatch(expected["reason"], got["reason"]) is not None,
        "engaged": got["engaged"] == expected["engaged"],
        "stopped": got["stopped"] == expected["stopped"] or not expected["stopped"],
        "log": got["log"] or not expected["log"],
    }
    end_ok = all(checks.values())
    metrics = {
        "scenario": env.get("scenario"), "sim_scenario": env.get("sim"), "plant_scenario": env.get("plant"),
        "drive": env.get("drive"),
        "secoc": env.get("secoc") == "1",
        "secoc_gateway": auth_gw or None, "secoc_plcs": auth_plant or None,
        "drive_note": ("the run was driven by dbw-console over DDS (secure): path load, speed, start, "
                       "stop, log fetch" if env.get("drive") == "console" else
                       "the run was started by the daemon's [run] autostart, not through dbw-console: "
                       + (env.get("drive_why") or "reason not recorded")),
        "run_log_console_samples": (len(next(iter(conlog.values()))) if conlog else 0) if conlog is not None else None,
        "in_vm": env.get("in_vm") == "1", "end": env.get("end"), "elapsed_s": float(env.get("elapsed_s", 0)),
        "attempts": int(env.get("attempts", "1")), "retried_faults": env.get("retried_faults", ""),
        "hil": hilm, "sim": sim, "sim_as_shipped": sim_shipped,
        "bus": bus, "bitrate_bit_s": CAN_BITRATE,
        "frames_rejected_by_plcs": rej, "frames_rejected_by_daemon": gw_rej, "daemon_can": gw_can,
        "deadline_misses": misses, "tasks_us": tasks,
        "gps_gaps_dead_reckoned": gps_gaps,
        "mode_log": [l for l in events if "mode " in l],
        "end_state": {"expected": expected, "got": got, "checks": checks, "ok": end_ok},
    }
    json.dump(metrics, open(os.path.join(out, "metrics.json"), "w"), indent=1)

    # ---- plots ----------------------------------------------------------------------
    pngs = []

    def save(fig, name, title):
        fig.tight_layout()
        fig.savefig(os.path.join(out, name), dpi=80)
        plt.close(fig)
        pngs.append((name, title))

    if path:
        fig, ax = plt.subplots(figsize=(7, 4.5))
        ax.plot(path["x"], path["y"], "k--", lw=1, label="path")
        if simcsv.get("x_m"):
            ax.plot(simcsv["x_m"], simcsv["y_m"], "b-", lw=0.8, alpha=0.6, label="dbw-sim")
        if truth:
            ax.plot(truth["x_m"], truth["y_m"], "r-", lw=1.2, label="HIL (dbw-plant truth)")
        ax.set_xlabel("x [m]"); ax.set_ylabel("y [m]"); ax.axis("equal"); ax.grid(alpha=0.3)
        ax.legend(loc="best", fontsize=8)
        ax.set_title(f"{env.get('scenario')}: path and driven trajectory")
        save(fig, "xy.png", "Path and driven trajectory (xy plane, like the paper's Fig. 5-7)")
    if runlog.get("t_s"):
        t = runlog["t_s"]
        fig, axs = plt.subplots(4, 1, figsize=(7, 8), sharex=True)
        axs[0].plot(t, runlog["lateral_err_m"], "r-", lw=1, label="HIL (daemon's estimate)")
        axs[1].plot(t, runlog["heading_err_rad"], "r-", lw=1, label="HIL")
        axs[2].plot(t, runlog["steer_cmd_rad"], "b-", lw=1, label="commanded")
        axs[2].plot(t, runlog["steer_rad"], "r-", lw=1, label="actual (PLC report)")
        axs[3].plot(t, runlog["speed_m_s"], "r-", lw=1, label="HIL")
        if simcsv.get("t_s"):
            ts0 = t[0]
            st = [x + ts0 for x in simcsv["t_s"]]
            for ax, k in ((axs[0], "lateral_err_m"), (axs[1], "heading_err_rad"), (axs[3], "speed_m_s")):
                if simcsv.get(k):
                    ax.plot(st, simcsv[k], "b-", lw=0.7, alpha=0.6, label="dbw-sim (shifted to the start)")
        for ax, yl in zip(axs, ("lateral error [m]", "heading error [rad]", "steering [rad]", "speed [m/s]")):
            ax.set_ylabel(yl); ax.grid(alpha=0.3); ax.legend(fontsize=7, loc="best")
        axs[-1].set_xlabel("t [s] (daemon clock from its start)")
        save(fig, "time.png", "Lateral error, heading error, steering commanded and actual, speed over time (J5 run log)")
    if tasks:
        names = [k for k in tasks]
        fig, ax = plt.subplots(figsize=(7, 3.5))
        x = range(len(names))
        for off, k, c in ((-0.27, "resp_p50", "g"), (0, "resp_p99", "orange"), (0.27, "resp_max", "r")):
            ax.bar([i + off for i in x], [tasks[n][k] / 1000 for n in names], width=0.27, color=c, label=k)
        ax.plot(list(x), [tasks[n]["deadline"] / 1000 for n in names], "k_", ms=20, mew=2, label="deadline")
        ax.set_yscale("log"); ax.set_xticks(list(x)); ax.set_xticklabels(names, fontsize=8)
        ax.set_ylabel("response time [ms]"); ax.legend(fontsize=7); ax.grid(alpha=0.3, axis="y")
        save(fig, "tasks.png", "Per-task response time p50/p99/max against the deadline")
    hists = resp_hists(gw_lines)
    if hists:
        names = list(hists)
        cols = 3
        rows_n = (len(names) + cols - 1) // cols
        fig, axs = plt.subplots(rows_n, cols, figsize=(9, 2.2 * rows_n), squeeze=False)
        for k, name in enumerate(names):
            ax = axs[k // cols][k % cols]
            # the last bin (beyond 34 s, upper edge INT64_MAX) is drawn at 34 s
            edges = [min(e, 1 << 35) for e, _ in hists[name]]  # ns
            counts = [c for _, c in hists[name]]
            # log-linear bins (dbw_sched_stats.h): 16 per power of two, so a bin whose upper
            # edge e lies in (2^k, 2^(k+1)] is 2^k / 16 wide (1 ns below 16 ns)
            widths = [max(1, (1 << (max(e - 1, 1).bit_length() - 1)) // 16) for e in edges]
            ax.bar([(e - w) / 1e6 for e, w in zip(edges, widths)], counts, width=[w / 1e6 for w in widths],
                   align="edge", color="tab:blue")
            dl = tasks.get(name, {}).get("deadline")  # us
            if dl:
                ax.axvline(dl / 1000, color="r", lw=1, label="deadline")
                ax.legend(fontsize=6)
            ax.set_xscale("log"); ax.set_yscale("log")
            ax.set_title(f"{name} ({sum(counts)} jobs)", fontsize=8)
            ax.tick_params(labelsize=6)
            ax.set_xlabel("response [ms]", fontsize=6)
        for k in range(len(names), rows_n * cols):
            axs[k // cols][k % cols].axis("off")
        fig.tight_layout()
        save(fig, "tasks-hist.png", "Histogram of each task's response time (the daemon's own bins: 16 per power "
                                    "of two; red: the deadline)")

    # ---- report ---------------------------------------------------------------------
    def fmt(v, nd=4):
        return "-" if v is None else (f"{v:.{nd}f}" if isinstance(v, float) else str(v))

    rows = [
        ("lateral RMS [m]", hilm["lateral_rms_m"], sim.get("lateral_rms_m")),
        ("lateral max [m]", hilm["lateral_max_m"], sim.get("lateral_max_m")),
        ("heading RMS [rad]", hilm["heading_rms_rad"], sim.get("heading_rms_rad")),
        ("mean speed [m/s]", hilm["speed_mean_m_s"], sim.get("speed_m_s")),
        ("path completed", hilm["path_completed"], sim.get("path_completed")),
    ]
    table = ["| metric | HIL | dbw-sim |", "|---|---|---|"] + \
        [f"| {n} | {fmt(a)} | {fmt(b)} |" for n, a, b in rows]
    md = [f"# HIL run {env.get('scenario')}", "",
          f"Scenario `{a.hil}` (dbw-sim `{env.get('sim')}`, dbw-plant `{env.get('plant')}`); "
          f"{'inside hil/vm (QEMU TCG, no timing guarantee)' if env.get('in_vm') == '1' else 'native vcan'}; "
          f"run ended by: {env.get('end')} after {env.get('elapsed_s')} s.", "",
          f"**Controller:** `{sim.get('controller', '?')}`"
          f"{' + cascade' if sim.get('cascade') else ''} (the sim scenario's [control], given to the daemon).", "",
          f"**Drive:** {metrics['drive_note']}" + (
              f"; run log fetched over DDS: {metrics['run_log_console_samples']} samples (run-console.csv)"
              if metrics['run_log_console_samples'] is not None else "") + ".", "",
          "## Metrics", "",
          "HIL metrics from dbw-plant's ground truth with the control library's projection "
          "(dbw-truth-metrics: from both PLCs engaged to the path's end or a disengage); dbw-sim's on the "
          "same scenario started like the HIL run (at rest: `--set initial.speed_m_s=0`; true state, no noise, no CAN; "
          f"as shipped, rolling at the set speed from t = 0: lateral RMS {fmt(sim_shipped.get('lateral_rms_m'))} m).", "",
          f"Attempts: {env.get('attempts', '1')}" + (f" (earlier attempts ended in SAFE_STOP {env.get('retried_faults')}: "
          "a TCG VM stall trips the PLC watchdogs; their logs are attemptN.gw.err)" if env.get('retried_faults') else "") + ".",
          ""] + table + [
          "", "## End state", "",
          f"Expected: mode {expected['mode']}, reason {expected['reason']}, PLCs engaged {expected['engaged']}, "
          f"stopped {expected['stopped']}, log line /{expected['log']}/.", "",
          f"Got: mode {got['mode']}, reason {got['reason']}, PLCs engaged {got['engaged']}, "
          f"final speed {fmt(speed_end, 3)} m/s, log line {'found' if got['log'] else 'missing'}: "
          f"**{'as documented' if end_ok else 'NOT as documented'}**.", "",
          "## Bus", "",
          f"{bus.get('frames', 0)} frames over {bus.get('duration_s', 0)} s (candump -L of the whole bus). "
          f"Load against {CAN_BITRATE // 1000} kbit/s: {fmt(bus.get('load_unstuffed'))} without stuffing, "
          f"{fmt(bus.get('load_worst_stuffing'))} with worst-case stuffing (Davis et al. 2007 bound); "
          "vcan has no bit timing, so this is the load these frames would put on a 500 kbit/s bus.", "",
          "Frames per ID: " + ", ".join(f"0x{k} {v}" for k, v in bus.get("frames_per_id", {}).items()), "",
          "## Frames rejected, deadline misses", "",
          "Rejected by the PLCs (dbw-plant, the daemon's commands): " +
          "; ".join(f"{n} crc {r['crc']} counter {r['counter']} dlc {r['dlc']} range {r['range']}"
                    for n, r in rej.items()) + ". "
          + ("Rejected by the daemon on receive: " + ", ".join(f"{k} {v}" for k, v in gw_rej.items())
             if gw_rej is not None else "Rejected by the daemon on receive: not in its log") +
          f" (rx {gw_can.get('rx', '-')}, tx {gw_can.get('tx', '-')}, tx dropped {gw_can.get('tx_dropped', '-')}, "
          f"tx refused (range) {gw_can.get('tx_refused', '-')}, "
          f"bus-off {gw_can.get('bus_off', '-')}). tests/hil/check_run.sh checks every frame of bus.log.", "",
          "Message authentication (README \"Message authentication\"): " +
          (f"{auth_gw}; PLCs: {auth_plant}." if env.get("secoc") == "1"
           else "off (the unauthenticated commands; scenario key secoc = true turns it on)."), "",
          "| task | jobs | resp p50 [us] | resp p99 [us] | resp max [us] | deadline [us] | misses |",
          "|---|---|---|---|---|---|---|"] + \
        [f"| {n} | {int(v['jobs'])} | {v['resp_p50']:.0f} | {v['resp_p99']:.0f} | {v['resp_max']:.0f} | "
         f"{v['deadline']:.0f} | {int(v['misses'])} |" for n, v in tasks.items()] + [""]
    for name, title in pngs:
        md += [f"### {title}", "", f"![{title}]({name})", ""]
    hev = open(os.path.join(out, "events.txt")).read().splitlines() \
        if os.path.exists(os.path.join(out, "events.txt")) else []
    md += ["## Mode and event log", "", "hil/run (seconds from the plant's start):", "", "```"] + hev + ["```", "",
           "dbw-gatewayd:", "", f"({gps_gaps} GPS gaps bridged by dead reckoning in all.)", "", "```"] + \
        ev_short[:80] + ["```", ""]
    open(os.path.join(out, "report.md"), "w").write("\n".join(md))

    print("\n".join(table))
    print(f"| bus load (500 kbit/s, unstuffed / worst stuffing) | {fmt(bus.get('load_unstuffed'))} / "
          f"{fmt(bus.get('load_worst_stuffing'))} | - |")
    print(f"| deadline misses (all tasks) | {sum(misses.values())} | - |")
    print(f"end state: {got['mode']} (reason {got['reason']}): {'as documented' if end_ok else 'NOT as documented'}")
    print(f"drive: {env.get('drive')}")
    print(f"controller: {sim.get('controller', '?')}{' + cascade' if sim.get('cascade') else ''}")
    print(f"report: {os.path.join(out, 'report.md')}")
    return 0 if end_ok else 1


if __name__ == "__main__":
    sys.exit(main())
