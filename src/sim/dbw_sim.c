/* dbw_sim.c: scenario schema, path generators, the closed loop, metrics. */
#include "sim/dbw_sim.h"

#include <limits.h>
#include <math.h>
#include <stddef.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "config/dbw_cfg_path.h"
#include "config/dbw_cfg_vehicle.h"

#define PI 3.14159265358979323846
#define TICK_S 0.001 /* plant integration step and task clock resolution */

typedef struct dbw_sim_scenario S;

static const struct dbw_cfg_enum_name plant_names[] = {
    {"kinematic", CTL_PLANT_KINEMATIC}, {"dynamic", CTL_PLANT_DYNAMIC}, {NULL, 0}};
static const struct dbw_cfg_enum_name path_names[] = {{"rounded_rect", DBW_SIM_PATH_ROUNDED_RECT},
                                                      {"s_path", DBW_SIM_PATH_S},
                                                      {"csv", DBW_SIM_PATH_CSV},
                                                      {NULL, 0}};

#define KD(f, sec, k, lo, hi, def, doc) DBW_CFG_KEY_DOUBLE(S, f, sec, k, lo, hi, def, doc)
#define KI(f, sec, k, lo, hi, def, doc) DBW_CFG_KEY_INT(S, f, sec, k, lo, hi, def, doc)
#define KB(f, sec, k, def, doc) DBW_CFG_KEY_BOOL(S, f, sec, k, def, doc)

static const struct dbw_cfg_key keys[] = {
    DBW_CFG_KEY_STRING(S, name, "scenario", "name", 1, NULL, "scenario name (JSON \"name\")"),
    DBW_CFG_KEY_STRING(S, vehicle_file, "scenario", "vehicle_file", 1,
                       "../../src/control/params/minibaja.ini",
                       "vehicle file, relative to the scenario file"),
    DBW_CFG_KEY_ENUM(S, plant, "scenario", "plant", plant_names, "dynamic",
                     "plant model: kinematic | dynamic"),
    KD(duration_max_s, "scenario", "duration_max_s", 1, 3600, "120", "stop after this, s"),
    KD(end_margin_m, "scenario", "end_margin_m", 0.01, 10, "0.5",
       "path completed when the projection is this close to the end, m"),

    KD(v_speed_max_m_s, "vehicle", "speed_max_m_s", -1, 60, "-1",
       "override top speed, m/s (< 0: vehicle file)"),
    KD(v_steer_max_rad, "vehicle", "steer_max_rad", -1, 1.2, "-1", "override |delta| limit, rad"),
    KD(v_steer_rate_max_rad_s, "vehicle", "steer_rate_max_rad_s", -1, 20, "-1",
       "override steering drive rate limit, rad/s"),
    KD(v_steer_lag_s, "vehicle", "steer_lag_s", -1, 5, "-1", "override steering drive lag, s"),
    KD(v_steer_delay_s, "vehicle", "steer_delay_s", -1, 1, "-1",
       "override steering drive delay, s"),
    KD(v_drive_force_max_n, "vehicle", "drive_force_max_n", -1, 1e5, "-1",
       "override traction force at full throttle, N"),
    KD(v_tire_mu, "vehicle", "tire_mu", -1, 2, "-1", "override friction coefficient"),
    KD(v_kin_length_m, "vehicle", "kin_length_m", -1, 10, "-1",
       "override L of theta' = (vf/L) sin(delta), m"),

    DBW_CFG_KEY_ENUM(S, path_type, "path", "type", path_names, NULL, "rounded_rect | s_path | csv"),
    DBW_CFG_KEY_STRING(S, path_file, "path", "file", 0, "",
                       "path CSV x,y[,speed] (type = csv), relative to the scenario file"),
    KD(path_x0_m, "path", "x0_m", -1e5, 1e5, "0", "start of the generated path, m"),
    KD(path_y0_m, "path", "y0_m", -1e5, 1e5, "0", "start of the generated path, m"),
    KD(path_heading_rad, "path", "heading_rad", -10, 10, "0", "initial direction, rad"),
    KD(rr_width_m, "path", "width_m", 0.1, 1e4, "20", "rounded_rect: side along the start, m"),
    KD(rr_height_m, "path", "height_m", 0.1, 1e4, "10", "rounded_rect: other side, m"),
    KD(rr_corner_radius_m, "path", "corner_radius_m", 0.1, 1e4, "3",
       "rounded_rect: corner radius, m"),
    KD(s_amplitude_m, "path", "amplitude_m", -1e4, 1e4, "6", "s_path: lateral shift, m"),
    KD(s_length_m, "path", "length_m", 0.1, 1e4, "20", "s_path: length of the S, m"),
    KD(s_lead_in_m, "path", "lead_in_m", 0, 1e4, "3", "s_path: straight before, m"),
    KD(s_lead_out_m, "path", "lead_out_m", 0, 1e4, "5", "s_path: straight after, m"),
    KD(spacing_m, "path", "spacing_m", 0.01, 100, "0.25", "waypoint spacing, m"),

    KD(x0_m, "initial", "x_m", -1e5, 1e5, "0", "initial guiding point, m"),
    KD(y0_m, "initial", "y_m", -1e5, 1e5, "0", "initial guiding point, m"),
    KD(theta0_rad, "initial", "theta_rad", -10, 10, "0", "initial heading, rad"),
    KD(v0_m_s, "initial", "speed_m_s", -1, 60, "-1", "initial speed, m/s (< 0: setpoint)"),

    KD(setpoint_m_s, "speed", "setpoint_m_s", 0, 60, NULL, "speed setpoint vf, m/s"),

    DBW_CFG_CTL_KEYS(S, ctl),
    KD(kin_period_s, "control", "kin_period_s", 0.001, 1, "0.05", "tau1 period, s"),
    KD(dyn_period_s, "control", "dyn_period_s", 0.001, 1, "0.01", "tau8 period, s"),
    KD(speed_period_s, "control", "speed_period_s", 0.001, 1, "0.02", "tau9 period, s"),

    KB(obstacle, "obstacle", "enabled", "false", "an obstacle on the path"),
    KD(obstacle_s_m, "obstacle", "s_m", 0, 1e6, "0", "its arc length on the path, m"),
    KD(obstacle_range_m, "obstacle", "range_m", 0.5, 200, "5",
       "the obstacle sensor sees it this far ahead (arc length), m"),

    KD(m_sample_s, "metrics", "sample_s", 0.001, 1, "0.01", "metrics and CSV sample, s"),
    KD(m_corner_curvature_1_m, "metrics", "corner_curvature_1_m", 0, 100, "0.1",
       "corner samples: |path curvature| above, 1/m"),
    KD(m_sign_change_deadband_rad_s, "metrics", "sign_change_deadband_rad_s", 0, 10, "0.02",
       "steer_sign_changes only: the 1 ms steering rate has a sign only above this, rad/s"),
    KD(m_rate_deadband_rad_s, "metrics", "rate_deadband_rad_s", -1, 10, "-1",
       "old name of sign_change_deadband_rad_s, so older scenario files load (< 0: unset)"),
    KD(m_converge_band_m, "metrics", "converge_band_m", 0.001, 100, "0.2",
       "converge_time_s: |lateral error| stays below this to the end, m"),
};

