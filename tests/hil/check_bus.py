#!/usr/bin/env python3
"""check_bus.py BUS.log DBC [--foreign ID,...] [--injected ID:N] [--second-sender ID] [--drops CANDUMP.err]:
every frame of a candump -L log
of a HIL run decodes with cantools against the DBC, every E2E frame carries
the right CRC-8 SAE J1850 (tests/hil/can_agree.py's independent crc8_j1850)
and every alive counter advances by one modulo 16 per message ID. IDs given
with --foreign (a second sender's flood, not part of the DBC) are counted and
left out. --injected ID:N: hil/run injected exactly N frames with a flipped CRC on
ID (the bad-frame runs): exactly N frames of ID fail the CRC, they are counted
and left out of the other checks. --second-sender ID: a second sender with its
own valid counter sequence shares ID: its frames are checked for CRC but the
counter sequence of ID is not. Prints one summary line and exits 0 when all
frames pass, 1 if not."""
import argparse
import ast
import os
import sys

import cantools


def _load_crc():
    """crc8_j1850 of tests/hil/can_agree.py (that script runs main() on import:
    only its function definition is taken)."""
    src = open(os.path.join(os.path.dirname(os.path.abspath(__file__)), "can_agree.py")).read()
    fn = next(n for n in ast.parse(src).body if isinstance(n, ast.FunctionDef) and n.name == "crc8_j1850")
    ns = {}
    exec(compile(ast.Module(body=[fn], type_ignores=[]), "can_agree.py", "exec"), ns)
    return ns["crc8_j1850"]


crc8_j1850 = _load_crc()


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("log")
    ap.add_argument("dbc")
    ap.add_argument("--foreign", default="")
    ap.add_argument("--drops", default="", help="candump's stderr (-d: DROPCOUNT lines)")
    ap.add_argument("--injected", default="", help="ID:N bad-CRC frames injected on ID (hex)")
    ap.add_argument("--second-sender", default="", help="ID (hex) shared by a second sender")
    a = ap.parse_args()
    foreign = {int(x, 16) for x in a.foreign.split(",") if x}
    inj_id, inj_n = (int(a.injected.split(":")[0], 16), int(a.injected.split(":")[1])) if a.injected else (None, 0)
    second = int(a.second_sender, 16) if a.second_sender else None
    inj_seen = 0
    db = cantools.database.load_file(a.dbc)
    assert crc8_j1850(b"123456789") == 0x4B
    n = nf = 0
    bad_decode, bad_crc, bad_counter, unknown = [], [], [], []
    last = {}
    drops = 0
    for f in [a.log] + ([a.drops] if a.drops and os.path.exists(a.drops) else []):
        for line in open(f):
            if "DROPCOUNT" in line and "total drops" in line:
                drops = max(drops, int(line.split("total drops")[1].strip(" )\n")))
    # frames in the order they were sent: on a 2-CPU machine vcan may hand
    # frames sent from two CPUs to candump's socket out of their (send-time)
    # timestamp order, so the log is sorted by timestamp (stable) first
    recs = []
    for line in open(a.log):
        p = line.split()
        if len(p) < 3 or "#" not in p[2]:
            continue
        recs.append((float(p[0].strip("()")), p))
    recs.sort(key=lambda r: r[0])
    for _, p in recs:
        ids, data = p[2].split("#", 1)
        fid, data = int(ids, 16), bytes.fromhex(data)
        if fid in foreign:
            nf += 1
            continue
        n += 1
        try:
            msg = db.get_message_by_frame_id(fid)
        except KeyError:
            unknown.append(hex(fid))
            continue
        try:
            got = msg.decode(data, decode_choices=False, scaling=True)
        except Exception as e:  # cantools raises its own and struct errors
            bad_decode.append(f"{msg.name}: {e}")
            continue
        names = {s.name for s in msg.signals}
        if "CRC" in names:
            crc = crc8_j1850(bytes([(fid >> 8) & 0xFF, fid & 0xFF]) + data[:-1])
            if crc != data[-1] and fid == inj_id:
                inj_seen += 1
                continue
            if crc != data[-1]:
                bad_crc.append(f"{msg.name} at {p[0]}: crc 0x{data[-1]:02x}, expected 0x{crc:02x}")
        if "COUNTER" in names and fid != second:
            c = int(got["COUNTER"])
            if fid in last and c != (last[fid] + 1) % 16:
                bad_counter.append(f"{msg.name} at {p[0]}: counter {last[fid]} -> {c}")
            last[fid] = c
    # a counter jump is the sender's error unless candump itself lost frames
    # (its receive buffer overflowed: -d counts them); then at most one jump
    # per dropped frame is put down to the recorder
    ok = n > 0 and not (bad_decode or bad_crc or unknown) and len(bad_counter) <= drops and inj_seen == inj_n
    print(f"{n} frames ({len(last)} IDs with counters; {nf} foreign frames left out): "
          f"undecodable {len(bad_decode)}, unknown IDs {len(set(unknown))}, bad CRC {len(bad_crc)}, "
          f"counter jumps {len(bad_counter)} (candump dropped {drops} frames)"
          + (f"; injected bad-CRC frames on 0x{inj_id:03x}: {inj_seen} (hil/run sent {inj_n})" if inj_id is not None else "")
          + (f"; 0x{second:03x} shared with a second sender (its counter sequence not checked)" if second is not None else "")
          + (f"; first: {(bad_decode + sorted(set(unknown)) + bad_crc + bad_counter)[:3]}" if not ok and n else ""))
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
