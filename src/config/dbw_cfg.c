/* dbw_cfg.c: typed key tables over libinih. See dbw_cfg.h. */
#include "config/dbw_cfg.h"

#include <ctype.h>
#include <errno.h>
#include <stdarg.h>
#include <limits.h>
#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>
#include <sys/stat.h>

#include <ini.h>

/* ---- values ----------------------------------------------------------------- */

static const char *type_name(enum dbw_cfg_type t)
{
    switch (t) {
    case DBW_CFG_DOUBLE: return "double";
    case DBW_CFG_INT: return "int";
    case DBW_CFG_BOOL: return "bool";
    case DBW_CFG_STRING: return "string";
    case DBW_CFG_ENUM: return "enum";
    case DBW_CFG_CAN_ID: return "can_id";
    }
    return "?";
}

static size_t enum_list(const struct dbw_cfg_key *k, char *buf, size_t len)
{
    size_t used = 0;
    buf[0] = 0;
    for (const struct dbw_cfg_enum_name *n = k->names; n && n->name; n++) {
        int w = snprintf(buf + used, len - used, "%s%s", used ? ", " : "", n->name);
        if (w < 0 || (size_t)w >= len - used)
            break;
        used += (size_t)w;
    }
    return used;
}

bool dbw_cfg_decimal(const char *text, double *out)
{
    if (!text || !out)
        return false;
    const char *p = text;
    if (*p == '+' || *p == '-')
        p++;
    size_t digits = 0;
    while (isdigit((unsigned char)*p)) {
        p++;
        digits++;
    }
    if (*p == '.') {
        p++;
        while (isdigit((unsigned char)*p)) {
            p++;
            digits++;
        }
    }
    if (digits == 0)
        return false;
    if (*p == 'e' || *p == 'E') {
        p++;
        if (*p == '+' || *p == '-')
            p++;
        if (!isdigit((unsigned char)*p))
            return false;
        while (isdigit((unsigned char)*p))
            p++;
    }
    if (*p)
        return false;
    /* the text is plain decimal now: strtod reads all of it the same way in
     * the C locale (the programs never call setlocale) */
    char *end;
    double v = strtod(text, &end);
    if (*end || !isfinite(v)) /* 1e400 overflows to inf */
        return false;
    *out = v;
    return true;
}

const char *dbw_cfg_number_why(const char *text)
{
    char *end;
    double v = strtod(text, &end);
    if (end == text || *end)
        return "not a number";
    if (!isfinite(v)) /* nan, inf, and overflow (strtod gives inf) */
        return "not a finite number";
    return "not a decimal number"; /* hex integer or hex float */
}

/* Parse text as the value of k into dst (k->size bytes). On failure writes a
 * reason into why and returns DBW_E_PARSE or DBW_E_RANGE; dst may then hold
 * garbage (callers parse into scratch memory only). */
