#!/usr/bin/env python3
"""tools/soak.py: the fault soak (make soak; README "Fault soak (make soak)").

Runs inside hil/vm (one boot, real vcan0): back to back, for SOAK_S seconds
(default 600), one HIL run after another of dbw-gatewayd + dbw-plant, each with
one fault drawn from hil/soak/faults.ini (a shuffled round of every fault, then
the next round), injected a random delay after RUNNING. The daemon and the
plant are started fresh for each run (a SAFE_STOP is latched until the daemon
restarts, and the car goes back to the start). Random but reproducible: every
draw comes from SOAK_SEED (printed; default: drawn from the OS).

Per run it checks: the documented end state (mode, reason, PLCs, car) within
the fault's bound (time to safe state from the plant's ground truth); that the
fault was detected as documented; that every mode change the daemon logged
reached a `dbw-console events --follow` (and that its event sequence numbers
have no gap); that the daemon's VmRSS did not grow past the threshold. A run
that missed its state with a timeout-type fault tied to a VM stall
(tests/hil/stall.sh) is counted as "stall", not as a pass.

Writes build/soak/: runs.jsonl (one JSON object per run), table.md (the
table, also printed), runs/NNN-FAULT/ (the files of every run that did not end
as documented). Exit 0 when every run ended as documented with no event lost
and the RSS within bounds, 1 otherwise, 2 on bad usage or set-up.

Environment: SOAK_S, SOAK_SEED, SOAK_FAULTS (comma list: only these faults),
BUILD (default build), DBW_HIL_DOMAIN (default 42).
"""
import configparser
import json
import math
import os
import random
import re
import shutil
import signal
import statistics
import subprocess
import sys
import time

TOP = os.path.abspath(os.path.join(os.path.dirname(__file__), ".."))
os.chdir(TOP)
BUILD = os.environ.get("BUILD", "build")
BIN = os.path.join(BUILD, "bin")
IF = "vcan0"
CFG = "hil/gateway-vcan.ini"
VEH = "src/control/params/minibaja.ini"
PLANT_BASE = "hil/gateway/plant-exp2.ini"
FAULTS = "hil/soak/faults.ini"
OUT = os.path.join(BUILD, "soak")
SEC = os.path.join(TOP, BUILD, "security")
DOM = os.environ.get("DBW_HIL_DOMAIN", "42")
LEASE = "3"
# The operator bridge runs WITHOUT DDS Security by default: on the shared 2-core host the
# TCG VM took longer than a run to authenticate each new console, or refused it ("Remote
# secure participant ... not allowed") and did not retry within the run, so the event
# check would measure the handshake, not the events. The secure path is what
# tests/hil/test_operator*.sh test; SOAK_SECURE=1 runs the soak with it.
SECURE = os.environ.get("SOAK_SECURE", "0") == "1"
# where the run's live files go: a tmpfs in the VM (the build tree is 9p, slow)
LIVE = "/tmp/dbw-soak"

# the plant's first STEERING_REPORT comes one report period (10 ms) after its t = 0
REPORT_PERIOD_S = 0.010
PATH_FILE = "hil/paths/exp2-s-path.csv"   # hil/gateway-vcan.ini [path] file
TRIGGER_RADIUS_M = 1.0     # dbw-plant [events] trigger_radius_m (its default)
START_WAIT_S = 60.0        # daemon start to RUNNING (secure DDS start-up in TCG is slow)
STOP_WAIT_S = 30.0         # SIGTERM to exit (a controlled stop from 1 m/s first)
EVENT_SETTLE_S = 30.0      # at most this long for the console to match and get the last events
STANDSTILL_M_S = 0.05


def die(msg, rc=2):
    print(f"soak: {msg}", file=sys.stderr)
    sys.exit(rc)


def rng_range(rng, spec):
    """'a-b' -> uniform draw; 'a' -> a"""
    spec = str(spec).strip()
    m = re.fullmatch(r"([0-9.]+)\s*-\s*([0-9.]+)", spec)
    if m:
        return rng.uniform(float(m.group(1)), float(m.group(2)))
    return float(spec)


def load_faults(path):
    cp = configparser.ConfigParser(inline_comment_prefixes=(";",), comment_prefixes=(";", "#"))
    if not cp.read(path):
        die(f"{path}: cannot read")
    soak = cp["soak"] if cp.has_section("soak") else {}
    faults = {}
    need = {"inject", "duration_s", "end", "mode", "reason", "detect"}
    for name in cp.sections():
        if name == "soak":
            continue
        f = dict(cp[name])
        miss = need - set(f)
        if miss:
            die(f"{path}: [{name}] lacks {', '.join(sorted(miss))}")
        if f["end"] not in ("safe", "drive"):
            die(f"{path}: [{name}] end = {f['end']}: must be safe or drive")
        if f["end"] == "safe" and "bound_s" not in f:
            die(f"{path}: [{name}] end = safe needs bound_s")
        if f["end"] == "drive" and "window_s" not in f:
            die(f"{path}: [{name}] end = drive needs window_s")
        if f["inject"] not in ("gps_dropout", "compass_stuck", "corrupt", "flood", "stress", "kill", "console"):
            die(f"{path}: [{name}] inject = {f['inject']}: unknown")
        faults[name] = f
    return faults, dict(soak)


