#!/usr/bin/env python3
"""tools/track_paths.py: generate the tracking suite's paths, hil/track/paths/*.csv.

    tools/track_paths.py [--out hil/track/paths] [--check]

Deterministic (stdlib only, no randomness): the same CSVs every time. Each path
is built from pieces (straights, arcs, clothoids, cosine lane changes, a
lemniscate) traced at 1 cm and resampled every 0.25 m of arc length, written as
"x,y" (the form dbw_cfg_path_load reads) after a '#' comment naming the
geometry. The path is the one the guiding point (middle of the front axle)
follows.

Drivability: the front axle of the kinematic bicycle turns on a radius
L / sin(delta); the Mini-Baja (L = 1.6 m, |delta| <= 0.5 rad) cannot follow a
radius below 1.6 / sin(0.5) = 3.34 m. Every path's largest curvature (three
consecutive points' circumcircle) is checked against that limit and the
script fails naming the path if it is exceeded. --check regenerates into a
temporary directory and fails when the committed CSVs differ.
"""
import argparse
import filecmp
import math
import os
import sys
import tempfile

WHEELBASE_M = 1.6        # src/control/params/minibaja.ini kin_length_m
STEER_MAX_RAD = 0.5      # steer_max_rad
KAPPA_MAX_1_M = math.sin(STEER_MAX_RAD) / WHEELBASE_M   # 0.2996 1/m: R_min = 3.34 m
SPACING_M = 0.25
DS_M = 0.01              # tracing step


class Tracer:
    """A pen with a pose; every piece appends dense points."""

    def __init__(self, x=0.0, y=0.0, heading=0.0):
        self.x, self.y, self.h = x, y, heading
        self.pts = [(x, y)]

    def _curv(self, length, kappa_of_s):
        n = max(1, int(math.ceil(length / DS_M)))
        ds = length / n
        for i in range(n):
            # midpoint rule on the heading
            k0 = kappa_of_s(i * ds)
            k1 = kappa_of_s((i + 1) * ds)
            hm = self.h + 0.5 * ds * 0.5 * (k0 + k1)
            self.x += ds * math.cos(hm)
            self.y += ds * math.sin(hm)
            self.h += ds * 0.5 * (k0 + k1)
            self.pts.append((self.x, self.y))

    def straight(self, length):
        self._curv(length, lambda s: 0.0)

    def arc(self, radius, angle):
        """left for angle > 0, right for angle < 0"""
        k = (1.0 if angle > 0 else -1.0) / radius
        self._curv(radius * abs(angle), lambda s: k)

    def clothoid(self, length, k0, k1):
        self._curv(length, lambda s: k0 + (k1 - k0) * s / length)

    def lane_change(self, shift, length):
        """y = shift (1 - cos(pi u)) / 2 over length along the heading (same form as dbw-sim's s_path)"""
        c, s = math.cos(self.h), math.sin(self.h)
        x0, y0 = self.x, self.y
        n = max(1, int(math.ceil(length / DS_M)))
        for i in range(1, n + 1):
            u = i / n
            lx, ly = length * u, shift * (1 - math.cos(math.pi * u)) / 2
            self.x, self.y = x0 + c * lx - s * ly, y0 + s * lx + c * ly
            self.pts.append((self.x, self.y))

    def points(self, pts):
        """absolute points (already continuous with the pen), the pen ends on the last two"""
        for p in pts:
            self.pts.append(p)
        (ax, ay), (bx, by) = self.pts[-2], self.pts[-1]
        self.x, self.y, self.h = bx, by, math.atan2(by - ay, bx - ax)


def resample(pts, spacing=SPACING_M):
    out = [pts[0]]
    s_next = spacing
    acc = 0.0
    for (ax, ay), (bx, by) in zip(pts, pts[1:]):
        d = math.hypot(bx - ax, by - ay)
        if d <= 0:
            continue
        while acc + d >= s_next - 1e-12:
            u = (s_next - acc) / d
            out.append((ax + u * (bx - ax), ay + u * (by - ay)))
            s_next += spacing
        acc += d
    last = pts[-1]
    if math.hypot(last[0] - out[-1][0], last[1] - out[-1][1]) > 0.2 * spacing:
        out.append(last)
    else:
        out[-1] = last
    return out


def curvature_max(pts):
    """largest |curvature| of three consecutive points' circumcircle"""
    kmax = 0.0
    for (ax, ay), (bx, by), (cx, cy) in zip(pts, pts[1:], pts[2:]):
        a = math.hypot(bx - ax, by - ay)
        b = math.hypot(cx - bx, cy - by)
        c = math.hypot(cx - ax, cy - ay)
        cross = (bx - ax) * (cy - ay) - (by - ay) * (cx - ax)
        if a * b * c > 0:
            kmax = max(kmax, abs(2 * cross / (a * b * c)))
    return kmax