/* ticks of a period, 0 when not a whole number of milliseconds */
static long ticks_of(double period_s)
{
    double t = period_s / TICK_S;
    long n = lround(t);
    if (n < 1 || fabs(t - (double)n) > 1e-6)
        return 0;
    return n;
}

static dbw_status_t scenario_check(const void *cfg, struct dbw_error *err)
{
    const S *s = cfg;
    for (const char *c = s->name; *c; c++)
        if (!((*c >= 'a' && *c <= 'z') || (*c >= 'A' && *c <= 'Z') || (*c >= '0' && *c <= '9') ||
              *c == '-' || *c == '_' || *c == '.'))
            return dbw_error_set(err, DBW_E_RANGE,
                                 "[scenario] name: '%c' not allowed (letters, digits, - _ .)", *c);
    const struct {
        const char *key;
        double v;
    } per[] = {{"[control] kin_period_s", s->kin_period_s},
               {"[control] kin_sample_s", s->ctl.kin_sample_s},
               {"[control] dyn_period_s", s->dyn_period_s},
               {"[control] speed_period_s", s->speed_period_s},
               {"[metrics] sample_s", s->m_sample_s}};
    for (size_t i = 0; i < sizeof per / sizeof per[0]; i++)
        if (ticks_of(per[i].v) == 0)
            return dbw_error_set(err, DBW_E_RANGE, "%s = %g must be a whole number of ms",
                                 per[i].key, per[i].v);
    if (s->ctl.dyn_sample_s != 0) {
        long a = ticks_of(s->ctl.dyn_sample_s), b = ticks_of(s->dyn_period_s);
        if (a == 0 || b == 0 || a % b != 0)
            return dbw_error_set(err, DBW_E_RANGE,
                                 "[control] dyn_sample_s = %g must be 0 or a whole multiple of "
                                 "dyn_period_s = %g",
                                 s->ctl.dyn_sample_s, s->dyn_period_s);
    }
    if (s->ctl.kin_sample_s < s->kin_period_s)
        return dbw_error_set(err, DBW_E_RANGE,
                             "[control] kin_sample_s = %g must be >= kin_period_s = %g",
                             s->ctl.kin_sample_s, s->kin_period_s);
    if (s->dyn_period_s > s->kin_period_s)
        return dbw_error_set(err, DBW_E_RANGE,
                             "[control] dyn_period_s = %g must be <= kin_period_s = %g",
                             s->dyn_period_s, s->kin_period_s);
    dbw_status_t cst = dbw_cfg_ctl_check(&s->ctl, err);
    if (cst != DBW_OK)
        return cst;
    if (s->path_type == DBW_SIM_PATH_CSV && s->path_file[0] == 0)
        return dbw_error_set(err, DBW_E_RANGE, "[path] file: missing (type = csv)");
    if (s->path_type == DBW_SIM_PATH_ROUNDED_RECT &&
        2 * s->rr_corner_radius_m > fmin(s->rr_width_m, s->rr_height_m))
        return dbw_error_set(err, DBW_E_RANGE,
                             "[path] corner_radius_m = %g must be <= half of width_m and height_m",
                             s->rr_corner_radius_m);
    return DBW_OK;
}

static const struct dbw_cfg_schema schema = {
    "scenario file", keys, sizeof keys / sizeof keys[0], sizeof(S), scenario_check,
};

const struct dbw_cfg_schema *dbw_sim_schema(void)
{
    return &schema;
}

dbw_status_t dbw_sim_scenario_load(const char *path, struct dbw_sim_scenario *sc,
                                   struct dbw_error *err)
{
    if (!path || !sc)
        return dbw_error_set(err, DBW_E_INVALID_ARG, "scenario: NULL argument");
    S tmp;
    memset(&tmp, 0, sizeof tmp);
    dbw_status_t st = dbw_cfg_load(path, &schema, &tmp, err);
    if (st != DBW_OK)
        return st;
    if (strlen(path) >= sizeof tmp.file)
        return dbw_error_set(err, DBW_E_RANGE, "%s: file name too long", path);
    strcpy(tmp.file, path);
    const char *slash = strrchr(path, '/');
    if (slash) {
        size_t n = (size_t)(slash - path);
        memcpy(tmp.dir, path, n);
        tmp.dir[n] = 0;
    } else {
        strcpy(tmp.dir, ".");
    }
    *sc = tmp;
    return DBW_OK;
}

