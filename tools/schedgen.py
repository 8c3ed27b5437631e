#!/usr/bin/env python3
"""tools/schedgen.py: offline checker and generator of the dbw task table.

Reads a task table (src/sched/tasks.tbl, format documented in that file),
computes every priority ceiling from the resource users, runs the fixed-
priority response-time analysis with priority-ceiling blocking

    R_i = C_i + B_i + sum_{j in hp(i)} ceil(R_i / T_j) * C_j
    B_i = max { cs(j, r) : prio(j) < prio(i), j uses r, ceiling(r) >= prio(i) }

for every periodic and sporadic task, bounds the aperiodic jobs run by the
background server, and prints a readable report.

    schedgen.py --table FILE --check [--machine]
        report on stdout; exit 0 schedulable, 1 unschedulable, 2 bad table
    schedgen.py --table FILE --out-c C --out-h H --report TXT
        same analysis; writes the report to TXT (always) and, only when the
        table is schedulable, the generated C table; on failure the report goes
        to stderr and the exit status is 1 (2 for a malformed table).

Python standard library only.
"""

import argparse
import math
import os
import re
import sys

PRIO_MIN, PRIO_MAX = 1, 49
UNIT_US = {"us": 1, "ms": 1000, "s": 1000000}


class TableError(Exception):
    pass


def parse_time(tok, where, what):
    m = re.fullmatch(r"(\d+)(us|ms|s)", tok)
    if not m:
        raise TableError(f"{where}: {what} '{tok}' is not a time (integer with us, ms or s)")
    return int(m.group(1)) * UNIT_US[m.group(2)]


def fmt_us(us):
    if us is None:
        return "-"
    if us == math.inf:
        return "inf"
    if us >= 1000000 and us % 1000000 == 0:
        return f"{us // 1000000}s"
    if us >= 1000 and us % 1000 == 0:
        return f"{us // 1000}ms"
    if us >= 1000:
        return f"{us / 1000:.3f}ms"
    return f"{us}us"