def length(pts):
    return sum(math.hypot(b[0] - a[0], b[1] - a[1]) for a, b in zip(pts, pts[1:]))


# ---- the paths --------------------------------------------------------------------
# hairpins: straight, clothoid in, arc, clothoid out, straight. The clothoid is
# 3.3 m long: the length the 0.4 rad/s drive needs at 2.77 m/s to go from 0 to
# the arc's steering (about 0.475 rad at R = 3.5 m), so the wheel can follow it.

def hairpin_r3p5():
    r, lc = 3.5, 3.3
    t = Tracer()
    t.straight(8.0)
    t.clothoid(lc, 0.0, 1 / r)
    t.arc(r, math.pi - lc / r)          # each clothoid turns lc / (2 r)
    t.clothoid(lc, 1 / r, 0.0)
    t.straight(8.0)
    return t.pts, ("left hairpin (180 deg) of radius 3.5 m (95 % of the wheel limit: "
                   "asin(1.6/3.5) = 0.475 rad), 3.3 m clothoids, 8 m straights")


def hairpin_r5():
    r, lc = 5.0, 2.4
    t = Tracer()
    t.straight(6.0)
    t.clothoid(lc, 0.0, -1 / r)
    t.arc(r, -(math.pi - lc / r))
    t.clothoid(lc, -1 / r, 0.0)
    t.straight(10.0)
    return t.pts, "right hairpin (180 deg) of radius 5 m, 2.4 m clothoids, 6 m / 10 m straights"


def straight_40():
    t = Tracer()
    t.straight(40.0)
    return t.pts, "straight 40 m along +x (the offset is the scenario's initial pose)"


def straight_arc_45():
    t = Tracer()
    t.straight(25.0)
    t.arc(20.0, math.radians(30))
    t.straight(10.0)
    return t.pts, ("straight 25 m, gentle left arc R = 20 m over 30 deg, 10 m straight "
                   "(the offset is the scenario's initial pose)")


def figure_eight():
    """two circles R = 6 m, centres (+-12, 0), joined by the two straights tangent to
    both, which cross at the origin at 60 deg (sin 30 deg = 6 / 12). Starts on the
    right circle's rightmost point heading north and ends 30 deg of arc before it
    (no retraced piece, the start and the end 3.1 m apart)."""
    r, d = 6.0, 12.0
    al = math.asin(r / d)
    ln = math.sqrt(d * d - r * r)
    t = Tracer(d + r, 0.0, math.pi / 2)
    t.arc(r, math.pi / 2 + al)          # over the top of the right circle
    t.straight(2 * ln)                  # through the origin
    t.arc(r, -(math.pi + 2 * al))       # around the left circle (clockwise)
    t.straight(2 * ln)                  # through the origin again: the crossing
    t.arc(r, math.pi / 2 + al - math.radians(30))
    return t.pts, ("figure-eight: circles R = 6 m centred at (+-12, 0) joined by their common "
                   "tangents, which cross at the origin at 60 deg; from (18, 0) heading north, "
                   "ends 30 deg of arc before the start")


def alpha_loop():
    r = 5.0
    t = Tracer(-12.0, 0.0, 0.0)
    t.straight(12.0)                    # to (0, 0), heading east
    t.arc(r, math.radians(270))         # left loop: ends at (-5, 5) heading south
    t.straight(10.0)                    # crosses the entry line at (-5, 0)
    t.arc(r, math.radians(90))          # to (0, -10) heading east
    t.straight(12.0)
    return t.pts, ("alpha loop: 12 m east, left 270 deg arc R = 5 m, 10 m south across the "
                   "entry straight, left 90 deg arc R = 5 m, 12 m east")


def lane_change_single():
    t = Tracer()
    t.straight(10.0)
    t.lane_change(3.5, 15.0)
    t.straight(15.0)
    return t.pts, "single lane change: 10 m, 3.5 m to the left over 15 m (cosine), 15 m"


def lane_change_double():
    t = Tracer()
    t.straight(12.0)
    t.lane_change(3.5, 13.5)
    t.straight(11.0)
    t.lane_change(-3.5, 12.5)
    t.straight(15.0)
    return t.pts, ("double lane change (ISO 3888-1-like lengths): 12 m, +3.5 m over 13.5 m, "
                   "11 m, -3.5 m over 12.5 m, 15 m")


def curvature_step_r8():
    t = Tracer()
    t.straight(12.0)
    t.arc(8.0, math.radians(135))
    t.straight(8.0)
    return t.pts, "curvature step: 12 m straight into a left arc R = 8 m over 135 deg, 8 m straight"


def curvature_step_r4p5():
    t = Tracer()
    t.straight(12.0)
    t.arc(4.5, -math.radians(135))
    t.straight(8.0)
    return t.pts, ("curvature step: 12 m straight into a right arc R = 4.5 m (asin(1.6/4.5) = "
                   "0.36 rad) over 135 deg, 8 m straight")