dbw_status_t dbw_sim_scenario_set(struct dbw_sim_scenario *sc, const char *assignment,
                                  struct dbw_error *err)
{
    if (!sc || !assignment)
        return dbw_error_set(err, DBW_E_INVALID_ARG, "--set: NULL argument");
    return dbw_cfg_apply_set(assignment, &schema, sc, err);
}

/* ---- path generators ------------------------------------------------------ */

struct pw {
    struct ctl_waypoint *out;
    size_t cap, n;
    double x0, y0, c, s;
    int overflow;
};

static void put(struct pw *w, double lx, double ly)
{
    if (w->n >= w->cap) {
        w->overflow = 1;
        return;
    }
    double x = w->x0 + w->c * lx - w->s * ly;
    double y = w->y0 + w->s * lx + w->c * ly;
    if (w->n > 0) {
        double dx = x - w->out[w->n - 1].x_m, dy = y - w->out[w->n - 1].y_m;
        if (dx * dx + dy * dy < 1e-12)
            return;
    }
    w->out[w->n].x_m = x;
    w->out[w->n].y_m = y;
    w->out[w->n].speed_m_s = 0.0;
    w->n++;
}

/* Points of a straight of length len, and of a quarter arc of radius r, at
 * spacing sp (the start point excluded). Doubles: counted (and refused by
 * too_many) before any loop runs, so a huge count is never cast to int. */
static double seg_points(double len, double sp)
{
    return ceil(len / sp);
}
static double arc_points(double r, double sp)
{
    return fmax(4.0, ceil(r * PI / 2 / sp));
}

/* The generators' count check, before generating: more than cap (or than an
 * int loop counter holds) points, or a count that is not a number. */
static int too_many(double count, size_t cap)
{
    return !(count <= (double)cap && count <= (double)INT_MAX);
}

/* straight from (ax, ay) to (bx, by), excluding the start point */
static void seg(struct pw *w, double ax, double ay, double bx, double by, double sp)
{
    int k = (int)seg_points(hypot(bx - ax, by - ay), sp);
    for (int i = 1; i <= k && !w->overflow; i++)
        put(w, ax + (bx - ax) * i / k, ay + (by - ay) * i / k);
}

/* left arc of radius r around (cx, cy) from angle a0 over +pi/2, excluding the start */
static void arc(struct pw *w, double cx, double cy, double r, double a0, double sp)
{
    int k = (int)arc_points(r, sp);
    for (int i = 1; i <= k && !w->overflow; i++) {
        double a = a0 + PI / 2 * i / k;
        put(w, cx + r * cos(a), cy + r * sin(a));
    }
}

dbw_status_t dbw_sim_path_rounded_rect(double x0, double y0, double heading, double w, double h,
                                       double rc, double spacing_m, struct ctl_waypoint *out,
                                       size_t cap, size_t *n, struct dbw_error *err)
{
    *n = 0;
    if (!(w > 0 && h > 0 && rc > 0 && 2 * rc <= w && 2 * rc <= h && spacing_m > 0) ||
        !isfinite(x0 + y0 + heading))
        return dbw_error_set(err, DBW_E_RANGE,
                             "rounded_rect: need width, height > 0, 0 < corner radius <= "
                             "min/2, spacing > 0 (w %g h %g rc %g sp %g)",
                             w, h, rc, spacing_m);
    double sx = w - 2 * rc, sy = h - 2 * rc;
    double count = 1 + 2 * seg_points(sx, spacing_m) + 2 * seg_points(sy, spacing_m) +
                   4 * arc_points(rc, spacing_m);
    if (too_many(count, cap))
        return dbw_error_set(err, DBW_E_RANGE,
                             "rounded_rect: %.0f waypoints at spacing %g m, more than %zu", count,
                             spacing_m, cap);
    struct pw p = {out, cap, 0, x0, y0, cos(heading), sin(heading), 0};
    put(&p, 0, 0);
    seg(&p, 0, 0, sx, 0, spacing_m);
    arc(&p, sx, rc, rc, -PI / 2, spacing_m);
    seg(&p, sx + rc, rc, sx + rc, rc + sy, spacing_m);
    arc(&p, sx, rc + sy, rc, 0, spacing_m);
    seg(&p, sx, h, 0, h, spacing_m);
    arc(&p, 0, rc + sy, rc, PI / 2, spacing_m);
    seg(&p, -rc, rc + sy, -rc, rc, spacing_m);
    arc(&p, 0, rc, rc, PI, spacing_m);
    if (p.overflow)
        return dbw_error_set(err, DBW_E_RANGE, "rounded_rect: more than %zu waypoints", cap);
    *n = p.n;
    return DBW_OK;
}

