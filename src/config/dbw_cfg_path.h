/* dbw_cfg_path.h: the one path parser and path builder of every entry point:
 * dbw-sim (scenario path files and generated paths), dbw-gatewayd (the [path]
 * file at start-up, --check-config, SIGHUP reload in J3, the operator's DDS
 * Path in the vehicle's validation and in J3) and dbw-console (`path load`).
 *
 * CSV format: one waypoint per line, "x,y" or "x,y,speed" (metres, metres,
 * m/s); every data line has the same number of fields (2 or 3). Blank lines
 * and lines whose first non-blank character is '#' are skipped; the first
 * other line may be a header (its first field is not a number: "x,y,speed"),
 * any later non-numeric field is an error. Fields may be padded with blanks.
 * Numbers are decimal (dbw_cfg_decimal: no hex, no inf/nan).
 * Rejected, whole, with "FILE:LINE: reason": a malformed number, a wrong field
 * count, a data line longer than DBW_CFG_PATH_LINE_MAX (comment and blank
 * lines may be longer, within the file limit), more than cap points, and
 * every rule of the path itself (below); with "FILE: reason" a NUL byte, a
 * directory, and the rules on the whole path (fewer than 2 points, length,
 * samples).
 *
 * The rules of a path (the same for a file, a generated path and a DDS Path;
 * dbw_cfg_path_add/_end apply them, allocation-free):
 *   - 2 .. DBW_CFG_PATH_POINTS_MAX points (callers may give a smaller cap);
 *   - finite coordinates within +-DBW_CFG_PATH_COORD_MAX_M;
 *   - speeds (when given) finite and >= 0;
 *   - consecutive points at least DBW_CFG_PATH_MIN_SPACING_M apart;
 *   - a length along the waypoints (the polyline) of at most
 *     DBW_CFG_PATH_LENGTH_MAX_M, and at most CTL_PATH_SAMPLES_MAX samples
 *     once resampled (the count ctl_path_create would allocate), both checked
 *     before anything is allocated: "path is 99999 m long: the limit is 1000 m".
 *
 * Why these limits: every test track of hil/track is under 150 m and the
 * paper's longest path (experiment 1, the 200 m x 150 m rounded rectangle) is
 * about 700 m; J3 (the path job of src/sched/tasks.tbl, budget 10 ms) parses
 * and builds a path, so its worst case is a file of DBW_CFG_PATH_POINTS_MAX
 * points and the longest path: see README "Path files and their limits" for its measured
 * cost against the budget. DBW_CFG_PATH_POINTS_MAX is the DDS Path's
 * PATH_MAX_POINTS, so a file the daemon reads can also be sent by the console.
 *
 * Start-up / J3 code only (file I/O). dbw_cfg_path_load and
 * dbw_cfg_path_build allocate; the check functions, dbw_cfg_path_parse,
 * dbw_cfg_path_load_into and dbw_cfg_path_rebuild (J3's) allocate nothing. */
#ifndef DBW_CFG_PATH_H
#define DBW_CFG_PATH_H

#include <stddef.h>

#include "common/dbw_status.h"
#include "control/ctl.h"