def epoch():
    return time.time()


LIVE_PROCS = []   # every Proc started (killed by pid if a run fails with a soak error)


class Proc:
    """a child process with its output in files"""

    def __init__(self, argv, out, err=None, env=None):
        self.argv = argv
        self.fo = open(out, "w")
        self.fe = open(err, "w") if err else subprocess.STDOUT
        self.p = subprocess.Popen(argv, stdout=self.fo, stderr=self.fe, stdin=subprocess.DEVNULL, env=env)
        self.pid = self.p.pid
        LIVE_PROCS.append(self)

    def alive(self):
        return self.p.poll() is None

    def send(self, sig):
        if self.alive():
            try:
                self.p.send_signal(sig)
            except ProcessLookupError:
                pass

    def wait(self, timeout):
        try:
            return self.p.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            return None

    def stop(self, sig=signal.SIGTERM, timeout=5.0):
        self.send(sig)
        rc = self.wait(timeout)
        if rc is None:
            self.send(signal.SIGKILL)
            rc = self.wait(5.0)
        self.close()
        return rc

    def close(self):
        for f in (self.fo, self.fe):
            if f not in (None, subprocess.STDOUT) and not f.closed:
                f.close()


def vmrss_kb(pid):
    try:
        with open(f"/proc/{pid}/status") as f:
            for line in f:
                if line.startswith("VmRSS:"):
                    return int(line.split()[1])
    except OSError:
        return None
    return None


def read(path):
    try:
        with open(path, errors="replace") as f:
            return f.read()
    except OSError:
        return ""


MODE_RE = re.compile(r"^<\d>dbw-gatewayd: (mode [A-Z_]+: .*)$")
EVENT_RE = re.compile(r"^\S+ #(\d+) (\S+)\s+kind (\d+) \(([^)]*)\): (.*)$")


def mode_lines(gw_text):
    """the daemon's mode changes before the soak's SIGTERM, in order"""
    out = []
    for line in gw_text.splitlines():
        if "SIGTERM: stopping the vehicle" in line:
            break
        m = MODE_RE.match(line)
        if m:
            out.append(m.group(1))
    return out


def last_mode(gw_text):
    ml = mode_lines(gw_text)
    if not ml:
        return "-", "none"
    m = re.match(r"mode ([A-Z_]+): (.*)", ml[-1])
    mode, why = m.group(1), m.group(2)
    r = re.search(r"mode SAFE_STOP: fault ([a-z_]+)", "\n".join(ml))
    return mode, (r.group(1) if r else "none")


def events_of(text):
    return [(int(m.group(1)), m.group(5)) for m in map(EVENT_RE.match, text.splitlines()) if m]


def events_lost(gw_text, ev_text):
    """(lost, logged, received, gaps): mode lines of the log missing from the events,
    and missing sequence numbers among those received"""
    logged = mode_lines(gw_text)
    ev = events_of(ev_text)
    got = [r for _, r in ev]
    lost = 0
    pool = list(got)
    for line in logged:
        want = line[:255]
        if want in pool:
            pool.remove(want)
        else:
            lost += 1
    seqs = sorted({s for s, _ in ev})
    gaps = (seqs[-1] - len(seqs)) if seqs else 0  # seq starts at 1
    return lost, len(logged), len(ev), gaps


def truth_rows(path):
    rows = []
    try:
        with open(path) as f:
            hdr = f.readline().strip().split(",")
            ix = {k: i for i, k in enumerate(hdr)}
            for line in f:
                p = line.strip().split(",")
                if len(p) != len(hdr):
                    continue
                try:
                    rows.append((float(p[ix["t_s"]]), float(p[ix["speed_m_s"]]), int(float(p[ix["steer_enabled"]])),
                                 int(float(p[ix["trac_enabled"]])), int(float(p[ix["steer_reason"]])),
                                 int(float(p[ix["trac_reason"]]))))
                except (ValueError, KeyError):
                    continue
    except OSError:
        pass
    return rows


def truth_at(rows, t):
    last = None
    for r in rows:
        if r[0] > t:
            break
        last = r
    return last


def time_to_safe(rows, t_inj):
    """first plant time >= t_inj at which the car is at rest with both PLCs disengaged
    and stays so to the end of the truth; minus t_inj"""
    cand = None
    for r in rows:
        if r[0] < t_inj:
            continue
        safe = abs(r[1]) < STANDSTILL_M_S and r[2] == 0 and r[3] == 0
        if safe and cand is None:
            cand = r[0]
        elif not safe:
            cand = None
    return None if cand is None else cand - t_inj


def first_disengage(rows, t_inj):
    """(t, steer_reason, trac_reason) of the first row after t_inj with both PLCs disengaged"""
    for r in rows:
        if r[0] >= t_inj and r[2] == 0 and r[3] == 0:
            return r
    return None