static dbw_status_t parse_value(const struct dbw_cfg_key *k, const char *text, void *dst, char *why,
                                size_t why_len)
{
    switch (k->type) {
    case DBW_CFG_DOUBLE: {
        if (!*text) {
            snprintf(why, why_len, "empty value (expected a number)");
            return DBW_E_PARSE;
        }
        double v;
        if (!dbw_cfg_decimal(text, &v)) {
            snprintf(why, why_len, "'%s' is %s", text, dbw_cfg_number_why(text));
            return DBW_E_PARSE;
        }
        if (v < k->min || v > k->max) {
            snprintf(why, why_len, "%s out of range [%g, %g]", text, k->min, k->max);
            return DBW_E_RANGE;
        }
        memcpy(dst, &v, sizeof v);
        return DBW_OK;
    }
    case DBW_CFG_INT: {
        const char *p = text;
        char *end;
        if (*p == '+' || *p == '-')
            p++;
        for (const char *q = p; *q; q++)
            if (!isdigit((unsigned char)*q))
                p = ""; /* not all digits: 0x10, 1e3, 1.5, junk */
        if (!*p) {
            bool hex = strpbrk(text, "xX") && strchr(text, '0');
            snprintf(why, why_len, "'%s' is not %s", text,
                     hex ? "a decimal integer" : "an integer");
            return DBW_E_PARSE;
        }
        errno = 0;
        long long v = strtoll(text, &end, 10);
        if (*end) {
            snprintf(why, why_len, "'%s' is not a decimal integer", text);
            return DBW_E_PARSE;
        }
        if (errno == ERANGE || (double)v < k->min || (double)v > k->max) {
            snprintf(why, why_len, "%s out of range [%.0f, %.0f]", text, k->min, k->max);
            return DBW_E_RANGE;
        }
        int iv = (int)v; /* in [min, max], which the schema check keeps in int */
        memcpy(dst, &iv, sizeof iv);
        return DBW_OK;
    }
    case DBW_CFG_CAN_ID: {
        const char *p = text + 2;
        if (text[0] != '0' || (text[1] != 'x' && text[1] != 'X') || !*p || strlen(p) > 8) {
            snprintf(why, why_len, "'%s' is not a CAN ID in hex (0x050)", text);
            return DBW_E_PARSE;
        }
        for (const char *q = p; *q; q++)
            if (!isxdigit((unsigned char)*q)) {
                snprintf(why, why_len, "'%s' is not a CAN ID in hex (0x050)", text);
                return DBW_E_PARSE;
            }
        long long v = strtoll(p, NULL, 16);
        if ((double)v < k->min || (double)v > k->max) {
            snprintf(why, why_len, "%s out of range [0x%03llX, 0x%03llX]", text, (long long)k->min,
                     (long long)k->max);
            return DBW_E_RANGE;
        }
        int iv = (int)v;
        memcpy(dst, &iv, sizeof iv);
        return DBW_OK;
    }
    case DBW_CFG_BOOL: {
        static const char *const yes[] = {"true", "yes", "on", "1"};
        static const char *const no[] = {"false", "no", "off", "0"};
        for (size_t i = 0; i < 4; i++) {
            if (!strcasecmp(text, yes[i]) || !strcasecmp(text, no[i])) {
                bool b = !strcasecmp(text, yes[i]);
                memcpy(dst, &b, sizeof b);
                return DBW_OK;
            }
        }
        snprintf(why, why_len, "'%s' is not a bool (true/false, yes/no, on/off, 1/0)", text);
        return DBW_E_PARSE;
    }
    case DBW_CFG_STRING: {
        size_t n = strlen(text);
        if (n + 1 > k->size) {
            snprintf(why, why_len, "value of %zu characters too long (max %zu)", n, k->size - 1);
            return DBW_E_RANGE;
        }
        if ((double)n < k->min) {
            snprintf(why, why_len, "value shorter than %.0f characters", k->min);
            return DBW_E_RANGE;
        }
        memcpy(dst, text, n + 1);
        return DBW_OK;
    }
    case DBW_CFG_ENUM: {
        for (const struct dbw_cfg_enum_name *n = k->names; n && n->name; n++) {
            if (!strcmp(n->name, text)) {
                memcpy(dst, &n->value, sizeof n->value);
                return DBW_OK;
            }
        }
        char list[160];
        enum_list(k, list, sizeof list);
        snprintf(why, why_len, "'%s' is not one of: %s", text, list);
        return DBW_E_PARSE;
    }
    }
    snprintf(why, why_len, "bad key type %d", (int)k->type);
    return DBW_E_INTERNAL;
}

/* ---- schema ----------------------------------------------------------------- */

static bool name_ok(const char *s)
{
    return s && *s && strlen(s) <= DBW_CFG_NAME_MAX;
}

