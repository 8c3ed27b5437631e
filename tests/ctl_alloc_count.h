/* ctl_alloc_count.h: the heap-allocation counter of the control and sim tests.
 * Include in exactly one .c per test binary: it defines malloc and friends for
 * the whole program (forwarding to glibc's __libc_* entry points), so every
 * allocation, including C++ operator new inside the library, is counted.
 * Use (the count only grows; take a snapshot before the hot calls):
 *     size_t a0 = ctl_alloc_count(); <hot calls>;
 *     assert_int_equal(ctl_alloc_count() - a0, 0); */
#ifndef DBW_CTL_ALLOC_COUNT_H
#define DBW_CTL_ALLOC_COUNT_H

#include <errno.h>
#include <stddef.h>

extern void *__libc_malloc(size_t n);
extern void *__libc_calloc(size_t n, size_t m);
extern void *__libc_realloc(void *p, size_t n);
extern void __libc_free(void *p);
extern void *__libc_memalign(size_t a, size_t n);

static size_t ctl_alloc_n;

static inline void ctl_alloc_count_one(void) { __atomic_add_fetch(&ctl_alloc_n, 1, __ATOMIC_RELAXED); }

void *malloc(size_t n)
{
    ctl_alloc_count_one();
    return __libc_malloc(n);
}
void *calloc(size_t n, size_t m)
{
    ctl_alloc_count_one();
    return __libc_calloc(n, m);
}
void *realloc(void *p, size_t n)
{
    ctl_alloc_count_one();
    return __libc_realloc(p, n);
}
void free(void *p) { __libc_free(p); }
void *memalign(size_t a, size_t n)
{
    ctl_alloc_count_one();
    return __libc_memalign(a, n);
}
void *aligned_alloc(size_t a, size_t n)
{
    ctl_alloc_count_one();
    return __libc_memalign(a, n);
}
int posix_memalign(void **out, size_t a, size_t n)
{
    ctl_alloc_count_one();
    void *p = __libc_memalign(a, n);
    if (!p)
        return ENOMEM;
    *out = p;
    return 0;
}

/* Allocations so far in the whole program (every thread); only grows. */
static inline size_t ctl_alloc_count(void) { return __atomic_load_n(&ctl_alloc_n, __ATOMIC_RELAXED); }

#endif