def parse(path):
    """Parse the table; returns a dict. Raises TableError with file:line."""
    t = {"auto_top": None, "resources": [], "server": None, "tasks": []}
    names = set()
    try:
        with open(path, encoding="utf-8") as f:
            lines = f.readlines()
    except OSError as e:
        raise TableError(f"{path}: cannot read: {e.strerror}")
    for n, raw in enumerate(lines, 1):
        where = f"{path}:{n}"
        line = raw.split("#", 1)[0].strip()
        if not line:
            continue
        if line.startswith("resource"):
            m = re.fullmatch(r'resource\s+(\w+)\s+"([^"]*)"', line)
            if not m:
                raise TableError(f'{where}: expected: resource NAME "description"')
            name = m.group(1)
            if name in names:
                raise TableError(f"{where}: name '{name}' declared twice")
            names.add(name)
            t["resources"].append({"name": name, "desc": m.group(2), "line": where})
            continue
        cols = line.split()
        key = cols[0]
        if key == "auto_top":
            if len(cols) != 2 or not cols[1].isdigit():
                raise TableError(f"{where}: expected: auto_top PRIORITY")
            t["auto_top"] = int(cols[1])
            if not PRIO_MIN <= t["auto_top"] <= PRIO_MAX:
                raise TableError(f"{where}: auto_top {cols[1]} outside {PRIO_MIN}..{PRIO_MAX}")
        elif key == "server":
            if len(cols) != 4:
                raise TableError(f"{where}: expected: server NAME POLICY PRIORITY")
            if t["server"]:
                raise TableError(f"{where}: a second server")
            if cols[2] != "background":
                raise TableError(f"{where}: server policy '{cols[2]}' unknown (only 'background')")
            if not cols[3].isdigit() or not PRIO_MIN <= int(cols[3]) <= PRIO_MAX:
                raise TableError(f"{where}: server priority '{cols[3]}' outside {PRIO_MIN}..{PRIO_MAX}")
            t["server"] = {"name": cols[1], "policy": cols[2], "prio": int(cols[3]), "line": where}
        elif key == "task":
            if len(cols) != 11:
                raise TableError(f"{where}: a task has 10 columns after 'task' "
                                 f"(NAME KIND PERIOD OFFSET DEADLINE PRIO BUDGET CRIT WHEN USES), "
                                 f"found {len(cols) - 1}")
            _, name, kind, per, off, dl, prio, bud, crit, when, uses = cols
            if not re.fullmatch(r"[A-Za-z_]\w*", name):
                raise TableError(f"{where}: task name '{name}' is not an identifier")
            if name in names:
                raise TableError(f"{where}: name '{name}' declared twice")
            names.add(name)
            if kind not in ("periodic", "sporadic", "aperiodic"):
                raise TableError(f"{where}: {name}: kind '{kind}' is not periodic, sporadic or aperiodic")
            task = {"name": name, "kind": kind, "line": where}
            if kind == "aperiodic":
                for col, tok in (("PERIOD", per), ("OFFSET", off), ("PRIO", prio)):
                    if tok != "-":
                        raise TableError(f"{where}: {name}: an aperiodic job has no {col} (use -)")
                task["period"] = None
                task["offset"] = None
                task["prio"] = None
                task["deadline"] = None if dl == "-" else parse_time(dl, where, "deadline")
            else:
                task["period"] = parse_time(per, where, "period")
                if task["period"] <= 0:
                    raise TableError(f"{where}: {name}: period must be > 0")
                if kind == "periodic":
                    task["offset"] = parse_time(off, where, "offset")
                    if task["offset"] >= task["period"]:
                        raise TableError(f"{where}: {name}: offset {off} not below the period {per}")
                else:
                    if off != "-":
                        raise TableError(f"{where}: {name}: a sporadic task has no offset (use -)")
                    task["offset"] = None
                task["deadline"] = task["period"] if dl == "=" else parse_time(dl, where, "deadline")
                if task["deadline"] > task["period"]:
                    raise TableError(f"{where}: {name}: deadline {dl} beyond the period {per} "
                                     f"(the analysis needs D <= T)")
                if prio == "auto":
                    task["prio"] = "auto"
                elif prio.isdigit() and PRIO_MIN <= int(prio) <= PRIO_MAX:
                    task["prio"] = int(prio)
                else:
                    raise TableError(f"{where}: {name}: priority '{prio}' is not auto or {PRIO_MIN}..{PRIO_MAX}")
            task["budget"] = parse_time(bud, where, "budget")
            if task["budget"] <= 0:
                raise TableError(f"{where}: {name}: budget must be > 0")
            if task["deadline"] is not None and task["budget"] > task["deadline"]:
                raise TableError(f"{where}: {name}: budget {bud} exceeds its deadline")
            if crit not in ("hard", "soft"):
                raise TableError(f"{where}: {name}: criticality '{crit}' is not hard or soft")
            if kind == "aperiodic" and crit == "hard":
                raise TableError(f"{where}: {name}: an aperiodic job in a background server cannot be hard")
            task["hard"] = crit == "hard"
            if when not in ("any", "stopped"):
                raise TableError(f"{where}: {name}: WHEN '{when}' is not any or stopped")
            if when == "stopped" and kind != "aperiodic":
                raise TableError(f"{where}: {name}: only aperiodic jobs can be restricted to 'stopped'")
            task["stopped_only"] = when == "stopped"
            task["uses"] = []
            if uses != "-":
                seen = set()
                for item in uses.split(","):
                    m = re.fullmatch(r"(\w+):(\w+)", item)
                    if not m:
                        raise TableError(f"{where}: {name}: use '{item}' is not RES:CS")
                    res, cs = m.group(1), parse_time(m.group(2), where, f"critical section of {m.group(1)}")
                    if res in seen:
                        raise TableError(f"{where}: {name}: resource '{res}' listed twice")
                    seen.add(res)
                    if cs <= 0 or cs > task["budget"]:
                        raise TableError(f"{where}: {name}: critical section on '{res}' must be "
                                         f"> 0 and within the budget {bud}")
                    task["uses"].append((res, cs))
            t["tasks"].append(task)
        else:
            raise TableError(f"{where}: unknown record '{key}' (auto_top, resource, server, task)")

    if not t["tasks"]:
        raise TableError(f"{path}: no tasks")
    resnames = [r["name"] for r in t["resources"]]
    for task in t["tasks"]:
        for res, _ in task["uses"]:
            if res not in resnames:
                raise TableError(f"{task['line']}: {task['name']}: resource '{res}' is not declared")
    for r in t["resources"]:
        if not any(res == r["name"] for task in t["tasks"] for res, _ in task["uses"]):
            raise TableError(f"{r['line']}: resource '{r['name']}' has no user (no ceiling can be computed)")
    aper = [x for x in t["tasks"] if x["kind"] == "aperiodic"]
    if aper and not t["server"]:
        raise TableError(f"{path}: aperiodic jobs ({aper[0]['name']}, ...) but no server record")
    return t


