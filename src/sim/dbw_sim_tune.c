/* dbw_sim_tune.c: dbw-sim --tune (see dbw_sim_tune.h). */
#include "sim/dbw_sim_tune.h"

#include <errno.h>
#include <ini.h>
#include <math.h>
#include <nlopt.h>
#include <stdarg.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "config/dbw_cfg_vehicle.h"

typedef struct dbw_sim_tune T;

/* ---- small text helpers --------------------------------------------------- */

/* the number rule of every config file (decimal: no hex, no inf/nan) */
static int parse_double(const char *s, double *v)
{
    return s && dbw_cfg_decimal(s, v);
}

static int parse_int(const char *s, int *v)
{
    if (!s || !*s)
        return 0;
    char *end;
    errno = 0;
    long d = strtol(s, &end, 10);
    if (end == s || *end || errno == ERANGE || d < -1000000000L || d > 1000000000L)
        return 0;
    *v = (int)d;
    return 1;
}

/* snprintf whose truncation is intended (messages end in "..." when cut) */
static void msgf(char *out, size_t cap, const char *fmt, ...) __attribute__((format(printf, 3, 4)));
static void msgf(char *out, size_t cap, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    int n = vsnprintf(out, cap, fmt, ap);
    va_end(ap);
    if (n >= 0 && (size_t)n >= cap && cap > 4)
        memcpy(out + cap - 4, "...", 4);
}

/* dir of path into out ("." when none) */
static void dir_of(const char *path, char *out, size_t cap)
{
    const char *slash = strrchr(path, '/');
    if (!slash)
        snprintf(out, cap, ".");
    else
        snprintf(out, cap, "%.*s", (int)(slash - path), path);
}

static int resolve(const char *dir, const char *name, char *out, size_t cap)
{
    int n =
        name[0] == '/' ? snprintf(out, cap, "%s", name) : snprintf(out, cap, "%s/%s", dir, name);
    return n >= 0 && (size_t)n < cap;
}

static const struct dbw_cfg_key *find_key(const char *dotted)
{
    const char *dot = strrchr(dotted, '.');
    if (!dot || dot == dotted || !dot[1])
        return NULL;
    char sec[DBW_CFG_NAME_MAX + 1];
    size_t n = (size_t)(dot - dotted);
    if (n > DBW_CFG_NAME_MAX)
        return NULL;
    memcpy(sec, dotted, n);
    sec[n] = 0;
    return dbw_cfg_find(dbw_sim_schema(), sec, dot + 1);
}

/* why a section may not be tuned, NULL when it may */
static const char *section_refused(const char *dotted)
{
    static const struct {
        const char *sec, *why;
    } no[] = {
        {"vehicle", "the vehicle's limits are the car's, not a tuning: the tuner works under them"},
        {"scenario", "it defines the case, not the controller"},
        {"path", "it defines the case, not the controller"},
        {"initial", "it defines the case, not the controller"},
        {"speed", "it defines the case, not the controller (use [tune] speeds)"},
        {"obstacle", "it defines the case, not the controller"},
        {"metrics", "it defines the measurement, not the controller"},
    };
    for (size_t i = 0; i < sizeof no / sizeof no[0]; i++) {
        size_t n = strlen(no[i].sec);
        if (!strncmp(dotted, no[i].sec, n) && dotted[n] == '.')
            return no[i].why;
    }
    return NULL;
}

/* the value of a double/int key in a scenario */
static double key_value(const struct dbw_cfg_key *k, const struct dbw_sim_scenario *sc)
{
    const unsigned char *p = (const unsigned char *)sc + k->offset;
    if (k->type == DBW_CFG_INT) {
        int v;
        memcpy(&v, p, sizeof v);
        return v;
    }
    double v;
    memcpy(&v, p, sizeof v);
    return v;
}

/* the text a parameter value is applied as (and reported as) */
static void value_text(const struct dbw_sim_tune_param *p, double x, char *out, size_t cap)
{
    if (p->is_int)
        snprintf(out, cap, "%d", (int)lround(x));
    else
        snprintf(out, cap, "%.6g", x);
}

static double value_rounded(const struct dbw_sim_tune_param *p, double x)
{
    char b[64];
    value_text(p, x, b, sizeof b);
    return strtod(b, NULL);
}

/* Apply every parameter at x to sc. Each --set runs the scenario's cross-key
 * check, so an order that passes through an invalid intermediate state (ld0_m
 * up past the old ld_max_m before ld_max_m rises) is retried in further
 * passes; DBW_OK when every value is in, else the last refusal. On failure sc
 * may hold some of the values (callers work on a copy). */
static dbw_status_t apply_params(const T *t, const double *x, struct dbw_sim_scenario *sc,
                                 struct dbw_error *err)
{
    int applied[DBW_SIM_TUNE_PARAMS_MAX] = {0};
    int left = t->n_params;
    dbw_status_t st = DBW_OK;
    while (left > 0) {
        int progress = 0;
        for (int i = 0; i < t->n_params; i++) {
            if (applied[i])
                continue;
            char v[64], a[DBW_SIM_TUNE_KEY_MAX + 70];
            value_text(&t->params[i], x[i], v, sizeof v);
            snprintf(a, sizeof a, "%s=%s", t->params[i].key, v);
            st = dbw_sim_scenario_set(sc, a, err);
            if (st == DBW_OK) {
                applied[i] = 1;
                left--;
                progress = 1;
            }
        }
        if (!progress)
            return st;
    }
    return DBW_OK;
}

/* ---- the tune file --------------------------------------------------------- */

struct load_ctx {
    T *t;
    FILE *f;
    const char *path;
    int line;
    int indented;
    struct dbw_error first;
    int have_error;
    int seen_params_lines[DBW_SIM_TUNE_PARAMS_MAX];
    /* line where each [tune] key was set (0: not set) */
    int l_suite, l_controllers, l_controller, l_method, l_max_evals, l_speeds, l_rate, l_inc,
        l_viol, l_fail, l_step, l_xtol;
};

static void fail_at(struct load_ctx *c, int line, dbw_status_t st, const char *fmt, ...)
    __attribute__((format(printf, 4, 5)));
