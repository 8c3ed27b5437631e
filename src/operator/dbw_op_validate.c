/* dbw_op_validate.c: validation of the operator's requests (pure). */
#include "operator/dbw_op_validate.h"

#include "config/dbw_cfg.h"
#include "config/dbw_cfg_path.h"

#include <ctype.h>
#include <errno.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#define CTL_HORIZON_BOUND 50 /* = CTL_HORIZON_MAX of control/ctl.h */

#define K_INT(name, bit, lo, hi)                                                                   \
    {                                                                                              \
#name, bit, true, offsetof(struct dbw_op_tuning, name), lo, hi, ""                         \
    }
#define K_DBL(name, bit, lo, hi, unit)                                                             \
    {                                                                                              \
#name, bit, false, offsetof(struct dbw_op_tuning, name), lo, hi, unit                      \
    }

static const struct dbw_op_tune_key tune_keys[DBW_OP_TUNE_COUNT] = {
    K_INT(n2_yl, DBW_OP_TUNE_N2_YL, 1, CTL_HORIZON_BOUND),
    K_INT(n2_theta, DBW_OP_TUNE_N2_THETA, 1, CTL_HORIZON_BOUND),
    K_INT(nu, DBW_OP_TUNE_NU, 1, CTL_HORIZON_BOUND),
    K_DBL(q_y, DBW_OP_TUNE_Q_Y, 0.0, 1e6, ""),
    K_DBL(q_theta, DBW_OP_TUNE_Q_THETA, 0.0, 1e6, ""),
    K_DBL(r, DBW_OP_TUNE_R, 1e-3, 1e6, ""),
    K_DBL(lookahead_base_m, DBW_OP_TUNE_LOOKAHEAD_BASE_M, 0.1, 50.0, "m"),
    K_DBL(lookahead_gain, DBW_OP_TUNE_LOOKAHEAD_GAIN, 0.0, 10.0, ""),
    K_DBL(lookahead_min_m, DBW_OP_TUNE_LOOKAHEAD_MIN_M, 0.1, 50.0, "m"),
    K_DBL(lookahead_max_m, DBW_OP_TUNE_LOOKAHEAD_MAX_M, 0.1, 50.0, "m"),
    K_DBL(steer_max_rad, DBW_OP_TUNE_STEER_MAX_RAD, 0.01, 1.0, "rad"),
    K_DBL(steer_rate_max_rad_s, DBW_OP_TUNE_STEER_RATE_MAX_RAD_S, 0.01, 10.0, "rad/s"),
    K_DBL(speed_max_m_s, DBW_OP_TUNE_SPEED_MAX_M_S, 0.1, 10.0, "m/s"),
};

void dbw_op_limits_default(struct dbw_op_limits *lim)
{
    lim->speed_max_m_s = 2.77;
    lim->path_max_points = DBW_OP_PATH_MAX_POINTS;
}

const struct dbw_op_tune_key *dbw_op_tune_keys(size_t *n)
{
    if (n)
        *n = DBW_OP_TUNE_COUNT;
    return tune_keys;
}

double dbw_op_tuning_get(const struct dbw_op_tuning *t, unsigned bit)
{
    if (bit >= DBW_OP_TUNE_COUNT)
        return NAN;
    const struct dbw_op_tune_key *k = &tune_keys[bit];
    const char *p = (const char *)t + k->offset;
    if (k->is_int) {
        int32_t v;
        memcpy(&v, p, sizeof v);
        return (double)v;
    }
    double v;
    memcpy(&v, p, sizeof v);
    return v;
}

static void tuning_put(struct dbw_op_tuning *t, unsigned bit, double v)
{
    const struct dbw_op_tune_key *k = &tune_keys[bit];
    char *p = (char *)t + k->offset;
    if (k->is_int) {
        int32_t iv = (int32_t)v;
        memcpy(p, &iv, sizeof iv);
    } else {
        memcpy(p, &v, sizeof v);
    }
}

