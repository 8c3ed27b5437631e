#!/usr/bin/env python3
"""gen_can_table.py: generate the message descriptor table from the DBC.

    gen_can_table.py [--database-name minibaja] -o OUTDIR DBC
    gen_can_table.py --markdown DBC      (the README's message table)

writes OUTDIR/<name>_table.h and OUTDIR/<name>_table.c: one struct
dbw_can_msg_desc (src/can/dbw_can_desc.h) per message, sorted by frame ID,
with generic wrappers around the code `cantools generate_c_source
--database-name <name>` writes for the same DBC (<name>.h, which must sit in
the same include path). Runs at build time in the project venv; the output is
never committed.

It also checks the contract rules the E2E and codec modules rely on and exits
non-zero naming the offending message/signal when one is broken.
"""
import argparse
import math
import os
import sys

import cantools
from cantools.database.can.c_source import camel_to_snake_case

COUNTER = "COUNTER"
CRC = "CRC"
FRESHNESS = "FRESHNESS"
MAC = "MAC"


class ContractError(Exception):
    pass


def attr(msg, name, default=None):
    a = msg.dbc.attributes.get(name) if msg.dbc is not None else None
    if a is None:
        return default
    return a.value


def c_string(s):
    s = "" if s is None else str(s)
    return '"' + s.replace("\\", "\\\\").replace('"', '\\"') + '"'


def c_double(x):
    x = float(x)
    if not math.isfinite(x):
        raise ContractError(f"non-finite number {x}")
    return repr(x)


def c_type(sig):
    n = sig.length
    width = 8 if n <= 8 else 16 if n <= 16 else 32 if n <= 32 else 64
    return ("int" if sig.is_signed else "uint") + f"{width}_t"


def raw_limits(sig):
    """DBC physical [min, max] in raw units, rounded inwards, within the bits."""
    lo_bits = -(1 << (sig.length - 1)) if sig.is_signed else 0
    hi_bits = (1 << (sig.length - 1)) - 1 if sig.is_signed else (1 << sig.length) - 1
    mn = sig.minimum if sig.minimum is not None else lo_bits * sig.scale + sig.offset
    mx = sig.maximum if sig.maximum is not None else hi_bits * sig.scale + sig.offset
    rmin = math.ceil((mn - sig.offset) / sig.scale - 1e-9)
    rmax = math.floor((mx - sig.offset) / sig.scale + 1e-9)
    rmin = max(rmin, lo_bits)
    rmax = min(rmax, hi_bits)
    if rmin > rmax:
        raise ContractError(f"signal {sig.name}: empty raw range")
    return mn, mx, rmin, rmax