dbw_status_t dbw_sim_path_s(double x0, double y0, double heading, double a, double l,
                            double lead_in, double lead_out, double spacing_m,
                            struct ctl_waypoint *out, size_t cap, size_t *n, struct dbw_error *err)
{
    *n = 0;
    if (!(l > 0 && lead_in >= 0 && lead_out >= 0 && spacing_m > 0) || !isfinite(a) ||
        !isfinite(x0 + y0 + heading))
        return dbw_error_set(err, DBW_E_RANGE,
                             "s_path: need length > 0, lead_in, lead_out >= 0, spacing > 0");
    /* the S by arc-length-ish steps: sample u finely enough */
    double arc_len = l + fabs(a) * 1.6; /* upper bound of the S's length */
    double count = 1 + (lead_in > 0 ? seg_points(lead_in, spacing_m) : 0) +
                   ceil(arc_len / spacing_m) + (lead_out > 0 ? seg_points(lead_out, spacing_m) : 0);
    if (too_many(count, cap))
        return dbw_error_set(err, DBW_E_RANGE,
                             "s_path: %.0f waypoints at spacing %g m, more than %zu", count,
                             spacing_m, cap);
    struct pw p = {out, cap, 0, x0, y0, cos(heading), sin(heading), 0};
    put(&p, 0, 0);
    if (lead_in > 0)
        seg(&p, 0, 0, lead_in, 0, spacing_m);
    int k = (int)ceil(arc_len / spacing_m);
    for (int i = 1; i <= k && !p.overflow; i++) {
        double u = (double)i / k;
        put(&p, lead_in + l * u, a * (1 - cos(PI * u)) / 2);
    }
    if (lead_out > 0)
        seg(&p, lead_in + l, a, lead_in + l + lead_out, a, spacing_m);
    if (p.overflow)
        return dbw_error_set(err, DBW_E_RANGE, "s_path: more than %zu waypoints", cap);
    *n = p.n;
    return DBW_OK;
}

/* ---- the closed loop ------------------------------------------------------ */

static void resolve(const S *sc, const char *name, char *out, size_t cap)
{
    if (name[0] == '/' || sc->dir[0] == 0)
        snprintf(out, cap, "%s", name);
    else
        snprintf(out, cap, "%s/%s", sc->dir, name);
}

static int cmp_double(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return x < y ? -1 : x > y;
}

static double now_us(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return ts.tv_sec * 1e6 + ts.tv_nsec * 1e-3;
}

static double wrap(double a)
{
    while (a > PI)
        a -= 2 * PI;
    while (a <= -PI)
        a += 2 * PI;
    return a;
}

static void build_loop_config(const S *sc, const struct ctl_vehicle_params *vp,
                              struct ctl_loop_config *lc)
{
    dbw_cfg_ctl_to_loop(&sc->ctl, vp, sc->kin_period_s, sc->dyn_period_s, sc->speed_period_s, lc);
}

static dbw_status_t setup_vehicle(const S *sc, struct ctl_vehicle_params *vp, struct dbw_error *err)
{
    char vf[2 * DBW_SIM_FILE_MAX + 2];
    resolve(sc, sc->vehicle_file, vf, sizeof vf);
    dbw_status_t st = dbw_cfg_vehicle_load(vf, vp, err);
    if (st != DBW_OK)
        return st;
    if (sc->v_speed_max_m_s >= 0)
        vp->speed_max_m_s = sc->v_speed_max_m_s;
    if (sc->v_steer_max_rad >= 0)
        vp->steer_max_rad = sc->v_steer_max_rad;
    if (sc->v_steer_rate_max_rad_s >= 0)
        vp->steer_rate_max_rad_s = sc->v_steer_rate_max_rad_s;
    if (sc->v_steer_lag_s >= 0)
        vp->steer_lag_s = sc->v_steer_lag_s;
    if (sc->v_steer_delay_s >= 0)
        vp->steer_delay_s = sc->v_steer_delay_s;
    if (sc->v_drive_force_max_n >= 0)
        vp->drive_force_max_n = sc->v_drive_force_max_n;
    if (sc->v_tire_mu >= 0)
        vp->tire_mu = sc->v_tire_mu;
    if (sc->v_kin_length_m >= 0)
        vp->kin_length_m = sc->v_kin_length_m;
    struct dbw_error e;
    st = ctl_vehicle_validate(vp, &e);
    if (st != DBW_OK)
        return dbw_error_set(err, st, "[vehicle] overrides: %s", e.msg);
    if (sc->setpoint_m_s > vp->speed_max_m_s)
        return dbw_error_set(err, DBW_E_RANGE,
                             "[speed] setpoint_m_s = %g exceeds the vehicle's speed_max_m_s = %g "
                             "(override it in [vehicle])",
                             sc->setpoint_m_s, vp->speed_max_m_s);
    return DBW_OK;
}

/* the scenario's waypoints into wp (DBW_SIM_WAYPOINTS_MAX of room) */
static dbw_status_t gen_waypoints(const S *sc, struct ctl_waypoint *wp, size_t *n, int *has_speed,
                                  struct dbw_error *err)
{
    *n = 0;
    *has_speed = 0;
    if (sc->path_type == DBW_SIM_PATH_ROUNDED_RECT)
        return dbw_sim_path_rounded_rect(sc->path_x0_m, sc->path_y0_m, sc->path_heading_rad,
                                         sc->rr_width_m, sc->rr_height_m, sc->rr_corner_radius_m,
                                         sc->spacing_m, wp, DBW_SIM_WAYPOINTS_MAX, n, err);
    if (sc->path_type == DBW_SIM_PATH_S)
        return dbw_sim_path_s(sc->path_x0_m, sc->path_y0_m, sc->path_heading_rad, sc->s_amplitude_m,
                              sc->s_length_m, sc->s_lead_in_m, sc->s_lead_out_m, sc->spacing_m, wp,
                              DBW_SIM_WAYPOINTS_MAX, n, err);
    char pf[2 * DBW_SIM_FILE_MAX + 2];
    resolve(sc, sc->path_file, pf, sizeof pf);
    return dbw_cfg_path_load(pf, wp, DBW_SIM_WAYPOINTS_MAX, n, has_speed, err);
}

static dbw_status_t setup_path(const S *sc, struct ctl_path **path, struct dbw_error *err)
{
    struct ctl_waypoint *wp = malloc(sizeof *wp * DBW_SIM_WAYPOINTS_MAX);
    if (!wp)
        return dbw_error_set(err, DBW_E_NOMEM, "path: out of memory");
    size_t n = 0;
    int has_speed = 0;
    dbw_status_t st = gen_waypoints(sc, wp, &n, &has_speed, err);
    if (st == DBW_OK)
        st = dbw_cfg_path_build(wp, n, has_speed, path, err);
    free(wp);
    return st;
}

