/* ctl_alloc_count.h: the heap-allocation counter of the control and sim tests.
 * Include in exactly one .c per test binary: every allocation of the whole
 * program (every thread), including C++ operator new inside the library, is
 * counted.
 *  - Normal (and UBSan-only) builds: the header defines malloc and friends,
 *    forwarding to glibc's __libc_* entry points.
 *  - Under ASan, TSan, MSan or LSan the sanitizer owns malloc (an override
 *    here would bypass or crash it: TSan died at start-up), so the count
 *    comes from the sanitizer allocator's own hook instead
 *    (__sanitizer_install_malloc_and_free_hooks, sanitizer_common), which
 *    sees malloc, calloc, realloc, the aligned forms and operator new (under
 *    TSan the aligned forms are wrapped here: its hook misses them). The
 *    hook is installed by a constructor; failing to install it aborts.
 *    test_ctl_qp's alloc_counter_sees_every_allocation_form checks each form.
 * Use (the count only grows; take a snapshot before the hot calls):
 *     size_t a0 = ctl_alloc_count(); <hot calls>;
 *     assert_int_equal(ctl_alloc_count() - a0, 0); */
#ifndef DBW_CTL_ALLOC_COUNT_H
#define DBW_CTL_ALLOC_COUNT_H

#include <errno.h>
#include <stddef.h>

#if defined(__SANITIZE_ADDRESS__) || defined(__SANITIZE_THREAD__)
#define CTL_ALLOC_COUNT_HOOK 1
#elif defined(__has_feature)
#if __has_feature(address_sanitizer) || __has_feature(thread_sanitizer) ||                         \
    __has_feature(memory_sanitizer) || __has_feature(leak_sanitizer)
#define CTL_ALLOC_COUNT_HOOK 1
#endif
#endif

static size_t ctl_alloc_n;

static inline void ctl_alloc_count_one(void)
{
    __atomic_add_fetch(&ctl_alloc_n, 1, __ATOMIC_RELAXED);
}

#ifdef CTL_ALLOC_COUNT_HOOK
#include <stdio.h>
#include <stdlib.h>

/* sanitizer_common's interface (sanitizer/allocator_interface.h in LLVM;
 * gcc 12 ships the runtime symbol without that header). */
extern int __sanitizer_install_malloc_and_free_hooks(void (*malloc_hook)(const volatile void *p,
                                                                         size_t n),
                                                     void (*free_hook)(const volatile void *p));

static void ctl_alloc_hook_malloc(const volatile void *p, size_t n)
{
    (void)p;
    (void)n;
    ctl_alloc_count_one();
}
static void ctl_alloc_hook_free(const volatile void *p)
{
    (void)p;
}

#if defined(__SANITIZE_THREAD__)
#define CTL_ALLOC_COUNT_TSAN 1
#elif defined(__has_feature)
#if __has_feature(thread_sanitizer)
#define CTL_ALLOC_COUNT_TSAN 1
#endif
#endif
#ifdef CTL_ALLOC_COUNT_TSAN
/* TSan runs the hook from malloc, calloc, realloc and operator new only (gcc
 * 12's libtsan: not from memalign, aligned_alloc, posix_memalign), so those
 * three are counted here and forwarded to TSan's own entry points. Should a
 * TSan hook them one day, the counter's self-test sees 2 per call and fails. */
extern void *__interceptor_memalign(size_t a, size_t n);
extern void *__interceptor_aligned_alloc(size_t a, size_t n);
extern int __interceptor_posix_memalign(void **out, size_t a, size_t n);
void *memalign(size_t a, size_t n)
{
    ctl_alloc_count_one();
    return __interceptor_memalign(a, n);
}
void *aligned_alloc(size_t a, size_t n)
{
    ctl_alloc_count_one();
    return __interceptor_aligned_alloc(a, n);
}
int posix_memalign(void **out, size_t a, size_t n)
{
    ctl_alloc_count_one();
    return __interceptor_posix_memalign(out, a, n);
}
#endif

__attribute__((constructor)) static void ctl_alloc_hook_install(void)
{
    if (!__sanitizer_install_malloc_and_free_hooks(ctl_alloc_hook_malloc, ctl_alloc_hook_free)) {
        fputs("ctl_alloc_count.h: __sanitizer_install_malloc_and_free_hooks refused the hook: "
              "allocations cannot be counted\n",
              stderr);
        abort();
    }
}
#else
extern void *__libc_malloc(size_t n);
extern void *__libc_calloc(size_t n, size_t m);
extern void *__libc_realloc(void *p, size_t n);
extern void __libc_free(void *p);
extern void *__libc_memalign(size_t a, size_t n);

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
void free(void *p)
{
    __libc_free(p);
}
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
#endif

/* Allocations so far in the whole program (every thread); only grows. */
static inline size_t ctl_alloc_count(void)
{
    return __atomic_load_n(&ctl_alloc_n, __ATOMIC_RELAXED);
}

#endif