def plant_t0_epoch(buslog):
    """epoch of the plant's t = 0: its first STEERING_REPORT minus one report period"""
    try:
        with open(buslog) as f:
            for line in f:
                p = line.split()
                if len(p) >= 3 and p[2].startswith("200#"):
                    return float(p[0].strip("()")) - REPORT_PERIOD_S
    except OSError:
        pass
    return None


def plant_rejects(plant_err):
    tot = 0
    for node in ("steering", "traction"):
        m = re.search(rf"dbw-plant: {node} engaged \d+, rejected crc (\d+) counter (\d+) dlc (\d+) range (\d+)",
                      plant_err)
        if m:
            tot += sum(int(x) for x in m.groups())
    return tot


# PLCs that consume each command ID (dbw_plant_on_frame): a reject is counted by each
CONSUMERS = {"010": 2, "011": 2, "100": 1, "101": 1, "102": 1}


def stall_tied(buslog):
    r = subprocess.run(["sh", "-c", '. tests/hil/stall.sh; stall_tied "$1"', "sh", buslog],
                       capture_output=True, text=True)
    return r.returncode == 0, r.stdout.strip()


class Daemon:
    def __init__(self, d, tag, run_log, want_watch=False):
        self.d, self.tag = d, tag
        self.err = os.path.join(d, f"{tag}.err")
        # DDS Security off (SOAK_SECURE=1: on, with the test PKI): see SECURE above
        dds = ["--set", f"dds.domain={DOM}", "--set", f"dds.lease={LEASE}", "--set", "dds.lost_console=stop"]
        if SECURE:
            dds += ["--set", f"dds.identity_ca={SEC}/ca.pem", "--set", f"dds.permissions_ca={SEC}/ca.pem",
                    "--set", f"dds.governance={SEC}/governance.p7s",
                    "--set", f"dds.identity_cert={SEC}/vehicle/cert.pem",
                    "--set", f"dds.private_key={SEC}/vehicle/key.pem",
                    "--set", f"dds.permissions={SEC}/vehicle/permissions.p7s"]
        else:
            dds += ["--set", "dds.security=false"]
        # dds.enabled last: the [dds] keys it needs are checked when it is set
        dds += ["--set", "dds.enabled=true"]
        self.t_start = epoch()
        self.p = Proc([f"{BIN}/dbw-gatewayd", "--config", CFG, "--set", f"run.run_log={run_log}"] + dds,
                      os.devnull, self.err)
        self.follower = None    # dbw-console events --follow, once the bridge is up
        self.followers = []     # every one started (a new one when one exits early)
        self.want_watch = want_watch
        self.watch = None       # dbw-console watch (the console the console_loss fault kills)
        self.t_watch = None     # its first telemetry line
        self.modes = []         # (epoch first seen, mode line)
        self.rss = []           # (epoch, kB)
        self.t_running = None
        self.t_follow = None    # the follower's first event
        self.killed_at = None
        self.hung = False       # no exit after the SIGTERM

    def text(self):
        return read(self.err)

    def poll(self):
        now = epoch()
        if self.p.alive():
            kb = vmrss_kb(self.pid)
            if kb is not None:
                self.rss.append((now, kb))
        text = self.text()
        if (self.follower is not None and not self.follower.alive() and self.p.alive()
                and len(self.followers) < 20):
            # `events --follow` exits when it declares the vehicle lost (the daemon's
            # SCHED_OTHER operator thread did not assert its 3 s lease: measured in the
            # starved VM); the events are transient local, so a new one gets them all
            self.follower.close()
            self.start_follower()
        if self.follower is None and "operator bridge up" in text:
            # consoles start once the bridge is up: a console that announces itself
            # while the vehicle's secure participant starts is refused ("Remote
            # secure participant ... not allowed") and not retried for a long time
            self.start_consoles()
        ml = mode_lines(text)
        for line in ml[len(self.modes):]:
            self.modes.append((now, line))
        if self.t_running is None and any(l.startswith("mode RUNNING") for _, l in self.modes):
            self.t_running = now
        if self.follower and self.t_follow is None and events_of(self.events_text()):
            self.t_follow = now
        if self.watch and self.t_watch is None and "| seq " in read(self.watch.fo.name):
            self.t_watch = now

    def start_follower(self):
        k = len(self.followers)
        sfx = "" if k == 0 else f".{k}"
        self.follower = Proc(console_argv("--follow", "events"), os.path.join(self.d, f"{self.tag}.events{sfx}"),
                             os.path.join(self.d, f"{self.tag}.events{sfx}.err"))
        self.followers.append(self.follower)

    def start_consoles(self):
        self.start_follower()
        if self.want_watch:
            self.watch = Proc(console_argv("watch"), os.path.join(self.d, f"{self.tag}.watch"))

    def events_text(self):
        """what the events consoles received: the last one that received anything (each
        new one gets the whole transient-local history)"""
        texts = [read(f.fo.name) for f in self.followers]
        got = [t for t in texts if events_of(t)]
        return got[-1] if got else ""

    def stopped(self):
        """a stop or SAFE_STOP seen (before the fault: the run is disturbed)"""
        return any(re.match(r"mode (SAFE_STOP|STOPPING)", l) for _, l in self.modes)

    def modes_before(self, t):
        """the mode lines first seen before epoch t"""
        return [l for tt, l in self.modes if tt < t]

    @property
    def pid(self):
        return self.p.pid

    def rss_growth(self):
        """growth from the first sample once RUNNING and the follower matched (+1 s) to
        the last sample before the SIGTERM or the kill"""
        if self.t_running is None or self.t_follow is None:
            return None, None
        t_a = max(self.t_running, self.t_follow) + 1.0
        s = [kb for t, kb in self.rss if t >= t_a]
        if len(s) < 2:
            return None, None
        return max(s) - s[0], s[0]