dbw_status_t dbw_sim_path_write(const struct dbw_sim_scenario *sc, FILE *out, struct dbw_error *err)
{
    if (!sc || !out)
        return dbw_error_set(err, DBW_E_INVALID_ARG, "dbw_sim_path_write: NULL argument");
    struct ctl_waypoint *wp = malloc(sizeof *wp * DBW_SIM_WAYPOINTS_MAX);
    if (!wp)
        return dbw_error_set(err, DBW_E_NOMEM, "path: out of memory");
    size_t n = 0;
    int has_speed = 0;
    dbw_status_t st = gen_waypoints(sc, wp, &n, &has_speed, err);
    if (st == DBW_OK) {
        fprintf(out, "# %s: the path of scenario %s (dbw-sim --dump-path)\n", sc->name, sc->file);
        fprintf(out, has_speed ? "x,y,speed\n" : "x,y\n");
        for (size_t i = 0; i < n; i++) {
            if (has_speed)
                fprintf(out, "%.6f,%.6f,%.6f\n", wp[i].x_m, wp[i].y_m, wp[i].speed_m_s);
            else
                fprintf(out, "%.6f,%.6f\n", wp[i].x_m, wp[i].y_m);
        }
    }
    free(wp);
    return st;
}

/* running sums of one metric */
struct acc {
    double sum2, max;
    long n;
};
static void acc_add(struct acc *a, double v)
{
    a->sum2 += v * v;
    if (fabs(v) > a->max)
        a->max = fabs(v);
    a->n++;
}
static double acc_rms(const struct acc *a)
{
    return a->n ? sqrt(a->sum2 / (double)a->n) : 0.0;
}
/* dst += src, src emptied */
static void acc_take(struct acc *dst, struct acc *src)
{
    dst->sum2 += src->sum2;
    if (src->max > dst->max)
        dst->max = src->max;
    dst->n += src->n;
    memset(src, 0, sizeof *src);
}

/* The recorder of dbw_sim_run_dump: the QP of each constrained LGPC step. */
struct qp_rec {
    struct ctl_qp_buffers buf;
    double H_prev[CTL_HORIZON_MAX * CTL_HORIZON_MAX];
    int n_prev;
    long blocks;
};

static void put_vec(FILE *f, const char *key, const double *v, int n)
{
    fputs(key, f);
    for (int i = 0; i < n; i++)
        fprintf(f, " %.17g", v[i]);
    fputc('\n', f);
}

/* One block of the dump format (dbw_sim.h) for the stage's last QP. */
static void qp_record(struct qp_rec *r, FILE *f, const struct ctl_kin_stage *kin, long step,
                      double t_s)
{
    struct ctl_qp_problem p;
    if (ctl_kin_stage_last_qp(kin, &r->buf, &p, NULL) != DBW_OK)
        return;
    const int n = p.n, nn = p.n * p.n;
    fprintf(f, "qp %ld %.6f %d %d\n", step, t_s, p.n, p.m);
    if (n == r->n_prev && memcmp(r->H_prev, p.H, sizeof(double) * (size_t)nn) == 0) {
        fputs("H =\n", f);
    } else {
        put_vec(f, "H", p.H, nn);
        memcpy(r->H_prev, p.H, sizeof(double) * (size_t)nn);
        r->n_prev = n;
    }
    put_vec(f, "g", p.g, n);
    put_vec(f, "lb", p.lb, n);
    put_vec(f, "ub", p.ub, n);
    fputs("A cumsum\n", f);
    put_vec(f, "lbA", p.lbA, p.m);
    put_vec(f, "ubA", p.ubA, p.m);
    r->blocks++;
}

dbw_status_t dbw_sim_run(const struct dbw_sim_scenario *sc, FILE *csv, struct dbw_sim_metrics *m,
                         int *setup_failed, struct dbw_error *err)
{
    return dbw_sim_run_dump(sc, csv, NULL, m, setup_failed, err);
}

dbw_status_t dbw_sim_run_dump(const struct dbw_sim_scenario *sc, FILE *csv, FILE *qp_out,
                              struct dbw_sim_metrics *m, int *setup_failed, struct dbw_error *err)
{
    int dummy;
    if (!setup_failed)
        setup_failed = &dummy;
    *setup_failed = 1;
    if (!sc || !m)
        return dbw_error_set(err, DBW_E_INVALID_ARG, "dbw_sim_run: NULL argument");
    memset(m, 0, sizeof *m);
    snprintf(m->name, sizeof m->name, "%s", sc->name);
    m->controller = dbw_cfg_ctl_name(sc->ctl.controller);
    m->plant = sc->plant == CTL_PLANT_KINEMATIC ? "kinematic" : "dynamic";
    m->cascade = sc->ctl.cascade;
    m->constrained = sc->ctl.constrained;
    m->delay_comp = sc->ctl.delay_comp;

    struct dbw_error e;
    struct ctl_vehicle_params vp;
    struct ctl_path *path = NULL;
    struct ctl_plant *plant = NULL;
    struct ctl_kin_stage *kin = NULL;
    struct ctl_dyn_stage *dyn = NULL;
    struct ctl_spd_stage spd;
    double *step_us = NULL;
    struct qp_rec *rec = NULL;
    dbw_status_t st;
    const char *fname = sc->file[0] ? sc->file : sc->name;

#define SETUP(call)                                                                                \
    do {                                                                                           \
        st = (call);                                                                               \
        if (st != DBW_OK) {                                                                        \
            dbw_error_set(err, st, "%s: %s", fname, e.msg);                                        \
            goto out;                                                                              \
        }                                                                                          \
    } while (0)