void dbw_op_tuning_defaults(struct dbw_op_tuning *t)
{
    memset(t, 0, sizeof *t);
    t->set_mask = DBW_OP_TUNE_ALL;
    t->n2_yl = 30;
    t->n2_theta = 30;
    t->nu = 30;
    t->q_y = 1.0;
    t->q_theta = 1.0;
    t->r = 10.0;
    t->lookahead_base_m = 3.0;
    t->lookahead_gain = 1.0;
    t->lookahead_min_m = 1.0;
    t->lookahead_max_m = 8.0;
    t->steer_max_rad = 0.5;
    t->steer_rate_max_rad_s = 0.6;
    t->speed_max_m_s = 2.77;
}

static dbw_status_t check_key(const struct dbw_op_tuning *t, unsigned bit, struct dbw_error *err)
{
    const struct dbw_op_tune_key *k = &tune_keys[bit];
    double v = dbw_op_tuning_get(t, bit);
    if (!isfinite(v))
        return dbw_error_set(err, DBW_E_NUMERIC, "tuning key %s is not finite", k->key);
    if (v < k->min || v > k->max)
        return dbw_error_set(err, DBW_E_RANGE, "tuning key %s = %g%s%s outside [%g, %g]", k->key, v,
                             k->unit[0] ? " " : "", k->unit, k->min, k->max);
    return DBW_OK;
}

static dbw_status_t check_cross(const struct dbw_op_tuning *t, uint32_t mask, struct dbw_error *err)
{
    const uint32_t la =
        (UINT32_C(1) << DBW_OP_TUNE_LOOKAHEAD_MIN_M) | (UINT32_C(1) << DBW_OP_TUNE_LOOKAHEAD_MAX_M);
    if ((mask & la) == la && t->lookahead_min_m > t->lookahead_max_m)
        return dbw_error_set(err, DBW_E_RANGE,
                             "tuning key lookahead_min_m = %g m exceeds lookahead_max_m = %g m",
                             t->lookahead_min_m, t->lookahead_max_m);
    const uint32_t hz = (UINT32_C(1) << DBW_OP_TUNE_N2_YL) | (UINT32_C(1) << DBW_OP_TUNE_N2_THETA) |
                        (UINT32_C(1) << DBW_OP_TUNE_NU);
    if ((mask & hz) == hz) {
        int32_t n2 = t->n2_yl > t->n2_theta ? t->n2_yl : t->n2_theta;
        if (t->nu > n2)
            return dbw_error_set(
                err, DBW_E_RANGE,
                "tuning key nu = %d exceeds the prediction horizon max(n2_yl, n2_theta) = %d",
                (int)t->nu, (int)n2);
    }
    return DBW_OK;
}

dbw_status_t dbw_op_validate_tuning(const struct dbw_op_tuning *t, struct dbw_error *err)
{
    if (!t)
        return dbw_error_set(err, DBW_E_INVALID_ARG, "tuning: no request");
    if (t->set_mask == 0)
        return dbw_error_set(err, DBW_E_INVALID_ARG, "tuning: no key set");
    if (t->set_mask & ~DBW_OP_TUNE_ALL)
        return dbw_error_set(err, DBW_E_INVALID_ARG, "tuning: unknown key bits 0x%x in set_mask",
                             (unsigned)(t->set_mask & ~DBW_OP_TUNE_ALL));
    for (unsigned b = 0; b < DBW_OP_TUNE_COUNT; b++) {
        if (!(t->set_mask & (UINT32_C(1) << b)))
            continue;
        dbw_status_t s = check_key(t, b, err);
        if (s != DBW_OK)
            return s;
    }
    return check_cross(t, t->set_mask, err);
}