def console_argv(*args):
    sec = ["--sec-dir", os.path.join(BUILD, "security")] if SECURE else ["--no-security"]
    return [f"{BIN}/dbw-console", "--domain", DOM, "--timeout", "30", "--lease", LEASE, *sec, *args]


def sleep_poll(daemons, seconds, until=None):
    t_end = time.monotonic() + seconds
    while time.monotonic() < t_end:
        for dm in daemons:
            dm.poll()
        if until and until():
            return True
        time.sleep(0.25)
    return False


def path_points():
    """the daemon's path (hil/gateway-vcan.ini [path] file), as (x, y)"""
    pts = []
    with open(PATH_FILE) as f:
        for line in f:
            if line.startswith("#") or not line.strip():
                continue
            p = line.split(",")
            try:
                pts.append((float(p[0]), float(p[1])))
            except (ValueError, IndexError):
                continue    # the header line x,y[,speed]
    return pts


def point_at(pts, s_m):
    """the point of the polyline pts s_m along it"""
    acc = 0.0
    for (x0, y0), (x1, y1) in zip(pts, pts[1:]):
        seg = math.hypot(x1 - x0, y1 - y0)
        if acc + seg >= s_m:
            u = (s_m - acc) / seg
            return x0 + u * (x1 - x0), y0 + u * (y1 - y0)
        acc += seg
    return pts[-1]


