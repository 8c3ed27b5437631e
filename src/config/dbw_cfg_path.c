/* dbw_cfg_path.c: the path CSV parser and the path rules (see dbw_cfg_path.h). */
#include "config/dbw_cfg_path.h"

#include <errno.h>
#include <fcntl.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "config/dbw_cfg.h"

/* the sample count bound must hold for every path within the other limits
 * (see CTL_PATH_SAMPLES_MAX): length / 0.05 m + 1 + one per segment (an
 * integer constant expression: a floating constant may only be cast) */
_Static_assert((long)DBW_CFG_PATH_LENGTH_MAX_M * 20 + 1 + DBW_CFG_PATH_POINTS_MAX <=
                   CTL_PATH_SAMPLES_MAX,
               "CTL_PATH_SAMPLES_MAX too small for the length and point limits");

/* ---- the rules ---------------------------------------------------------------- */

void dbw_cfg_path_begin(struct dbw_cfg_path_acc *a)
{
    memset(a, 0, sizeof *a);
}

dbw_status_t dbw_cfg_path_add(struct dbw_cfg_path_acc *a, double x_m, double y_m, int has_speed,
                              double speed_m_s, struct dbw_error *err)
{
    if (a->ds_m == 0.0) { /* zeroed: the ctl_path default step */
        struct ctl_path_config pc;
        ctl_path_config_default(&pc);
        a->ds_m = pc.ds_m;
    }
    if (a->n >= DBW_CFG_PATH_POINTS_MAX)
        return dbw_error_set(err, DBW_E_RANGE, "more than %d points (the limit)",
                             DBW_CFG_PATH_POINTS_MAX);
    if (!isfinite(x_m) || !isfinite(y_m))
        return dbw_error_set(err, DBW_E_NUMERIC, "coordinate is not finite (x=%g y=%g)", x_m, y_m);
    if (fabs(x_m) > DBW_CFG_PATH_COORD_MAX_M || fabs(y_m) > DBW_CFG_PATH_COORD_MAX_M)
        return dbw_error_set(err, DBW_E_RANGE, "(%g, %g) m beyond +-%g m", x_m, y_m,
                             DBW_CFG_PATH_COORD_MAX_M);
    if (has_speed) {
        if (!isfinite(speed_m_s))
            return dbw_error_set(err, DBW_E_NUMERIC, "speed is not finite");
        if (speed_m_s < 0.0)
            return dbw_error_set(err, DBW_E_RANGE, "speed %g m/s is negative", speed_m_s);
    }
    if (a->n > 0) {
        /* the same arithmetic as ctl_path_create's chord parameter */
        double d = hypot(x_m - a->x_m, y_m - a->y_m);
        if (d < DBW_CFG_PATH_MIN_SPACING_M)
            return dbw_error_set(err, DBW_E_RANGE,
                                 "(%g, %g) repeats the previous point (%.3g m apart, the minimum "
                                 "is %g m)",
                                 x_m, y_m, d, DBW_CFG_PATH_MIN_SPACING_M);
        double tn = a->t_m + d;
        double m = ceil((tn - a->t_m) / a->ds_m);
        a->samples += m < 1.0 ? 1.0 : m;
        a->t_m = tn;
    } else {
        a->samples = 1.0;
    }
    a->x_m = x_m;
    a->y_m = y_m;
    a->n++;
    return DBW_OK;
}

dbw_status_t dbw_cfg_path_end(const struct dbw_cfg_path_acc *a, struct dbw_error *err)
{
    if (a->n < 2)
        return dbw_error_set(err, DBW_E_RANGE, "%zu point(s), a path needs at least 2", a->n);
    if (a->t_m > DBW_CFG_PATH_LENGTH_MAX_M)
        return dbw_error_set(err, DBW_E_RANGE, "path is %.6g m long: the limit is %g m", a->t_m,
                             DBW_CFG_PATH_LENGTH_MAX_M);
    if (a->samples > (double)CTL_PATH_SAMPLES_MAX)
        return dbw_error_set(err, DBW_E_RANGE, "path resamples to %.0f samples: the limit is %d",
                             a->samples, CTL_PATH_SAMPLES_MAX);
    return DBW_OK;
}

dbw_status_t dbw_cfg_path_check(const struct ctl_waypoint *wp, size_t n, int has_speed,
                                struct dbw_error *err)
{
    if (!wp && n > 0)
        return dbw_error_set(err, DBW_E_INVALID_ARG, "path: waypoints NULL");
    struct dbw_cfg_path_acc a;
    dbw_cfg_path_begin(&a);
    struct dbw_error e;
    for (size_t i = 0; i < n; i++) {
        dbw_status_t st =
            dbw_cfg_path_add(&a, wp[i].x_m, wp[i].y_m, has_speed, wp[i].speed_m_s, &e);
        if (st != DBW_OK)
            return dbw_error_set(err, st, "path point %zu: %s", i, e.msg);
    }
    dbw_status_t st = dbw_cfg_path_end(&a, &e);
    if (st != DBW_OK)
        return dbw_error_set(err, st, "path: %s", e.msg);
    return DBW_OK;
}

