#!/usr/bin/env python3
"""tests/fuzz/make_ini_dict.py: a libFuzzer dictionary for an INI schema.

Reads a dump of the schema (dbw-sim --dump, dbw-plant --dump-scenario,
dbw-gatewayd --check-config, or the vehicle file itself) on stdin and writes
its "[section]" headers, keys, "key = " prefixes and enum names from the
docs, plus the value syntax the loader must refuse or accept (nan, inf, hex,
exponents, bools, comments, CR), one libFuzzer dictionary entry a line.

    dbw-sim --dump S.ini | python3 tests/fuzz/make_ini_dict.py [WORD...] > tests/fuzz/fuzz_sim_scenario.dict
"""
import re
import sys

toks = []
seen = set()


def add(t):
    if t and t not in seen:
        seen.add(t)
        toks.append(t)


for line in sys.stdin:
    line = line.rstrip("\n")
    m = re.match(r"^\s*(\[[A-Za-z0-9_]+\])\s*$", line)
    if m:
        add(m.group(1))
        continue
    m = re.match(r"^\s*([A-Za-z0-9_]+)\s*=\s*([^;]*?)\s*(;(.*))?$", line)
    if m:
        add(m.group(1))
        add(m.group(1) + " = ")
        doc = m.group(4) or ""
        for alt in re.findall(r"\b([a-z_]+)(?=\s*\|)|(?<=\|\s)([a-z_]+)\b", doc):
            add(alt[0] or alt[1])
for t in sys.argv[1:]:  # extra words (enum names the docs do not list)
    add(t)
for t in ["nan", "inf", "-inf", "1e308", "1e-400", "4.9e-324", "-0", "0x", "0X7fffffff",
          "2147483648", "-2147483649", "true", "false", "yes", "off", "; ", "# ", "\r\n",
          "\n", " = ", "=", "[", "]", "\t", "\\x00"]:
    add(t)
for t in toks:
    # libFuzzer's dictionary syntax: printable ASCII, \\ \" and \xNN escapes only
    t = t.replace("\\x00", "\0")
    esc = "".join(c if 32 <= ord(c) < 127 and c not in '\\"' else
                  ("\\" + c if c in '\\"' else "\\x%02X" % ord(c)) for c in t)
    print(f'"{esc}"')