def run_one(i, name, f, soak, rng, plant_rt, pts):
    d = os.path.join(LIVE, f"{i:03d}-{name}")
    shutil.rmtree(d, ignore_errors=True)
    os.makedirs(d)
    inj = f["inject"]
    delay = rng_range(rng, soak.get("delay_s", "2-8"))
    dur = rng_range(rng, f["duration_s"])
    seed = rng.randrange(1, 2**31)
    res = {"run": i, "fault": name, "inject": inj, "delay_s": round(delay, 2), "duration_s": round(dur, 2),
           "seed": seed}
    # the plant's scenario: exp2's start, plus the plant-side fault where the car is
    # about delay_s into the run (from rest at 1 m/s^2 to 1 m/s: s = delay + 0.5 m)
    trig = None
    with open(PLANT_BASE) as fb, open(os.path.join(d, "plant.ini"), "w") as fp:
        fp.write(fb.read())
        if inj in ("gps_dropout", "compass_stuck"):
            trig = point_at(pts, delay + 0.5)
            res["at_xy_m"] = [round(trig[0], 3), round(trig[1], 3)]
            fp.write(f"\n[events]\ntrigger_radius_m = {TRIGGER_RADIUS_M}\n"
                     f"\n[event1]\ntype = {inj}\ntrigger = position\nat_x_m = {trig[0]:.4f}\n"
                     f"at_y_m = {trig[1]:.4f}\nduration_s = {dur:.3f}\n")
    bus = os.path.join(d, "bus.log")
    cd = Proc(["candump", "-L", "-d", "-r", "8388608", f"{IF},010:7FF,011:7FF,100:7FF,102:7FF,200:7FF,210:7FF,700:7FF"],
              bus, os.path.join(d, "candump.err"))
    pl = Proc(plant_rt + [f"{BIN}/dbw-plant", "--can", IF, "--vehicle", VEH, "--scenario",
                          os.path.join(d, "plant.ini"), "--seed", str(seed % 1000000),
                          "--truth", os.path.join(d, "truth.csv")],
              os.path.join(d, "plant.out"), os.path.join(d, "plant.err"))
    time.sleep(0.3)
    gw = Daemon(d, "gw", os.path.join(d, "run.csv"), want_watch=(inj == "console"))
    daemons = [gw]
    extra = []   # helper processes to stop at the end
    # until RUNNING (the daemon's DDS start-up, the handshake)
    sleep_poll(daemons, START_WAIT_S, lambda: gw.t_running is not None or not gw.p.alive() or gw.stopped())
    if inj == "console" and gw.t_running is not None:
        # the console to lose must be matched (telemetry shown) first
        sleep_poll(daemons, START_WAIT_S, lambda: gw.t_watch is not None or gw.stopped())
        res["watch_matched"] = gw.t_watch is not None
    res["running"] = gw.t_running is not None
    t_inj_epoch = None
    obs_end = None
    if gw.t_running is not None and not gw.stopped() and res.get("watch_matched") is not False:
        if trig is None:
            sleep_poll(daemons, max(0.0, gw.t_running + delay - epoch()), gw.stopped)
        if trig is None and not gw.stopped():
            t_inj_epoch = epoch()
            if inj == "kill":
                gw.p.send(signal.SIGKILL)
                gw.killed_at = epoch()
                gw.p.wait(5)
            elif inj == "console":
                gw.watch.send(signal.SIGKILL)
                gw.watch.wait(5)
            elif inj == "flood":
                extra.append(Proc(["timeout", f"{dur:.2f}", "cangen", IF, "-g", "0", "-I", "050", "-L", "8",
                                   "-D", "i", "-p", "1"], os.devnull))
            elif inj == "stress":
                extra.append(Proc(["stress-ng", "--cpu", "2", "--timeout", f"{dur:.2f}s", "--quiet"],
                                  os.path.join(d, "stress.out")))
            elif inj == "corrupt":
                extra.append(Proc([sys.executable, "hil/soak/inject_corrupt.py", IF, "--rate", f["rate"],
                                   "--duration", f"{dur:.2f}", "--seed", str(seed),
                                   "--log", os.path.join(d, "inject.log")], os.path.join(d, "inject.out")))
        elif trig is not None:
            # the plant's fault, where the car reaches the point: wait for that (bounded)
            def reached():
                r = truth_tail(os.path.join(d, "truth.csv"))
                return r is not None and math.hypot(r[0] - trig[0], r[1] - trig[1]) <= TRIGGER_RADIUS_M
            if sleep_poll(daemons, delay + 20.0, lambda: reached() or gw.stopped()) and not gw.stopped():
                t_inj_epoch = epoch()   # refined from the truth below
    if t_inj_epoch is not None:
        # observe: to the bound (+1 s to see it settle) or through the window
        span = float(f["bound_s"]) + 1.0 if f["end"] == "safe" else float(f["window_s"])
        sleep_poll(daemons, span)
        obs_end = epoch()
        if inj == "kill":
            # the daemon started again: it must engage again (autostart) in time
            gw2 = Daemon(d, "gw2", os.path.join(d, "run2.csv"))
            daemons.append(gw2)
            t_re = epoch()
            rb = float(f.get("restart_bound_s", "15"))
            sleep_poll(daemons, rb, lambda: gw2.t_running is not None or not gw2.p.alive())
            res["restart_running_s"] = None if gw2.t_running is None else round(gw2.t_running - t_re, 2)
            sleep_poll(daemons, 1.0)
    # let the last events reach the followers, then stop everything
    # (the events are transient local, keep last 64: a console that matches late gets them all)
    sleep_poll(daemons, EVENT_SETTLE_S,
               lambda: all(dm.t_follow is not None and events_lost(dm.text(), dm.events_text())[0] == 0
                           for dm in daemons if dm.p.alive()))
    for p in extra:
        p.stop(signal.SIGTERM, 5)
    for dm in daemons:
        if dm.p.alive():
            dm.p.send(signal.SIGTERM)
    for dm in daemons:
        if dm.p.wait(STOP_WAIT_S) is None:
            dm.hung = True
            dm.p.send(signal.SIGKILL)
            dm.p.wait(5)
        dm.p.close()
        for c in dm.followers + [dm.watch]:
            if c:
                c.stop(signal.SIGTERM, 3)
    pl.stop(signal.SIGTERM, 10)
    cd.stop(signal.SIGTERM, 3)
    return analyse(d, i, name, f, soak, res, gw, daemons, trig, t_inj_epoch, obs_end)


def truth_tail(path):
    """(x, y) of the truth's last complete row, or None"""
    try:
        with open(path, "rb") as fh:
            fh.seek(0, 2)
            n = fh.tell()
            fh.seek(max(0, n - 4096))
            lines = fh.read().decode(errors="replace").splitlines()
    except OSError:
        return None
    for line in reversed(lines[:-1]):
        p = line.split(",")
        try:
            return float(p[1]), float(p[2])
        except (ValueError, IndexError):
            continue
    return None


def truth_xy_reach(path, trig):
    """plant time of the first truth row within the trigger radius of trig"""
    try:
        with open(path) as fh:
            fh.readline()
            for line in fh:
                p = line.split(",")
                try:
                    if math.hypot(float(p[1]) - trig[0], float(p[2]) - trig[1]) <= TRIGGER_RADIUS_M:
                        return float(p[0])
                except (ValueError, IndexError):
                    continue
    except OSError:
        pass
    return None