dbw_status_t dbw_cfg_path_build(const struct ctl_waypoint *wp, size_t n, int has_speed,
                                struct ctl_path **out, struct dbw_error *err)
{
    if (!out)
        return dbw_error_set(err, DBW_E_INVALID_ARG, "path: out is NULL");
    *out = NULL;
    dbw_status_t st = dbw_cfg_path_check(wp, n, has_speed, err);
    if (st != DBW_OK)
        return st;
    return ctl_path_create(wp, n, has_speed, NULL, out, err);
}

dbw_status_t dbw_cfg_path_rebuild(struct ctl_path *path, const struct ctl_waypoint *wp, size_t n,
                                  int has_speed, struct dbw_error *err)
{
    dbw_status_t st = dbw_cfg_path_check(wp, n, has_speed, err);
    if (st != DBW_OK)
        return st;
    return ctl_path_rebuild(path, wp, n, has_speed, NULL, err);
}

/* ---- CSV ---------------------------------------------------------------------- */

/* Parse one field [b, e) as a decimal number; 1 on success. */
static int parse_num(const char *b, const char *e, double *v)
{
    b += strspn(b, " \t"); /* stops at the ',' or '\n' ending the field at the latest */
    if (b > e)
        b = e;
    while (e > b && (e[-1] == ' ' || e[-1] == '\t' || e[-1] == '\r'))
        e--;
    if (b == e || e - b >= 64)
        return 0;
    char buf[64];
    memcpy(buf, b, (size_t)(e - b));
    buf[e - b] = 0;
    return dbw_cfg_decimal(buf, v);
}

/* Why field [b, e) is not a number (for the message). */
static const char *num_why(const char *b, const char *e)
{
    while (b < e && (*b == ' ' || *b == '\t'))
        b++;
    while (e > b && (e[-1] == ' ' || e[-1] == '\t' || e[-1] == '\r'))
        e--;
    if (b == e)
        return "not a number (empty)";
    if (e - b >= 64)
        return "not a number (longer than 63 characters)";
    char buf[64];
    memcpy(buf, b, (size_t)(e - b));
    buf[e - b] = 0;
    return dbw_cfg_number_why(buf);
}

dbw_status_t dbw_cfg_path_parse(const char *text, const char *fname, struct ctl_waypoint *out,
                                size_t cap, size_t *n, int *has_speed, struct dbw_error *err)
{
    if (!n || !has_speed)
        return dbw_error_set(err, DBW_E_INVALID_ARG, "path csv: n or has_speed NULL");
    *n = 0;
    *has_speed = 0;
    if (!text || !fname || (!out && cap > 0))
        return dbw_error_set(err, DBW_E_INVALID_ARG, "path csv: NULL argument");
    size_t count = 0;
    int fields_seen = 0; /* fields of the first data line */
    int first = 1;       /* the header may only be the first non-comment line */
    int lineno = 0;
    struct dbw_cfg_path_acc acc;
    dbw_cfg_path_begin(&acc);
    struct dbw_error e;
    const char *p = text;
    while (*p) {
        lineno++;
        const char *eol = strchr(p, '\n');
        if (!eol)
            eol = p + strlen(p);
        const char *b = p + strspn(p, " \t\r"); /* stops at '\n' or NUL at the latest */
        const char *next = *eol ? eol + 1 : eol;
        if (b == eol || *b == '#') {
            p = next;
            continue;
        }
        if (eol - p > DBW_CFG_PATH_LINE_MAX)
            return dbw_error_set(err, DBW_E_PARSE, "%s:%d: line longer than %d characters", fname,
                                 lineno, DBW_CFG_PATH_LINE_MAX);
        /* split on ',' */
        const char *fb[4], *fe[4];
        int nf = 0;
        const char *q = b;
        for (;;) {
            const char *c = memchr(q, ',', (size_t)(eol - q));
            if (nf == 4)
                break;
            fb[nf] = q;
            fe[nf] = c ? c : eol;
            nf++;
            if (!c)
                break;
            q = c + 1;
        }
        if (nf > 3)
            return dbw_error_set(err, DBW_E_PARSE,
                                 "%s:%d: too many fields (expected x,y or x,y,speed)", fname,
                                 lineno);
        double v[3] = {0, 0, 0};
        int okf[3] = {0, 0, 0};
        for (int i = 0; i < nf; i++)
            okf[i] = parse_num(fb[i], fe[i], &v[i]);
        if (first && !okf[0]) {
            first = 0; /* header line */
            p = next;
            continue;
        }
        first = 0;
        if (nf < 2)
            return dbw_error_set(err, DBW_E_PARSE,
                                 "%s:%d: too few fields (expected x,y or x,y,speed)", fname,
                                 lineno);
        static const char *const names[3] = {"x", "y", "speed"};
        for (int i = 0; i < nf; i++)
            if (!okf[i]) {
                int len = (int)(fe[i] - fb[i] > 40 ? 40 : fe[i] - fb[i]);
                return dbw_error_set(err, DBW_E_PARSE, "%s:%d: %s '%.*s' is %s", fname, lineno,
                                     names[i], len, fb[i], num_why(fb[i], fe[i]));
            }
        if (fields_seen == 0)
            fields_seen = nf;
        else if (nf != fields_seen)
            return dbw_error_set(err, DBW_E_PARSE, "%s:%d: %d fields where the first point had %d",
                                 fname, lineno, nf, fields_seen);
        if (count >= cap)
            return dbw_error_set(err, DBW_E_RANGE, "%s:%d: more than %zu points", fname, lineno,
                                 cap);
        dbw_status_t st = dbw_cfg_path_add(&acc, v[0], v[1], nf == 3, v[2], &e);
        if (st != DBW_OK)
            return dbw_error_set(err, st, "%s:%d: %s", fname, lineno, e.msg);
        out[count].x_m = v[0];
        out[count].y_m = v[1];
        out[count].speed_m_s = nf == 3 ? v[2] : 0.0;
        count++;
        p = next;
    }
    dbw_status_t st = dbw_cfg_path_end(&acc, &e);
    if (st != DBW_OK)
        return dbw_error_set(err, st, "%s: %s", fname, e.msg);
    *n = count;
    *has_speed = fields_seen == 3;
    return DBW_OK;
}