dbw_status_t dbw_cfg_schema_check(const struct dbw_cfg_schema *s, struct dbw_error *err)
{
    if (!s || !s->keys || s->n_keys == 0 || s->struct_size == 0)
        return dbw_error_set(err, DBW_E_INTERNAL, "config schema: empty or NULL");
    const char *what = s->name ? s->name : "config";
    if (s->n_keys > DBW_CFG_KEYS_MAX)
        return dbw_error_set(err, DBW_E_INTERNAL, "%s schema: %zu keys > %d", what, s->n_keys,
                             DBW_CFG_KEYS_MAX);
    for (size_t i = 0; i < s->n_keys; i++) {
        const struct dbw_cfg_key *k = &s->keys[i];
        if (!name_ok(k->section) || !name_ok(k->key) || strchr(k->key, '.') || strchr(k->key, '='))
            return dbw_error_set(err, DBW_E_INTERNAL, "%s schema: entry %zu: bad section/key name",
                                 what, i);
        for (size_t j = 0; j < i; j++)
            if (!strcmp(s->keys[j].section, k->section) && !strcmp(s->keys[j].key, k->key))
                return dbw_error_set(err, DBW_E_INTERNAL, "%s schema: [%s] %s listed twice", what,
                                     k->section, k->key);
        size_t want = 0;
        switch (k->type) {
        case DBW_CFG_DOUBLE: want = sizeof(double); break;
        case DBW_CFG_INT: want = sizeof(int); break;
        case DBW_CFG_BOOL: want = sizeof(bool); break;
        case DBW_CFG_ENUM: want = sizeof(int); break;
        case DBW_CFG_CAN_ID: want = sizeof(int); break;
        case DBW_CFG_STRING: want = k->size ? k->size : 1; break;
        default:
            return dbw_error_set(err, DBW_E_INTERNAL, "%s schema: [%s] %s: bad type", what,
                                 k->section, k->key);
        }
        if (k->size != want || k->offset > s->struct_size || k->size > s->struct_size - k->offset)
            return dbw_error_set(err, DBW_E_INTERNAL,
                                 "%s schema: [%s] %s: field size %zu/offset %zu wrong for %s", what,
                                 k->section, k->key, k->size, k->offset, type_name(k->type));
        if ((k->type == DBW_CFG_DOUBLE || k->type == DBW_CFG_INT || k->type == DBW_CFG_CAN_ID) &&
            (isnan(k->min) || isnan(k->max) || k->min > k->max))
            return dbw_error_set(err, DBW_E_INTERNAL, "%s schema: [%s] %s: min > max", what,
                                 k->section, k->key);
        if ((k->type == DBW_CFG_INT && (k->min < INT_MIN || k->max > INT_MAX)) ||
            (k->type == DBW_CFG_CAN_ID && (k->min < 0 || k->max > 0x1FFFFFFF)))
            return dbw_error_set(err, DBW_E_INTERNAL, "%s schema: [%s] %s: range exceeds int", what,
                                 k->section, k->key);
        if (k->type == DBW_CFG_ENUM && (!k->names || !k->names[0].name))
            return dbw_error_set(err, DBW_E_INTERNAL, "%s schema: [%s] %s: enum without names",
                                 what, k->section, k->key);
        if (k->def) {
            char why[200];
            dbw_status_t st;
            if (k->type == DBW_CFG_STRING) {
                size_t n = strlen(k->def);
                st = (n + 1 > k->size || (double)n < k->min) ? DBW_E_RANGE : DBW_OK;
                snprintf(why, sizeof why, "length %zu does not fit", n);
            } else {
                union {
                    double d;
                    int i;
                    bool b;
                } tmp;
                st = parse_value(k, k->def, &tmp, why, sizeof why);
            }
            if (st != DBW_OK)
                return dbw_error_set(err, DBW_E_INTERNAL, "%s schema: [%s] %s: default: %s", what,
                                     k->section, k->key, why);
        }
    }
    return DBW_OK;
}