    if (sc->m_rate_deadband_rad_s >= 0 && sc->m_sign_change_deadband_rad_s != 0.02 &&
        sc->m_rate_deadband_rad_s != sc->m_sign_change_deadband_rad_s) {
        st = dbw_error_set(err, DBW_E_RANGE,
                           "%s: [metrics] rate_deadband_rad_s = %g (the old name) and "
                           "sign_change_deadband_rad_s = %g disagree: set one",
                           fname, sc->m_rate_deadband_rad_s, sc->m_sign_change_deadband_rad_s);
        goto out;
    }
    SETUP(setup_vehicle(sc, &vp, &e));
    SETUP(setup_path(sc, &path, &e));
    struct ctl_loop_config lc;
    build_loop_config(sc, &vp, &lc);
    const int step_bounded = ctl_loop_bounds_step(&lc); /* the controller's own step bound */
    double v0 = sc->v0_m_s >= 0 ? sc->v0_m_s : sc->setpoint_m_s;
    double vdesign = fmax(fmax(v0, sc->setpoint_m_s), sc->ctl.speed_min_m_s);
    SETUP(ctl_kin_stage_create(&lc, &vp, path, vdesign, &kin, &e));
    SETUP(ctl_dyn_stage_create(&lc, &vp, &dyn, &e));
    SETUP(ctl_spd_stage_init(&spd, &vp, NULL, sc->speed_period_s, v0, &e));
    SETUP(ctl_plant_create(&vp, (enum ctl_plant_kind)sc->plant, &plant, &e));
    struct ctl_pose p0 = {sc->x0_m, sc->y0_m, sc->theta0_rad};
    st = ctl_plant_reset(plant, &p0, v0);
    if (st != DBW_OK) {
        dbw_error_set(err, st, "%s: [initial]: plant reset rejected the initial state", fname);
        goto out;
    }
    long n_kin = ticks_of(sc->kin_period_s), n_dyn = ticks_of(sc->dyn_period_s),
         n_spd = ticks_of(sc->speed_period_s), n_met = ticks_of(sc->m_sample_s);
    long n_ticks = lround(sc->duration_max_s / TICK_S);
    long max_kin = n_ticks / n_kin + 2;
    step_us = malloc(sizeof *step_us * (size_t)max_kin);
    if (qp_out) {
        if (lc.controller != CTL_LOOP_LGPC || !lc.constrained) {
            st = dbw_error_set(
                err, DBW_E_RANGE,
                "%s: --dump-qp needs [control] controller = lgpc and constrained = true", fname);
            goto out;
        }
        rec = calloc(1, sizeof *rec);
        fprintf(qp_out,
                "# dbw-sim QP dump v1: %s, one block per constrained LGPC step:\n"
                "# min 1/2 x'Hx + g'x, lb <= x <= ub, lbA <= A x <= ubA (x: the steering steps)\n"
                "# qp STEP T_S N M / H (N*N row-major; 'H =': the previous block's) / g / lb / ub\n"
                "# / A cumsum (row j: x_0 + .. + x_j) / lbA / ubA\n",
                fname);
    }
    if (!step_us || (qp_out && !rec)) {
        st = dbw_error_set(err, DBW_E_NOMEM, "%s: out of memory", fname);
        goto out;
    }
    *setup_failed = 0;

    const double plen = ctl_path_length_m(path);
    m->path_length_m = plen;
    struct ctl_path_tracker etr = {0.0, 1}; /* evaluation projection, from the start */
    struct ctl_kin_output ko;
    memset(&ko, 0, sizeof ko);
    struct ctl_kin_horizon hz;
    memset(&hz, 0, sizeof hz);
    struct ctl_speed_output so;
    memset(&so, 0, sizeof so);
    double kin_cmd = 0.0, act_cmd = 0.0, prev_kin_cmd = 0.0, prev_dyn_cmd = 0.0;
    int prev_dyn_active = 0;
    double kin_s = 0.0;
    int kin_at_end = 0;
    struct acc lat = {0}, head = {0}, corner = {0}, steer = {0};
    double speed_sum = 0.0;
    /* Rates, every 1 ms tick: the actual steering differenced tick to tick
     * (rate) with its sign changes, and the commanded steering's slope between
     * its updates (cmd_rate, time-weighted: sum2 of rate^2 * dt, n unused,
     * cmd_w the time). They wait in *_pend until the next metrics sample, which
     * counts them, or drops them when it is past the path's end. */
    struct acc rate = {0}, rate_pend = {0};
    long sign_pend = 0;
    int rate_sign = 0;
    double prev_steer = 0.0;
    double cmd_sum2 = 0.0, cmd_w = 0.0, cmd_sum2_pend = 0.0, cmd_w_pend = 0.0;
    double prev_cmd = 0.0, prev_cmd_t = 0.0;
    /* the old key name counts when the new one is at its default (0.02) */
    const double db = sc->m_rate_deadband_rad_s >= 0 && sc->m_sign_change_deadband_rad_s == 0.02
                          ? sc->m_rate_deadband_rad_s
                          : sc->m_sign_change_deadband_rad_s;
    int conv_in = 0; /* the samples since conv_t are all inside the band */
    double conv_t = 0.0;
    long n_uncon = 0, dyn_active = 0;
    double kin_flops = 0.0, dyn_flops = 0.0;
    const double eps = 1e-9;
    const double dyn_sample = sc->ctl.dyn_sample_s > 0 ? sc->ctl.dyn_sample_s : sc->dyn_period_s;
    const double obst_range_m = sc->obstacle_range_m;