static void fail_at(struct load_ctx *c, int line, dbw_status_t st, const char *fmt, ...)
{
    if (c->have_error)
        return;
    char reason[200];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(reason, sizeof reason, fmt, ap);
    va_end(ap);
    c->have_error = 1;
    if (line > 0)
        dbw_error_set(&c->first, st, "%s:%d: %s", c->path, line, reason);
    else
        dbw_error_set(&c->first, st, "%s: %s", c->path, reason);
}

static char *reader(char *str, int num, void *stream)
{
    struct load_ctx *c = stream;
    if (!fgets(str, num, c->f))
        return NULL;
    c->line++;
    size_t n = strlen(str);
    if (n > 0 && str[n - 1] != '\n' && !feof(c->f)) {
        fail_at(c, c->line, DBW_E_PARSE, "line longer than %d characters", num - 2);
        int ch;
        while ((ch = fgetc(c->f)) != EOF && ch != '\n')
            ;
    }
    const char *p = str;
    while (*p == ' ' || *p == '\t')
        p++;
    c->indented = p != str && *p && *p != '\n' && *p != '\r' && *p != ';' && *p != '#' && *p != '[';
    if (*p == '[') {
        const char *e = strchr(p, ']');
        size_t len = e ? (size_t)(e - p - 1) : 0;
        if (e && !((len == 4 && !strncmp(p + 1, "tune", 4)) ||
                   (len == 6 && !strncmp(p + 1, "params", 6))))
            fail_at(c, c->line, DBW_E_PARSE,
                    "[%.*s]: unknown section (expected [tune] or [params])",
                    (int)(len > 60 ? 60 : len), p + 1);
    }
    return str;
}

static int method_of(const char *s, enum dbw_sim_tune_method *m)
{
    if (!strcmp(s, "bobyqa"))
        *m = DBW_SIM_TUNE_BOBYQA;
    else if (!strcmp(s, "cobyla"))
        *m = DBW_SIM_TUNE_COBYLA;
    else if (!strcmp(s, "neldermead"))
        *m = DBW_SIM_TUNE_NELDERMEAD;
    else
        return 0;
    return 1;
}

static void tune_key(struct load_ctx *c, const char *key, const char *value)
{
    T *t = c->t;
    struct {
        const char *name;
        int *line;
    } lines[] = {{"suite", &c->l_suite},
                 {"controllers", &c->l_controllers},
                 {"controller", &c->l_controller},
                 {"method", &c->l_method},
                 {"max_evals", &c->l_max_evals},
                 {"speeds", &c->l_speeds},
                 {"steer_rate_weight", &c->l_rate},
                 {"incomplete_penalty_m", &c->l_inc},
                 {"violation_penalty_m", &c->l_viol},
                 {"failure_penalty_m", &c->l_fail},
                 {"initial_step", &c->l_step},
                 {"xtol_rel", &c->l_xtol}};
    int *lp = NULL;
    for (size_t i = 0; i < sizeof lines / sizeof lines[0]; i++)
        if (!strcmp(key, lines[i].name))
            lp = lines[i].line;
    if (!lp) {
        fail_at(c, c->line, DBW_E_PARSE,
                "[tune] %s: unknown key (suite, controllers, controller, method, max_evals, "
                "speeds, steer_rate_weight, incomplete_penalty_m, violation_penalty_m, "
                "failure_penalty_m, initial_step, xtol_rel)",
                key);
        return;
    }
    if (*lp) {
        fail_at(c, c->line, DBW_E_PARSE, "[tune] %s: duplicate key (first set at line %d)", key,
                *lp);
        return;
    }
    *lp = c->line;
    double d;
    if (lp == &c->l_suite || lp == &c->l_controllers) {
        char dir[DBW_SIM_FILE_MAX];
        dir_of(c->path, dir, sizeof dir);
        char *dst = lp == &c->l_suite ? t->suite : t->controllers;
        if (!*value || !resolve(dir, value, dst, sizeof t->suite))
            fail_at(c, c->line, DBW_E_PARSE, "[tune] %s: %s", key,
                    *value ? "file name too long" : "empty");
        else if (lp == &c->l_controllers && value[0] != '/') /* relative to the suite: later */
            snprintf(dst, sizeof t->controllers, "%s", value);
    } else if (lp == &c->l_controller) {
        if (!*value || strlen(value) >= sizeof t->controller)
            fail_at(c, c->line, DBW_E_PARSE, "[tune] controller: empty or too long");
        else
            snprintf(t->controller, sizeof t->controller, "%s", value);
    } else if (lp == &c->l_method) {
        if (!method_of(value, &t->method))
            fail_at(c, c->line, DBW_E_PARSE,
                    "[tune] method: '%s' unknown (bobyqa | cobyla | neldermead)", value);
    } else if (lp == &c->l_max_evals) {
        if (!parse_int(value, &t->max_evals) || t->max_evals < 1 || t->max_evals > 100000)
            fail_at(c, c->line, DBW_E_RANGE, "[tune] max_evals: '%s' not an integer in 1..100000",
                    value);
    } else if (lp == &c->l_speeds) {
        char buf[DBW_CFG_STRING_MAX];
        snprintf(buf, sizeof buf, "%s", value);
        t->n_speeds = 0;
        for (char *sv, *tok = strtok_r(buf, " \t", &sv); tok; tok = strtok_r(NULL, " \t", &sv)) {
            if (t->n_speeds == DBW_SIM_TUNE_SPEEDS_MAX) {
                fail_at(c, c->line, DBW_E_RANGE, "[tune] speeds: more than %d",
                        DBW_SIM_TUNE_SPEEDS_MAX);
                return;
            }
            if (!parse_double(tok, &d) || d <= 0 || d > 60) {
                fail_at(c, c->line, DBW_E_RANGE, "[tune] speeds: '%s' not a speed in (0, 60] m/s",
                        tok);
                return;
            }
            t->speeds[t->n_speeds++] = d;
        }
        if (t->n_speeds == 0)
            fail_at(c, c->line, DBW_E_PARSE,
                    "[tune] speeds: empty (leave the key out to use "
                    "each scenario's own setpoint)");
    } else {
        double *dst = lp == &c->l_rate   ? &t->steer_rate_weight
                      : lp == &c->l_inc  ? &t->incomplete_penalty_m
                      : lp == &c->l_viol ? &t->violation_penalty_m
                      : lp == &c->l_fail ? &t->failure_penalty_m
                      : lp == &c->l_step ? &t->initial_step
                                         : &t->xtol_rel;
        double lo = 0, hi = 1e6;
        if (dst == &t->initial_step)
            lo = 1e-4, hi = 1;
        if (dst == &t->xtol_rel)
            hi = 1;
        if (!parse_double(value, &d) || d < lo || d > hi)
            fail_at(c, c->line, DBW_E_RANGE, "[tune] %s: '%s' not a number in [%g, %g]", key, value,
                    lo, hi);
        else
            *dst = d;
    }
}

