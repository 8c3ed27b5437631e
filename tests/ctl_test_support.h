/* ctl_test_support.h: helpers for the ctlA control-library tests (included by
 * exactly one .c per test binary).
 *
 * 1. A malloc-counting hook: malloc/calloc/realloc/free defined here replace
 *    glibc's for the whole test binary (they forward to __libc_*), so a test
 *    can assert that a per-sample call performs no allocation:
 *        size_t a0 = ctl_test_allocs(); ...hot calls...; assert == a0.
 * 2. ctl_test_load_minibaja(): the shipped vehicle file
 *    src/control/params/minibaja.ini read by the project's loader
 *    dbw_cfg_vehicle_load (src/config/dbw_cfg_vehicle.h). */
#ifndef CTL_TEST_SUPPORT_H
#define CTL_TEST_SUPPORT_H

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "config/dbw_cfg_vehicle.h"
#include "control/ctl.h"

extern void *__libc_malloc(size_t);
extern void *__libc_calloc(size_t, size_t);
extern void *__libc_realloc(void *, size_t);
extern void __libc_free(void *);

static size_t ctl_test_alloc_count;

void *malloc(size_t n)
{
    __atomic_add_fetch(&ctl_test_alloc_count, 1, __ATOMIC_RELAXED);
    return __libc_malloc(n);
}
void *calloc(size_t a, size_t b)
{
    __atomic_add_fetch(&ctl_test_alloc_count, 1, __ATOMIC_RELAXED);
    return __libc_calloc(a, b);
}
void *realloc(void *p, size_t n)
{
    __atomic_add_fetch(&ctl_test_alloc_count, 1, __ATOMIC_RELAXED);
    return __libc_realloc(p, n);
}
void free(void *p) { __libc_free(p); }

static inline size_t ctl_test_allocs(void)
{
    return __atomic_load_n(&ctl_test_alloc_count, __ATOMIC_RELAXED);
}

#define CTL_TEST_VEHICLE_FILE "src/control/params/minibaja.ini"

/* 0 on success: the shipped vehicle file through the project's loader
 * (which also runs ctl_vehicle_validate). */
static inline int ctl_test_load_minibaja(struct ctl_vehicle_params *p)
{
    struct dbw_error e;
    memset(p, 0, sizeof *p);
    if (dbw_cfg_vehicle_load(CTL_TEST_VEHICLE_FILE, p, &e) != DBW_OK) {
        fprintf(stderr, "# %s: %s\n", CTL_TEST_VEHICLE_FILE, e.msg);
        return -1;
    }
    return 0;
}

#endif
