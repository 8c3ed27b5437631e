#!/bin/sh
# tools/cross-deps.sh TRIPLET PREFIX SRCDIR: build the libraries that the
# cross-built unit tests need and that Debian 12 does not package for every
# target (cmocka, inih, nlopt: none exists for 32-bit PowerPC, a ports
# architecture in Debian 12), as static libraries for TRIPLET
# (aarch64-linux-gnu, powerpc-linux-gnu) into PREFIX/{include,lib}, from
# Debian's own source packages (apt-get source: the same upstream versions
# and Debian patches as the host's -dev packages). The sources are fetched
# once into SRCDIR (needs a deb-src line: `make deps` adds one); nothing is
# committed. PREFIX/.complete marks a finished prefix.
#
# Eigen is header-only: the host's /usr/include/eigen3 serves every target.
set -eu
[ $# -eq 3 ] || { echo "usage: $0 TRIPLET PREFIX SRCDIR" >&2; exit 2; }
T=$1 PREFIX=$2 SRC=$3
command -v "$T-gcc" >/dev/null || { echo "cross-deps: no $T-gcc (make deps installs it)" >&2; exit 1; }
[ -f "$PREFIX/.complete" ] && exit 0
mkdir -p "$SRC" "$PREFIX/include" "$PREFIX/lib"
PREFIX=$(cd "$PREFIX" && pwd) SRC=$(cd "$SRC" && pwd)
JOBS=${JOBS:-2}

# fetch_newer PKG: the same from Debian 13's sources, through a list of our
# own that is removed again (the mirror here serves no source of bookworm's
# libinih 55; trixie's 59 has the same ini_parse_stream contract). Root only.
fetch_newer() {
    [ "$(id -u)" -eq 0 ] || return 1
    f=/etc/apt/sources.list.d/dbw-cross-trixie-src.list
    echo "deb-src http://deb.debian.org/debian trixie main" >"$f"
    apt-get update -qq >>"$SRC/$1.fetch.log" 2>&1
    rc=0
    (cd "$SRC" && apt-get source -qq -t trixie "$1" >>"$SRC/$1.fetch.log" 2>&1) || rc=1
    rm -f "$f"
    apt-get update -qq >>"$SRC/$1.fetch.log" 2>&1 || true
    return $rc
}

# fetch PKG: unpack Debian's source package PKG (patches applied) under $SRC
# once; prints its directory.
fetch() {
    d=$(ls -d "$SRC/$1"-[0-9]*/ 2>/dev/null | head -n 1 || true)
    if [ -z "$d" ]; then
        (cd "$SRC" && apt-get source -qq "$1" >"$SRC/$1.fetch.log" 2>&1) ||
            fetch_newer "$1" || {
            echo "cross-deps: apt-get source $1 failed (no deb-src line? run make deps as root):" >&2
            tail -n 5 "$SRC/$1.fetch.log" >&2
            exit 1
        }
        d=$(ls -d "$SRC/$1"-[0-9]*/ | head -n 1)
    fi
    echo "${d%/}"
}

case $T in
    aarch64-*) proc=aarch64 ;;
    powerpc-*) proc=ppc ;;
    *) proc=${T%%-*} ;;
esac
tc=$PREFIX/toolchain.cmake
cat >"$tc" <<EOF
set(CMAKE_SYSTEM_NAME Linux)
set(CMAKE_SYSTEM_PROCESSOR $proc)
set(CMAKE_C_COMPILER $T-gcc)
set(CMAKE_CXX_COMPILER $T-g++)
set(CMAKE_FIND_ROOT_PATH /usr/$T)
set(CMAKE_FIND_ROOT_PATH_MODE_PROGRAM NEVER)
set(CMAKE_FIND_ROOT_PATH_MODE_LIBRARY ONLY)
set(CMAKE_FIND_ROOT_PATH_MODE_INCLUDE ONLY)
EOF
log=$PREFIX/build.log
: >"$log"

# cmocka: upstream CMake, static library only
d=$(fetch cmocka)
b=$PREFIX/obj/cmocka
rm -rf "$b" && mkdir -p "$b"
cmake -S "$d" -B "$b" -DCMAKE_TOOLCHAIN_FILE="$tc" -DCMAKE_BUILD_TYPE=Release \
    -DBUILD_STATIC_LIB=ON -DWITH_EXAMPLES=OFF -DUNIT_TESTING=OFF >>"$log" 2>&1
cmake --build "$b" -j "$JOBS" --target cmocka-static >>"$log" 2>&1
cp "$d/include/cmocka.h" "$PREFIX/include/"
cp "$(find "$b" -name 'libcmocka-static.a' | head -n 1)" "$PREFIX/lib/libcmocka.a"

# inih: one C file; Debian builds it with meson's defaults, which are ini.h's
d=$(fetch libinih)
mkdir -p "$PREFIX/obj/inih"
"$T-gcc" -O2 -fPIC -c -o "$PREFIX/obj/inih/ini.o" "$d/ini.c" >>"$log" 2>&1
rm -f "$PREFIX/lib/libinih.a"
ar rcs "$PREFIX/lib/libinih.a" "$PREFIX/obj/inih/ini.o"
cp "$d/ini.h" "$PREFIX/include/"

# nlopt: upstream CMake, C API only (the tests use SLSQP and L-BFGS)
d=$(fetch nlopt)
b=$PREFIX/obj/nlopt
rm -rf "$b" && mkdir -p "$b"
cmake -S "$d" -B "$b" -DCMAKE_TOOLCHAIN_FILE="$tc" -DCMAKE_BUILD_TYPE=Release \
    -DBUILD_SHARED_LIBS=OFF -DNLOPT_CXX=OFF -DNLOPT_FORTRAN=OFF -DNLOPT_PYTHON=OFF \
    -DNLOPT_OCTAVE=OFF -DNLOPT_MATLAB=OFF -DNLOPT_GUILE=OFF -DNLOPT_SWIG=OFF \
    -DNLOPT_TESTS=OFF -DCMAKE_INSTALL_PREFIX="$PREFIX" >>"$log" 2>&1
cmake --build "$b" -j "$JOBS" >>"$log" 2>&1
cmake --install "$b" >>"$log" 2>&1
[ -f "$PREFIX/lib/libnlopt.a" ] || cp "$(find "$PREFIX" -name libnlopt.a | head -n 1)" "$PREFIX/lib/"

touch "$PREFIX/.complete"