static void param_line(struct load_ctx *c, const char *key, const char *value)
{
    T *t = c->t;
    for (int i = 0; i < t->n_params; i++)
        if (!strcmp(t->params[i].key, key)) {
            fail_at(c, c->line, DBW_E_PARSE, "[params] %s: duplicate key (first set at line %d)",
                    key, t->params[i].line);
            return;
        }
    const char *why = section_refused(key);
    if (why) {
        fail_at(c, c->line, DBW_E_RANGE, "[params] %s: refused: %s", key, why);
        return;
    }
    const struct dbw_cfg_key *k = find_key(key);
    if (!k) {
        fail_at(c, c->line, DBW_E_PARSE,
                "[params] %s: not a scenario key (section.key, see dbw-sim --dump)", key);
        return;
    }
    if (k->type != DBW_CFG_DOUBLE && k->type != DBW_CFG_INT) {
        fail_at(c, c->line, DBW_E_RANGE,
                "[params] %s: not a number key (only double and int "
                "keys can be tuned)",
                key);
        return;
    }
    if (t->n_params == DBW_SIM_TUNE_PARAMS_MAX) {
        fail_at(c, c->line, DBW_E_RANGE, "[params] %s: more than %d parameters", key,
                DBW_SIM_TUNE_PARAMS_MAX);
        return;
    }
    struct dbw_sim_tune_param p;
    memset(&p, 0, sizeof p);
    snprintf(p.key, sizeof p.key, "%s", key);
    p.line = c->line;
    p.is_int = k->type == DBW_CFG_INT;
    char buf[DBW_CFG_STRING_MAX];
    snprintf(buf, sizeof buf, "%s", value);
    char *tok[5];
    int n = 0;
    for (char *sv, *w = strtok_r(buf, " \t", &sv); w; w = strtok_r(NULL, " \t", &sv)) {
        if (n == 5)
            break;
        tok[n++] = w;
    }
    if (n < 3 || n > 4 || (n == 4 && strcmp(tok[3], "log"))) {
        fail_at(c, c->line, DBW_E_PARSE,
                "[params] %s: expected 'lo start hi' or 'lo start hi "
                "log' (start may be 'shipped'), got '%s'",
                key, value);
        return;
    }
    p.log_scale = n == 4;
    p.start_shipped = !strcmp(tok[1], "shipped");
    if (!parse_double(tok[0], &p.lo) || !parse_double(tok[2], &p.hi) ||
        (!p.start_shipped && !parse_double(tok[1], &p.start))) {
        fail_at(c, c->line, DBW_E_PARSE, "[params] %s: '%s': lo, start, hi must be numbers", key,
                value);
        return;
    }
    if (!(p.lo < p.hi)) {
        fail_at(c, c->line, DBW_E_RANGE, "[params] %s: lo = %g must be < hi = %g", key, p.lo, p.hi);
        return;
    }
    if (p.lo < k->min || p.hi > k->max) {
        fail_at(c, c->line, DBW_E_RANGE,
                "[params] %s: bounds [%g, %g] outside the key's range [%g, %g]", key, p.lo, p.hi,
                k->min, k->max);
        return;
    }
    if (p.log_scale && p.lo <= 0) {
        fail_at(c, c->line, DBW_E_RANGE, "[params] %s: log scale needs lo > 0 (lo = %g)", key,
                p.lo);
        return;
    }
    if (!p.start_shipped && (p.start < p.lo || p.start > p.hi)) {
        fail_at(c, c->line, DBW_E_RANGE, "[params] %s: start = %g outside [%g, %g]", key, p.start,
                p.lo, p.hi);
        return;
    }
    t->params[t->n_params++] = p;
}

static int handler(void *user, const char *section, const char *key, const char *value)
{
    struct load_ctx *c = user;
    if (c->indented) {
        fail_at(c, c->line, DBW_E_PARSE, "[%s] %s: continuation lines are not supported", section,
                key);
        return 1;
    }
    if (!*section)
        fail_at(c, c->line, DBW_E_PARSE, "%s: key outside any [section]", key);
    else if (!strcmp(section, "tune"))
        tune_key(c, key, value);
    else if (!strcmp(section, "params"))
        param_line(c, key, value);
    /* other sections were reported by the reader */
    return 1;
}

/* ---- the suite ------------------------------------------------------------- */

#define TSV_COLS 8

/* Split a TSV line in place; returns the number of columns (<= TSV_COLS). */
static int tsv_split(char *line, char **col)
{
    size_t n = strlen(line);
    while (n > 0 && (line[n - 1] == '\n' || line[n - 1] == '\r'))
        line[--n] = 0;
    int k = 0;
    char *p = line;
    for (;;) {
        if (k < TSV_COLS)
            col[k++] = p;
        char *tab = strchr(p, '\t');
        if (!tab)
            break;
        *tab = 0;
        p = tab + 1;
    }
    return k;
}

static int blank_or_comment(const char *s)
{
    while (*s == ' ' || *s == '\t')
        s++;
    return *s == 0 || *s == '\n' || *s == '\r' || *s == '#';
}

static int col_index(char **col, int n, const char *name)
{
    for (int i = 0; i < n; i++)
        if (!strcmp(col[i], name))
            return i;
    return -1;
}

