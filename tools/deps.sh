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
pkg-config:cmd:pkg-config
gcc:cmd:gcc
g++:cmd:g++
clang:cmd:clang
python3-venv:py:venv
qemu-system-x86:cmd:qemu-system-x86_64
busybox-static:file:/bin/busybox
cpio:cmd:cpio
can-utils:cmd:candump
iproute2:cmd:ip
systemd:cmd:systemd-analyze
"

missing=""
for line in $NEEDED; do
    pkg=${line%%:*}; rest=${line#*:}; kind=${rest%%:*}; probe=${rest#*:}
    case $kind in
        pc)   pkg-config --exists "$probe" 2>/dev/null && continue ;;
        cmd)  command -v "$probe" >/dev/null 2>&1 && continue ;;
        file) [ -e "$probe" ] && continue ;;
        py)   python3 -c "import ensurepip, $probe" >/dev/null 2>&1 && continue ;;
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