def mixed_a():
    t = Tracer()
    t.straight(10.0)
    t.arc(12.0, math.radians(60))
    t.straight(8.0)
    t.lane_change(-3.0, 14.0)
    t.arc(6.0, -math.radians(100))
    t.straight(6.0)
    t.clothoid(4.0, 0.0, 1 / 5.0)
    t.arc(5.0, math.radians(90))
    t.clothoid(4.0, 1 / 5.0, 0.0)
    t.straight(10.0)
    t.arc(20.0, -math.radians(45))
    t.arc(9.0, math.radians(70))
    t.straight(12.0)
    t.arc(7.0, -math.radians(80))
    t.straight(10.0)
    return t.pts, ("mixed A (~150 m): straights, arcs R = 20, 12, 9, 7, 6, 5 m of both signs, "
                   "a lane change, clothoids, S-bends from arc to opposite arc")


def mixed_b():
    t = Tracer()
    t.straight(8.0)
    t.arc(15.0, -math.radians(40))
    t.arc(6.5, math.radians(110))
    t.straight(9.0)
    t.lane_change(2.5, 10.0)
    t.straight(5.0)
    t.arc(4.5, -math.radians(120))
    t.straight(7.0)
    t.arc(10.0, math.radians(75))
    t.clothoid(3.0, 1 / 10.0, -1 / 8.0)
    t.arc(8.0, -math.radians(60))
    t.straight(14.0)
    t.lane_change(-3.0, 12.0)
    t.arc(25.0, math.radians(30))
    t.straight(10.0)
    return t.pts, ("mixed B (~150 m): arcs R = 25, 15, 10, 8, 6.5, 4.5 m of both signs, "
                   "two lane changes, an arc-to-arc clothoid, straights")


PATHS = {
    "hairpin_r3p5": hairpin_r3p5,
    "hairpin_r5": hairpin_r5,
    "straight_40": straight_40,
    "straight_arc_45": straight_arc_45,
    "figure_eight": figure_eight,
    "alpha_loop": alpha_loop,
    "lane_change_single": lane_change_single,
    "lane_change_double": lane_change_double,
    "curvature_step_r8": curvature_step_r8,
    "curvature_step_r4p5": curvature_step_r4p5,
    "mixed_a": mixed_a,
    "mixed_b": mixed_b,
}


def write_all(outdir):
    os.makedirs(outdir, exist_ok=True)
    bad = []
    rows = []
    for name, fn in PATHS.items():
        dense, doc = fn()
        pts = resample(dense)
        kmax = curvature_max(pts)
        rows.append((name, len(pts), length(pts), kmax))
        if kmax > KAPPA_MAX_1_M:
            bad.append(f"{name}: max curvature {kmax:.4f} 1/m (radius {1 / kmax:.2f} m) exceeds "
                       f"sin({STEER_MAX_RAD})/{WHEELBASE_M} = {KAPPA_MAX_1_M:.4f} 1/m")
        with open(os.path.join(outdir, name + ".csv"), "w") as f:
            f.write(f"# {name}: {doc}; {length(pts):.2f} m, max curvature {kmax:.4f} 1/m "
                    f"(radius {1 / kmax if kmax > 0 else float('inf'):.2f} m); "
                    f"generated by tools/track_paths.py\n")
            f.write("x,y\n")
            for x, y in pts:
                f.write(f"{x:.4f},{y:.4f}\n")
    return rows, bad


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    top = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    ap.add_argument("--out", default=os.path.join(top, "hil", "track", "paths"))
    ap.add_argument("--check", action="store_true",
                    help="regenerate into a temporary directory and compare with --out")
    a = ap.parse_args()
    if a.check:
        with tempfile.TemporaryDirectory() as tmp:
            _, bad = write_all(tmp)
            diff = [n for n in PATHS if not os.path.exists(os.path.join(a.out, n + ".csv")) or
                    not filecmp.cmp(os.path.join(tmp, n + ".csv"), os.path.join(a.out, n + ".csv"),
                                    shallow=False)]
        for b in bad:
            print("track_paths: " + b, file=sys.stderr)
        for n in diff:
            print(f"track_paths: {a.out}/{n}.csv differs from the generator's output "
                  f"(run tools/track_paths.py)", file=sys.stderr)
        return 1 if bad or diff else 0
    rows, bad = write_all(a.out)
    for name, n, ln, k in rows:
        print(f"{name:22s} {n:5d} points {ln:7.2f} m  max curvature {k:.4f} 1/m "
              f"(radius {1 / k if k > 0 else float('inf'):6.2f} m)")
    for b in bad:
        print("track_paths: " + b, file=sys.stderr)
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