dbw_status_t dbw_cfg_defaults(const struct dbw_cfg_schema *s, void *cfg, struct dbw_error *err)
{
    dbw_status_t st = dbw_cfg_schema_check(s, err);
    if (st != DBW_OK)
        return st;
    if (!cfg)
        return dbw_error_set(err, DBW_E_INVALID_ARG, "config: NULL struct");
    for (size_t i = 0; i < s->n_keys; i++) {
        const struct dbw_cfg_key *k = &s->keys[i];
        char why[200];
        if (k->def && parse_value(k, k->def, (unsigned char *)cfg + k->offset, why, sizeof why))
            return dbw_error_set(err, DBW_E_INTERNAL, "[%s] %s: default: %s", k->section, k->key,
                                 why);
    }
    return DBW_OK;
}

const struct dbw_cfg_key *dbw_cfg_find(const struct dbw_cfg_schema *s, const char *section,
                                       const char *key)
{
    if (!s || !section || !key)
        return NULL;
    for (size_t i = 0; i < s->n_keys; i++)
        if (!strcmp(s->keys[i].section, section) && !strcmp(s->keys[i].key, key))
            return &s->keys[i];
    return NULL;
}

static bool section_known(const struct dbw_cfg_schema *s, const char *section)
{
    for (size_t i = 0; i < s->n_keys; i++)
        if (!strcmp(s->keys[i].section, section))
            return true;
    return false;
}

/* ---- loading ---------------------------------------------------------------- */

struct load_ctx {
    const struct dbw_cfg_schema *s;
    unsigned char *scratch;
    const char *path;
    FILE *f;
    int line;      /* number of the line last read */
    bool indented; /* that line starts with a blank */
    int seen_line[DBW_CFG_KEYS_MAX];
    char bad_section[DBW_CFG_NAME_MAX + 2]; /* unknown section already reported */
    bool have_prev;
    char prev_section[DBW_CFG_NAME_MAX + 2];
    char prev_key[DBW_CFG_NAME_MAX + 2];
    int n_errors;
    int first_line; /* line of the first error (INT_MAX: no line) */
    struct dbw_error first;
};

static void add_error(struct load_ctx *c, int line, dbw_status_t st, const char *fmt, ...)
    __attribute__((format(printf, 4, 5)));

static void add_error(struct load_ctx *c, int line, dbw_status_t st, const char *fmt, ...)
{
    c->n_errors++;
    if (c->n_errors > 1 && line >= c->first_line)
        return;
    char reason[sizeof c->first.msg];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(reason, sizeof reason, fmt, ap);
    va_end(ap);
    c->first_line = line;
    if (line == INT_MAX)
        dbw_error_set(&c->first, st, "%s: %s", c->path, reason);
    else
        dbw_error_set(&c->first, st, "%s:%d: %s", c->path, line, reason);
}

/* fgets-style reader for ini_parse_stream that counts lines, catches lines
 * longer than the parser's buffer and section headers of unknown sections. */
static char *reader(char *str, int num, void *stream)
{
    struct load_ctx *c = stream;
    if (!fgets(str, num, c->f))
        return NULL;
    c->line++;
    size_t n = strlen(str);
    if (n > 0 && str[n - 1] != '\n' && !feof(c->f)) {
        /* longer than the parser's buffer: fine for a comment (the rest is
         * dropped), an error for anything else (inih would split it) */
        const char *q = str;
        while (*q == ' ' || *q == '\t')
            q++;
        bool comment = (*q == ';' || *q == '#');
        int ch;
        while ((ch = fgetc(c->f)) != EOF && ch != '\n')
            ;
        if (comment) {
            /* end it with the newline the parser looks for: inih from r56
             * on would otherwise discard the next line as the rest of
             * this one (we have consumed the rest ourselves) */
            str[n - 1] = '\n';
            return str;
        }
        add_error(c, c->line, DBW_E_PARSE, "line longer than %d characters", num - 2);
        str[0] = '\n';
        str[1] = 0;
        return str;
    }
    c->indented = (str[0] == ' ' || str[0] == '\t');
    const char *p = str;
    while (*p == ' ' || *p == '\t')
        p++;
    if (*p == '[') {
        const char *end = strchr(p + 1, ']');
        if (end) {
            char name[DBW_CFG_NAME_MAX + 2];
            size_t len = (size_t)(end - p - 1);
            if (len > DBW_CFG_NAME_MAX)
                len = DBW_CFG_NAME_MAX + 1;
            memcpy(name, p + 1, len);
            name[len] = 0;
            c->have_prev = false;
            if (!section_known(c->s, name)) {
                add_error(c, c->line, DBW_E_PARSE, "[%s]: unknown section", name);
                snprintf(c->bad_section, sizeof c->bad_section, "%s", name);
            }
        }
    }
    return str;
}

