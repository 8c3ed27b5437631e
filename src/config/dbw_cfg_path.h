/* dbw_cfg_path.h: the path CSV format, one parser for dbw-sim, dbw-gatewayd
 * and the operator console (`path load FILE.csv`).
 *
 * Format: one waypoint per line, "x,y" or "x,y,speed" (metres, metres, m/s);
 * every data line has the same number of fields (2 or 3). Blank lines and
 * lines whose first non-blank character is '#' are skipped; the first other
 * line may be a header (its first field is not a number: "x,y,speed"), any
 * later non-numeric field is an error. Fields may be padded with blanks.
 * Rejected, whole, with "FILE:LINE: reason": a malformed number, NaN or inf,
 * a negative speed, a wrong field count, a point repeating the previous one
 * (closer than DBW_CFG_PATH_MIN_SPACING_M), more than cap points, a line
 * longer than DBW_CFG_PATH_LINE_MAX; and "FILE: reason" for fewer than 2
 * points. Start-up / J3 code only (file I/O). */
#ifndef DBW_CFG_PATH_H
#define DBW_CFG_PATH_H

#include <stddef.h>

#include "common/dbw_status.h"
#include "control/ctl.h"

#ifdef __cplusplus
extern "C" {
#endif

#define DBW_CFG_PATH_MIN_SPACING_M 1e-6
#define DBW_CFG_PATH_LINE_MAX 512

/* Parse the NUL-terminated CSV text (fname names it in reasons). On DBW_OK
 * out[0 .. *n-1] hold the points and *has_speed is 1 for the 3-field form.
 * On failure *n = 0 and err says "fname:LINE: reason" (DBW_E_PARSE for
 * syntax, DBW_E_RANGE for values and sizes). */
dbw_status_t dbw_cfg_path_parse(const char *text, const char *fname, struct ctl_waypoint *out,
                                size_t cap, size_t *n, int *has_speed, struct dbw_error *err);

/* Read the file at path and parse it as above (DBW_E_IO naming the file and
 * errno when it cannot be read). */
dbw_status_t dbw_cfg_path_load(const char *path, struct ctl_waypoint *out, size_t cap,
                               size_t *n, int *has_speed, struct dbw_error *err);

#ifdef __cplusplus
}
#endif

#endif
