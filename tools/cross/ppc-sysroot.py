#!/usr/bin/env python3
"""tools/cross/ppc-sysroot.py SYSROOT OUT: the 32-bit PowerPC sysroot for qemu-ppc -L.

glibc 2.36 (Debian 12, powerpc) issues the POWER ISA 3.0 forms of mffs
(mffscrni, mffscrn, mffsl, mffsce ...) also on older CPUs, relying on them
reading as plain mffs there (its fenv code then sets the rounding mode by
hand); the ISA defines them that way. qemu 7.2's 32-bit PowerPC models
instead raise an illegal instruction on them, so libm's sin, cos, exp ...
die under qemu-ppc. OUT/lib gets a symlink to every file of SYSROOT/lib,
except that each shared library containing such words in its executable
sections is copied with those words rewritten to plain mffs of the same
target register: the behaviour of a pre-ISA 3.0 CPU (like the paper's
MPC5200). Prints what it patched; nothing outside OUT is touched.
"""
import os
import shutil
import struct
import sys

# mffs family: primary opcode 63, XO 583 (bits 21-30), Rc 0; bits 11-15 select
# the ISA 3.0 variant (1 mffsce, 20 mffscdrn, 21 mffscdrni, 22 mffscrn,
# 23 mffscrni, 24 mffsl); plain mffs has 0 there and in bits 16-20.
VARIANTS = {1, 20, 21, 22, 23, 24}


def is_variant(w):
    return (w >> 26) == 63 and ((w >> 1) & 0x3FF) == 583 and (w & 1) == 0 and ((w >> 16) & 0x1F) in VARIANTS


def patch(data):
    """Rewrite the variants in executable sections of an ELF32 big-endian
    image; returns (new bytes, count)."""
    if data[:4] != b"\x7fELF" or data[4] != 1 or data[5] != 2:
        return data, 0
    shoff, = struct.unpack_from(">I", data, 0x20)
    shentsize, shnum = struct.unpack_from(">HH", data, 0x2E)
    buf = bytearray(data)
    n = 0
    for i in range(shnum):
        _, stype, flags, _, off, size = struct.unpack_from(">IIIIII", data, shoff + i * shentsize)
        if stype != 1 or not flags & 0x4:  # SHT_PROGBITS with SHF_EXECINSTR
            continue
        for p in range(off, off + size - 3, 4):
            w, = struct.unpack_from(">I", buf, p)
            if is_variant(w):
                struct.pack_into(">I", buf, p, (63 << 26) | (w & 0x03E00000) | (583 << 1))  # mffs FRT
                n += 1
    return bytes(buf), n


def main():
    if len(sys.argv) != 3:
        sys.exit("usage: ppc-sysroot.py SYSROOT OUT")
    src, out = os.path.abspath(sys.argv[1]), os.path.abspath(sys.argv[2])
    lib = os.path.join(out, "lib")
    shutil.rmtree(out, ignore_errors=True)
    os.makedirs(lib)
    for name in sorted(os.listdir(os.path.join(src, "lib"))):
        path = os.path.join(src, "lib", name)
        dst = os.path.join(lib, name)
        if os.path.isfile(path) and not os.path.islink(path) and ".so" in name:
            with open(path, "rb") as f:
                data = f.read()
            new, n = patch(data)
            if n:
                with open(dst, "wb") as f:
                    f.write(new)
                shutil.copymode(path, dst)
                print(f"ppc-sysroot: {name}: {n} ISA 3.0 mffs forms rewritten to mffs")
                continue
        os.symlink(path, dst)


if __name__ == "__main__":
    main()