/* the controller's row of controllers.tsv into t->overrides */
static dbw_status_t load_controller(T *t, struct dbw_error *err)
{
    FILE *f = fopen(t->controllers, "r");
    if (!f)
        return dbw_error_set(err, DBW_E_IO, "%s: cannot open the controller table: %s",
                             t->controllers, strerror(errno));
    char line[4096];
    char *col[TSV_COLS];
    int ln = 0, header = 0, i_name = -1, i_ovr = -1, found = 0;
    dbw_status_t st = DBW_OK;
    while (fgets(line, sizeof line, f)) {
        ln++;
        if (blank_or_comment(line))
            continue;
        int n = tsv_split(line, col);
        if (!header) {
            header = 1;
            i_name = col_index(col, n, "name");
            i_ovr = col_index(col, n, "overrides");
            if (i_name < 0 || i_ovr < 0) {
                st = dbw_error_set(err, DBW_E_PARSE,
                                   "%s:%d: header must name the columns 'name' and 'overrides' "
                                   "(tab-separated)",
                                   t->controllers, ln);
                break;
            }
            continue;
        }
        if (n <= i_name || strcmp(col[i_name], t->controller))
            continue;
        found = ln;
        const char *ovr = n > i_ovr ? col[i_ovr] : "";
        char buf[4096];
        snprintf(buf, sizeof buf, "%s", ovr);
        for (char *sv, *w = strtok_r(buf, " ", &sv); w; w = strtok_r(NULL, " ", &sv)) {
            if (t->n_overrides == DBW_SIM_TUNE_OVERRIDES_MAX || strlen(w) >= DBW_CFG_STRING_MAX) {
                st = dbw_error_set(err, DBW_E_RANGE, "%s:%d: %s: too many or too long overrides",
                                   t->controllers, ln, t->controller);
                break;
            }
            snprintf(t->overrides[t->n_overrides++], DBW_CFG_STRING_MAX, "%s", w);
        }
        break;
    }
    fclose(f);
    if (st != DBW_OK)
        return st;
    if (!header)
        return dbw_error_set(err, DBW_E_PARSE, "%s: empty (no header)", t->controllers);
    if (!found)
        return dbw_error_set(err, DBW_E_PARSE, "%s: [tune] controller = %s: no such row in %s",
                             t->file, t->controller, t->controllers);
    return DBW_OK;
}

/* one case's base scenario: the file, the controller's overrides, the speed */
static dbw_status_t case_base(const T *t, const char *scen, double speed,
                              struct dbw_sim_scenario *sc, double *speed_used, char *msg,
                              size_t cap)
{
    struct dbw_error e;
    if (dbw_sim_scenario_load(scen, sc, &e) != DBW_OK) {
        msgf(msg, cap, "%s", e.msg);
        return e.status;
    }
    for (int i = 0; i < t->n_overrides; i++)
        if (dbw_sim_scenario_set(sc, t->overrides[i], &e) != DBW_OK) {
            msgf(msg, cap, "controller %s (%s): %s", t->controller, t->controllers, e.msg);
            return e.status;
        }
    *speed_used = sc->setpoint_m_s;
    if (speed > 0) {
        /* a scenario that starts rolling at its setpoint rolls at the new one */
        int rolling = sc->v0_m_s >= 0 && fabs(sc->v0_m_s - sc->setpoint_m_s) < 1e-9;
        char a[64];
        snprintf(a, sizeof a, "speed.setpoint_m_s=%.6g", speed);
        dbw_status_t st = dbw_sim_scenario_set(sc, a, &e);
        if (st == DBW_OK && rolling) {
            snprintf(a, sizeof a, "initial.speed_m_s=%.6g", speed);
            st = dbw_sim_scenario_set(sc, a, &e);
        }
        if (st != DBW_OK) {
            msgf(msg, cap, "speed %g: %s", speed, e.msg);
            return st;
        }
        *speed_used = speed;
    }
    /* the vehicle's top speed: checked here so a bad speed fails before any run */
    char vf[3 * DBW_SIM_FILE_MAX];
    if (!resolve(sc->dir, sc->vehicle_file, vf, sizeof vf)) {
        msgf(msg, cap, "vehicle file name too long");
        return DBW_E_RANGE;
    }
    struct ctl_vehicle_params vp;
    if (dbw_cfg_vehicle_load(vf, &vp, &e) != DBW_OK) {
        msgf(msg, cap, "%s", e.msg);
        return e.status;
    }
    double vmax = sc->v_speed_max_m_s >= 0 ? sc->v_speed_max_m_s : vp.speed_max_m_s;
    if (sc->setpoint_m_s > vmax + 1e-9) {
        msgf(msg, cap, "speed %g m/s exceeds the vehicle's speed_max_m_s = %g (%s)",
             sc->setpoint_m_s, vmax, vf);
        return DBW_E_RANGE;
    }
    return DBW_OK;
}

