/* tests/fuzz/fuzz_support.h: shared helpers of the libFuzzer targets
 * (tests/fuzz/fuzz_*.c, built and run by `make fuzz`, README "Fuzzing").
 *
 * - fuzz_file(): the loaders that only take a file name (dbw_cfg_load and
 *   what calls it) read the input through a memfd: the bytes are written to
 *   an anonymous in-memory file once per input and the loader opens
 *   /proc/self/fd/N itself, so the real entry point runs unchanged and no
 *   disk is touched.
 * - struct fuzz_in: a cursor that takes fixed-size fields off the input
 *   (zero once exhausted), for the targets whose input is binary (frames,
 *   DDS samples).
 * - FUZZ_CHECK(cond): an oracle of the target (a property that must hold
 *   for every input); a violation aborts, which libFuzzer reports as a
 *   crash with the input saved. */
#ifndef DBW_FUZZ_SUPPORT_H
#define DBW_FUZZ_SUPPORT_H

#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/mman.h>
#include <unistd.h>

#define FUZZ_CHECK(cond)                                                                           \
    do {                                                                                           \
        if (!(cond)) {                                                                             \
            fprintf(stderr, "%s:%d: fuzz oracle failed: %s\n", __FILE__, __LINE__, #cond);         \
            abort();                                                                               \
        }                                                                                          \
    } while (0)

/* The memfd a target's loader reads, and its name ("/proc/self/fd/N").
 * One per process (libFuzzer runs the inputs one after another). */
struct fuzz_file {
    int fd;
    char path[64];
};

/* Replace the memfd's contents by data[0..n-1]; returns its path. */
static inline const char *fuzz_file_set(struct fuzz_file *f, const uint8_t *data, size_t n)
{
    if (f->fd <= 0) {
        f->fd = memfd_create("dbw-fuzz", 0);
        if (f->fd < 0) {
            perror("memfd_create");
            abort();
        }
        snprintf(f->path, sizeof f->path, "/proc/self/fd/%d", f->fd);
    }
    if (ftruncate(f->fd, 0) != 0)
        abort();
    size_t off = 0;
    while (off < n) {
        ssize_t w = pwrite(f->fd, data + off, n - off, (off_t)off);
        if (w <= 0)
            abort();
        off += (size_t)w;
    }
    return f->path;
}

struct fuzz_in {
    const uint8_t *p;
    size_t n;
};

/* Copy the next len bytes into dst (zeros past the end of the input). */
static inline void fuzz_take(struct fuzz_in *in, void *dst, size_t len)
{
    size_t k = in->n < len ? in->n : len;
    memcpy(dst, in->p, k);
    memset((uint8_t *)dst + k, 0, len - k);
    in->p += k;
    in->n -= k;
}

static inline uint8_t fuzz_u8(struct fuzz_in *in)
{
    uint8_t v;
    fuzz_take(in, &v, sizeof v);
    return v;
}

static inline uint16_t fuzz_u16(struct fuzz_in *in)
{
    uint16_t v;
    fuzz_take(in, &v, sizeof v);
    return v;
}

static inline uint32_t fuzz_u32(struct fuzz_in *in)
{
    uint32_t v;
    fuzz_take(in, &v, sizeof v);
    return v;
}

static inline uint64_t fuzz_u64(struct fuzz_in *in)
{
    uint64_t v;
    fuzz_take(in, &v, sizeof v);
    return v;
}

/* A double from the input: the raw 8 bytes (any bit pattern: NaN, inf,
 * subnormals) when the selector byte is odd, else a small decimal-ish value
 * (int16 / 16), so ranges near the limits are reachable too. */
static inline double fuzz_double(struct fuzz_in *in)
{
    uint8_t sel = fuzz_u8(in);
    if (sel & 1) {
        double d;
        fuzz_take(in, &d, sizeof d);
        return d;
    }
    int16_t v = (int16_t)fuzz_u16(in);
    return (double)v / 16.0;
}

#endif
