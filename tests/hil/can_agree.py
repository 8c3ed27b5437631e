"""can_agree.py CANDUMP_LOG SENT_JSONL DBC: an independent decoder agrees.

Every frame in the candump -L log is decoded with cantools; the physical
values must equal what dbw-canprobe says it encoded (SENT_JSONL, one line per
frame, same order per ID) within one LSB of each signal; E2E frames must carry
a CRC-8 SAE J1850 computed here independently (poly 0x1D, init 0xFF, xorout
0xFF over the ID as two big-endian bytes and the payload before the CRC) and
an alive counter that advances by one modulo 16 per message. Prints TAP lines.
"""
import json
import sys
from collections import defaultdict

import cantools


def crc8_j1850(data):
    crc = 0xFF
    for b in data:
        crc ^= b
        for _ in range(8):
            crc = ((crc << 1) ^ 0x1D) & 0xFF if crc & 0x80 else (crc << 1) & 0xFF
    return crc ^ 0xFF


def main():
    log_path, sent_path, dbc_path = sys.argv[1:4]
    db = cantools.database.load_file(dbc_path)
    sent = defaultdict(list)
    for line in open(sent_path):
        line = line.strip()
        if line.startswith("{") and '"values"' in line:
            o = json.loads(line)
            sent[o["id"]].append(o["values"])
    frames = []
    for line in open(log_path):
        parts = line.split()
        if len(parts) < 3 or "#" not in parts[2]:
            continue
        ids, data = parts[2].split("#", 1)
        frames.append((int(ids, 16), bytes.fromhex(data)))

    n = 0
    def tap(ok, what):
        nonlocal n
        n += 1
        print(("ok" if ok else "not ok") + f" {n} - {what}")

    assert crc8_j1850(b"123456789") == 0x4B
    tap(len(frames) > 0 and len(frames) == sum(len(v) for v in sent.values()),
        f"candump captured every sent frame ({len(frames)} of {sum(len(v) for v in sent.values())})")
    seen = defaultdict(int)
    last_counter = {}
    bad_values, bad_crc, bad_counter, unknown = [], [], [], []
    for fid, data in frames:
        try:
            msg = db.get_message_by_frame_id(fid)
        except KeyError:
            unknown.append(hex(fid))
            continue
        i = seen[fid]
        seen[fid] += 1
        if i >= len(sent[fid]):
            bad_values.append(f"{msg.name}: more frames than sent")
            continue
        want = sent[fid][i]
        got = msg.decode(data, decode_choices=False, scaling=True)
        for sig in msg.signals:
            lsb = abs(sig.scale) if sig.scale else 1.0
            if abs(float(got[sig.name]) - float(want[sig.name])) > lsb * 1.0000001:
                bad_values.append(f"{msg.name}.{sig.name}: cantools {got[sig.name]} vs dbw {want[sig.name]}")
        names = {s.name for s in msg.signals}
        if "CRC" in names:
            crc = crc8_j1850(bytes([(fid >> 8) & 0xFF, fid & 0xFF]) + data[:-1])
            if crc != data[-1]:
                bad_crc.append(f"{msg.name}: crc 0x{data[-1]:02x}, expected 0x{crc:02x}")
        if "COUNTER" in names:
            c = int(got["COUNTER"])
            if fid in last_counter and c != (last_counter[fid] + 1) % 16:
                bad_counter.append(f"{msg.name}: counter {last_counter[fid]} -> {c}")
            last_counter[fid] = c
    tap(not unknown, "every captured ID is in the DBC" + (f": {unknown[:5]}" if unknown else ""))
    tap(not bad_values, "cantools decodes the same physical values within one LSB"
        + (f": {bad_values[:5]}" if bad_values else f" ({len(frames)} frames)"))
    tap(not bad_crc, "every E2E frame carries the right CRC-8 SAE J1850" + (f": {bad_crc[:5]}" if bad_crc else ""))
    tap(not bad_counter, "alive counters advance by one modulo 16" + (f": {bad_counter[:5]}" if bad_counter else ""))
    tap(all(seen[m.frame_id] > 0 for m in db.messages),
        "every message of the DBC was exercised")


main()