static dbw_status_t load_suite(T *t, struct dbw_error *err)
{
    FILE *f = fopen(t->suite, "r");
    if (!f)
        return dbw_error_set(err, DBW_E_IO, "%s: cannot open the suite: %s", t->suite,
                             strerror(errno));
    char dir[2 * DBW_SIM_FILE_MAX];
    dir_of(t->suite, dir, sizeof dir);
    int per_row = t->n_speeds > 0 ? t->n_speeds : 1;
    t->cases = calloc((size_t)(DBW_SIM_TUNE_ROWS_MAX * per_row), sizeof *t->cases);
    if (!t->cases) {
        fclose(f);
        return dbw_error_set(err, DBW_E_NOMEM, "suite: out of memory");
    }
    char line[4096];
    char *col[TSV_COLS];
    int ln = 0, header = 0, i_name = -1, i_scen = -1, i_split = -1, i_kind = -1, rows = 0;
    dbw_status_t st = DBW_OK;
    while (st == DBW_OK && fgets(line, sizeof line, f)) {
        ln++;
        if (blank_or_comment(line))
            continue;
        int n = tsv_split(line, col);
        if (!header) {
            header = 1;
            i_name = col_index(col, n, "name");
            i_scen = col_index(col, n, "scenario");
            i_split = col_index(col, n, "split");
            i_kind = col_index(col, n, "kind");
            if (i_name < 0 || i_scen < 0 || i_split < 0)
                st = dbw_error_set(err, DBW_E_PARSE,
                                   "%s:%d: header must name the columns 'name', 'scenario' and "
                                   "'split' (tab-separated)",
                                   t->suite, ln);
            continue;
        }
        int need = i_name > i_scen ? i_name : i_scen;
        need = need > i_split ? need : i_split;
        if (n <= need) {
            st = dbw_error_set(err, DBW_E_PARSE, "%s:%d: %d columns, the header has more", t->suite,
                               ln, n);
            break;
        }
        int heldout;
        if (!strcmp(col[i_split], "train"))
            heldout = 0;
        else if (!strcmp(col[i_split], "heldout"))
            heldout = 1;
        else {
            st = dbw_error_set(err, DBW_E_PARSE, "%s:%d: split '%s': expected train or heldout",
                               t->suite, ln, col[i_split]);
            break;
        }
        if (!col[i_name][0] || strlen(col[i_name]) >= DBW_SIM_NAME_MAX) {
            st = dbw_error_set(err, DBW_E_PARSE, "%s:%d: name empty or too long", t->suite, ln);
            break;
        }
        for (int i = 0; i < t->n_cases; i++)
            if (!strcmp(t->cases[i].row, col[i_name])) {
                st = dbw_error_set(err, DBW_E_PARSE, "%s:%d: row '%s' twice", t->suite, ln,
                                   col[i_name]);
                break;
            }
        if (st != DBW_OK)
            break;
        if (rows == DBW_SIM_TUNE_ROWS_MAX) {
            st = dbw_error_set(err, DBW_E_RANGE, "%s:%d: more than %d rows", t->suite, ln,
                               DBW_SIM_TUNE_ROWS_MAX);
            break;
        }
        rows++;
        char scen[3 * DBW_SIM_FILE_MAX];
        if (!resolve(dir, col[i_scen], scen, sizeof scen) || strlen(scen) >= DBW_SIM_FILE_MAX) {
            st =
                dbw_error_set(err, DBW_E_RANGE, "%s:%d: scenario file name too long", t->suite, ln);
            break;
        }
        for (int s = 0; s < per_row; s++) {
            struct dbw_sim_tune_case *k = &t->cases[t->n_cases];
            snprintf(k->row, sizeof k->row, "%s", col[i_name]);
            snprintf(k->kind, sizeof k->kind, "%s", i_kind >= 0 && n > i_kind ? col[i_kind] : "");
            k->heldout = heldout;
            char msg[sizeof err->msg];
            dbw_status_t cs = case_base(t, scen, t->n_speeds ? t->speeds[s] : 0, &k->base,
                                        &k->speed_m_s, msg, sizeof msg);
            if (cs != DBW_OK) {
                st = dbw_error_set(err, cs, "%s:%d: %s: %s", t->suite, ln, k->row, msg);
                break;
            }
            snprintf(k->name, sizeof k->name, "%s@%g", k->row, k->speed_m_s);
            t->n_cases++;
            if (heldout)
                t->n_heldout++;
            else
                t->n_train++;
        }
    }
    fclose(f);
    if (st != DBW_OK)
        return st;
    if (!header)
        return dbw_error_set(err, DBW_E_PARSE, "%s: empty (no header)", t->suite);
    if (t->n_train == 0)
        return dbw_error_set(err, DBW_E_PARSE, "%s: no train rows", t->suite);
    if (t->n_heldout == 0)
        return dbw_error_set(err, DBW_E_PARSE,
                             "%s: no heldout rows (the result is reported on "
                             "them)",
                             t->suite);
    return DBW_OK;
}

void dbw_sim_tune_free(struct dbw_sim_tune *t)
{
    if (!t)
        return;
    free(t->cases);
    free(t);
}

dbw_status_t dbw_sim_tune_load(const char *path, struct dbw_sim_tune **out, struct dbw_error *err)
{
    if (!path || !out)
        return dbw_error_set(err, DBW_E_INVALID_ARG, "tune: NULL argument");
    *out = NULL;
    if (strlen(path) >= DBW_SIM_FILE_MAX)
        return dbw_error_set(err, DBW_E_RANGE, "%s: file name too long", path);
    T *t = calloc(1, sizeof *t);
    struct load_ctx *c = calloc(1, sizeof *c);
    if (!t || !c) {
        free(t);
        free(c);
        return dbw_error_set(err, DBW_E_NOMEM, "tune: out of memory");
    }
    snprintf(t->file, sizeof t->file, "%s", path);
    t->method = DBW_SIM_TUNE_BOBYQA;
    t->max_evals = 50;
    t->steer_rate_weight = 1.0;
    t->incomplete_penalty_m = 1.0;
    t->violation_penalty_m = 1.0;
    t->failure_penalty_m = 10.0;
    t->initial_step = 0.2;
    t->xtol_rel = 1e-4;
    c->t = t;
    c->path = path;
    dbw_status_t st = DBW_OK;
    c->f = fopen(path, "r");
    if (!c->f) {
        st = dbw_error_set(err, DBW_E_IO, "%s: cannot open the tune file: %s", path,
                           strerror(errno));
        goto out;
    }
    int rc = ini_parse_stream(reader, c, handler, c);
    fclose(c->f);
    if (rc > 0)
        fail_at(c, rc, DBW_E_PARSE, "syntax error (expected [section] or key = value)");
    else if (rc < 0)
        fail_at(c, 0, DBW_E_NOMEM, "parser failed (%d)", rc);
    if (!c->have_error && !c->l_suite)
        fail_at(c, 0, DBW_E_PARSE, "[tune] suite: missing");
    if (!c->have_error && !c->l_controller)
        fail_at(c, 0, DBW_E_PARSE, "[tune] controller: missing");
    if (!c->have_error && t->n_params == 0)
        fail_at(c, 0, DBW_E_PARSE, "[params]: no parameter to tune");
    if (c->have_error) {
        *err = c->first;
        st = c->first.status;
        goto out;
    }
    /* controllers.tsv: relative to the suite's folder unless absolute */
    {
        char sdir[2 * DBW_SIM_FILE_MAX], rel[2 * DBW_SIM_FILE_MAX];
        dir_of(t->suite, sdir, sizeof sdir);
        snprintf(rel, sizeof rel, "%s", c->l_controllers ? t->controllers : "controllers.tsv");
        if (!resolve(sdir, rel, t->controllers, sizeof t->controllers)) {
            st =
                dbw_error_set(err, DBW_E_RANGE, "%s: [tune] controllers: file name too long", path);
            goto out;
        }
    }
    {
        FILE *sf = fopen(t->suite, "r"); /* the suite's absence named before the table's */
        if (!sf) {
            st = dbw_error_set(err, DBW_E_IO, "%s: cannot open the suite: %s", t->suite,
                               strerror(errno));
            goto out;
        }
        fclose(sf);
    }
    st = load_controller(t, err);
    if (st == DBW_OK)
        st = load_suite(t, err);
    if (st != DBW_OK)
        goto out;
    /* starts: 'shipped' from the first training case; then the start on every case */
    const struct dbw_sim_tune_case *first = NULL;
    for (int i = 0; i < t->n_cases && !first; i++)
        if (!t->cases[i].heldout)
            first = &t->cases[i];
    for (int j = 0; j < t->n_params; j++) {
        struct dbw_sim_tune_param *p = &t->params[j];
        if (p->start_shipped) {
            p->start = key_value(find_key(p->key), &first->base);
            if (p->start < p->lo || p->start > p->hi) {
                st = dbw_error_set(err, DBW_E_RANGE,
                                   "%s:%d: [params] %s: the shipped value %g (case %s) is outside "
                                   "[%g, %g]",
                                   path, p->line, p->key, p->start, first->name, p->lo, p->hi);
                goto out;
            }
        }
        t->x_start[j] = value_rounded(p, p->start);
    }
    for (int i = 0; i < t->n_cases; i++) {
        struct dbw_sim_scenario sc = t->cases[i].base;
        struct dbw_error e;
        if (apply_params(t, t->x_start, &sc, &e) != DBW_OK) {
            st = dbw_error_set(err, e.status, "%s: [params] start refused on case %s: %s", path,
                               t->cases[i].name, e.msg);
            goto out;
        }
    }
out:
    free(c);
    if (st != DBW_OK) {
        dbw_sim_tune_free(t);
        return st;
    }
    *out = t;
    return DBW_OK;
}