static int handler(void *user, const char *section, const char *key, const char *value)
{
    struct load_ctx *c = user;
    const struct dbw_cfg_schema *s = c->s;
    bool continuation = c->indented && c->have_prev && !strcmp(c->prev_section, section) &&
                        !strcmp(c->prev_key, key);
    snprintf(c->prev_section, sizeof c->prev_section, "%s", section);
    snprintf(c->prev_key, sizeof c->prev_key, "%s", key);
    c->have_prev = true;
    if (continuation) {
        add_error(c, c->line, DBW_E_PARSE, "[%s] %s: continuation lines are not supported", section,
                  key);
        return 1;
    }
    if (!*section) {
        add_error(c, c->line, DBW_E_PARSE, "%s: key outside any [section]", key);
        return 1;
    }
    if (!section_known(s, section)) {
        if (strcmp(c->bad_section, section))
            add_error(c, c->line, DBW_E_PARSE, "[%s]: unknown section", section);
        return 1;
    }
    const struct dbw_cfg_key *k = dbw_cfg_find(s, section, key);
    if (!k) {
        add_error(c, c->line, DBW_E_PARSE, "[%s] %s: unknown key", section, key);
        return 1;
    }
    size_t i = (size_t)(k - s->keys);
    if (c->seen_line[i]) {
        add_error(c, c->line, DBW_E_PARSE, "[%s] %s: duplicate key (first set at line %d)", section,
                  key, c->seen_line[i]);
        return 1;
    }
    c->seen_line[i] = c->line;
    char why[200];
    dbw_status_t st = parse_value(k, value, c->scratch + k->offset, why, sizeof why);
    if (st != DBW_OK)
        add_error(c, c->line, st, "[%s] %s: %s", section, key, why);
    return 1;
}

dbw_status_t dbw_cfg_load(const char *path, const struct dbw_cfg_schema *s, void *cfg,
                          struct dbw_error *err)
{
    if (!path || !cfg)
        return dbw_error_set(err, DBW_E_INVALID_ARG, "config load: NULL path or struct");
    dbw_status_t st = dbw_cfg_schema_check(s, err);
    if (st != DBW_OK)
        return st;
    struct load_ctx *c = calloc(1, sizeof *c);
    unsigned char *scratch = malloc(s->struct_size);
    if (!c || !scratch) {
        free(c);
        free(scratch);
        return dbw_error_set(err, DBW_E_NOMEM, "%s: no memory for the scratch copy", path);
    }
    memcpy(scratch, cfg, s->struct_size);
    st = dbw_cfg_defaults(s, scratch, err);
    if (st != DBW_OK)
        goto out;
    c->f = fopen(path, "r");
    if (!c->f) {
        st = dbw_error_set(err, DBW_E_IO, "%s: cannot open %s: %s", path,
                           s->name ? s->name : "config file", strerror(errno));
        goto out;
    }
    struct stat sb;
    if (fstat(fileno(c->f), &sb) == 0 && S_ISDIR(sb.st_mode)) { /* fopen opens a directory */
        fclose(c->f);
        st = dbw_error_set(err, DBW_E_IO, "%s: is a directory, not a %s", path,
                           s->name ? s->name : "config file");
        goto out;
    }
    c->s = s;
    c->scratch = scratch;
    c->path = path;
    c->first_line = INT_MAX;
    int rc = ini_parse_stream(reader, c, handler, c);
    if (ferror(c->f))
        add_error(c, c->line, DBW_E_IO, "read error");
    fclose(c->f);
    if (rc > 0)
        add_error(c, rc, DBW_E_PARSE, "syntax error (expected [section] or key = value)");
    else if (rc < 0)
        add_error(c, c->line, DBW_E_NOMEM, "parser failed (%d)", rc);
    for (size_t i = 0; i < s->n_keys; i++)
        if (!s->keys[i].def && !c->seen_line[i])
            add_error(c, INT_MAX, DBW_E_PARSE, "[%s] %s: missing", s->keys[i].section,
                      s->keys[i].key);
    if (c->n_errors) {
        if (err) {
            *err = c->first;
            if (c->n_errors > 1) {
                size_t n = strlen(err->msg);
                snprintf(err->msg + n, sizeof err->msg - n, " (+%d more)", c->n_errors - 1);
            }
        }
        st = c->first.status;
        goto out;
    }
    if (s->check) {
        struct dbw_error e = {DBW_OK, ""};
        st = s->check(scratch, &e);
        if (st != DBW_OK) {
            dbw_error_set(err, st, "%s: %s", path, e.msg);
            goto out;
        }
    }
    memcpy(cfg, scratch, s->struct_size);
    st = DBW_OK;
out:
    free(c);
    free(scratch);
    return st;
}