def assign_priorities(t):
    """Resolve "auto" by deadline monotonic from auto_top downward, skipping
    priorities taken explicitly. Rejects duplicates."""
    analysed = [x for x in t["tasks"] if x["kind"] != "aperiodic"]
    explicit = {}
    for x in analysed:
        if x["prio"] != "auto":
            if x["prio"] in explicit:
                raise TableError(f"{x['line']}: {x['name']}: priority {x['prio']} already taken by "
                                 f"{explicit[x['prio']]} (priorities must be distinct)")
            explicit[x["prio"]] = x["name"]
    autos = [x for x in analysed if x["prio"] == "auto"]
    if autos and t["auto_top"] is None:
        raise TableError(f"{autos[0]['line']}: {autos[0]['name']}: 'auto' priority needs an auto_top record")
    order = {id(x): i for i, x in enumerate(t["tasks"])}
    autos.sort(key=lambda x: (x["deadline"], 0 if x["hard"] else 1, x["period"], order[id(x)]))
    p = t["auto_top"]
    for x in autos:
        while p in explicit:
            p -= 1
        if p < PRIO_MIN:
            raise TableError(f"{x['line']}: {x['name']}: auto priorities ran below {PRIO_MIN}")
        x["prio"] = p
        x["prio_auto"] = True
        p -= 1
    srv = t["server"]
    if srv:
        for x in analysed:
            if x["prio"] <= srv["prio"]:
                raise TableError(f"{x['line']}: {x['name']}: priority {x['prio']} not above the "
                                 f"background server's {srv['prio']}")
        if srv["prio"] in explicit:
            raise TableError(f"{srv['line']}: server priority {srv['prio']} taken by {explicit[srv['prio']]}")
        for x in t["tasks"]:
            if x["kind"] == "aperiodic":
                x["prio"] = srv["prio"]