dbw_status_t dbw_op_tuning_merge(const struct dbw_op_tuning *cur, const struct dbw_op_tuning *upd,
                                 struct dbw_op_tuning *out, struct dbw_error *err)
{
    dbw_status_t s = dbw_op_validate_tuning(upd, err);
    if (s != DBW_OK)
        return s;
    struct dbw_op_tuning m = *cur;
    for (unsigned b = 0; b < DBW_OP_TUNE_COUNT; b++)
        if (upd->set_mask & (UINT32_C(1) << b))
            tuning_put(&m, b, dbw_op_tuning_get(upd, b));
    m.set_mask = DBW_OP_TUNE_ALL;
    m.command_id = upd->command_id;
    memcpy(m.issuer, upd->issuer, sizeof m.issuer);
    m.issuer[sizeof m.issuer - 1] = 0;
    for (unsigned b = 0; b < DBW_OP_TUNE_COUNT; b++) {
        s = check_key(&m, b, err);
        if (s != DBW_OK)
            return s;
    }
    s = check_cross(&m, DBW_OP_TUNE_ALL, err);
    if (s != DBW_OK)
        return s;
    *out = m;
    return DBW_OK;
}

static dbw_status_t tuning_kv(struct dbw_op_tuning *t, const char *kv, bool check,
                              struct dbw_error *err)
{
    const char *eq = kv ? strchr(kv, '=') : NULL;
    if (!eq || eq == kv)
        return dbw_error_set(err, DBW_E_PARSE, "tuning: '%s' is not KEY=VALUE", kv ? kv : "");
    size_t klen = (size_t)(eq - kv);
    const struct dbw_op_tune_key *k = NULL;
    for (unsigned b = 0; b < DBW_OP_TUNE_COUNT; b++)
        if (strlen(tune_keys[b].key) == klen && strncmp(tune_keys[b].key, kv, klen) == 0)
            k = &tune_keys[b];
    if (!k)
        return dbw_error_set(err, DBW_E_INVALID_ARG, "tuning: unknown key '%.*s'", (int)klen, kv);
    const char *val = eq + 1;
    char *end = NULL;
    errno = 0;
    double v = 0.0;
    bool ok;
    if (k->is_int) {
        long l = strtol(val, &end, 10);
        v = (double)l;
        ok = *val != 0 && end != val && *end == 0 && errno != ERANGE;
    } else {
        ok = dbw_cfg_decimal(val, &v); /* the number rule of the config files */
    }
    if (!ok)
        return dbw_error_set(err, DBW_E_PARSE, "tuning key %s: '%s' is %s", k->key, val,
                             k->is_int ? "not an integer" : dbw_cfg_number_why(val));
    if (check && !isfinite(v))
        return dbw_error_set(err, DBW_E_NUMERIC, "tuning key %s is not finite", k->key);
    if (check && (v < k->min || v > k->max))
        return dbw_error_set(err, DBW_E_RANGE, "tuning key %s = %g%s%s outside [%g, %g]", k->key, v,
                             k->unit[0] ? " " : "", k->unit, k->min, k->max);
    if (k->is_int && (v < INT32_MIN || v > INT32_MAX))
        return dbw_error_set(err, DBW_E_RANGE, "tuning key %s = %g does not fit an int32", k->key,
                             v);
    tuning_put(t, k->bit, v);
    t->set_mask |= UINT32_C(1) << k->bit;
    return DBW_OK;
}

dbw_status_t dbw_op_validate_path(const struct dbw_op_waypoint *pts, size_t n,
                                  const struct dbw_op_limits *lim, struct dbw_error *err)
{
    size_t max = lim->path_max_points;
    if (max > DBW_OP_PATH_MAX_POINTS)
        max = DBW_OP_PATH_MAX_POINTS;
    if (n < 2)
        return dbw_error_set(err, DBW_E_RANGE, "path: %zu point%s, at least 2 needed", n,
                             n == 1 ? "" : "s");
    if (n > max)
        return dbw_error_set(err, DBW_E_RANGE, "path: %zu points, at most %zu allowed", n, max);
    if (!pts)
        return dbw_error_set(err, DBW_E_INVALID_ARG, "path: no points");
    /* the rules of every path (src/config/dbw_cfg_path.h), then this
     * vehicle's speed limit */
    struct dbw_cfg_path_acc acc;
    dbw_cfg_path_begin(&acc);
    struct dbw_error e;
    for (size_t i = 0; i < n; i++) {
        const struct dbw_op_waypoint *p = &pts[i];
        dbw_status_t st = dbw_cfg_path_add(&acc, p->x_m, p->y_m, p->has_speed, p->speed_m_s, &e);
        if (st != DBW_OK)
            return dbw_error_set(err, st, "path point %zu: %s", i, e.msg);
        if (p->has_speed && p->speed_m_s > lim->speed_max_m_s)
            return dbw_error_set(err, DBW_E_RANGE, "path point %zu: speed %g m/s outside [0, %g]",
                                 i, p->speed_m_s, lim->speed_max_m_s);
    }
    dbw_status_t st = dbw_cfg_path_end(&acc, &e);
    if (st != DBW_OK)
        return dbw_error_set(err, st, "path: %s", e.msg);
    return DBW_OK;
}