/* Read the file at path into buf (size bytes: the file and its NUL) with
 * open/read(2): no stdio, no allocation. */
static dbw_status_t read_file(const char *path, char *buf, size_t size, size_t *len_out,
                              struct dbw_error *err)
{
    if (!buf || size < 1)
        return dbw_error_set(err, DBW_E_INVALID_ARG, "%s: no buffer to read into", path);
    size_t limit = size - 1;
    int fd = open(path, O_RDONLY | O_CLOEXEC);
    if (fd < 0)
        return dbw_error_set(err, DBW_E_IO, "%s: cannot open: %s", path, strerror(errno));
    struct stat sb;
    dbw_status_t st = DBW_OK;
    if (fstat(fd, &sb) == 0 && S_ISDIR(sb.st_mode))
        st = dbw_error_set(err, DBW_E_IO, "%s: is a directory, not a path file", path);
    else if (fstat(fd, &sb) == 0 && S_ISREG(sb.st_mode) && (unsigned long long)sb.st_size > limit)
        st = dbw_error_set(err, DBW_E_RANGE, "%s: %llu bytes: the limit is %zu", path,
                           (unsigned long long)sb.st_size, limit);
    size_t len = 0;
    while (st == DBW_OK) {
        /* one byte past the limit tells a longer file (a pipe, a growing file) */
        ssize_t got = read(fd, buf + len, size - len);
        if (got < 0 && errno == EINTR)
            continue;
        if (got < 0)
            st = dbw_error_set(err, DBW_E_IO, "%s: read error: %s", path, strerror(errno));
        else if (got == 0)
            break;
        else if ((len += (size_t)got) > limit)
            st = dbw_error_set(err, DBW_E_RANGE, "%s: longer than %zu bytes (the limit)", path,
                               limit);
    }
    close(fd);
    if (st != DBW_OK)
        return st;
    buf[len] = 0;
    *len_out = len;
    return DBW_OK;
}

dbw_status_t dbw_cfg_path_load_into(const char *path, char *buf, size_t size,
                                    struct ctl_waypoint *out, size_t cap, size_t *n, int *has_speed,
                                    struct dbw_error *err)
{
    if (n)
        *n = 0;
    if (!path)
        return dbw_error_set(err, DBW_E_INVALID_ARG, "path csv: file name NULL");
    size_t len = 0;
    dbw_status_t st = read_file(path, buf, size, &len, err);
    if (st != DBW_OK)
        return st;
    if (memchr(buf, 0, len))
        return dbw_error_set(err, DBW_E_PARSE, "%s: contains a NUL byte (not a text file)", path);
    return dbw_cfg_path_parse(buf, path, out, cap, n, has_speed, err);
}

dbw_status_t dbw_cfg_path_load(const char *path, struct ctl_waypoint *out, size_t cap, size_t *n,
                               int *has_speed, struct dbw_error *err)
{
    if (n)
        *n = 0;
    if (!path)
        return dbw_error_set(err, DBW_E_INVALID_ARG, "path csv: file name NULL");
    char *buf = malloc(DBW_CFG_PATH_LOAD_BUF);
    if (!buf)
        return dbw_error_set(err, DBW_E_NOMEM, "%s: out of memory", path);
    dbw_status_t st =
        dbw_cfg_path_load_into(path, buf, DBW_CFG_PATH_LOAD_BUF, out, cap, n, has_speed, err);
    free(buf);
    return st;
}
