#!/usr/bin/env python3
"""e2e_timing.py BUS.log DBC --id HEX --kind single|burst|second: the times of a bad-frame HIL
run (hil/run actions corrupt1, corrupt_burst, second_sender) measured on the bus capture
(candump -L timestamps, one clock): the first injected frame on ID (a CRC failure for
single/burst; for second the first frame that breaks ID's counter sequence), then the first
STEERING_REPORT with ENABLED = 0 and its DISENGAGE_REASON (plc_off_ms), the first GW_HEARTBEAT
with STATE = FAULT, i.e. the daemon in SAFE_STOP (safe_stop_ms), and the first TRACTION_REPORT
at rest after it (|SPEED| < 0.05 m/s, rest_ms), all in ms after the injection. Prints one JSON
line; exit 1 when no injected frame is found."""
import argparse
import json
import os
import sys

import cantools

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from check_bus import crc8_j1850  # noqa: E402  (the independent CRC of can_agree.py)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("log")
    ap.add_argument("dbc")
    ap.add_argument("--id", required=True)
    ap.add_argument("--kind", required=True, choices=["single", "burst", "second"])
    a = ap.parse_args()
    inj = int(a.id, 16)
    db = cantools.database.load_file(a.dbc)
    recs = []
    for line in open(a.log):
        p = line.split()
        if len(p) < 3 or "#" not in p[2]:
            continue
        ids, data = p[2].split("#", 1)
        recs.append((float(p[0].strip("()")), int(ids, 16), bytes.fromhex(data)))
    recs.sort(key=lambda r: r[0])
    t_inj, n_inj, last_c, run = None, 0, None, 0
    for t, fid, d in recs:
        if fid != inj:
            continue
        bad = crc8_j1850(bytes([(fid >> 8) & 0xFF, fid & 0xFF]) + d[:-1]) != d[-1]
        if a.kind in ("single", "burst"):
            if bad:
                n_inj += 1
                t_inj = t if t_inj is None else t_inj
            continue
        c = d[4] & 0x0F  # GW_STEERING_CMD COUNTER: bits 32..35
        if last_c is not None and c != (last_c + 1) % 16 and run >= 10 and t_inj is None:
            t_inj = t
        if t_inj is None:
            run = run + 1 if last_c is None or c == (last_c + 1) % 16 else 0
            last_c = c
        else:
            n_inj += 1
    if t_inj is None:
        print(json.dumps({"error": f"no injected frame on 0x{inj:03x} found"}))
        return 1
    out = {"kind": a.kind, "injected_frames": n_inj}
    sr = db.get_message_by_name("STEERING_REPORT")
    hb = db.get_message_by_name("GW_HEARTBEAT")
    tr = db.get_message_by_name("TRACTION_REPORT")
    t_safe = None
    for t, fid, d in recs:
        if t < t_inj:
            continue
        if fid == sr.frame_id and "plc_off_ms" not in out:
            m = sr.decode(d, decode_choices=False)
            if not m["ENABLED"]:
                r = int(m["DISENGAGE_REASON"])
                out["plc_off_ms"] = round((t - t_inj) * 1e3, 1)
                out["plc_reason"] = r
                out["plc_reason_name"] = str(sr.get_signal_by_name("DISENGAGE_REASON").choices.get(r, r))
        elif fid == hb.frame_id and t_safe is None:
            if int(hb.decode(d, decode_choices=False)["STATE"]) == 3:
                t_safe = t
                out["safe_stop_ms"] = round((t - t_inj) * 1e3, 1)
        elif fid == tr.frame_id and t_safe is not None and "rest_ms" not in out:
            if abs(tr.decode(d, decode_choices=False)["SPEED"]) < 0.05:
                out["rest_ms"] = round((t - t_inj) * 1e3, 1)
    print(json.dumps(out))
    return 0


if __name__ == "__main__":
    sys.exit(main())
