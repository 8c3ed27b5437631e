#!/usr/bin/env python3
"""tests/fuzz/make_op_seeds.py: write the seed corpus of fuzz_op_validate.

Requests as a console sends them (the record format of
tests/fuzz/fuzz_op_validate.c): state changes, every command kind, the paper's
experiment 2 tuning and partial tunings, hil/paths/exp2-s-path.csv as a DDS
Path, and edge cases (NaN, a path over the IDL's 4096 points, an unterminated
issuer, unknown tuning bits). The 99,999 m two-point path of issue 13,
state(0, 1) + path(20, [(0, 0), (99999, 0)]), is a finding, kept in
tests/fuzz/findings/fuzz_op_validate/ instead.

    python3 tests/fuzz/make_op_seeds.py hil/paths/exp2-s-path.csv tests/fuzz/corpus/fuzz_op_validate
"""
import math
import os
import struct
import sys


def dbl(v):
    return b"\x01" + struct.pack("<d", v)  # odd selector: the raw 8 bytes


def issuer(s):
    return s.encode()[:32].ljust(32, b"\0")


def state(mode, quiet, have_path=0):
    return bytes([0, mode, (1 if quiet else 0) | (2 if have_path else 0)])


def command(cid, kind, value=0.0, who="console"):
    return bytes([1]) + struct.pack("<Q", cid) + issuer(who) + bytes([kind]) + dbl(value)


def path(cid, pts, who="console"):
    out = bytes([2]) + struct.pack("<Q", cid) + issuer(who) + struct.pack("<H", len(pts))
    for p in pts:
        x, y = p[0], p[1]
        sp = p[2] if len(p) > 2 else 0.0
        out += dbl(x) + dbl(y) + dbl(sp) + bytes([1 if len(p) > 2 else 0])
    return out


# bit order of enum dbw_op_tune_bit
EXP2 = dict(n2_yl=30, n2_theta=30, nu=30, q_y=1.0, q_theta=1.0, r=10.0, lookahead_base_m=2.0,
            lookahead_gain=1.0, lookahead_min_m=1.0, lookahead_max_m=6.0, steer_max_rad=0.5,
            steer_rate_max_rad_s=1.0, speed_max_m_s=2.77)
KEYS = ["n2_yl", "n2_theta", "nu", "q_y", "q_theta", "r", "lookahead_base_m", "lookahead_gain",
        "lookahead_min_m", "lookahead_max_m", "steer_max_rad", "steer_rate_max_rad_s", "speed_max_m_s"]


def tuning(cid, fields, mask=None, who="console"):
    if mask is None:
        mask = sum(1 << KEYS.index(k) for k in fields)
    v = dict(EXP2)
    v.update(fields)
    out = bytes([3]) + struct.pack("<Q", cid) + issuer(who) + struct.pack("<I", mask)
    out += struct.pack("<iii", v["n2_yl"], v["n2_theta"], v["nu"])
    for k in KEYS[3:]:
        out += dbl(v[k])
    return out


def main():
    pts = []
    for line in open(sys.argv[1]):
        line = line.strip()
        if not line or line.startswith("#") or line[0].isalpha():
            continue
        pts.append(tuple(float(f) for f in line.split(",")))
    out = sys.argv[2]
    os.makedirs(out, exist_ok=True)
    seeds = {
        "real-start-stop": state(0, 1, 1) + command(1, 1) + state(2, 0, 1) + command(2, 4, 1.5) + command(3, 2) + command(4, 3),
        "real-exp2-path": state(0, 1) + path(7, pts),
        "real-exp2-tuning": tuning(8, dict(EXP2)),
        "real-partial-tunings": tuning(9, {"r": 40.0}) + tuning(10, {"lookahead_min_m": 2.0, "lookahead_max_m": 8.0}) + tuning(11, {"nu": 5}),
        "edge-nan-inf": command(12, 4, math.nan) + path(13, [(0, 0), (math.inf, 1)]) + tuning(14, {"q_y": math.nan}),
        "edge-unknown": command(15, 9) + tuning(16, {}, mask=0xFFFFFFFF) + tuning(17, {}, mask=0),
        "edge-issuer-unterminated": command(18, 1, who="x" * 40),
        "edge-path-while-running": state(2, 0, 1) + path(19, [(0, 0), (10, 0)]),
        "edge-path-over-idl": state(0, 1) + bytes([2]) + struct.pack("<Q", 21) + issuer("c") + struct.pack("<H", 4100),
        "edge-cross-rules": tuning(22, {"lookahead_min_m": 9.0, "lookahead_max_m": 1.0}) + tuning(23, {"nu": 50, "n2_yl": 5, "n2_theta": 5}),
    }
    for name, data in seeds.items():
        with open(os.path.join(out, name), "wb") as f:
            f.write(data)
    print(f"{len(seeds)} seeds in {out}")


main()
