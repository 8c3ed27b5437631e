#!/usr/bin/env python3
"""tools/readme-toc.py [--check] [README.md]: write (or, with --check, only
compare) the table of contents of README.md between the lines
"<!-- toc -->" and "<!-- /toc -->": one entry per "## " and "### " heading
outside code blocks, linked by GitHub's anchors (lower case, punctuation
dropped, spaces to '-', repeats numbered -1, -2 ...). --check exits 1 naming
what differs when the TOC is not current (tests/test_readme_toc.sh)."""
import re
import sys

START, END = "<!-- toc -->", "<!-- /toc -->"


def anchor(title, seen):
    a = re.sub(r"[`*]", "", title).strip().lower()
    a = re.sub(r"[^\w\- ]", "", a)
    a = a.replace(" ", "-")
    n = seen.get(a, 0)
    seen[a] = n + 1
    return a if n == 0 else f"{a}-{n}"


def toc(lines):
    out, seen, fence = [], {}, None
    for line in lines:
        m = re.match(r"^(```+|~~~+)", line)
        if m:
            if fence is None:
                fence = m.group(1)[0] * 3
            elif line.startswith(fence):
                fence = None
            continue
        if fence:
            continue
        m = re.match(r"^(#{1,6}) (.+?)\s*#*\s*$", line)
        if not m:
            continue
        level, title = len(m.group(1)), m.group(2)
        a = anchor(title, seen)
        if level in (2, 3) and title.lower() != "contents":
            out.append(f"{'  ' * (level - 2)}- [{title.replace('[', '').replace(']', '')}](#{a})")
    return out


def main():
    args = [a for a in sys.argv[1:] if a != "--check"]
    check = "--check" in sys.argv[1:]
    path = args[0] if args else "README.md"
    text = open(path, encoding="utf-8").read()
    lines = text.split("\n")
    if START not in lines or END not in lines:
        sys.exit(f"readme-toc: {path} has no '{START}' ... '{END}' lines")
    i, j = lines.index(START), lines.index(END)
    new = lines[:i + 1] + toc(lines) + lines[j:]
    if check:
        if new != lines:
            old_toc, new_toc = lines[i + 1:j], new[i + 1:new.index(END)]
            print(f"readme-toc: the table of contents of {path} is not current (run tools/readme-toc.py):")
            for l in sorted(set(old_toc) ^ set(new_toc)):
                print(("  + " if l in new_toc else "  - ") + l)
            return 1
        print(f"readme-toc: {path}: table of contents current ({j - i - 1} entries)")
        return 0
    if new != lines:
        open(path, "w", encoding="utf-8").write("\n".join(new))
        print(f"readme-toc: {path}: table of contents written ({new.index(END) - i - 1} entries)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