def check_message(m):
    where = f"message {m.name} (0x{m.frame_id:03x})"
    if m.is_extended_frame or m.frame_id > 0x7FF:
        raise ContractError(f"{where}: not a standard 11-bit ID")
    if m.is_multiplexed():
        raise ContractError(f"{where}: multiplexing is not supported")
    if not m.comment:
        raise ContractError(f"{where}: no comment (CM_ BO_)")
    if not 1 <= m.length <= 8:
        raise ContractError(f"{where}: DLC {m.length} is not classic CAN")
    if len(m.senders) != 1:
        raise ContractError(f"{where}: needs exactly one sender, has {m.senders}")
    cycle = m.cycle_time
    timeout = attr(m, "DbwTimeoutMs")
    e2e = attr(m, "DbwE2E", 0)
    if not cycle or cycle <= 0:
        raise ContractError(f"{where}: no GenMsgCycleTime")
    if timeout is None or timeout <= cycle:
        raise ContractError(f"{where}: DbwTimeoutMs {timeout} must exceed the cycle {cycle} ms")
    if e2e not in (0, 1):
        raise ContractError(f"{where}: DbwE2E must be 0 or 1")
    names = [s.name for s in m.signals]
    for s in m.signals:
        sw = f"{where} signal {s.name}"
        if not s.comment:
            raise ContractError(f"{sw}: no comment (CM_ SG_)")
        if s.byte_order != "little_endian":
            raise ContractError(f"{sw}: only Intel (little-endian) signals are supported")
        if s.is_float:
            raise ContractError(f"{sw}: float signals are not supported")
        if s.length > 32:
            raise ContractError(f"{sw}: signals longer than 32 bits are not supported")
        if s.scale == 0:
            raise ContractError(f"{sw}: scale 0")
        if s.minimum is None or s.maximum is None:
            raise ContractError(f"{sw}: needs a [min|max] range")
        _, _, rmin, rmax = raw_limits(s)
        if s.choices:
            for v in s.choices:
                if not rmin <= int(v) <= rmax:
                    raise ContractError(f"{sw}: choice {v} outside the range")
    if e2e:
        if COUNTER not in names or CRC not in names:
            raise ContractError(f"{where}: E2E message needs signals {COUNTER} and {CRC}")
        c = m.get_signal_by_name(COUNTER)
        if c.length != 4 or c.is_signed or c.scale != 1 or c.offset != 0 \
                or c.start // 8 != (c.start + 3) // 8:
            raise ContractError(f"{where}: {COUNTER} must be 4 unsigned raw bits inside one byte")
        k = m.get_signal_by_name(CRC)
        if k.length != 8 or k.is_signed or k.scale != 1 or k.offset != 0 \
                or k.start != (m.length - 1) * 8:
            raise ContractError(f"{where}: {CRC} must be the unsigned last byte")
        if timeout >= 15 * cycle:
            raise ContractError(f"{where}: timeout {timeout} ms must be < 15 cycles "
                                "so a counter wrap is always seen as a timeout")
    elif COUNTER in names or CRC in names:
        raise ContractError(f"{where}: {COUNTER}/{CRC} signals on a message without DbwE2E")
    secoc = attr(m, "DbwSecOC", 0)
    if secoc not in (0, 1, 2):
        raise ContractError(f"{where}: DbwSecOC must be 0, 1 or 2")
    if secoc:
        # the one layout dbw_can_auth.h relies on: the authentic payload in
        # bytes 0..3, FRESHNESS at 32|4, MAC at 36|28, 8 bytes, no E2E
        if e2e:
            raise ContractError(f"{where}: DbwSecOC and DbwE2E exclude each other")
        if m.length != 8:
            raise ContractError(f"{where}: an authenticated message has DLC 8")
        for n, start, length in ((FRESHNESS, 32, 4), (MAC, 36, 28)):
            if n not in names:
                raise ContractError(f"{where}: authenticated message needs signal {n}")
            k = m.get_signal_by_name(n)
            if k.start != start or k.length != length or k.is_signed or k.scale != 1 \
                    or k.offset != 0:
                raise ContractError(f"{where}: {n} must be unsigned raw bits {start}|{length}")
        for k in m.signals:
            if k.name not in (FRESHNESS, MAC) and k.start + k.length > 32:
                raise ContractError(f"{where} signal {k.name}: outside the authentic "
                                    "payload (bytes 0..3)")
    elif FRESHNESS in names or MAC in names:
        raise ContractError(f"{where}: {FRESHNESS}/{MAC} signals on a message without DbwSecOC")