/* ---- the objective --------------------------------------------------------- */

static void eval_case(const T *t, struct dbw_sim_tune_case *k, const double *x,
                      struct dbw_sim_tune_eval *ev)
{
    memset(ev, 0, sizeof *ev);
    ev->j = t->failure_penalty_m;
    struct dbw_sim_scenario sc = k->base;
    struct dbw_error e;
    if (x && apply_params(t, x, &sc, &e) != DBW_OK)
        return;
    struct dbw_sim_metrics m;
    int setup_failed = 0;
    k->runs++;
    if (dbw_sim_run(&sc, NULL, &m, &setup_failed, &e) != DBW_OK)
        return;
    if (!isfinite(m.lateral_rms_m) || !isfinite(m.steer_rate_rms_rad_s))
        return;
    ev->ok = 1;
    ev->lateral_rms_m = m.lateral_rms_m;
    ev->steer_rate_rms_rad_s = m.steer_rate_rms_rad_s;
    ev->completed = m.path_completed;
    ev->violations = m.constraint_violations + m.step_failures;
    ev->j = m.lateral_rms_m + t->steer_rate_weight * m.steer_rate_rms_rad_s +
            (m.path_completed ? 0.0 : t->incomplete_penalty_m) +
            (ev->violations > 0 ? t->violation_penalty_m : 0.0);
}

struct opt_ctx {
    T *t;
    FILE *progress;
    struct dbw_sim_tune_eval *evs; /* n_cases scratch */
    double *memo_x;                /* evaluated points (applied values) */
    double *memo_j;
    int memo_n, memo_cap;
    double best;
};

static void u_to_x(const T *t, const double *u, double *x)
{
    for (int i = 0; i < t->n_params; i++) {
        const struct dbw_sim_tune_param *p = &t->params[i];
        double v = u[i] < 0 ? 0 : u[i] > 1 ? 1 : u[i];
        double r = p->log_scale ? exp(log(p->lo) + v * (log(p->hi) - log(p->lo)))
                                : p->lo + v * (p->hi - p->lo);
        r = value_rounded(p, r);
        x[i] = r < p->lo ? p->lo : r > p->hi ? p->hi : r;
    }
}

static void x_to_u(const T *t, const double *x, double *u)
{
    for (int i = 0; i < t->n_params; i++) {
        const struct dbw_sim_tune_param *p = &t->params[i];
        u[i] = p->log_scale ? (log(x[i]) - log(p->lo)) / (log(p->hi) - log(p->lo))
                            : (x[i] - p->lo) / (p->hi - p->lo);
        u[i] = u[i] < 0 ? 0 : u[i] > 1 ? 1 : u[i];
    }
}

/* the training objective at the applied point x (memoised: the loop is
 * deterministic, so a point seen before is not run again) */
static double objective_x(struct opt_ctx *o, const double *x)
{
    T *t = o->t;
    for (int m = 0; m < o->memo_n; m++)
        if (!memcmp(&o->memo_x[m * t->n_params], x, sizeof *x * (size_t)t->n_params))
            return o->memo_j[m];
    double sum = 0;
    for (int i = 0; i < t->n_cases; i++) {
        if (t->cases[i].heldout)
            continue;
        eval_case(t, &t->cases[i], x, &o->evs[i]);
        sum += o->evs[i].j;
    }
    double j = sum / t->n_train;
    int idx = t->evals++;
    if (o->memo_n < o->memo_cap) {
        memcpy(&o->memo_x[o->memo_n * t->n_params], x, sizeof *x * (size_t)t->n_params);
        o->memo_j[o->memo_n++] = j;
    }
    int better = idx == 0 || j < o->best;
    if (better) {
        o->best = j;
        t->best_eval = idx;
        memcpy(t->x_best, x, sizeof *x * (size_t)t->n_params);
        for (int i = 0; i < t->n_cases; i++)
            if (!t->cases[i].heldout) {
                t->cases[i].tuned = o->evs[i];
                if (idx == 0)
                    t->cases[i].start = o->evs[i];
            }
    }
    if (o->progress) {
        fprintf(o->progress, "tune: eval %3d  J = %.5f%s ", idx, j, better ? " *" : "  ");
        for (int i = 0; i < t->n_params; i++) {
            char v[64];
            value_text(&t->params[i], x[i], v, sizeof v);
            fprintf(o->progress, " %s=%s", t->params[i].key, v);
        }
        fputc('\n', o->progress);
        fflush(o->progress);
    }
    return j;
}