def analyse(t):
    """Ceilings, blocking, RTA, utilisation. Fills fields in place; returns
    True when every task meets its deadline bound."""
    tasks = t["tasks"]
    for r in t["resources"]:
        users = [(x["prio"], x["name"]) for x in tasks for res, _ in x["uses"] if res == r["name"]]
        r["ceiling"] = max(p for p, _ in users)
        r["users"] = [n for _, n in sorted(users, reverse=True)]
    ceil = {r["name"]: r["ceiling"] for r in t["resources"]}
    analysed = sorted([x for x in tasks if x["kind"] != "aperiodic"], key=lambda x: -x["prio"])
    aper = [x for x in tasks if x["kind"] == "aperiodic"]

    ok = True
    t["U"] = sum(x["budget"] / x["period"] for x in analysed)
    for x in analysed:
        # blocking: one critical section of a lower-priority task (aperiodic
        # jobs included, at the server's priority) on a resource whose ceiling
        # reaches this task's priority
        b, by = 0, None
        for y in tasks:
            if y["prio"] >= x["prio"]:
                continue
            for res, cs in y["uses"]:
                if ceil[res] >= x["prio"] and cs > b:
                    b, by = cs, f"{y['name']}/{res}"
        x["B"], x["B_by"] = b, by
        hp = [y for y in analysed if y["prio"] > x["prio"]]
        r = x["budget"] + b
        while True:
            nxt = x["budget"] + b + sum(math.ceil(r / y["period"]) * y["budget"] for y in hp)
            if nxt == r or nxt > x["deadline"]:
                r = nxt
                break
            r = nxt
        x["R"] = r
        x["ok"] = r <= x["deadline"]
        ok = ok and x["ok"]

    # background server: jobs run in posting order, each at most once pending,
    # so the work ahead of and including a job is at most one instance of every
    # aperiodic job; every analysed task interferes.
    t["W"] = sum(x["budget"] for x in aper)
    for x in aper:
        x["B"], x["B_by"] = 0, None
        if t["U"] >= 1.0:
            x["R"] = math.inf
        else:
            r = t["W"]
            limit = x["deadline"] if x["deadline"] is not None else 3600 * 1000000
            while True:
                nxt = t["W"] + sum(math.ceil(r / y["period"]) * y["budget"] for y in analysed)
                if nxt == r or nxt > limit:
                    r = nxt
                    break
                r = nxt
            x["R"] = r
        x["ok"] = x["deadline"] is None or x["R"] <= x["deadline"]
        ok = ok and x["ok"]
    if t["U"] > 1.0:
        ok = False
    t["ok"] = ok
    return ok


def report(t, path, machine=False):
    out = []
    analysed = sorted([x for x in t["tasks"] if x["kind"] != "aperiodic"], key=lambda x: -x["prio"])
    aper = [x for x in t["tasks"] if x["kind"] == "aperiodic"]
    n = len(analysed)
    ll = n * (2 ** (1 / n) - 1) if n else 1.0
    out.append(f"dbw schedule report for {path}")
    out.append("fixed priorities (SCHED_FIFO), immediate priority ceiling (PTHREAD_PRIO_PROTECT),")
    out.append("one CPU (all RT threads pinned to one core), critical instant (offsets ignored: safe bound)")
    out.append("")
    out.append("resources (ceiling = max priority of the users):")
    for r in t["resources"]:
        out.append(f"  {r['name']:<8} ceiling {r['ceiling']:>2}  users {', '.join(r['users'])}")
    out.append("")
    out.append("periodic and sporadic tasks, highest priority first (R = C + B + sum ceil(R/Tj) Cj):")
    out.append(f"  {'task':<11}{'kind':<9}{'prio':>4} {'crit':<5}{'T':>8}{'C':>9}{'B':>8}{'R':>10}{'D':>8}  verdict  blocked by")
    for x in analysed:
        pr = f"{x['prio']}" + ("a" if x.get("prio_auto") else "")
        v = "ok" if x["ok"] else "MISS"
        out.append(f"  {x['name']:<11}{x['kind']:<9}{pr:>4} {'hard' if x['hard'] else 'soft':<5}"
                   f"{fmt_us(x['period']):>8}{fmt_us(x['budget']):>9}{fmt_us(x['B']):>8}"
                   f"{fmt_us(x['R']):>10}{fmt_us(x['deadline']):>8}  {v:<7}  {x['B_by'] or '-'}")
    out.append("  (prio 'a' = assigned by deadline monotonic from auto_top; B = longest critical section of a")
    out.append("   lower-priority task on a resource whose ceiling >= prio; for a MISS, R is the first")
    out.append("   iterate beyond D, where the analysis stops)")
    out.append("")
    if t["server"]:
        s = t["server"]
        out.append(f"aperiodic server '{s['name']}': {s['policy']}, SCHED_FIFO {s['prio']} "
                   f"(adds no interference above it; blocks only through its critical sections)")
        out.append(f"  jobs run in posting order, at most one pending instance each: "
                   f"work ahead of a job W = sum C = {fmt_us(t['W'])}")
        out.append(f"  R = W + sum ceil(R/Tj) Cj over every periodic/sporadic task")
        out.append(f"  {'job':<11}{'when':<9}{'C':>9}{'R':>10}{'D':>8}  verdict  critical sections")
        for x in aper:
            v = "ok" if x["ok"] else "MISS"
            cs = ", ".join(f"{r}:{fmt_us(c)}" for r, c in x["uses"]) or "-"
            out.append(f"  {x['name']:<11}{'stopped' if x['stopped_only'] else 'any':<9}"
                       f"{fmt_us(x['budget']):>9}{fmt_us(x['R']):>10}{fmt_us(x['deadline']):>8}  {v:<7}  {cs}")
        out.append("")
    out.append(f"utilisation U = sum C/T = {t['U']:.4f}  (Liu-Layland bound for {n} tasks: {ll:.4f}; "
               f"information only, the verdict is the RTA)")
    bad = [x["name"] for x in t["tasks"] if not x["ok"]]
    if t["U"] > 1.0:
        bad.append("U > 1")
    if t["ok"]:
        out.append("verdict: SCHEDULABLE")
    else:
        out.append(f"verdict: UNSCHEDULABLE ({', '.join(bad)})")
    if machine:
        out.append("")
        for x in analysed + aper:
            r = "inf" if x["R"] == math.inf else str(x["R"])
            d = "-" if x["deadline"] is None else str(x["deadline"])
            out.append(f"task {x['name']} prio={x['prio']} C={x['budget']} B={x['B']} R={r} D={d} "
                       f"{'ok' if x['ok'] else 'miss'}")
        for r in t["resources"]:
            out.append(f"resource {r['name']} ceiling={r['ceiling']}")
        out.append(f"U={t['U']:.6f}")
    return "\n".join(out) + "\n"


