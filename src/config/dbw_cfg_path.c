/* dbw_cfg_path.c: the path CSV parser (see dbw_cfg_path.h). */
#include "config/dbw_cfg_path.h"

#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* Parse one field [b, e) as a finite double; 1 on success. */
static int parse_num(const char *b, const char *e, double *v)
{
    while (b < e && (*b == ' ' || *b == '\t'))
        b++;
    while (e > b && (e[-1] == ' ' || e[-1] == '\t' || e[-1] == '\r'))
        e--;
    if (b == e || e - b >= 64)
        return 0;
    char buf[64];
    memcpy(buf, b, (size_t)(e - b));
    buf[e - b] = 0;
    char *end;
    errno = 0;
    *v = strtod(buf, &end);
    return *end == 0 && end != buf;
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
    const char *p = text;
    while (*p) {
        lineno++;
        const char *eol = strchr(p, '\n');
        if (!eol)
            eol = p + strlen(p);
        if (eol - p > DBW_CFG_PATH_LINE_MAX)
            return dbw_error_set(err, DBW_E_PARSE, "%s:%d: line longer than %d characters",
                                 fname, lineno, DBW_CFG_PATH_LINE_MAX);
        const char *b = p;
        while (b < eol && (*b == ' ' || *b == '\t' || *b == '\r'))
            b++;
        const char *next = *eol ? eol + 1 : eol;
        if (b == eol || *b == '#') {
            p = next;
            continue;
        }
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
        if (nf > 3 || (nf == 4))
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
        for (int i = 0; i < nf; i++) {
            if (!okf[i])
                return dbw_error_set(err, DBW_E_PARSE, "%s:%d: %s is not a number", fname,
                                     lineno, names[i]);
            if (!isfinite(v[i]))
                return dbw_error_set(err, DBW_E_RANGE, "%s:%d: %s is not finite (%g)", fname,
                                     lineno, names[i], v[i]);
        }
        if (fields_seen == 0)
            fields_seen = nf;
        else if (nf != fields_seen)
            return dbw_error_set(err, DBW_E_PARSE,
                                 "%s:%d: %d fields where the first point had %d", fname, lineno,
                                 nf, fields_seen);
        if (nf == 3 && v[2] < 0.0)
            return dbw_error_set(err, DBW_E_RANGE, "%s:%d: speed %g is negative", fname, lineno,
                                 v[2]);
        if (count > 0) {
            double dx = v[0] - out[count - 1].x_m, dy = v[1] - out[count - 1].y_m;
            if (sqrt(dx * dx + dy * dy) < DBW_CFG_PATH_MIN_SPACING_M)
                return dbw_error_set(err, DBW_E_RANGE,
                                     "%s:%d: point (%g, %g) repeats the previous point", fname,
                                     lineno, v[0], v[1]);
        }
        if (count >= cap)
            return dbw_error_set(err, DBW_E_RANGE, "%s:%d: more than %zu points", fname, lineno,
                                 cap);
        out[count].x_m = v[0];
        out[count].y_m = v[1];
        out[count].speed_m_s = nf == 3 ? v[2] : 0.0;
        count++;
        p = next;
    }
    if (count < 2)
        return dbw_error_set(err, DBW_E_RANGE, "%s: %zu point(s), a path needs at least 2", fname,
                             count);
    *n = count;
    *has_speed = fields_seen == 3;
    return DBW_OK;
}

dbw_status_t dbw_cfg_path_load(const char *path, struct ctl_waypoint *out, size_t cap,
                               size_t *n, int *has_speed, struct dbw_error *err)
{
    if (n)
        *n = 0;
    if (!path)
        return dbw_error_set(err, DBW_E_INVALID_ARG, "path csv: file name NULL");
    FILE *f = fopen(path, "rb");
    if (!f)
        return dbw_error_set(err, DBW_E_IO, "%s: cannot open: %s", path, strerror(errno));
    size_t len = 0, room = 4096;
    char *buf = malloc(room);
    dbw_status_t st = DBW_OK;
    if (!buf) {
        fclose(f);
        return dbw_error_set(err, DBW_E_NOMEM, "%s: out of memory", path);
    }
    for (;;) {
        if (len + 1 >= room) {
            if (room > (64u << 20)) {
                st = dbw_error_set(err, DBW_E_RANGE, "%s: file larger than 64 MiB", path);
                break;
            }
            char *nb = realloc(buf, room * 2);
            if (!nb) {
                st = dbw_error_set(err, DBW_E_NOMEM, "%s: out of memory", path);
                break;
            }
            buf = nb;
            room *= 2;
        }
        size_t got = fread(buf + len, 1, room - 1 - len, f);
        len += got;
        if (got == 0) {
            if (ferror(f))
                st = dbw_error_set(err, DBW_E_IO, "%s: read error: %s", path, strerror(errno));
            break;
        }
    }
    fclose(f);
    if (st == DBW_OK) {
        buf[len] = 0;
        if (memchr(buf, 0, len))
            st = dbw_error_set(err, DBW_E_PARSE, "%s: contains a NUL byte (not a text file)",
                               path);
        else
            st = dbw_cfg_path_parse(buf, path, out, cap, n, has_speed, err);
    }
    free(buf);
    return st;
}
