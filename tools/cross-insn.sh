#!/bin/sh
# tools/cross-insn.sh: per-step instruction counts of the LGPC and E-SSPC
# steps at N2 = Nu = 20 (dbw-ctl-xcheck --count) on x86-64, aarch64 and
# 32-bit big-endian PowerPC, all under qemu-user with the counting plugin
# tools/cross/insn_count.c (built here against qemu-plugin.h from Debian's
# qemu source package), and on x86-64 also natively under valgrind
# --tool=callgrind when valgrind is installed. Per step = (count at R2 steps
# - count at R1 steps) / (R2 - R1): start-up and design cancel out.
# Needs the host build and `make CROSS=...` of each target (make test-cross
# makes both). Prints a markdown table. Not part of make test.
# TARGETS="x86_64 aarch64 powerpc" (default) selects rows; CALLGRIND=0 skips valgrind.
set -eu
BUILD=${BUILD:-build}
R1=${R1:-1000} R2=${R2:-2000}
SRC=$BUILD/cross-src
plugin=$SRC/qemu-plugin/libinsn_count.so
if [ ! -f "$plugin" ]; then
    mkdir -p "$SRC/qemu-plugin"
    tarball=$(ls "$SRC"/qemu_*.orig.tar.xz 2>/dev/null | head -n 1 || true)
    if [ -z "$tarball" ]; then
        (cd "$SRC" && apt-get source --download-only -qq qemu >qemu.fetch.log 2>&1) || {
            echo "cross-insn: apt-get source qemu failed (deb-src line: make deps)" >&2; exit 1; }
        tarball=$(ls "$SRC"/qemu_*.orig.tar.xz | head -n 1)
    fi
    hdr=$(tar -tJf "$tarball" | grep 'include/qemu/qemu-plugin.h$')
    tar -xJf "$tarball" -C "$SRC/qemu-plugin" "$hdr"
    gcc -shared -fPIC -O2 -Wall -Wextra -Werror -I "$SRC/qemu-plugin/$(dirname "$hdr")" \
        -o "$plugin" tools/cross/insn_count.c
fi

# qcount QEMU SYSROOT BIN KIND REPS: instructions of the whole run
qcount() {
    q=$1 root=$2 bin=$3
    shift 3
    if [ -n "$root" ]; then
        "$q" -L "$root" -plugin "$plugin" "$bin" --count "$@" 2>&1 >/dev/null | sed -n 's/^insns //p'
    else
        "$q" -plugin "$plugin" "$bin" --count "$@" 2>&1 >/dev/null | sed -n 's/^insns //p'
    fi
}
per_step() { echo $((($2 - $1) / (R2 - R1))); }

echo "| target | counter | LGPC unconstrained | LGPC constrained | E-SSPC unconstrained | E-SSPC constrained |"
echo "| --- | --- | --- | --- | --- | --- |"
for t in ${TARGETS:-x86_64 aarch64 powerpc}; do
    case $t in
        x86_64) q=qemu-x86_64 root= bin=$BUILD/bin/dbw-ctl-xcheck ;;
        aarch64) q=qemu-aarch64 root=/usr/aarch64-linux-gnu bin=$BUILD/cross-aarch64/bin/dbw-ctl-xcheck ;;
        powerpc) q=qemu-ppc root=$BUILD/cross-powerpc/sysroot bin=$BUILD/cross-powerpc/bin/dbw-ctl-xcheck ;;
    esac
    [ -x "$bin" ] || { echo "| $t | (not built: $bin) | | | | |"; continue; }
    line="| $t | qemu-user insn_count plugin |"
    for k in lgpc-unc lgpc-con essp-unc essp-con; do
        line="$line $(per_step "$(qcount $q "$root" "$bin" $k $R1)" "$(qcount $q "$root" "$bin" $k $R2)") |"
    done
    echo "$line"
done
if [ "${CALLGRIND:-1}" = 1 ] && command -v valgrind >/dev/null 2>&1; then
    line="| x86_64 | valgrind callgrind (Ir) |"
    for k in lgpc-unc lgpc-con essp-unc essp-con; do
        c=""
        for r in $R1 $R2; do
            c="$c $(valgrind --tool=callgrind --callgrind-out-file=/dev/null "$BUILD/bin/dbw-ctl-xcheck" --count $k $r 2>&1 |
                sed -n 's/.*Collected : *\([0-9]*\).*/\1/p')"
        done
        set -- $c
        line="$line $(per_step "$1" "$2") |"
    done
    echo "$line"
fi
echo
echo "(instructions per step = (count at $R2 steps - count at $R1 steps) / $((R2 - R1)); gcc 12 -O2 -g, default -march of each Debian toolchain)"
