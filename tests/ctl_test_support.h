/* ctl_test_support.h: the Mini-Baja vehicle of the control tests and of
 * dbw-bench-ctl, and the bench situations (below). ctl_test_load_minibaja() reads the shipped
 * vehicle file src/control/params/minibaja.ini through the project's loader dbw_cfg_vehicle_load
 * (src/config/dbw_cfg_vehicle.h), so the tests use the numbers the daemon uses. The path is
 * relative: run from the repo root (as tools/run-tests.sh and tools/bench.sh do). Counting
 * allocations is tests/ctl_alloc_count.h's (a separate header: it replaces malloc for the whole
 * binary, which the benchmark must not do). */
#ifndef CTL_TEST_SUPPORT_H
#define CTL_TEST_SUPPORT_H

#include <math.h>
#include <stdio.h>
#include <string.h>
#include <time.h>

#include "config/dbw_cfg_vehicle.h"
#include "control/ctl.h"

#define CTL_TEST_VEHICLE_FILE "src/control/params/minibaja.ini"

/* Benchmarks: CLOCK_MONOTONIC in ns, and a qsort comparator of doubles. */
static inline double ctl_bench_now_ns(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec * 1e9 + (double)ts.tv_nsec;
}

static inline int ctl_bench_cmp_double(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

/* 0 on success: the shipped vehicle file through the project's loader
 * (which also runs ctl_vehicle_validate). On failure the reason is printed
 * as a TAP comment and *p is zeroed. */
static inline int ctl_test_load_minibaja(struct ctl_vehicle_params *p)
{
    struct dbw_error e;
    memset(p, 0, sizeof *p);
    if (dbw_cfg_vehicle_load(CTL_TEST_VEHICLE_FILE, p, &e) != DBW_OK) {
        fprintf(stderr, "# %s: %s\n", CTL_TEST_VEHICLE_FILE, e.msg);
        memset(p, 0, sizeof *p);
        return -1;
    }
    return 0;
}

/* The bench situations of dbw-bench-ctl, which dbw-ctl-xcheck computes too (one
 * definition, so the instruction counts and the timings are of the same case):
 * n horizon steps of T = 0.1 s at vf = 1 m/s. */

/* LGPC: the paper's exp2 approach path, curving toward a lateral offset of 1.5 m
 * (n references each). */
static inline void ctl_bench_approach(int n, double *y_ref_m, double *theta_ref_rad)
{
    for (int j = 0; j < n; j++) {
        double x = 0.1 * (j + 1);
        y_ref_m[j] = 1.5 * (1 - exp(-x));
        theta_ref_rad[j] = atan(1.5 * exp(-x));
    }
}

/* LGPC's bench limits on top of ctl_lgpc_config_default. */
static inline void ctl_bench_lgpc_limits(struct ctl_lgpc_config *cfg, int constrained)
{
    cfg->constrained = constrained;
    cfg->steer_max_rad = 0.1;
    cfg->steer_step_max_rad = 0.01;
}

/* E-SSPC: a circle of 6 m radius ahead (n + 1 reference poses, n steering
 * references). */
static inline void ctl_bench_circle(int n, struct ctl_pose *ref, double *steer_ref_rad)
{
    for (int i = 0; i <= n; i++) {
        double a = 0.1 * i / 6.0;
        ref[i] = (struct ctl_pose){6.0 * sin(a), 6.0 * (1 - cos(a)), a};
        if (i < n)
            steer_ref_rad[i] = atan(1.6 / 6.0);
    }
}

/* E-SSPC's bench configuration at N2 = Nu = n. */
static inline struct ctl_essp_config ctl_bench_essp_config(int n, int constrained)
{
    return (struct ctl_essp_config){.n2 = n,
                                    .nu = n,
                                    .q_x = 1,
                                    .q_y = 1,
                                    .q_theta = 1,
                                    .r = 10,
                                    .sample_s = 0.1,
                                    .constrained = constrained,
                                    .steer_max_rad = 0.3,
                                    .steer_step_max_rad = 0.01};
}

#endif
