#!/usr/bin/env python3
"""tools/convert-asserts.py FILE...: rewrite, in cmocka test sources, the
single-line asserts whose failure prints nothing useful into the asserts of
tests/dbw_test_assert.h that print their values (issue 14). Only whole lines
of these two shapes change, everything else stays byte for byte:

  assert_true(fabs(A - B) <= T);   ->  assert_near(A, B, T);
  assert_true(fabs(A - B) < T);    ->  assert_near_lt(A, B, T);
  assert_true(fabs(X) <= T);       ->  assert_near(X, 0.0, T);
  assert_int_equal(S, DBW_xxx);    ->  assert_status(S, DBW_xxx);
  assert_int_equal(f(..., &e), DBW_xxx);  ->  assert_status_err(f(..., &e), DBW_xxx, &e);
      (when the call's last argument is &NAME of a `struct dbw_error NAME` of the file)

A - B is split at its last top-level " - " (left-associative, so A may hold
more terms) only when B has no top-level + or -; T must be one arithmetic
expression (no comparison, logic, ternary or comma at its top level).
Anything else is left alone. Adds #include "dbw_test_assert.h" after
<cmocka.h> where a line changed. Prints what it changed per file.
Re-runnable: converted lines no longer match."""
import re
import sys

LINE = re.compile(r"^(\s*)assert_true\((.*)\);(\s*(?:/\*.*\*/|//.*)?)$")
STATUS = re.compile(r"^(\s*)assert_int_equal\((.*), (DBW_(?:OK|E_[A-Z_]+))\);(\s*(?:/\*.*\*/|//.*)?)$")


def top_level(s):
    """yield (index, char) of characters at paren/bracket depth 0 outside strings"""
    depth, q = 0, None
    for i, c in enumerate(s):
        if q:
            if c == q and s[i - 1] != "\\":
                q = None
            continue
        if c in "\"'":
            q = c
        elif c in "([{":
            depth += 1
        elif c in ")]}":
            depth -= 1
            if depth < 0:
                return
        elif depth == 0:
            yield i, c


def balanced(s):
    depth = 0
    for c in s:
        depth += c in "([{"
        depth -= c in ")]}"
        if depth < 0:
            return False
    return depth == 0


def split_fabs(body):
    """body = 'fabs(INNER) OP T' -> (INNER, OP, T) or None"""
    if not body.startswith("fabs("):
        return None
    depth = 0
    for i in range(4, len(body)):
        depth += body[i] == "("
        depth -= body[i] == ")"
        if depth == 0:
            break
    else:
        return None
    inner, rest = body[5:i], body[i + 1:].strip()
    m = re.fullmatch(r"(<=|<)\s*(.+)", rest)
    if not m or not balanced(inner) or not balanced(m.group(2)):
        return None
    t = m.group(2)
    tl = "".join(c for _, c in top_level(t.replace("->", ".")))
    if re.search(r"[<>=!&|?,]", tl):
        return None
    return inner, m.group(1), t


def split_minus(inner):
    """A - B at the last top-level ' - ' with no top-level +/- in B, else None"""
    pos = [i for i, c in top_level(inner) if c == "-" and inner[i - 1:i + 2] == " - "]
    if not pos:
        return None
    i = pos[-1]
    a, b = inner[:i].rstrip(), inner[i + 2:].strip()
    if any(c in "+-" and j > 0 for j, c in top_level(b) if b[j - 1] == " "):
        return None
    if not a or not b:
        return None
    return a, b


def convert(text):
    errs = set(re.findall(r"struct dbw_error\s+(\w+)\s*(?:=|;|\[)", text))
    out, n_near, n_status = [], 0, 0
    for line in text.split("\n"):
        m = LINE.match(line)
        if m:
            f = split_fabs(m.group(2))
            if f:
                inner, op, t = f
                ab = split_minus(inner)
                if ab is None and not any(c in "+-" and j > 0 and inner[j - 1] == " " for j, c in top_level(inner)):
                    ab = (inner, "0.0")
                if ab:
                    mac = "assert_near" if op == "<=" else "assert_near_lt"
                    out.append(f"{m.group(1)}{mac}({ab[0]}, {ab[1]}, {t});{m.group(3)}")
                    n_near += 1
                    continue
        m = STATUS.match(line)
        if m and balanced(m.group(2)):
            expr, want = m.group(2), m.group(3)
            tl = [(i, c) for i, c in top_level(expr)]
            if not any(c == "," for _, c in tl):  # one expression
                em = re.search(r",\s*&(\w+)\)$", expr)
                if em and em.group(1) in errs and expr.endswith(")"):
                    out.append(f"{m.group(1)}assert_status_err({expr}, {want}, &{em.group(1)});{m.group(4)}")
                else:
                    out.append(f"{m.group(1)}assert_status({expr}, {want});{m.group(4)}")
                n_status += 1
                continue
        out.append(line)
    text2 = "\n".join(out)
    if (n_near or n_status) and '#include "dbw_test_assert.h"' not in text2:
        text2 = text2.replace("#include <cmocka.h>\n", "#include <cmocka.h>\n\n#include \"dbw_test_assert.h\"\n", 1)
    return text2, n_near, n_status


def main():
    tot = [0, 0]
    for p in sys.argv[1:]:
        s = open(p).read()
        s2, a, b = convert(s)
        if s2 != s:
            open(p, "w").write(s2)
        tot[0] += a
        tot[1] += b
        print(f"{p}: {a} float asserts, {b} status asserts")
    print(f"total: {tot[0]} float asserts, {tot[1]} status asserts")


if __name__ == "__main__":
    main()
