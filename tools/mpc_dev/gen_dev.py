#!/usr/bin/env python3
"""Write the mpc development set: hil/scenarios/dev/*.csv paths and
hil/scenarios/dev-*.ini scenarios (each path at 1 m/s and 2.77 m/s, dynamic
plant, Mini-Baja drive unchanged). A tuning set for ctl_pmpc, not the
official suite (hil/track, another branch)."""
import math, os, sys

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
SC = os.path.join(ROOT, "hil", "scenarios")
DEV = os.path.join(SC, "dev")
SP = 0.25  # waypoint spacing, m


class P:
    def __init__(self, x=0.0, y=0.0, h=0.0):
        self.x, self.y, self.h = x, y, h
        self.pts = [(x, y)]

    def line(self, l):
        n = max(1, int(math.ceil(l / SP)))
        for i in range(1, n + 1):
            self.pts.append((self.x + math.cos(self.h) * l * i / n, self.y + math.sin(self.h) * l * i / n))
        self.x, self.y = self.pts[-1]
        return self

    def arc(self, r, ang):  # ang > 0 left
        n = max(4, int(math.ceil(abs(ang) * r / SP)))
        sg = 1 if ang > 0 else -1
        cx, cy = self.x - sg * r * math.sin(self.h), self.y + sg * r * math.cos(self.h)
        a0 = math.atan2(self.y - cy, self.x - cx)
        for i in range(1, n + 1):
            a = a0 + ang * i / n
            self.pts.append((cx + r * math.cos(a), cy + r * math.sin(a)))
        self.x, self.y = self.pts[-1]
        self.h += ang
        return self


def lane_change(shift, l_change, l_keep, lead=10.0, tail=10.0):
    pts = []
    x = 0.0
    def add_straight(x0, y, l):
        n = int(math.ceil(l / SP))
        return [(x0 + l * i / n, y) for i in range(1, n + 1)]
    pts.append((0.0, 0.0))
    pts += add_straight(0.0, 0.0, lead); x = lead
    n = int(math.ceil(l_change / SP))
    pts += [(x + l_change * i / n, shift * (1 - math.cos(math.pi * i / n)) / 2) for i in range(1, n + 1)]; x += l_change
    pts += add_straight(x, shift, l_keep); x += l_keep
    pts += [(x + l_change * i / n, shift - shift * (1 - math.cos(math.pi * i / n)) / 2) for i in range(1, n + 1)]; x += l_change
    pts += add_straight(x, 0.0, tail)
    return pts


def figure_eight(a):
    # lemniscate of Gerono x = a sin t, y = a sin t cos t, from t = 0 (origin,
    # heading 45 deg) once round plus a lead-out through the crossing
    pts = []
    n = 2000
    for i in range(n + 1):
        t = 2 * math.pi * i / n
        pts.append((a * math.sin(t), a * math.sin(t) * math.cos(t)))
    out = [pts[0]]
    for p in pts[1:]:
        if math.hypot(p[0] - out[-1][0], p[1] - out[-1][1]) >= SP:
            out.append(p)
    # lead-in straight before the crossing, lead-out after
    d = math.sqrt(0.5)
    lead = [(-8 * d + i * SP * d, -8 * d + i * SP * d) for i in range(int(8 / SP))]
    tail = [(j * SP * d, j * SP * d) for j in range(1, int(8 / SP) + 1)]
    return lead + out[:-1] + [(0.0, 0.0)] + tail


def paths():
    d = {}
    d["hairpin"] = P().line(10).arc(3.6, math.pi).line(10).pts
    d["offset"] = P(-10.0).line(50).pts  # from x = -10: the start pose is mid-path
    d["loop"] = P().line(12).arc(5.0, 1.5 * math.pi).line(10).arc(5.0, math.pi / 2).line(6).pts
    d["eight"] = figure_eight(20.0)  # Gerono lemniscate, least radius 4.2 m
    d["dlc"] = lane_change(3.5, 15.0, 8.0)
    d["kstep"] = P().line(10).arc(6.0, math.pi).line(8).pts
    m = P().line(6).arc(8, math.pi / 2).line(4).arc(5, -math.pi * 0.75).arc(12, math.pi / 3)
    m = m.line(5).arc(4.5, math.pi * 0.9).line(3).arc(20, -math.pi / 4).arc(6, -math.pi / 2).line(8)
    d["mixed"] = m.pts
    return d


# name, path, initial (x, y, theta), duration
CASES = [
    ("hairpin", "hairpin", (0.0, 0.0, 0.0)),
    ("offset3", "offset", (0.0, 3.0, 0.0)),
    ("offset3-h45", "offset", (0.0, -3.0, 0.785398)),
    ("offset3-h90", "offset", (0.0, 3.0, -1.570796)),
    ("loop", "loop", (0.0, 0.0, 0.0)),
    ("eight", "eight", None),
    ("dlc", "dlc", (0.0, 0.0, 0.0)),
    ("kstep", "kstep", (0.0, 0.0, 0.0)),
    ("mixed", "mixed", (0.0, 0.0, 0.0)),
]

INI = """; {name}: mpc development set (tools/mpc_dev/gen_dev.py), not the official suite.
[scenario]
name = {name}
vehicle_file = ../../src/control/params/minibaja.ini
plant = dynamic
duration_max_s = {dur:.0f}
end_margin_m = 0.5

[path]
type = csv
file = dev/{path}.csv

[initial]
x_m = {x:.6f}
y_m = {y:.6f}
theta_rad = {th:.6f}
speed_m_s = {v}

[speed]
setpoint_m_s = {v}

[control]
controller = mpc
kin_period_s = 0.05
kin_sample_s = 0.1

[metrics]
sample_s = 0.01
"""


def main():
    os.makedirs(DEV, exist_ok=True)
    ps = paths()
    for k, pts in ps.items():
        with open(os.path.join(DEV, k + ".csv"), "w") as f:
            f.write("# %s: mpc development path (tools/mpc_dev/gen_dev.py)\nx,y\n" % k)
            for x, y in pts:
                f.write("%.6f,%.6f\n" % (x, y))
    for name, path, init in CASES:
        pts = ps[path]
        if init is None:
            x0, y0 = pts[0]
            x1, y1 = pts[1]
            init = (x0, y0, math.atan2(y1 - y0, x1 - x0))
        length = sum(math.hypot(pts[i + 1][0] - pts[i][0], pts[i + 1][1] - pts[i][1]) for i in range(len(pts) - 1))
        for v, tag in ((1.0, "1"), (2.77, "277")):
            nm = "dev-%s-%s" % (name, tag)
            with open(os.path.join(SC, nm + ".ini"), "w") as f:
                f.write(INI.format(name=nm, path=path, x=init[0], y=init[1], th=init[2], v=v,
                                   dur=length / v * 1.5 + 30))


if __name__ == "__main__":
    main()