#ifdef __cplusplus
extern "C" {
#endif

#define DBW_CFG_PATH_MIN_SPACING_M 1e-3  /* closer consecutive points repeat */
#define DBW_CFG_PATH_COORD_MAX_M 1e5     /* |x|, |y| of a local-frame point */
#define DBW_CFG_PATH_LENGTH_MAX_M 1000.0 /* along the waypoints */
#define DBW_CFG_PATH_POINTS_MAX 4096     /* = DBW_OP_PATH_MAX_POINTS (IDL) */
/* the longest data line ("-100000.000000,-100000.000000,2.770000" is 38
 * characters; the rest is room for blanks) */
#define DBW_CFG_PATH_LINE_MAX 128
/* the longest file dbw_cfg_path_load reads (1 MiB: POINTS_MAX data lines of
 * the longest kind are 528 KB, the rest is room for comments) */
#define DBW_CFG_PATH_FILE_MAX ((size_t)1 << 20)

/* The running check of a path, point by point (no allocation): zero it
 * (or dbw_cfg_path_begin), dbw_cfg_path_add each point, dbw_cfg_path_end. */
struct dbw_cfg_path_acc {
    size_t n;        /* points added */
    double x_m, y_m; /* the last point */
    double t_m;      /* length so far along the waypoints */
    double samples;  /* resampled samples so far (ctl_path_create's count) */
    double ds_m;     /* resampling step (the ctl_path default) */
};

void dbw_cfg_path_begin(struct dbw_cfg_path_acc *a);

/* Check the next point (speed read only when has_speed) against the rules
 * above that one point can break, then account for it. On failure err holds
 * the reason without a place prefix ("point (1, 1) repeats the previous
 * point", "coordinate is not finite (x=nan y=2)", "more than 4096 points")
 * and the status: DBW_E_NUMERIC (not finite), DBW_E_RANGE (everything else). */
dbw_status_t dbw_cfg_path_add(struct dbw_cfg_path_acc *a, double x_m, double y_m, int has_speed,
                              double speed_m_s, struct dbw_error *err);

/* The rules on the whole path: at least 2 points, the length, the sample
 * count. DBW_E_RANGE with "N point(s), a path needs at least 2", "path is
 * 99999 m long: the limit is 1000 m" or "path resamples to N samples: the
 * limit is M". */
dbw_status_t dbw_cfg_path_end(const struct dbw_cfg_path_acc *a, struct dbw_error *err);

/* Every rule on wp[0 .. n-1] (n at most DBW_CFG_PATH_POINTS_MAX); reasons
 * name the point ("path point 7: ..."). No allocation. */
dbw_status_t dbw_cfg_path_check(const struct ctl_waypoint *wp, size_t n, int has_speed,
                                struct dbw_error *err);

/* dbw_cfg_path_check, then ctl_path_create (default config): the one way an
 * entry point turns waypoints into a path. Nothing is allocated for a path
 * the check refuses. *out is NULL on failure. */
dbw_status_t dbw_cfg_path_build(const struct ctl_waypoint *wp, size_t n, int has_speed,
                                struct ctl_path **out, struct dbw_error *err);

/* dbw_cfg_path_check, then ctl_path_rebuild into path (a path of
 * ctl_path_create_capacity, DBW_CFG_PATH_POINTS_MAX and CTL_PATH_SAMPLES_MAX
 * hold every path the check accepts): dbw_cfg_path_build without allocating
 * (J3). A refused path leaves path unchanged (ctl_path_rebuild's contract). */
dbw_status_t dbw_cfg_path_rebuild(struct ctl_path *path, const struct ctl_waypoint *wp, size_t n,
                                  int has_speed, struct dbw_error *err);

/* Parse the NUL-terminated CSV text (fname names it in reasons). On DBW_OK
 * out[0 .. *n-1] hold the points and *has_speed is 1 for the 3-field form.
 * On failure *n = 0 and err says "fname:LINE: reason" (DBW_E_PARSE for
 * syntax, DBW_E_RANGE / DBW_E_NUMERIC for values and sizes). The points pass
 * every rule of a path (dbw_cfg_path_build will not refuse them). */
dbw_status_t dbw_cfg_path_parse(const char *text, const char *fname, struct ctl_waypoint *out,
                                size_t cap, size_t *n, int *has_speed, struct dbw_error *err);

/* Read the file at path and parse it as above: DBW_E_IO naming the file and
 * errno when it cannot be read, "FILE: is a directory", DBW_E_RANGE for a
 * file longer than DBW_CFG_PATH_FILE_MAX, DBW_E_PARSE for a NUL byte. */
dbw_status_t dbw_cfg_path_load(const char *path, struct ctl_waypoint *out, size_t cap, size_t *n,
                               int *has_speed, struct dbw_error *err);

/* The buffer dbw_cfg_path_load_into needs for every file the limit allows:
 * the file and its NUL. */
#define DBW_CFG_PATH_LOAD_BUF (DBW_CFG_PATH_FILE_MAX + 1)

/* dbw_cfg_path_load without allocating (J3's SIGHUP reload): the file is read
 * with open/read(2) into buf (size bytes, the caller's, allocated at
 * start-up: DBW_CFG_PATH_LOAD_BUF), then parsed by dbw_cfg_path_parse on
 * that text. A file longer than size - 1 bytes is refused with DBW_E_RANGE
 * naming the file and that limit ("FILE: 2000000 bytes: the limit is
 * 1048576", or "FILE: longer than 1048576 bytes (the limit)" for one that
 * grows while read); every other reason as dbw_cfg_path_load (which is this
 * function on a buffer of its own). */
dbw_status_t dbw_cfg_path_load_into(const char *path, char *buf, size_t size,
                                    struct ctl_waypoint *out, size_t cap, size_t *n, int *has_speed,
                                    struct dbw_error *err);

#ifdef __cplusplus
}
#endif

#endif