def c_ident(name):
    return re.sub(r"\W", "_", name).upper()


def c_str(s):
    """A C string literal of s (ASCII; control characters escaped)."""
    out = []
    for ch in s:
        if ch in '\\"':
            out.append("\\" + ch)
        elif ch == "\n":
            out.append("\\n")
        elif ord(ch) < 32 or ord(ch) > 126:
            out.append(f"\\{ord(ch) & 0xff:03o}")
        else:
            out.append(ch)
    return '"' + "".join(out) + '"'


def gen_h(t, src):
    lines = [
        f"/* dbw_task_table.h: GENERATED by tools/schedgen.py from {src}. Do not edit. */",
        "#ifndef DBW_TASK_TABLE_H",
        "#define DBW_TASK_TABLE_H",
        "",
        '#include "sched/dbw_sched_table.h"',
        "",
        "enum dbw_task_id {",
    ]
    for i, x in enumerate(t["tasks"]):
        lines.append(f"    DBW_TASK_{c_ident(x['name'])} = {i},")
    lines += [f"    DBW_TASK_COUNT = {len(t['tasks'])}", "};", "", "enum dbw_res_id {"]
    for i, r in enumerate(t["resources"]):
        lines.append(f"    DBW_RES_{c_ident(r['name'])} = {i},")
    lines += [f"    DBW_RES_COUNT = {len(t['resources'])}", "};", "",
              "/* The shipped, checked table (ceilings and response bounds computed offline). */",
              "extern const struct dbw_task_table dbw_task_table;", "",
              "/* The checker's report for it (what schedule-report.txt holds). */",
              "extern const char dbw_task_table_report[];", "", "#endif", ""]
    return "\n".join(lines)


