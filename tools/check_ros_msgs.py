#!/usr/bin/env python3
"""tools/check_ros_msgs.py IDL PKGDIR: check the ROS 2 interface package
source PKGDIR (dbw_msgs/: msg/*.msg, package.xml, CMakeLists.txt) against the
operator IDL (src/operator/dbw_msgs.idl), field by field, as ROS 2 maps a .msg
to DDS (rosidl_generator_dds_idl: type dbw_msgs::msg::dds_::NAME_, fields in
order, uint8 -> octet, int32 -> long, uint32 -> unsigned long, int64 -> long
long, uint64 -> unsigned long long, float64 -> double, bool -> boolean,
string<=N -> string<N>, T[<=N] -> sequence<T, N>). Every IDL constant must be
a constant of exactly one .msg with the same type and value. Prints TAP.
Standard library only."""
import re
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

IDL2ROS = {"octet": "uint8", "long": "int32", "unsigned long": "uint32", "long long": "int64",
           "unsigned long long": "uint64", "double": "float64", "float": "float32",
           "boolean": "bool", "short": "int16", "unsigned short": "uint16"}
# ROS 2's own definition of builtin_interfaces/Time
ROS_TIME = [("int32", "sec"), ("uint32", "nanosec")]


def strip_comments(text):
    text = re.sub(r"/\*.*?\*/", "", text, flags=re.S)
    return re.sub(r"//[^\n]*", "", text)


def parse_idl(text):
    """-> (structs {module_path::Name_: [(idltype, field)]}, consts {NAME: (idltype, value, module)})"""
    text = strip_comments(text)
    structs, consts, stack = {}, {}, []
    tokens = re.finditer(r"module\s+(\w+)\s*\{|(?:@final\s+)?struct\s+(\w+)\s*\{(.*?)\}\s*;|"
                         r"const\s+([\w ]+?)\s+(\w+)\s*=\s*([^;]+);|\}\s*;", text, flags=re.S)
    for m in tokens:
        if m.group(1):
            stack.append(m.group(1))
        elif m.group(2):
            fields = []
            for decl in m.group(3).split(";"):
                decl = " ".join(decl.split())
                if not decl:
                    continue
                fm = re.fullmatch(r"(.+?)\s+(\w+)", decl)
                if not fm:
                    raise SystemExit(f"IDL: cannot read field '{decl}' of {m.group(2)}")
                fields.append((fm.group(1).replace(" ,", ","), fm.group(2)))
            structs["::".join(stack + [m.group(2)])] = fields
        elif m.group(5):
            consts[m.group(5)] = (" ".join(m.group(4).split()), int(m.group(6).strip(), 0), "::".join(stack))
        else:
            if stack:
                stack.pop()
    return structs, consts


def idl_to_ros(t, consts):
    """the .msg type of IDL type t"""
    m = re.fullmatch(r"sequence<\s*(\w+)\s*,\s*(\w+)\s*>", t)
    if m:
        bound = m.group(2)
        bound = consts[bound][1] if bound in consts else int(bound)
        return f"{idl_to_ros(m.group(1), consts)}[<={bound}]"
    m = re.fullmatch(r"string<(\d+)>", t.replace(" ", ""))
    if m:
        return f"string<={m.group(1)}"
    if t == "builtin_interfaces::msg::dds_::Time_":
        return "builtin_interfaces/Time"
    if t in IDL2ROS:
        return IDL2ROS[t]
    if t.endswith("_"):  # a type of this package
        return t[:-1]
    raise ValueError(f"no ROS 2 type for IDL type '{t}'")


def parse_msg(text):
    """-> (fields [(type, name)], consts {NAME: (type, value)})"""
    fields, consts = [], {}
    for raw in text.splitlines():
        line = raw.split("#", 1)[0].strip()
        if not line:
            continue
        m = re.fullmatch(r"(\S+)\s+([A-Z][A-Z0-9_]*)\s*=\s*(\S+)", line)
        if m:
            consts[m.group(2)] = (m.group(1), int(m.group(3), 0))
            continue
        m = re.fullmatch(r"(\S+)\s+([a-z][a-z0-9_]*)", line)
        if not m:
            raise ValueError(f"cannot read line '{raw}'")
        fields.append((m.group(1), m.group(2)))
    return fields, consts