static double nl_objective(unsigned n, const double *u, double *grad, void *data)
{
    (void)n;
    (void)grad; /* derivative-free methods only */
    struct opt_ctx *o = data;
    double x[DBW_SIM_TUNE_PARAMS_MAX];
    u_to_x(o->t, u, x);
    return objective_x(o, x);
}

static double now_s(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + ts.tv_nsec * 1e-9;
}

dbw_status_t dbw_sim_tune_run(struct dbw_sim_tune *t, FILE *progress, struct dbw_error *err)
{
    if (!t)
        return dbw_error_set(err, DBW_E_INVALID_ARG, "tune: NULL argument");
    double t0 = now_s();
    struct opt_ctx o = {t, progress, NULL, NULL, NULL, 0, t->max_evals + 1, 0};
    o.evs = calloc((size_t)t->n_cases, sizeof *o.evs);
    o.memo_x = calloc((size_t)o.memo_cap * (size_t)t->n_params, sizeof *o.memo_x);
    o.memo_j = calloc((size_t)o.memo_cap, sizeof *o.memo_j);
    nlopt_opt opt = NULL;
    dbw_status_t st = DBW_OK;
    if (!o.evs || !o.memo_x || !o.memo_j) {
        st = dbw_error_set(err, DBW_E_NOMEM, "tune: out of memory");
        goto out;
    }
    t->evals = 0;
    for (int i = 0; i < t->n_cases; i++)
        t->cases[i].runs = 0;
    /* the start first: the best seen can only improve on it */
    t->j_start = objective_x(&o, t->x_start);
    static const nlopt_algorithm algs[] = {NLOPT_LN_BOBYQA, NLOPT_LN_COBYLA, NLOPT_LN_NELDERMEAD};
    unsigned n = (unsigned)t->n_params;
    opt = nlopt_create(algs[t->method], n);
    if (!opt) {
        st = dbw_error_set(err, DBW_E_INTERNAL, "tune: nlopt_create failed");
        goto out;
    }
    double lb[DBW_SIM_TUNE_PARAMS_MAX], ub[DBW_SIM_TUNE_PARAMS_MAX], step[DBW_SIM_TUNE_PARAMS_MAX],
        u[DBW_SIM_TUNE_PARAMS_MAX];
    x_to_u(t, t->x_start, u);
    for (unsigned i = 0; i < n; i++) {
        lb[i] = 0;
        ub[i] = 1;
        /* a step that stays inside the box from where the start is */
        step[i] = t->initial_step;
        if (u[i] + step[i] > 1 && u[i] - step[i] < 0)
            step[i] = fmax(u[i], 1 - u[i]);
    }
    if (nlopt_set_min_objective(opt, nl_objective, &o) < 0 || nlopt_set_lower_bounds(opt, lb) < 0 ||
        nlopt_set_upper_bounds(opt, ub) < 0 || nlopt_set_initial_step(opt, step) < 0 ||
        nlopt_set_maxeval(opt, t->max_evals) < 0 || nlopt_set_xtol_rel(opt, t->xtol_rel) < 0) {
        st = dbw_error_set(err, DBW_E_INTERNAL, "tune: NLopt rejected the settings");
        goto out;
    }
    double f = 0;
    t->nlopt_result = (int)nlopt_optimize(opt, u, &f);
    t->j_best = o.best; /* the best seen, whatever NLopt returned */
    /* held-out: shipped (no parameter applied) and tuned, once each */
    double n_h = t->n_heldout;
    t->heldout_j_shipped = t->heldout_j_tuned = 0;
    t->heldout_lat_shipped_m = t->heldout_lat_tuned_m = 0;
    t->heldout_rate_shipped_rad_s = t->heldout_rate_tuned_rad_s = 0;
    for (int i = 0; i < t->n_cases; i++) {
        struct dbw_sim_tune_case *k = &t->cases[i];
        if (!k->heldout)
            continue;
        eval_case(t, k, NULL, &k->shipped);
        eval_case(t, k, t->x_best, &k->tuned);
        t->heldout_j_shipped += k->shipped.j / n_h;
        t->heldout_j_tuned += k->tuned.j / n_h;
        t->heldout_lat_shipped_m += k->shipped.lateral_rms_m / n_h;
        t->heldout_lat_tuned_m += k->tuned.lateral_rms_m / n_h;
        t->heldout_rate_shipped_rad_s += k->shipped.steer_rate_rms_rad_s / n_h;
        t->heldout_rate_tuned_rad_s += k->tuned.steer_rate_rms_rad_s / n_h;
    }
    t->done = 1;
    t->wall_s = now_s() - t0;
out:
    if (opt)
        nlopt_destroy(opt);
    free(o.evs);
    free(o.memo_x);
    free(o.memo_j);
    return st;
}

/* ---- output ---------------------------------------------------------------- */

static const char *method_name(enum dbw_sim_tune_method m)
{
    return m == DBW_SIM_TUNE_COBYLA       ? "cobyla"
           : m == DBW_SIM_TUNE_NELDERMEAD ? "neldermead"
                                          : "bobyqa";
}

void dbw_sim_tune_snippet(const struct dbw_sim_tune *t, FILE *out)
{
    for (int i = 0; i < t->n_params; i++) {
        char v[64];
        value_text(&t->params[i], t->x_best[i], v, sizeof v);
        fprintf(out, "%s = %s\n", t->params[i].key, v);
    }
}

static void ev_cells(FILE *out, const struct dbw_sim_tune_eval *a,
                     const struct dbw_sim_tune_eval *b)
{
    if (!a->ok || !b->ok) {
        fprintf(out, " %s | %s | %s | %s | %s/%s | %ld/%ld |", a->ok ? "" : "failed",
                b->ok ? "" : "failed", "", "", a->completed ? "yes" : "no",
                b->completed ? "yes" : "no", a->violations, b->violations);
        return;
    }
    fprintf(out, " %.4f | %.4f | %.4f | %.4f | %s/%s | %ld/%ld |", a->lateral_rms_m,
            b->lateral_rms_m, a->steer_rate_rms_rad_s, b->steer_rate_rms_rad_s,
            a->completed ? "yes" : "no", b->completed ? "yes" : "no", a->violations, b->violations);
}