def gen_c(t, src, rep):
    kinds = {"periodic": "DBW_TASK_PERIODIC", "sporadic": "DBW_TASK_SPORADIC",
             "aperiodic": "DBW_TASK_APERIODIC"}
    resid = {r["name"]: i for i, r in enumerate(t["resources"])}
    lines = [f"/* dbw_task_table.c: GENERATED by tools/schedgen.py from {src}. Do not edit. */",
             '#include "dbw_task_table.h"', "", "static const struct dbw_res_desc resources[] = {"]
    for r in t["resources"]:
        lines.append(f"    {{ .name = {c_str(r['name'])}, .description = {c_str(r['desc'])}, "
                     f".ceiling = {r['ceiling']} }},")
    lines += ["};", "", "static const struct dbw_task_desc tasks[] = {"]
    us = 1000
    for x in t["tasks"]:
        uses = ", ".join(f"{{ .res = {resid[r]}, .cs_ns = {cs * us} }}" for r, cs in x["uses"])
        r = 0 if x["R"] == math.inf else x["R"] * us
        lines += [
            "    {",
            f"        .name = {c_str(x['name'])},",
            f"        .kind = {kinds[x['kind']]},",
            f"        .period_ns = {(x['period'] or 0) * us},",
            f"        .offset_ns = {(x['offset'] or 0) * us},",
            f"        .deadline_ns = {(x['deadline'] or 0) * us},",
            f"        .priority = {x['prio']},",
            f"        .budget_ns = {x['budget'] * us},",
            f"        .hard = {1 if x['hard'] else 0},",
            f"        .stopped_only = {1 if x['stopped_only'] else 0},",
            f"        .n_uses = {len(x['uses'])},",
            f"        .uses = {{ {uses} }}," if uses else "        .uses = { { 0, 0 } },",
            f"        .blocking_ns = {x['B'] * us},",
            f"        .response_bound_ns = {r},",
            "    },",
        ]
    lines += ["};", "",
              "const struct dbw_task_table dbw_task_table = {",
              "    .tasks = tasks,",
              f"    .n_tasks = {len(t['tasks'])},",
              "    .resources = resources,",
              f"    .n_resources = {len(t['resources'])},",
              f"    .server_priority = {t['server']['prio'] if t['server'] else 0},",
              f"    .utilisation_ppm = {round(t['U'] * 1e6)},",
              "};", "", "const char dbw_task_table_report[] ="]
    for ln in rep.splitlines():
        lines.append("    " + c_str(ln)[:-1] + '\\n"')
    lines += ["    ;", ""]
    return "\n".join(lines)


def write_atomic(path, text):
    d = os.path.dirname(path)
    if d:
        os.makedirs(d, exist_ok=True)
    tmp = path + ".tmp"
    with open(tmp, "w", encoding="utf-8") as f:
        f.write(text)
    os.replace(tmp, path)


def main(argv):
    ap = argparse.ArgumentParser(description="check and generate the dbw task table")
    ap.add_argument("--table", required=True, help="task table (src/sched/tasks.tbl)")
    ap.add_argument("--check", action="store_true", help="report only, exit 0/1/2")
    ap.add_argument("--machine", action="store_true", help="append machine-readable lines")
    ap.add_argument("--out-c")
    ap.add_argument("--out-h")
    ap.add_argument("--report")
    a = ap.parse_args(argv)
    if not a.check and not (a.out_c and a.out_h and a.report):
        ap.error("give --check, or all of --out-c, --out-h and --report")
    try:
        t = parse(a.table)
        assign_priorities(t)
        if len(t["tasks"]) > 32 or len(t["resources"]) > 16:
            raise TableError(f"{a.table}: at most 32 tasks and 16 resources (runtime limits)")
        if any(len(x["uses"]) > 8 for x in t["tasks"]):
            raise TableError(f"{a.table}: at most 8 resources per task (runtime limit)")
    except TableError as e:
        msg = f"schedgen: bad task table: {e}\n"
        if a.report:
            write_atomic(a.report, msg)
        sys.stderr.write(msg)
        return 2
    ok = analyse(t)
    rep = report(t, a.table, a.machine)
    if a.check:
        sys.stdout.write(rep)
        return 0 if ok else 1
    write_atomic(a.report, rep)
    if not ok:
        sys.stderr.write(rep)
        sys.stderr.write(f"schedgen: {a.table} is unschedulable; nothing generated\n")
        return 1
    src = os.path.relpath(a.table)
    write_atomic(a.out_h, gen_h(t, src))
    write_atomic(a.out_c, gen_c(t, src, rep))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
