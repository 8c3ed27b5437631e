#!/usr/bin/env python3
"""hil/soak/inject_corrupt.py IFACE --rate P --duration S --seed N --log FILE

A second node on the bus that corrupts about P of the gateway's command frames
(make soak, hil/soak/faults.ini [corrupt_1pct]). It listens to the command IDs
(GW_SYSTEM_CMD 0x010, GW_HEARTBEAT 0x011, GW_STEERING_CMD 0x100, GW_SPEED_CMD
0x101, GW_THROTTLE_BRAKE_CMD 0x102) and, for each genuine frame, with
probability P sends right after it (before the next genuine one, 20 ms later)
one invalid copy, of a kind drawn at random:
  crc      the same payload with the CRC byte flipped (bad CRC)
  counter  the genuine frame again (a replay: the alive counter repeats)
  dlc      the genuine frame one byte short (wrong DLC)
Each injected frame is one line of the log: epoch_s id_hex kind. Stops after
S seconds or on SIGTERM. Linux SocketCAN, Python's standard library only.
"""
import argparse
import random
import signal
import socket
import struct
import sys
import time

CMD_IDS = (0x010, 0x011, 0x100, 0x101, 0x102)
FRAME = struct.Struct("=IB3x8s")  # struct can_frame
KINDS = ("crc", "counter", "dlc")


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("iface")
    ap.add_argument("--rate", type=float, required=True)
    ap.add_argument("--duration", type=float, required=True)
    ap.add_argument("--seed", type=int, required=True)
    ap.add_argument("--log", required=True)
    a = ap.parse_args()
    if not (0.0 < a.rate <= 1.0):
        sys.exit(f"inject_corrupt: --rate {a.rate}: must be in (0, 1]")
    if not (a.duration > 0.0):
        sys.exit(f"inject_corrupt: --duration {a.duration}: must be > 0")
    rng = random.Random(a.seed)
    s = socket.socket(socket.AF_CAN, socket.SOCK_RAW, socket.CAN_RAW)
    filt = b"".join(struct.pack("=II", i, 0x7FF) for i in CMD_IDS)
    s.setsockopt(socket.SOL_CAN_RAW, socket.CAN_RAW_FILTER, filt)
    s.bind((a.iface,))
    s.settimeout(0.1)
    stop = []
    signal.signal(signal.SIGTERM, lambda *_: stop.append(1))
    t_end = time.monotonic() + a.duration
    seen = sent = 0
    with open(a.log, "w", buffering=1) as log:
        while not stop and time.monotonic() < t_end:
            try:
                raw = s.recv(FRAME.size)
            except socket.timeout:
                continue
            except InterruptedError:
                continue
            cid, dlc, data = FRAME.unpack(raw)
            if cid not in CMD_IDS or dlc < 2:
                continue
            seen += 1
            if rng.random() >= a.rate:
                continue
            kind = rng.choice(KINDS)
            d = bytearray(data)
            if kind == "crc":
                d[dlc - 1] ^= 0x5A
            elif kind == "dlc":
                dlc -= 1
            s.send(FRAME.pack(cid, dlc, bytes(d)))
            sent += 1
            log.write(f"{time.time():.6f} {cid:03X} {kind}\n")
        log.write(f"# seen {seen} command frames, injected {sent}\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