/* ---- --set -------------------------------------------------------------------- */

dbw_status_t dbw_cfg_apply_set(const char *assignment, const struct dbw_cfg_schema *s, void *cfg,
                               struct dbw_error *err)
{
    if (!assignment || !cfg)
        return dbw_error_set(err, DBW_E_INVALID_ARG, "--set: NULL argument");
    dbw_status_t st = dbw_cfg_schema_check(s, err);
    if (st != DBW_OK)
        return st;
    const char *eq = strchr(assignment, '=');
    if (!eq)
        return dbw_error_set(err, DBW_E_PARSE, "--set %s: expected section.key=value", assignment);
    /* name = assignment[0, eq) without trailing blanks */
    const char *ne = eq;
    while (ne > assignment && isspace((unsigned char)ne[-1]))
        ne--;
    const char *nb = assignment;
    while (nb < ne && isspace((unsigned char)*nb))
        nb++;
    char name[2 * DBW_CFG_NAME_MAX + 2];
    size_t nlen = (size_t)(ne - nb);
    if (nlen >= sizeof name)
        return dbw_error_set(err, DBW_E_PARSE, "--set: name too long");
    memcpy(name, nb, nlen);
    name[nlen] = 0;
    char *dot = strrchr(name, '.');
    if (!dot || dot == name || !dot[1])
        return dbw_error_set(err, DBW_E_PARSE, "--set %s: expected section.key=value", name);
    *dot = 0;
    const char *section = name, *key = dot + 1;
    const struct dbw_cfg_key *k = dbw_cfg_find(s, section, key);
    if (!k)
        return dbw_error_set(err, DBW_E_PARSE, "--set %s.%s: %s", section, key,
                             section_known(s, section) ? "unknown key" : "unknown section");
    /* value without surrounding blanks, as inih would give it */
    const char *vb = eq + 1;
    while (isspace((unsigned char)*vb))
        vb++;
    size_t vlen = strlen(vb);
    while (vlen > 0 && isspace((unsigned char)vb[vlen - 1]))
        vlen--;
    char value[DBW_CFG_STRING_MAX + 1];
    if (vlen > DBW_CFG_STRING_MAX)
        return dbw_error_set(err, DBW_E_RANGE, "--set %s.%s: value longer than %d characters",
                             section, key, DBW_CFG_STRING_MAX);
    memcpy(value, vb, vlen);
    value[vlen] = 0;
    unsigned char *scratch = malloc(s->struct_size);
    if (!scratch)
        return dbw_error_set(err, DBW_E_NOMEM, "--set %s.%s: no memory", section, key);
    memcpy(scratch, cfg, s->struct_size);
    char why[200];
    st = parse_value(k, value, scratch + k->offset, why, sizeof why);
    if (st != DBW_OK) {
        dbw_error_set(err, st, "--set %s.%s: %s", section, key, why);
    } else if (s->check) {
        struct dbw_error e = {DBW_OK, ""};
        st = s->check(scratch, &e);
        if (st != DBW_OK)
            dbw_error_set(err, st, "--set %s.%s: %s", section, key, e.msg);
    }
    if (st == DBW_OK)
        memcpy(cfg, scratch, s->struct_size);
    free(scratch);
    return st;
}