def main():
    idl_path, pkg = Path(sys.argv[1]), Path(sys.argv[2])
    n = 0
    bad = 0

    def tap(ok, what, detail=()):
        nonlocal n, bad
        n += 1
        print(f"{'ok' if ok else 'not ok'} {n} - {what}")
        if not ok:
            bad += 1
            for d in detail:
                print(f"#   {d}")

    structs, iconsts = parse_idl(idl_path.read_text())
    ours = {k.split("::")[-1][:-1]: v for k, v in structs.items() if k.startswith("dbw_msgs::msg::dds_::")}
    time = structs.get("builtin_interfaces::msg::dds_::Time_")
    tap(time is not None and [(idl_to_ros(t, iconsts), f) for t, f in time] == ROS_TIME,
        "the IDL's builtin_interfaces::msg::dds_::Time_ is ROS 2's builtin_interfaces/Time (int32 sec, uint32 nanosec)",
        [f"IDL: {time}"])
    msgs = {p.stem: p for p in sorted((pkg / "msg").glob("*.msg"))}
    tap(set(msgs) == set(ours), f"one .msg per IDL struct of dbw_msgs::msg::dds_ ({len(ours)})",
        [f"only in the IDL: {sorted(set(ours) - set(msgs))}", f"only in msg/: {sorted(set(msgs) - set(ours))}"])
    mconsts = {}
    for name in sorted(ours):
        if name not in msgs:
            continue
        try:
            fields, consts = parse_msg(msgs[name].read_text())
        except ValueError as e:
            tap(False, f"msg/{name}.msg reads", [str(e)])
            continue
        want = [(idl_to_ros(t, iconsts), f) for t, f in ours[name]]
        diff = [f"field {i}: IDL {w}, msg {g}" for i, (w, g) in
                enumerate(zip(want + [None] * (len(fields) - len(want)), fields + [None] * (len(want) - len(fields))))
                if w != g]
        tap(not diff, f"msg/{name}.msg has the fields of {name}_ in order with their ROS 2 types ({len(want)})", diff)
        for c, v in consts.items():
            mconsts.setdefault(c, []).append((name, v))
    # constants: each IDL constant in exactly one .msg, same type and value
    cdiff = []
    for c, (t, v, _) in sorted(iconsts.items()):
        if not _.startswith("dbw_msgs"):
            continue
        where = mconsts.get(c, [])
        if len(where) != 1:
            cdiff.append(f"{c}: in {len(where)} .msg files ({[w for w, _ in where]}), want 1")
        elif where[0][1] != (IDL2ROS[t], v):
            cdiff.append(f"{c}: IDL {IDL2ROS[t]} {v}, msg/{where[0][0]}.msg {where[0][1]}")
    extra = sorted(set(mconsts) - set(iconsts))
    if extra:
        cdiff.append(f"constants only in msg/: {extra}")
    tap(not cdiff, f"every IDL constant is one .msg constant with its type and value ({len(iconsts)})", cdiff)
    # package.xml and CMakeLists.txt
    try:
        root = ET.parse(pkg / "package.xml").getroot()
        name = root.findtext("name")
        deps = {e.tag + ":" + (e.text or "") for e in root}
        need = {"buildtool_depend:rosidl_default_generators", "exec_depend:rosidl_default_runtime",
                "member_of_group:rosidl_interface_packages", "depend:builtin_interfaces"}
        tap(name == "dbw_msgs" and need <= deps and root.get("format") == "3",
            "package.xml: format 3, name dbw_msgs, rosidl generators and runtime, builtin_interfaces",
            [f"name {name}, format {root.get('format')}, missing {sorted(need - deps)}"])
    except (OSError, ET.ParseError) as e:
        tap(False, "package.xml reads", [str(e)])
    cm = (pkg / "CMakeLists.txt").read_text() if (pkg / "CMakeLists.txt").exists() else ""
    listed = set(re.findall(r'"msg/(\w+)\.msg"', cm))
    tap("rosidl_generate_interfaces" in cm and listed == set(msgs),
        "CMakeLists.txt generates every msg/*.msg (rosidl_generate_interfaces)",
        [f"listed {sorted(listed)}, files {sorted(msgs)}"])
    print(f"1..{n}")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
