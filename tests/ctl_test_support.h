/* ctl_test_support.h: helpers for the ctlA control-library tests (included by
 * exactly one .c per test binary).
 *
 * 1. A malloc-counting hook: malloc/calloc/realloc/free defined here replace
 *    glibc's for the whole test binary (they forward to __libc_*), so a test
 *    can assert that a per-sample call performs no allocation:
 *        size_t a0 = ctl_test_allocs(); ...hot calls...; assert == a0.
 * 2. ctl_test_load_minibaja(): the shipped vehicle file
 *    src/control/params/minibaja.ini read with inih, key = struct field name.
 *    This is a test-local reader: the project loader (src/config/
 *    dbw_cfg_vehicle.h, dbw_cfg_vehicle_load) did not exist when these tests
 *    were written; switch to it once it does. */
#ifndef CTL_TEST_SUPPORT_H
#define CTL_TEST_SUPPORT_H

#include <ini.h>
#include <stdlib.h>
#include <string.h>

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

struct ctl_test_ini {
    struct ctl_vehicle_params *p;
    unsigned seen;
    int bad;
};

static int ctl_test_ini_handler(void *user, const char *section, const char *name,
                                const char *value)
{
    (void)section;
    struct ctl_test_ini *c = (struct ctl_test_ini *)user;
    static const struct {
        const char *key;
        size_t off;
    } keys[] = {
#define K(f) {#f, offsetof(struct ctl_vehicle_params, f)}
        K(mass_kg), K(yaw_inertia_kg_m2), K(cg_to_front_m), K(cg_to_rear_m),
        K(cornering_front_n_rad), K(cornering_rear_n_rad), K(kin_length_m), K(tire_mu),
        K(steer_max_rad), K(steer_rate_max_rad_s), K(steer_lag_s), K(steer_delay_s),
        K(speed_max_m_s), K(accel_max_m_s2), K(decel_max_m_s2), K(jerk_max_m_s3),
        K(drive_force_max_n), K(brake_force_max_n), K(traction_lag_s), K(rolling_resist_n),
#undef K
    };
    for (size_t i = 0; i < sizeof keys / sizeof keys[0]; i++) {
        if (strcmp(name, keys[i].key) == 0) {
            char *end;
            double v = strtod(value, &end);
            if (end == value) {
                c->bad = 1;
                return 0;
            }
            memcpy((char *)c->p + keys[i].off, &v, sizeof v);
            c->seen |= 1u << i;
            return 1;
        }
    }
    c->bad = 1; /* unknown key */
    return 0;
}

/* 0 on success: every one of the 20 fields was read, nothing unknown. */
static inline int ctl_test_load_minibaja(struct ctl_vehicle_params *p)
{
    memset(p, 0, sizeof *p);
    struct ctl_test_ini c = {p, 0, 0};
    if (ini_parse(CTL_TEST_VEHICLE_FILE, ctl_test_ini_handler, &c) != 0 || c.bad)
        return -1;
    return c.seen == (1u << 20) - 1 ? 0 : -1;
}

#endif