/* ---- dump --------------------------------------------------------------------- */

static void format_double(double v, char *buf, size_t len)
{
    for (int prec = 1; prec <= 17; prec++) {
        snprintf(buf, len, "%.*g", prec, v);
        if (strtod(buf, NULL) == v)
            return;
    }
}

dbw_status_t dbw_cfg_dump(FILE *f, const struct dbw_cfg_schema *s, const void *cfg)
{
    if (!f || !cfg || dbw_cfg_schema_check(s, NULL) != DBW_OK)
        return DBW_E_INVALID_ARG;
    const unsigned char *base = cfg;
    bool done[DBW_CFG_KEYS_MAX] = {false};
    bool first_section = true;
    for (size_t i = 0; i < s->n_keys; i++) {
        if (done[i])
            continue;
        const char *sec = s->keys[i].section;
        fprintf(f, "%s[%s]\n", first_section ? "" : "\n", sec);
        first_section = false;
        for (size_t j = i; j < s->n_keys; j++) {
            const struct dbw_cfg_key *k = &s->keys[j];
            if (done[j] || strcmp(k->section, sec))
                continue;
            done[j] = true;
            char val[DBW_CFG_STRING_MAX + 32];
            const void *p = base + k->offset;
            switch (k->type) {
            case DBW_CFG_DOUBLE: {
                double d;
                memcpy(&d, p, sizeof d);
                format_double(d, val, sizeof val);
                break;
            }
            case DBW_CFG_INT: {
                int v;
                memcpy(&v, p, sizeof v);
                snprintf(val, sizeof val, "%d", v);
                break;
            }
            case DBW_CFG_CAN_ID: {
                int v;
                memcpy(&v, p, sizeof v);
                snprintf(val, sizeof val, "0x%03X", (unsigned)v);
                break;
            }
            case DBW_CFG_BOOL: {
                bool b;
                memcpy(&b, p, sizeof b);
                snprintf(val, sizeof val, "%s", b ? "true" : "false");
                break;
            }
            case DBW_CFG_STRING:
                snprintf(val, sizeof val, "%.*s", (int)k->size, (const char *)p);
                break;
            case DBW_CFG_ENUM: {
                int v;
                memcpy(&v, p, sizeof v);
                snprintf(val, sizeof val, "?%d", v);
                for (const struct dbw_cfg_enum_name *n = k->names; n->name; n++)
                    if (n->value == v) {
                        snprintf(val, sizeof val, "%s", n->name);
                        break;
                    }
                break;
            }
            }
            /* a key's doc goes on the key's line unless that line would pass
             * the reader's limit (INI_MAX_LINE - 2 characters, reader() above;
             * kept 40 below it): then above it as a comment line (the reader
             * takes long comments), so the dump of an accepted file always
             * loads back (found by fuzz_sim_scenario) */
            if (k->doc && strlen(k->key) + strlen(val) + strlen(k->doc) + 6 <= INI_MAX_LINE - 40)
                fprintf(f, "%s = %s ; %s\n", k->key, val, k->doc);
            else if (k->doc)
                fprintf(f, "; %s\n%s = %s\n", k->doc, k->key, val);
            else
                fprintf(f, "%s = %s\n", k->key, val);
        }
    }
    return ferror(f) ? DBW_E_IO : DBW_OK;
}
