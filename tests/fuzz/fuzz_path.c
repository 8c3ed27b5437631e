/* tests/fuzz/fuzz_path.c: a path file as dbw-sim (type = csv) and
 * dbw-gatewayd ([path] file, SIGHUP reload) read it: dbw_cfg_path_load
 * (src/config/dbw_cfg_path.c, through the memfd route) into the daemon's
 * DBW_CFG_PATH_POINTS_MAX-point buffer, then the path building of J3 /
 * start-up as dbw_gw_server.c calls it (dbw_cfg_path_build: the limits, then
 * ctl_path_create) and a few queries on the result.
 * Oracles: a refusal carries its status and a reason naming the file; an
 * accepted path has 2..DBW_CFG_PATH_POINTS_MAX finite points, and the built
 * path a finite length >= 0 whose point and projection queries are finite. */
#include <math.h>

#include "config/dbw_cfg_path.h"
#include "control/ctl.h"
#include "fuzz_support.h"

#define WAYPOINTS_MAX DBW_CFG_PATH_POINTS_MAX /* = dbw_gw_internal.h's */

static struct ctl_waypoint wp[WAYPOINTS_MAX];

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    static struct fuzz_file f;
    const char *name = fuzz_file_set(&f, data, size);
    size_t n = 0;
    int has_speed = 0;
    struct dbw_error e = {DBW_OK, ""};
    dbw_status_t st = dbw_cfg_path_load(name, wp, WAYPOINTS_MAX, &n, &has_speed, &e);
    if (st != DBW_OK) {
        FUZZ_CHECK(e.status == st && n == 0);
        FUZZ_CHECK(strncmp(e.msg, name, strlen(name)) == 0);
        return 0;
    }
    FUZZ_CHECK(n >= 2 && n <= WAYPOINTS_MAX);
    for (size_t i = 0; i < n; i++)
        FUZZ_CHECK(isfinite(wp[i].x_m) && isfinite(wp[i].y_m) && isfinite(wp[i].speed_m_s));
    struct ctl_path *p = NULL;
    st = dbw_cfg_path_build(wp, n, has_speed, &p, &e);
    if (st != DBW_OK) {
        FUZZ_CHECK(p == NULL && e.status == st && e.msg[0] != 0);
        return 0;
    }
    double len = ctl_path_length_m(p);
    FUZZ_CHECK(isfinite(len) && len >= 0);
    struct ctl_path_point pt;
    ctl_path_point_at(p, 0.5 * len, &pt);
    FUZZ_CHECK(isfinite(pt.x_m) && isfinite(pt.y_m) && isfinite(pt.heading_rad));
    struct ctl_path_tracker t;
    ctl_path_tracker_reset(&t);
    struct ctl_path_proj pr;
    if (ctl_path_project(p, &t, wp[n / 2].x_m, wp[n / 2].y_m, &pr) == DBW_OK)
        FUZZ_CHECK(isfinite(pr.dist_m) && isfinite(pr.pt.s_m));
    ctl_path_destroy(p);
    return 0;
}