    if (csv)
        fprintf(csv, "t_s,x_m,y_m,theta_rad,speed_m_s,steer_cmd_rad,steer_rad,beta_rad,"
                     "yaw_rate_rad_s,lateral_err_m,heading_err_rad,s_m\n");

    long i;
    for (i = 0; i <= n_ticks; i++) {
        const double t = (double)i * TICK_S;
        struct ctl_plant_state ps;
        ctl_plant_state(plant, &ps);
        if (i > 0) { /* the tick just integrated */
            double r = (ps.steer_rad - prev_steer) / TICK_S;
            acc_add(&rate_pend, r);
            int sg = r > db ? 1 : r < -db ? -1 : 0;
            if (sg != 0) {
                if (rate_sign != 0 && sg != rate_sign)
                    sign_pend++;
                rate_sign = sg;
            }
        }
        prev_steer = ps.steer_rad;

        if (i % n_kin == 0) {
            struct ctl_kin_input ki = {
                t, {ps.x_m, ps.y_m, ps.theta_rad}, ps.vf_m_s, 1, ps.steer_rad};
            double t0 = now_us();
            dbw_status_t ks = ctl_kin_stage_step(kin, &ki, &ko, &e);
            step_us[m->kin_steps] = now_us() - t0;
            if (rec && ks == DBW_OK && !ko.held)
                qp_record(rec, qp_out, kin, m->kin_steps, t);
            m->kin_steps++;
            kin_s = ko.s_m;
            kin_at_end = ko.at_end;
            if (ks != DBW_OK) {
                m->step_failures++;
            } else {
                kin_cmd = ko.steer_cmd_rad;
                hz = ko.horizon;
                n_uncon += ko.unconstrained;
                kin_flops += (double)ko.flops;
                if (ko.needs_redesign) { /* J2, synchronously (deterministic) */
                    if (ctl_kin_stage_redesign(kin, ki.vf_m_s, &e) == DBW_OK)
                        m->redesigns++;
                    else
                        m->step_failures++;
                }
            }
            if (!sc->ctl.cascade &&
                (fabs(kin_cmd) > vp.steer_max_rad + eps ||
                 (step_bounded &&
                  fabs(kin_cmd - prev_kin_cmd) > vp.steer_rate_max_rad_s * sc->kin_period_s + eps)))
                m->constraint_violations++;
            prev_kin_cmd = kin_cmd;
        }
        if (i % n_dyn == 0) {
            struct ctl_dyn_stage_input di = {t,   ps.speed_m_s, ps.beta_rad, ps.yaw_rate_rad_s,
                                             &hz, kin_cmd};
            struct ctl_dyn_stage_output dout;
            dbw_status_t ds = ctl_dyn_stage_step(dyn, &di, &dout, &e);
            if (ds != DBW_OK)
                m->step_failures++;
            act_cmd = dout.steer_cmd_rad;
            if (sc->ctl.cascade) {
                m->dyn_steps++;
                m->dyn_gpc_steps += dout.stepped;
                dyn_flops += (double)dout.flops;
                dyn_active += dout.dynamic_active;
                if (dout.dynamic_active &&
                    (fabs(act_cmd) > vp.steer_max_rad + eps ||
                     (prev_dyn_active &&
                      fabs(act_cmd - prev_dyn_cmd) > vp.steer_rate_max_rad_s * dyn_sample + eps)))
                    m->constraint_violations++;
            }
            prev_dyn_active = dout.dynamic_active;
            prev_dyn_cmd = act_cmd;
        }
        /* the command's update instants: the dynamic GPC's samples while it
         * drives, else tau1's periods; its slope since the last instant */
        if (i % ((m->cascade && prev_dyn_active) ? ticks_of(dyn_sample) : n_kin) == 0) {
            if (i > 0) {
                double dt = t - prev_cmd_t, r = (act_cmd - prev_cmd) / dt;
                cmd_sum2_pend += r * r * dt;
                cmd_w_pend += dt;
            }
            prev_cmd = act_cmd;
            prev_cmd_t = t;
        }
        if (i % n_spd == 0) {
            double obst_d = sc->obstacle_s_m - kin_s;
            int obst = sc->obstacle && obst_d < obst_range_m && obst_d > -1.0;
            struct ctl_spd_stage_input si = {
                t,     sc->setpoint_m_s, ps.speed_m_s, path,
                kin_s, kin_at_end,       obst,         obst_d > 0 ? obst_d : 0.01};
            if (ctl_spd_stage_step(&spd, &si, &so, &e) != DBW_OK)
                m->step_failures++;
        }
        int done = 0;
        if (i % n_met == 0) {
            struct ctl_path_proj pr;
            if (ctl_path_project(path, &etr, ps.x_m, ps.y_m, &pr) == DBW_OK) {
                double he = wrap(ps.theta_rad - pr.pt.heading_rad);
                /* projection clamped to the last point: the distance to it is
                 * no lateral error; not counted, NaN in the CSV */
                int past_end = pr.at_end;
                if (!past_end) {
                    acc_add(&lat, pr.lateral_m);
                    acc_add(&head, he);
                    if (fabs(pr.pt.curvature_1_m) > sc->m_corner_curvature_1_m)
                        acc_add(&corner, pr.lateral_m);
                    acc_add(&steer, ps.steer_rad);
                    speed_sum += ps.speed_m_s;
                    acc_take(&rate, &rate_pend);
                    m->steer_sign_changes += sign_pend;
                    cmd_sum2 += cmd_sum2_pend;
                    cmd_w += cmd_w_pend;
                    if (fabs(pr.lateral_m) >= sc->m_converge_band_m) {
                        conv_in = 0;
                    } else if (!conv_in) {
                        conv_in = 1;
                        conv_t = t;
                    }
                }
                memset(&rate_pend, 0, sizeof rate_pend);
                sign_pend = 0;
                cmd_sum2_pend = cmd_w_pend = 0.0;
                if (csv)
                    fprintf(csv, "%.3f,%.6f,%.6f,%.6f,%.6f,%.6f,%.6f,%.6f,%.6f,%.6f,%.6f,%.4f\n", t,
                            ps.x_m, ps.y_m, ps.theta_rad, ps.speed_m_s, act_cmd, ps.steer_rad,
                            ps.beta_rad, ps.yaw_rate_rad_s, past_end ? NAN : pr.lateral_m, he,
                            pr.pt.s_m);
                if (pr.pt.s_m >= plen - sc->end_margin_m || pr.at_end)
                    done = 1;
            }
        }
        if (done) {
            m->path_completed = 1;
            break;
        }
        if (i == n_ticks)
            break;
        st = ctl_plant_step(plant, act_cmd, so.throttle, so.brake, TICK_S);
        if (st != DBW_OK) {
            dbw_error_set(err, st, "%s: plant step failed at t = %.3f s", fname, t);
            goto out;
        }
    }
    m->sim_time_s = (double)(i < n_ticks ? i : n_ticks) * TICK_S;
    m->speed_m_s = lat.n ? speed_sum / (double)lat.n : 0.0;
    m->lateral_rms_m = acc_rms(&lat);
    m->lateral_max_m = lat.max;
    m->heading_rms_rad = acc_rms(&head);
    m->corner_lateral_rms_m = acc_rms(&corner);
    m->corner_samples = corner.n;
    m->steer_rms_rad = acc_rms(&steer);
    m->steer_rate_rms_rad_s = acc_rms(&rate);
    m->steer_cmd_rate_rms_rad_s = cmd_w > 0 ? sqrt(cmd_sum2 / cmd_w) : 0.0;
    m->lateral_samples = lat.n;
    m->converge_time_s = conv_in ? conv_t : NAN;
    long good = m->kin_steps - m->step_failures;
    m->unconstrained_fraction = m->kin_steps ? (double)n_uncon / (double)m->kin_steps : 0.0;
    m->kin_flops_per_step = good > 0 ? kin_flops / (double)good : 0.0;
    m->dyn_flops_per_step = m->dyn_gpc_steps ? dyn_flops / (double)m->dyn_gpc_steps : 0.0;
    m->dyn_active_fraction = m->dyn_steps ? (double)dyn_active / (double)m->dyn_steps : 0.0;
    if (m->kin_steps > 0) {
        qsort(step_us, (size_t)m->kin_steps, sizeof *step_us, cmp_double);
        m->step_us_p50 = step_us[(m->kin_steps - 1) / 2];
        m->step_us_p99 = step_us[(long)floor(0.99 * (double)(m->kin_steps - 1))];
    }
    st = DBW_OK;
out:
#undef SETUP
    free(step_us);
    free(rec);
    ctl_plant_destroy(plant);
    ctl_dyn_stage_destroy(dyn);
    ctl_kin_stage_destroy(kin);
    ctl_path_destroy(path);
    return st;
}

