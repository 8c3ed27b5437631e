#!/bin/sh
# tests/test_version.sh: every built program answers --version with its name
# and the one version string of the build ($(GEN)/dbw_version_gen.h, from
# `git describe --tags --always --dirty` at build time or "unknown"). TAP.
set -u
BUILD=${BUILD:-build}
n=0
tap() { n=$((n + 1)); if [ "$1" -eq 0 ]; then echo "ok $n - $2"; else echo "not ok $n - $2"; fi; }
want=$(sed -n 's/^#define DBW_VERSION "\(.*\)"$/\1/p' "$BUILD/gen/dbw_version_gen.h" 2>/dev/null)
[ -n "$want" ]; tap $? "the build's version string: '$want' ($BUILD/gen/dbw_version_gen.h)"
progs=$(ls "$BUILD"/bin/dbw-* 2>/dev/null)
[ -n "$progs" ]; tap $? "programs built: $(echo $progs | wc -w)"
for p in $progs; do
    name=$(basename "$p")
    out=$(timeout 10 "$p" --version 2>&1); rc=$?
    [ $rc -eq 0 ] && [ "$out" = "$name $want" ]
    tap $? "$name --version: '$out' (rc $rc)"
done
# the string is what git says of this tree (when it is one and unchanged since the build)
if g=$(git describe --tags --always --dirty 2>/dev/null); then
    if [ "$g" = "$want" ]; then tap 0 "the version is git describe of the tree ($g)"
    else echo "ok $((n + 1)) - the version is git describe of the tree # SKIP tree changed since the build (now $g, built $want)"; n=$((n + 1)); fi
fi
echo "1..$n"
