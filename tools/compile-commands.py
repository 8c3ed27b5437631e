#!/usr/bin/env python3
"""tools/compile-commands.py [MAKE ARGS...]: print a compile_commands.json
(the clang tooling database: clangd, clang-tidy) for the tree as make builds
it: the compile commands of `make -Bn V=1 all ARGS` (nothing is built), one
entry per source, with make's real flags. Used by `make compile_commands.json`."""
import json
import os
import shlex
import subprocess
import sys


def main():
    top = os.getcwd()
    cmd = [os.environ.get("MAKE", "make"), "--no-print-directory", "-Bn", "V=1", "all"] + sys.argv[1:]
    out = subprocess.run(cmd, capture_output=True, text=True)
    if out.returncode != 0:
        sys.stderr.write(out.stderr)
        sys.exit(f"compile-commands: {' '.join(cmd)} failed")
    entries, seen = [], set()
    for line in out.stdout.splitlines():
        if " -c -o " not in line:
            continue
        try:
            args = shlex.split(line)
        except ValueError:
            continue
        if "-c" not in args or "-o" not in args:
            continue
        src = args[-1]
        if not src.endswith((".c", ".cpp", ".cc")) or src in seen:
            continue
        seen.add(src)
        entries.append({"directory": top, "file": os.path.join(top, src), "arguments": args,
                        "output": os.path.join(top, args[args.index("-o") + 1])})
    if not entries:
        sys.exit("compile-commands: make printed no compile command")
    json.dump(entries, sys.stdout, indent=1)
    sys.stdout.write("\n")
    print(f"compile-commands: {len(entries)} sources", file=sys.stderr)


if __name__ == "__main__":
    main()
