/* ctl_alloc_count.h: heap-allocation counter for the control tests. Include
 * in exactly one test file per binary: it defines malloc and friends for the
 * whole program (forwarding to glibc's __libc_* entry points), so every
 * allocation, including C++ operator new inside the library, is counted.
 * Use: ctl_alloc_reset(); <hot calls>; assert_int_equal(ctl_alloc_count(), 0). */
#ifndef DBW_CTL_ALLOC_COUNT_H
#define DBW_CTL_ALLOC_COUNT_H

#include <errno.h>
#include <stddef.h>

extern void *__libc_malloc(size_t n);
extern void *__libc_calloc(size_t n, size_t m);
extern void *__libc_realloc(void *p, size_t n);
extern void __libc_free(void *p);
extern void *__libc_memalign(size_t a, size_t n);

static volatile unsigned long ctl_alloc_n;

void *malloc(size_t n)
{
    ctl_alloc_n++;
    return __libc_malloc(n);
}
void *calloc(size_t n, size_t m)
{
    ctl_alloc_n++;
    return __libc_calloc(n, m);
}
void *realloc(void *p, size_t n)
{
    ctl_alloc_n++;
    return __libc_realloc(p, n);
}
void free(void *p) { __libc_free(p); }
void *memalign(size_t a, size_t n)
{
    ctl_alloc_n++;
    return __libc_memalign(a, n);
}
void *aligned_alloc(size_t a, size_t n)
{
    ctl_alloc_n++;
    return __libc_memalign(a, n);
}
int posix_memalign(void **out, size_t a, size_t n)
{
    ctl_alloc_n++;
    void *p = __libc_memalign(a, n);
    if (!p)
        return ENOMEM;
    *out = p;
    return 0;
}

static inline void ctl_alloc_reset(void) { ctl_alloc_n = 0; }
static inline unsigned long ctl_alloc_count(void) { return ctl_alloc_n; }

#endif