int dbw_sim_metrics_json(const struct dbw_sim_metrics *m, char *buf, size_t cap)
{
    char conv[32];
    if (isfinite(m->converge_time_s))
        snprintf(conv, sizeof conv, "%.3f", m->converge_time_s);
    else
        snprintf(conv, sizeof conv, "null");
    return snprintf(
        buf, cap,
        "{\"name\":\"%s\",\"controller\":\"%s\",\"plant\":\"%s\",\"cascade\":%s,"
        "\"constrained\":%s,\"delay_comp\":%s,\"speed_m_s\":%.4f,\"lateral_rms_m\":%.5f,"
        "\"lateral_max_m\":%.5f,\"heading_rms_rad\":%.5f,\"corner_lateral_rms_m\":%.5f,"
        "\"corner_samples\":%ld,\"lateral_samples\":%ld,\"converge_time_s\":%s,"
        "\"steer_rms_rad\":%.5f,\"steer_rate_rms_rad_s\":%.5f,\"steer_cmd_rate_rms_rad_s\":%.5f,"
        "\"steer_sign_changes\":%ld,\"constraint_violations\":%ld,"
        "\"unconstrained_fraction\":%.4f,\"step_us_p50\":%.2f,\"step_us_p99\":%.2f,"
        "\"kin_flops_per_step\":%.0f,\"dyn_flops_per_step\":%.0f,\"dyn_active_fraction\":%.4f,"
        "\"kin_steps\":%ld,\"dyn_steps\":%ld,\"dyn_gpc_steps\":%ld,\"redesigns\":%ld,\"step_"
        "failures\":%ld,"
        "\"path_length_m\":%.3f,\"path_completed\":%s,\"sim_time_s\":%.3f}",
        m->name, m->controller, m->plant, m->cascade ? "true" : "false",
        m->constrained ? "true" : "false", m->delay_comp ? "true" : "false", m->speed_m_s,
        m->lateral_rms_m, m->lateral_max_m, m->heading_rms_rad, m->corner_lateral_rms_m,
        m->corner_samples, m->lateral_samples, conv, m->steer_rms_rad, m->steer_rate_rms_rad_s,
        m->steer_cmd_rate_rms_rad_s, m->steer_sign_changes, m->constraint_violations,
        m->unconstrained_fraction, m->step_us_p50, m->step_us_p99, m->kin_flops_per_step,
        m->dyn_flops_per_step, m->dyn_active_fraction, m->kin_steps, m->dyn_steps, m->dyn_gpc_steps,
        m->redesigns, m->step_failures, m->path_length_m, m->path_completed ? "true" : "false",
        m->sim_time_s);
}