def analyse(d, i, name, f, soak, res, gw, daemons, trig, t_inj_epoch, obs_end):
    inj = f["inject"]
    bus = os.path.join(d, "bus.log")
    t0 = plant_t0_epoch(bus)
    rows = truth_rows(os.path.join(d, "truth.csv"))
    gw_text = gw.text()
    mode, reason = last_mode(gw_text)
    if inj == "kill" and gw.killed_at:
        mode = "KILLED"
    res.update(mode=mode, reason=reason)
    # pre: why the fault never met a running car (the run is "disturbed": it says
    # nothing about the fault); why: how the fault missed its documented state;
    # hard: events lost, RSS growth, a hung daemon (failures whatever else happened)
    pre, why, hard = [], [], []
    if not res["running"]:
        ml = [l for _, l in gw.modes if l.startswith("mode SAFE_STOP")]
        pre.append(f"no RUNNING within {START_WAIT_S:.0f} s" + (f" ({ml[0]})" if ml else ""))
    if res.get("watch_matched") is False:
        pre.append("the watch console never got telemetry (no console to lose)")
    if res["running"] and t_inj_epoch is None and not pre:
        ml = [l for _, l in gw.modes if re.match(r"mode (SAFE_STOP|STOPPING)", l)]
        pre.append("no injection: " + (f"before it, {ml[0]}" if ml else "the trigger was not reached"))
    t_inj = None
    if trig is not None:
        t_inj = truth_xy_reach(os.path.join(d, "truth.csv"), trig)
        if t_inj is None and res["running"]:
            pre.append("the car never reached the fault's trigger point")
        if t_inj is not None and t0 is not None:
            t_inj_epoch = t0 + t_inj
    elif t0 is not None and t_inj_epoch is not None:
        t_inj = t_inj_epoch - t0
    res["t_inj_s"] = None if t_inj is None else round(t_inj, 3)
    if gw.t_running is not None and t0 is not None:
        res["t_running_s"] = round(gw.t_running - t0, 2)
    if not rows:
        why.append("no truth")
    # a fault before the injection (a VM stall) makes the run say nothing about the fault
    if t_inj_epoch is not None:
        pre_modes = [l for l in gw.modes_before(t_inj_epoch) if re.match(r"mode (SAFE_STOP|STOPPING)", l)]
        if pre_modes:
            pre.append(f"before the injection: {pre_modes[0]}")
        if rows and t_inj is not None:
            r = truth_at(rows, t_inj)
            if r is None or r[2] != 1 or r[3] != 1:
                pre.append("the PLCs were not both engaged at the injection")
    # documented end state
    if mode != f["mode"]:
        why.append(f"mode {mode}, documented {f['mode']}")
    if not re.fullmatch(f["reason"], reason):
        why.append(f"reason {reason}, documented {f['reason']}")
    if rows and t_inj is not None and obs_end is not None and t0 is not None:
        t_obs = obs_end - t0
        at_end = truth_at(rows, t_obs)
        if f["end"] == "safe":
            t_safe = time_to_safe([r for r in rows if r[0] <= t_obs], t_inj)
            res["t_safe_s"] = None if t_safe is None else round(t_safe, 3)
            if t_safe is None:
                why.append("no safe state (at rest, PLCs disengaged) before the observation ended")
            elif t_safe > float(f["bound_s"]):
                why.append(f"safe state after {t_safe:.2f} s > bound {f['bound_s']} s")
        else:
            win = [r for r in rows if t_inj <= r[0] <= t_obs]
            dis = [r for r in win if r[2] == 0 or r[3] == 0]
            vmax = max((r[1] for r in win), default=0.0)
            res["v_end_m_s"] = round(at_end[1], 3) if at_end else None
            if dis:
                why.append(f"a PLC disengaged {dis[0][0] - t_inj:.2f} s after the injection "
                           f"(DISENGAGE_REASON steering {dis[0][4]}, traction {dis[0][5]})")
            if vmax < 0.5:
                why.append(f"the car did not drive on (max {vmax:.2f} m/s)")
    # detected as documented
    det = f["detect"]
    detected = None
    if det.startswith("log:"):
        detected = re.search(det[4:], gw_text) is not None
    elif det.startswith("event:"):
        detected = re.search(det[6:], gw.events_text()) is not None
    elif det.startswith("plc_reasons:"):
        want = {int(x) for x in det.split(":", 1)[1].split(",")}
        r = first_disengage(rows, t_inj) if (rows and t_inj is not None) else None
        detected = r is not None and r[4] in want and r[5] in want
        if r:
            res["plc_reasons"] = f"{r[4]}/{r[5]}"
            res["t_disengage_s"] = round(r[0] - t_inj, 3)
    elif det == "rejects":
        log = read(os.path.join(d, "inject.log"))
        ids = [ln.split()[1] for ln in log.splitlines() if ln and not ln.startswith("#")]
        expect = sum(CONSUMERS.get(x, 0) for x in ids)
        got = plant_rejects(read(os.path.join(d, "plant.err")))
        res.update(injected=len(ids), rejects_expected=expect, rejects=got)
        detected = len(ids) > 0 and got == expect
    res["detected"] = detected
    if detected is False:
        why.append(f"not detected as documented ({det})")
    if inj == "kill" and res.get("restart_running_s") is None:
        why.append(f"the restarted daemon did not reach RUNNING within {f.get('restart_bound_s', '15')} s")
    # events and RSS, per daemon lifetime
    lost = gaps = logged = unmatched = 0
    growth, base = [], []
    for dm in daemons:
        lo, lg, nrx, gp = events_lost(dm.text(), dm.events_text())
        if lg and not nrx:
            # not a loss: nothing to compare (the console never matched the vehicle)
            hard.append(f"{dm.tag}: the events console received nothing in {EVENT_SETTLE_S:.0f} s"
                        + (" (it never started: no bridge)" if dm.follower is None else "")
                        + f": {lg} events not compared")
            unmatched += 1
            continue
        lost += lo
        gaps += gp
        logged += lg
        g, b = dm.rss_growth()
        growth.append(g)
        base.append(b)
        if dm.hung:
            hard.append(f"{dm.tag}: no exit within {STOP_WAIT_S:.0f} s of the SIGTERM (killed)")
    res.update(events_logged=logged, events_lost=lost, event_seq_gaps=gaps, events_uncompared=unmatched,
               rss_kb=base, rss_growth_kb=growth)
    lim = float(soak.get("rss_growth_max_kb", "512"))
    if lost or gaps:
        hard.append(f"{lost} events lost, {gaps} sequence gaps")
    for g in growth:
        if g is not None and g > lim:
            hard.append(f"RSS grew {g} kB > {lim:.0f} kB")
    res["stall"] = ""
    tied, line = (False, "")
    if pre or why:
        tied, line = stall_tied(bus)
        res["stall_check"] = line
    if pre:
        res["outcome"] = "disturbed"
        why = pre + [f"(then: {w})" for w in why[:2]]
    elif why:
        res["outcome"] = "stall" if tied else "bad"
        res["stall"] = line if tied else ""
    else:
        res["outcome"] = "ok"
    res["hard_fail"] = bool(hard)
    res["ok"] = res["outcome"] == "ok" and not hard
    res["why"] = "; ".join(why + hard)
    if not res["ok"]:
        keep = os.path.join(OUT, "runs", f"{i:03d}-{name}")
        shutil.rmtree(keep, ignore_errors=True)
        shutil.copytree(d, keep)
    shutil.rmtree(d, ignore_errors=True)
    return res


