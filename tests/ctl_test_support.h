/* ctl_test_support.h: the Mini-Baja vehicle of the control tests and of
 * dbw-bench-ctl. ctl_test_load_minibaja() reads the shipped vehicle file
 * src/control/params/minibaja.ini through the project's loader
 * dbw_cfg_vehicle_load (src/config/dbw_cfg_vehicle.h), so the tests use the
 * numbers the daemon uses. The path is relative: run from the repo root (as
 * tools/run-tests.sh and tools/bench.sh do).
 * Counting allocations is tests/ctl_alloc_count.h's (a separate header: it
 * replaces malloc for the whole binary, which the benchmark must not do). */
#ifndef CTL_TEST_SUPPORT_H
#define CTL_TEST_SUPPORT_H

#include <stdio.h>
#include <string.h>

#include "config/dbw_cfg_vehicle.h"
#include "control/ctl.h"

#define CTL_TEST_VEHICLE_FILE "src/control/params/minibaja.ini"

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

#endif
