#!/usr/bin/env python3
"""tests/fuzz/make_can_seeds.py: write the seed corpus of fuzz_can.

Real frames of the bus contract, encoded from can_dbc/minibaja.dbc with
cantools (every signal at the middle of its range, then at its min and max),
alive counter and CRC-8 SAE J1850 set as the E2E layer does
(src/can/dbw_can_e2e.h), as fuzz_can records (sel = 0: raw ID, nothing fixed
up; 1 ms apart), plus a few edge cases: a counter sequence 0..15 with a wrap,
a repeated counter, a bad CRC, a short frame, an unknown ID, extended / remote
/ error flags, a 255 length byte.

    build/venv/bin/python tests/fuzz/make_can_seeds.py can_dbc/minibaja.dbc tests/fuzz/corpus/fuzz_can
"""
import os
import struct
import sys

import cantools


def crc8_j1850(data):
    crc = 0xFF
    for b in data:
        crc ^= b
        for _ in range(8):
            crc = ((crc << 1) ^ 0x1D) & 0xFF if crc & 0x80 else (crc << 1) & 0xFF
    return crc ^ 0xFF


def record(sel, idx, length, gap, data):
    data = bytes(data)[:8].ljust(8, b"\0")
    return struct.pack("<BHBH", sel, idx, length, gap) + data


def frame(msg, values, counter):
    vals = dict(values)
    e2e = "COUNTER" in [s.name for s in msg.signals]
    if e2e:
        vals["COUNTER"] = counter
        vals["CRC"] = 0
    data = bytearray(msg.encode(vals, scaling=True, strict=False))
    if e2e:
        data[-1] = crc8_j1850(bytes([(msg.frame_id >> 8) & 0xFF, msg.frame_id & 0xFF]) + bytes(data[:-1]))
    return data


def values_at(msg, where):
    out = {}
    for s in msg.signals:
        if s.name in ("COUNTER", "CRC"):
            continue
        lo = s.minimum if s.minimum is not None else 0
        hi = s.maximum if s.maximum is not None else 0
        v = {"mid": (lo + hi) / 2, "min": lo, "max": hi}[where]
        if s.choices:
            keys = sorted(int(k) for k in s.choices)
            v = keys[len(keys) // 2] if where == "mid" else (keys[0] if where == "min" else keys[-1])
        elif s.is_float is False and s.scale == 1:
            v = int(round(v))
        out[s.name] = v
    return out


def main():
    db = cantools.database.load_file(sys.argv[1])
    out = sys.argv[2]
    os.makedirs(out, exist_ok=True)
    seeds = {}
    for m in db.messages:
        recs = b""
        for k, where in enumerate(("mid", "min", "max", "mid")):
            d = frame(m, values_at(m, where), k)
            recs += record(0, m.frame_id, m.length, 10, d)
        seeds["real-" + m.name.lower()] = recs
    steer = db.get_message_by_name("GW_STEERING_CMD")
    mid = values_at(steer, "mid")
    seq = b"".join(record(0, steer.frame_id, steer.length, 100, frame(steer, mid, c % 16)) for c in range(18))
    seeds["edge-counter-wrap"] = seq
    d = frame(steer, mid, 3)
    seeds["edge-counter-repeat"] = record(0, steer.frame_id, 6, 100, d) * 3
    bad = bytearray(d)
    bad[-1] ^= 0x5A
    seeds["edge-bad-crc"] = record(0, steer.frame_id, 6, 100, d) + record(0, steer.frame_id, 6, 100, bad)
    seeds["edge-short-dlc"] = record(8, steer.frame_id, 5, 100, d[:5])
    seeds["edge-long-len"] = record(8, steer.frame_id, 255, 100, d)
    seeds["edge-unknown-id"] = record(0, 0x123, 8, 100, b"\xff" * 8)
    seeds["edge-flags"] = b"".join(record(sel, steer.frame_id, 6, 100, d) for sel in (16, 32, 64, 112))
    seeds["edge-timeout-gap"] = record(0, steer.frame_id, 6, 100, d) + record(0, steer.frame_id, 6, 60000, frame(steer, mid, 9))
    seeds["edge-fixup"] = b"".join(record(7, i, 0, 10, b"\x10" * 8) for i in range(len(db.messages)))
    for name, data in seeds.items():
        with open(os.path.join(out, name), "wb") as f:
            f.write(data)
    print(f"{len(seeds)} seeds in {out}")


main()