def pct(v, q):
    v = sorted(v)
    if not v:
        return None
    k = (len(v) - 1) * q
    lo = int(k)
    hi = min(lo + 1, len(v) - 1)
    return v[lo] + (v[hi] - v[lo]) * (k - lo)


def table(results, faults, seed, soak_s, wall_s):
    lines = []
    lines.append(f"make soak: seed {seed}, SOAK_S {soak_s:.0f}, {len(results)} runs in {wall_s:.0f} s "
                 f"(hil/soak/faults.ini; in hil/vm: {os.environ.get('DBW_IN_VM', '0') == '1'}; "
                 f"DDS Security {'on' if SECURE else 'off'})")
    lines.append("")
    lines.append("| fault | runs | as documented | missed, VM stall tied | missed | disturbed before the fault "
                 "| detected | time to safe state p50 / max (s) | bound (s) | events lost | RSS growth max (kB) |")
    lines.append("| --- | ---: | ---: | ---: | ---: | ---: | ---: | --- | ---: | ---: | ---: |")
    for name, f in faults.items():
        rs_all = [r for r in results if r["fault"] == name]
        if not rs_all:
            continue
        rs = [r for r in rs_all if r["outcome"] != "disturbed"]
        n = {k: sum(1 for r in rs_all if r["outcome"] == k) for k in ("ok", "stall", "bad", "disturbed")}
        dets = [r["detected"] for r in rs if r["detected"] is not None]
        dcol = f"{sum(dets)}/{len(dets)}" if dets else ("n/a" if f["detect"] == "none" else "-")
        ts = [r["t_safe_s"] for r in rs if r.get("t_safe_s") is not None]
        if f["end"] == "safe":
            tcol = f"{pct(ts, 0.5):.2f} / {max(ts):.2f}" if ts else ("none reached" if rs else "-")
            if ts and len(ts) < len(rs):
                tcol += f" ({len(rs) - len(ts)} not reached)"
            bcol = f["bound_s"]
        else:
            tcol = "- (keeps driving)"
            bcol = "-"
        lost = sum(r["events_lost"] + r["event_seq_gaps"] for r in rs_all)
        logged = sum(r["events_logged"] for r in rs_all)
        unc = sum(1 for r in rs_all if r.get("events_uncompared"))
        gr = [g for r in rs_all for g in r["rss_growth_kb"] if g is not None]
        lines.append(f"| {name} | {len(rs)} | {n['ok']} | {n['stall']} | {n['bad']} | {n['disturbed']} | {dcol} | "
                     f"{tcol} | {bcol} | {lost} of {logged}{f' ({unc} runs not compared)' if unc else ''} | "
                     f"{max(gr) if gr else '-'} |")
    lines.append("")
    lines.append("runs: the fault met a running car; disturbed: the car was stopped before the fault came (why: below), "
                 "not counted in runs; events lost: mode changes the daemon logged that the events console "
                 "did not receive (+ sequence gaps), of those compared, over every run (not compared: the console "
                 "never matched the vehicle); RSS growth: the daemon's "
                 "VmRSS from RUNNING to the SIGTERM, per daemon lifetime.")
    bad = [r for r in results if not r["ok"]]
    if bad:
        lines.append("")
        lines.append("Runs not as documented:")
        for r in bad:
            lines.append(f"- run {r['run']} {r['fault']} ({r['outcome']}): {r['why']}"
                         + (f" [VM stall: {r['stall']}]" if r["stall"] else ""))
    return "\n".join(lines) + "\n"