def generate(db, dbname, outdir):
    msgs = sorted(db.messages, key=lambda m: m.frame_id)
    for m in msgs:
        check_message(m)
    up = dbname.upper()
    guard = f"{up}_TABLE_H"
    h = []
    h.append(f"/* {dbname}_table.h: GENERATED by tools/gen_can_table.py from the DBC; do not edit. */")
    h.append(f"#ifndef {guard}")
    h.append(f"#define {guard}")
    h.append("")
    h.append('#include "can/dbw_can_desc.h"')
    h.append(f'#include "{dbname}.h"')
    h.append("")
    h.append(f"#define {up}_TABLE_N_MESSAGES {len(msgs)}")
    h.append(f"#define {up}_TABLE_MAX_SIGNALS {max(len(m.signals) for m in msgs)}")
    h.append("")
    h.append("/* Index of each message in the table (sorted by frame ID). */")
    h.append(f"enum {dbname}_table_index {{")
    for i, m in enumerate(msgs):
        h.append(f"    {up}_IDX_{camel_to_snake_case(m.name).upper()} = {i},")
    h.append("};")
    h.append("")
    h.append("/* Large enough for the generated struct of any message. */")
    h.append(f"union {dbname}_table_any_msg {{")
    for m in msgs:
        sn = camel_to_snake_case(m.name)
        h.append(f"    struct {dbname}_{sn}_t {sn};")
    h.append("};")
    h.append("")
    h.append(f"extern const struct dbw_can_msg_desc {dbname}_table[{up}_TABLE_N_MESSAGES];")
    h.append("")
    h.append("#endif")

    c = []
    c.append(f"/* {dbname}_table.c: GENERATED by tools/gen_can_table.py from the DBC; do not edit. */")
    c.append(f'#include "{dbname}_table.h"')
    c.append("")
    c.append("static bool raw_within(int64_t raw, int64_t lo, int64_t hi)")
    c.append("{\n    return raw >= lo && raw <= hi;\n}")
    c.append("")
    for m in msgs:
        ms = camel_to_snake_case(m.name)
        st = f"struct {dbname}_{ms}_t"
        fn = f"{dbname}_{ms}"
        c.append(f"/* ---- {m.name} (0x{m.frame_id:03x}) */")
        c.append(f"static int pack_{ms}(uint8_t *dst, const void *msg, size_t size)")
        c.append(f"{{\n    return {fn}_pack(dst, (const {st} *)msg, size);\n}}")
        c.append(f"static int unpack_{ms}(void *msg, const uint8_t *src, size_t size)")
        c.append(f"{{\n    return {fn}_unpack(({st} *)msg, src, size);\n}}")
        for s in m.signals:
            ss = camel_to_snake_case(s.name)
            tag = f"{ms}__{ss}"
            mn, mx, rmin, rmax = raw_limits(s)
            ct = c_type(s)
            c.append(f"static double get_{tag}(const void *msg)")
            c.append(f"{{\n    return {fn}_{ss}_decode(((const {st} *)msg)->{ss});\n}}")
            # The same expression as cantools' _encode, so the pre-check sees
            # exactly the value it will round: no out-of-type conversion ever.
            c.append(f"static dbw_status_t set_{tag}(void *msg, double v)")
            c.append("{")
            c.append(f"    double r = (v - {c_double(s.offset)}) / {c_double(s.scale)};")
            c.append(f"    if (!(r > {rmin}.0 - 0.5 && r < {rmax}.0 + 0.5))")
            c.append("        return DBW_E_RANGE;")
            c.append(f"    {ct} raw = {fn}_{ss}_encode(v);")
            c.append(f"    if (!raw_within((int64_t)raw, INT64_C({rmin}), INT64_C({rmax})))")
            c.append("        return DBW_E_RANGE;")
            c.append(f"    (({st} *)msg)->{ss} = raw;")
            c.append("    return DBW_OK;")
            c.append("}")
            c.append(f"static int64_t get_raw_{tag}(const void *msg)")
            c.append(f"{{\n    return (int64_t)((const {st} *)msg)->{ss};\n}}")
            c.append(f"static void set_raw_{tag}(void *msg, int64_t raw)")
            c.append(f"{{\n    (({st} *)msg)->{ss} = ({ct})raw;\n}}")
            if s.choices:
                items = sorted((int(v), str(n)) for v, n in s.choices.items())
                c.append(f"static const int64_t choices_{tag}[] = {{"
                         + ", ".join(f"INT64_C({v})" for v, _ in items) + "};")
                c.append(f"static const char *const choice_names_{tag}[] = {{"
                         + ", ".join(c_string(n) for _, n in items) + "};")
        c.append(f"static const struct dbw_can_signal_desc signals_{ms}[] = {{")
        for s in m.signals:
            ss = camel_to_snake_case(s.name)
            tag = f"{ms}__{ss}"
            mn, mx, rmin, rmax = raw_limits(s)
            if s.choices:
                ch = f"choices_{tag}, choice_names_{tag}, {len(s.choices)}"
            else:
                ch = "NULL, NULL, 0"
            c.append(f"    {{{c_string(s.name)}, {c_string(s.unit)}, {s.start}, {s.length}, "
                     f"{'true' if s.is_signed else 'false'}, {c_double(s.scale)}, "
                     f"{c_double(s.offset)}, {c_double(mn)}, {c_double(mx)}, "
                     f"INT64_C({rmin}), INT64_C({rmax}), {ch}, get_{tag}, set_{tag}, "
                     f"get_raw_{tag}, set_raw_{tag}}},")
        c.append("};")
        c.append("")
    c.append(f"const struct dbw_can_msg_desc {dbname}_table[{up}_TABLE_N_MESSAGES] = {{")
    for i, m in enumerate(msgs):
        ms = camel_to_snake_case(m.name)
        names = [s.name for s in m.signals]
        cnt = names.index(COUNTER) if COUNTER in names else -1
        crc = names.index(CRC) if CRC in names else -1
        fre = names.index(FRESHNESS) if FRESHNESS in names else -1
        mac = names.index(MAC) if MAC in names else -1
        c.append(f"    {{{i}, 0x{m.frame_id:03x}u, {c_string(m.name)}, {m.length}, "
                 f"{c_string(m.senders[0])}, {m.cycle_time}u, {attr(m, 'DbwTimeoutMs')}u, "
                 f"{'true' if attr(m, 'DbwE2E', 0) else 'false'}, {cnt}, {crc}, "
                 f"{attr(m, 'DbwSecOC', 0)}, {fre}, {mac}, "
                 f"pack_{ms}, unpack_{ms}, sizeof(struct {dbname}_{ms}_t), "
                 f"signals_{ms}, {len(m.signals)}}},")
    c.append("};")
    c.append("")

    os.makedirs(outdir, exist_ok=True)
    for name, lines in ((f"{dbname}_table.h", h), (f"{dbname}_table.c", c)):
        path = os.path.join(outdir, name)
        tmp = path + ".tmp"
        with open(tmp, "w") as f:
            f.write("\n".join(lines) + "\n")
        os.replace(tmp, path)