dbw_status_t dbw_op_validate_vehicle_name(const char *name, struct dbw_error *err)
{
    if (!name)
        return dbw_error_set(err, DBW_E_INVALID_ARG, "vehicle name: none given");
    size_t n = strnlen(name, DBW_OP_VEHICLE_LEN);
    if (n >= DBW_OP_VEHICLE_LEN)
        return dbw_error_set(err, DBW_E_INVALID_ARG,
                             "vehicle name '%.40s...': longer than %d characters", name,
                             DBW_OP_VEHICLE_LEN - 1);
    if (n == 0)
        return DBW_OK;
    if (!isalpha((unsigned char)name[0]))
        return dbw_error_set(
            err, DBW_E_INVALID_ARG,
            "vehicle name '%s': must start with a letter (a ROS 2 namespace token)", name);
    for (size_t i = 1; i < n; i++) {
        unsigned char ch = (unsigned char)name[i];
        if (!(isalnum(ch) || ch == '_'))
            return dbw_error_set(
                err, DBW_E_INVALID_ARG,
                "vehicle name '%s': character %zu ('%c') is not a letter, digit or "
                "underscore",
                name, i + 1, isprint(ch) ? ch : '?');
        if (ch == '_' && name[i - 1] == '_')
            return dbw_error_set(
                err, DBW_E_INVALID_ARG,
                "vehicle name '%s': two underscores in a row (ROS 2 reserves them)", name);
    }
    return DBW_OK;
}

const char *dbw_op_cmd_name(unsigned kind)
{
    switch (kind) {
    case DBW_OP_CMD_START: return "start";
    case DBW_OP_CMD_STOP: return "stop";
    case DBW_OP_CMD_ESTOP: return "estop";
    case DBW_OP_CMD_SET_SPEED: return "speed";
    default: return "unknown";
    }
}

dbw_status_t dbw_op_validate_command(const struct dbw_op_command *c,
                                     const struct dbw_op_limits *lim, struct dbw_error *err)
{
    switch (c->kind) {
    case DBW_OP_CMD_START:
    case DBW_OP_CMD_STOP:
    case DBW_OP_CMD_ESTOP: return DBW_OK;
    case DBW_OP_CMD_SET_SPEED:
        if (!isfinite(c->value))
            return dbw_error_set(err, DBW_E_NUMERIC, "command speed: value is not finite");
        if (c->value < 0.0 || c->value > lim->speed_max_m_s)
            return dbw_error_set(err, DBW_E_RANGE, "command speed: %g m/s outside [0, %g]",
                                 c->value, lim->speed_max_m_s);
        return DBW_OK;
    default:
        return dbw_error_set(err, DBW_E_INVALID_ARG, "command: unknown kind %u", (unsigned)c->kind);
    }
}

dbw_status_t dbw_op_tuning_set_kv(struct dbw_op_tuning *t, const char *kv, struct dbw_error *err)
{
    return tuning_kv(t, kv, true, err);
}

dbw_status_t dbw_op_tuning_parse_kv(struct dbw_op_tuning *t, const char *kv, struct dbw_error *err)
{
    return tuning_kv(t, kv, false, err);
}