def main():
    soak_s = float(os.environ.get("SOAK_S") or 600)
    seed_env = os.environ.get("SOAK_SEED", "")
    if seed_env:
        if not re.fullmatch(r"[0-9]+", seed_env):
            die(f"SOAK_SEED '{seed_env}': not an unsigned integer")
        seed = int(seed_env)
    else:
        seed = int.from_bytes(os.urandom(4), "little")
    faults, soak = load_faults(FAULTS)
    sel = os.environ.get("SOAK_FAULTS", "")
    if sel:
        want = [s.strip() for s in sel.split(",") if s.strip()]
        unknown = [w for w in want if w not in faults]
        if unknown:
            die(f"SOAK_FAULTS: unknown fault(s) {', '.join(unknown)}; faults: {', '.join(faults)}")
        faults = {k: v for k, v in faults.items() if k in want}
    for b in ("dbw-gatewayd", "dbw-plant", "dbw-console"):
        if not os.access(os.path.join(BIN, b), os.X_OK):
            die(f"{BIN}/{b} not built (make BUILD={BUILD})")
    if SECURE and not os.path.exists(os.path.join(SEC, "vehicle", "permissions.p7s")):
        die(f"no test PKI in {SEC} (make BUILD={BUILD})")
    for c in ("candump", "cangen", "stress-ng"):
        if not shutil.which(c):
            die(f"'{c}' not found: run 'make deps'")
    if subprocess.run(["ip", "link", "show", IF], capture_output=True).returncode != 0:
        die(f"no {IF}: run inside hil/vm (make soak does)")
    os.environ["CYCLONEDDS_URI"] = f"file://{TOP}/hil/dds/loopback.xml"
    os.makedirs(OUT, exist_ok=True)
    shutil.rmtree(os.path.join(OUT, "runs"), ignore_errors=True)
    os.makedirs(LIVE, exist_ok=True)
    plant_rt = []
    if subprocess.run(["sh", "-c", "chrt -f 60 true && taskset -c 0 true"], capture_output=True).returncode == 0:
        plant_rt = ["chrt", "-f", "60", "taskset", "-c", "0"]
    print(f"soak: seed {seed} (SOAK_SEED={seed} repeats it), SOAK_S {soak_s:.0f}, faults: {', '.join(faults)}",
          flush=True)
    rng = random.Random(seed)
    results = []
    t_begin = time.monotonic()
    bag = []
    pts = path_points()
    with open(os.path.join(OUT, "runs.jsonl"), "w") as jl:
        i = 0
        while not results or time.monotonic() - t_begin < soak_s:
            if not bag:
                bag = list(faults)
                rng.shuffle(bag)
            name = bag.pop(0)
            i += 1
            try:
                r = run_one(i, name, faults[name], soak, rng, plant_rt, pts)
            except Exception as e:  # a bug of the soak: said, counted as a failure, next run
                import traceback
                traceback.print_exc()
                r = {"run": i, "fault": name, "outcome": "bad", "hard_fail": True, "ok": False,
                     "why": f"soak error: {type(e).__name__}: {e}", "stall": "", "mode": "-", "reason": "-",
                     "detected": None, "events_logged": 0, "events_lost": 0, "event_seq_gaps": 0,
                     "rss_growth_kb": []}
                for pr in LIVE_PROCS:   # every process this soak started, by its pid
                    if pr.alive():
                        pr.send(signal.SIGKILL)
                        pr.wait(5)
                LIVE_PROCS.clear()
            results.append(r)
            jl.write(json.dumps(r) + "\n")
            jl.flush()
            tl = f"{r['t_safe_s']:.2f} s to safe" if r.get("t_safe_s") is not None else ""
            print(f"soak: run {i:3d} {name:14s} {r['outcome']:9s}{'' if not r['hard_fail'] else ' HARD'} mode {r['mode']} reason {r['reason']}"
                  f" {tl} events {r['events_logged']}/-{r['events_lost']} rss+{r['rss_growth_kb']}"
                  f" [{time.monotonic() - t_begin:.0f} s]" + (f": {r['why']}" if r["why"] else ""), flush=True)
    wall = time.monotonic() - t_begin
    t = table(results, faults, seed, soak_s, wall)
    with open(os.path.join(OUT, "table.md"), "w") as f:
        f.write(t)
    print(t, flush=True)
    bad = [r for r in results if r["outcome"] == "bad" or r["hard_fail"]]
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