def markdown(db):
    rows = ["| ID | message | sender | cycle ms | timeout ms | E2E | SecOC |",
            "| --- | --- | --- | --- | --- | --- | --- |"]
    for m in sorted(db.messages, key=lambda m: m.frame_id):
        check_message(m)
        rows.append(f"| 0x{m.frame_id:03X} | {m.name} | {m.senders[0]} | {m.cycle_time} | "
                    f"{attr(m, 'DbwTimeoutMs')} | {'yes' if attr(m, 'DbwE2E', 0) else 'no'} | "
                    f"{('no', 'yes', 'sync')[attr(m, 'DbwSecOC', 0)]} |")
    return "\n".join(rows)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--database-name", default="minibaja")
    ap.add_argument("-o", "--output-directory")
    ap.add_argument("--markdown", action="store_true",
                    help="print the README's message table instead of generating C")
    ap.add_argument("dbc")
    a = ap.parse_args()
    if not a.markdown and not a.output_directory:
        ap.error("-o OUTDIR is required unless --markdown")
    try:
        db = cantools.database.load_file(a.dbc, strict=True)
        if a.markdown:
            print(markdown(db))
        else:
            generate(db, a.database_name, a.output_directory)
    except ContractError as e:
        print(f"{a.dbc}: {e}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
