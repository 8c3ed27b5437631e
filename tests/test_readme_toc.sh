#!/bin/sh
# tests/test_readme_toc.sh: README.md's table of contents is the one
# tools/readme-toc.py makes from its headings (after adding a section, run
# tools/readme-toc.py), and its links point at headings that exist.
set -u
top=$(cd "$(dirname "$0")/.." && pwd)
cd "$top"
out=$(python3 tools/readme-toc.py --check README.md 2>&1)
if [ $? -eq 0 ]; then echo "ok 1 - README.md's table of contents is current ($out)"
else echo "not ok 1 - README.md's table of contents is current"; printf '%s\n' "$out" | sed 's/^/#   /'; fi
n=$(sed -n '/^<!-- toc -->$/,/^<!-- \/toc -->$/p' README.md | grep -c '^ *- \[')
if [ "$n" -ge 10 ]; then echo "ok 2 - the table of contents has $n entries"; else echo "not ok 2 - the table of contents has $n entries (want >= 10)"; fi
echo "1..2"