void dbw_sim_tune_report(const struct dbw_sim_tune *t, const char *command, FILE *out)
{
    fprintf(out, "## dbw-sim --tune: controller %s, %s, %d parameter%s\n\n", t->controller,
            method_name(t->method), t->n_params, t->n_params == 1 ? "" : "s");
    fprintf(out, "Suite `%s`: %d training cases, %d held-out cases (row@speed m/s).\n", t->suite,
            t->n_train, t->n_heldout);
    fprintf(out,
            "Objective J (mean over cases, m): lateral RMS + %g x steering-rate RMS "
            "+ %g if the path is not completed + %g if any constraint violation or step "
            "failure; %g for a case that fails.\n\n",
            t->steer_rate_weight, t->incomplete_penalty_m, t->violation_penalty_m,
            t->failure_penalty_m);
    fprintf(out,
            "Training objective: start %.5f -> tuned %.5f (best at evaluation %d of %d; NLopt: "
            "%s; %.1f s)\n\n",
            t->j_start, t->j_best, t->best_eval, t->evals,
            nlopt_result_to_string((nlopt_result)t->nlopt_result), t->wall_s);
    fprintf(out, "| training case | lateral RMS start m | tuned m | steer-rate RMS start rad/s "
                 "| tuned rad/s | completed | violations |\n");
    fprintf(out, "| --- | --- | --- | --- | --- | --- | --- |\n");
    for (int i = 0; i < t->n_cases; i++)
        if (!t->cases[i].heldout) {
            fprintf(out, "| %s |", t->cases[i].name);
            ev_cells(out, &t->cases[i].start, &t->cases[i].tuned);
            fputc('\n', out);
        }
    fprintf(out, "\n| held-out case | kind | lateral RMS shipped m | tuned m | steer-rate RMS "
                 "shipped rad/s | tuned rad/s | completed | violations |\n");
    fprintf(out, "| --- | --- | --- | --- | --- | --- | --- | --- |\n");
    for (int i = 0; i < t->n_cases; i++)
        if (t->cases[i].heldout) {
            fprintf(out, "| %s | %s |", t->cases[i].name, t->cases[i].kind);
            ev_cells(out, &t->cases[i].shipped, &t->cases[i].tuned);
            fputc('\n', out);
        }
    fprintf(out, "| **mean** | | **%.4f** | **%.4f** | **%.4f** | **%.4f** | | |\n\n",
            t->heldout_lat_shipped_m, t->heldout_lat_tuned_m, t->heldout_rate_shipped_rad_s,
            t->heldout_rate_tuned_rad_s);
    int lat_better = 0, lat_worse = 0, rate_better = 0, rate_worse = 0;
    for (int i = 0; i < t->n_cases; i++) {
        const struct dbw_sim_tune_case *k = &t->cases[i];
        if (!k->heldout)
            continue;
        lat_better += k->tuned.lateral_rms_m < k->shipped.lateral_rms_m;
        lat_worse += k->tuned.lateral_rms_m > k->shipped.lateral_rms_m;
        rate_better += k->tuned.steer_rate_rms_rad_s < k->shipped.steer_rate_rms_rad_s;
        rate_worse += k->tuned.steer_rate_rms_rad_s > k->shipped.steer_rate_rms_rad_s;
    }
    fprintf(out,
            "Held-out objective J: shipped %.5f, tuned %.5f. Tuned vs shipped per held-out "
            "case: lateral RMS lower on %d, higher on %d of %d; steering-rate RMS lower on "
            "%d, higher on %d.\n\n",
            t->heldout_j_shipped, t->heldout_j_tuned, lat_better, lat_worse, t->n_heldout,
            rate_better, rate_worse);
    int differs = 0;
    for (int i = 0; i < t->n_params; i++)
        if (!t->params[i].start_shipped)
            differs = 1;
    if (differs)
        fprintf(out, "Note: some starts are not the shipped values; 'shipped' above is the "
                     "suite's controller as given, 'start' the tune file's start.\n\n");
    fprintf(out, "Tuned values (each line is a `--set section.key=value`; the user copies them "
                 "into the controller's tuning):\n\n```ini\n");
    dbw_sim_tune_snippet(t, out);
    fprintf(out, "```\n\nCommand: `%s`\n", command ? command : "dbw-sim --tune");
}

dbw_status_t dbw_sim_tune_write(const struct dbw_sim_tune *t, const char *command, const char *path,
                                struct dbw_error *err)
{
    FILE *f = fopen(path, "w");
    if (!f)
        return dbw_error_set(err, DBW_E_IO, "%s: cannot create: %s", path, strerror(errno));
    char date[64];
    time_t now = time(NULL);
    struct tm tm;
    gmtime_r(&now, &tm);
    strftime(date, sizeof date, "%Y-%m-%dT%H:%M:%SZ", &tm);
    fprintf(f, "; dbw-sim --tune result for controller %s (%s, %d evaluations)\n", t->controller,
            method_name(t->method), t->evals);
    fprintf(f, "; command: %s\n", command ? command : "dbw-sim --tune");
    fprintf(f, "; date: %s\n", date);
    fprintf(f, "; suite: %s (%d training, %d held-out cases)\n", t->suite, t->n_train,
            t->n_heldout);
    fprintf(f, "; training objective J: start %.5f -> tuned %.5f\n", t->j_start, t->j_best);
    fprintf(f,
            "; held-out: J shipped %.5f -> tuned %.5f; mean lateral RMS %.4f -> %.4f m; mean "
            "steer-rate RMS %.4f -> %.4f rad/s\n",
            t->heldout_j_shipped, t->heldout_j_tuned, t->heldout_lat_shipped_m,
            t->heldout_lat_tuned_m, t->heldout_rate_shipped_rad_s, t->heldout_rate_tuned_rad_s);
    fprintf(f, "; each line is a dbw-sim --set section.key=value\n");
    dbw_sim_tune_snippet(t, f);
    if (fclose(f) != 0)
        return dbw_error_set(err, DBW_E_IO, "%s: write failed", path);
    return DBW_OK;
}
