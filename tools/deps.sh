#!/bin/sh
# tools/deps.sh: install what the build, the tests and hil/vm need.
# As root on Debian: apt-get installs whatever is missing. Otherwise: one
# message naming the missing packages, exit 1.
set -eu

# package : probe (pkg-config module or command)
NEEDED="
libeigen3-dev:pc:eigen3
libnlopt-dev:pc:nlopt
cyclonedds-dev:pc:CycloneDDS
cyclonedds-tools:cmd:idlc
libcmocka-dev:pc:cmocka
libinih-dev:pc:inih
libsystemd-dev:pc:libsystemd
libssl-dev:pc:libcrypto
pkg-config:cmd:pkg-config
gcc:cmd:gcc
g++:cmd:g++
clang:cmd:clang
clang-format:cmd:clang-format
libclang-rt-14-dev:fuzzer:clang
python3-venv:py:venv
python3-dev:pyh:Python.h
qemu-system-x86:cmd:qemu-system-x86_64
busybox-static:file:/bin/busybox
cpio:cmd:cpio
can-utils:cmd:candump
stress-ng:cmd:stress-ng
rt-tests:cmd:cyclictest
iproute2:cmd:ip
systemd:cmd:systemd-analyze
gcc-aarch64-linux-gnu:cmd:aarch64-linux-gnu-gcc
g++-aarch64-linux-gnu:cmd:aarch64-linux-gnu-g++
gcc-powerpc-linux-gnu:cmd:powerpc-linux-gnu-gcc
g++-powerpc-linux-gnu:cmd:powerpc-linux-gnu-g++
qemu-user:cmd:qemu-ppc
libc6-dev-arm64-cross:file:/usr/aarch64-linux-gnu/include/stdio.h
libc6-dev-powerpc-cross:file:/usr/powerpc-linux-gnu/include/stdio.h
cmake:cmd:cmake
dpkg-dev:cmd:dpkg-source
udev:file:/lib/systemd/systemd-udevd
"

# Cross builds (issue 17) build cmocka, inih and nlopt for the targets from
# Debian's source packages (tools/cross-deps.sh): apt-get source needs a
# deb-src line. Our own list file; debian.sources is never edited.
DEB_SRC=/etc/apt/sources.list.d/dbw-deb-src.list
if [ "$(id -u)" -eq 0 ] && [ ! -f "$DEB_SRC" ] &&
    ! grep -rqsE '^(deb-src|Types:.*deb-src)' /etc/apt/sources.list /etc/apt/sources.list.d/; then
    echo "deb-src http://deb.debian.org/debian bookworm main" >"$DEB_SRC"
    apt-get update -qq
fi

missing=""
for line in $NEEDED; do
    pkg=${line%%:*}; rest=${line#*:}; kind=${rest%%:*}; probe=${rest#*:}
    case $kind in
        pc)   pkg-config --exists "$probe" 2>/dev/null && continue ;;
        cmd)  command -v "$probe" >/dev/null 2>&1 && continue ;;
        file) [ -e "$probe" ] && continue ;;
        py)   python3 -c "import ensurepip, $probe" >/dev/null 2>&1 && continue ;;
        pyh)  python3 -c "import os, sys, sysconfig; sys.exit(not os.path.exists(os.path.join(sysconfig.get_paths()['include'], '$probe')))" 2>/dev/null && continue ;;
        # clang's libFuzzer runtime (make fuzz, tests/test_fuzz.sh): a fuzz target links
        fuzzer) command -v "$probe" >/dev/null 2>&1 &&
                printf 'int LLVMFuzzerTestOneInput(const char *d, unsigned long n) { return d && n; }\n' |
                "$probe" -x c -fsanitize=fuzzer -o /dev/null - >/dev/null 2>&1 && continue ;;
    esac
    missing="$missing $pkg"
done

[ -z "$missing" ] && exit 0

if [ "$(id -u)" -ne 0 ]; then
    echo "deps: missing Debian packages:$missing" >&2
    echo "deps: run as root: apt-get install$missing" >&2
    exit 1
fi
echo "deps: installing$missing"
export DEBIAN_FRONTEND=noninteractive
apt-get update -qq
# shellcheck disable=SC2086
apt-get install -y -qq --no-install-recommends $missing >/dev/null
