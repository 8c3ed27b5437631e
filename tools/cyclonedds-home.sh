#!/bin/sh
# tools/cyclonedds-home.sh DIR: make DIR a CYCLONEDDS_HOME for building the
# Python `cyclonedds` binding from source against the system's Cyclone DDS C
# library (issue 14). The binding looks for DIR/include, DIR/bin (idlc) and
# DIR/lib/libddsc.so; Debian has them in /usr/include, /usr/bin and the
# multiarch /usr/lib/<triplet>: DIR gets one symbolic link to each.
# Why not the PyPI wheel: its bundled libddsc is built without DDS Security
# (no Security configuration, no security plugins), and dbw's domain is secure.
set -eu
dir=$1
lib=$(pkg-config --variable=libdir CycloneDDS) || { echo "cyclonedds-home: pkg-config finds no CycloneDDS (make deps)" >&2; exit 1; }
inc=$(pkg-config --variable=includedir CycloneDDS)
idlc=$(command -v idlc) || { echo "cyclonedds-home: no idlc (make deps: cyclonedds-tools)" >&2; exit 1; }
[ -e "$lib/libddsc.so" ] || { echo "cyclonedds-home: no $lib/libddsc.so" >&2; exit 1; }
mkdir -p "$dir"
ln -sfn "$inc" "$dir/include"
ln -sfn "$(dirname "$idlc")" "$dir/bin"
ln -sfn "$lib" "$dir/lib"
