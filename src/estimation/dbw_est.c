/* dbw_est.c: tau4 dead reckoning and GPS correction. See dbw_est.h. */
#include "estimation/dbw_est.h"

#include <math.h>
#include <string.h>

static const char *const reject_names[DBW_EST_REJ_COUNT] = {
    [DBW_EST_REJ_INVALID] = "invalid", [DBW_EST_REJ_NO_FIX] = "no-fix",
    [DBW_EST_REJ_HDOP] = "hdop",       [DBW_EST_REJ_ORDER] = "order",
    [DBW_EST_REJ_TOO_OLD] = "too-old", [DBW_EST_REJ_FUTURE] = "future",
    [DBW_EST_REJ_GATE] = "gate",
};

const char *dbw_est_reject_name(enum dbw_est_reject r)
{
    if ((unsigned)r >= DBW_EST_REJ_COUNT)
        return "unknown-reject";
    return reject_names[r];
}

static double ns_to_s(dbw_time_ns t)
{
    return (double)t / (double)DBW_NS_PER_S;
}

void dbw_est_config_default(struct dbw_est_config *c)
{
    memset(c, 0, sizeof *c);
    c->period_s = 0.01;
    c->gps_period_s = 0.2;
    c->gps_latency_s = 0.1;
    c->gps_timeout_s = 2.0;
    c->gps_sigma_m = 0.5;
    c->gps_hdop_max = 5.0;
    c->gps_quality_min = 1;
    c->gate_sigma = 5.0;
    c->compass_timeout_s = 0.3;
    c->speed_timeout_s = 0.3;
    c->speed_scale = 1.0;
    c->dr_along_sigma = 0.05;
    c->dr_cross_sigma = 0.1;
    c->yaw_rate_tau_s = 0.1;
}

dbw_status_t dbw_est_config_check(const struct dbw_est_config *c, struct dbw_error *err)
{
    if (!c)
        return dbw_error_set(err, DBW_E_INVALID_ARG, "estimator config: NULL");
    struct dbw_est_geo_datum d;
    dbw_status_t st = dbw_est_geo_datum(&d, c->datum_lat_deg, c->datum_lon_deg, c->datum_h_m, err);
    if (st != DBW_OK)
        return st;
    const struct {
        const char *name;
        double v, lo, hi;
    } rules[] = {
        {"period_s", c->period_s, 1e-4, 1.0},
        {"gps_period_s", c->gps_period_s, 1e-3, 10.0},
        {"gps_latency_s", c->gps_latency_s, 0.0, 5.0},
        {"gps_timeout_s", c->gps_timeout_s, 0.01, 60.0},
        {"gps_sigma_m", c->gps_sigma_m, 1e-3, 100.0},
        {"gps_hdop_max", c->gps_hdop_max, 0.5, 100.0},
        {"gate_sigma", c->gate_sigma, 1.0, 1e3},
        {"antenna_fwd_m", c->antenna_fwd_m, -10.0, 10.0},
        {"antenna_left_m", c->antenna_left_m, -10.0, 10.0},
        {"compass_offset_deg", c->compass_offset_deg, -180.0, 180.0},
        {"compass_timeout_s", c->compass_timeout_s, 1e-3, 10.0},
        {"speed_timeout_s", c->speed_timeout_s, 1e-3, 10.0},
        {"speed_scale", c->speed_scale, 0.5, 2.0},
        {"dr_along_sigma", c->dr_along_sigma, 0.0, 10.0},
        {"dr_cross_sigma", c->dr_cross_sigma, 0.0, 10.0},
        {"yaw_rate_tau_s", c->yaw_rate_tau_s, 0.0, 10.0},
    };
    for (size_t i = 0; i < sizeof rules / sizeof rules[0]; i++)
        if (!isfinite(rules[i].v) || rules[i].v < rules[i].lo || rules[i].v > rules[i].hi)
            return dbw_error_set(err, DBW_E_RANGE, "estimator: %s = %g outside [%g, %g]",
                                 rules[i].name, rules[i].v, rules[i].lo, rules[i].hi);
    if (c->gps_quality_min < 0 || c->gps_quality_min > 9)
        return dbw_error_set(err, DBW_E_RANGE, "estimator: gps_quality_min = %d outside [0, 9]",
                             c->gps_quality_min);
    double span_s = (DBW_EST_HISTORY - 2) * c->period_s;
    if (c->gps_latency_s + c->gps_period_s > span_s)
        return dbw_error_set(err, DBW_E_RANGE,
                             "estimator: gps_latency_s + gps_period_s = %g s exceeds the %d-step "
                             "history at period_s = %g (%g s)",
                             c->gps_latency_s + c->gps_period_s, DBW_EST_HISTORY, c->period_s,
                             span_s);
    return DBW_OK;
}

dbw_status_t dbw_est_init(struct dbw_est *e, const struct dbw_est_config *c, double rear_to_guide_m,
                          struct dbw_error *err)
{
    if (!e || !c)
        return dbw_error_set(err, DBW_E_INVALID_ARG, "estimator: NULL");
    dbw_status_t st = dbw_est_config_check(c, err);
    if (st != DBW_OK)
        return st;
    if (!isfinite(rear_to_guide_m) || rear_to_guide_m < 0.0 || rear_to_guide_m > 20.0)
        return dbw_error_set(err, DBW_E_RANGE, "estimator: rear_to_guide_m = %g outside [0, 20]",
                             rear_to_guide_m);
    memset(e, 0, sizeof *e);
    e->cfg = *c;
    e->rear_to_guide_m = rear_to_guide_m;
    return dbw_est_geo_datum(&e->datum, c->datum_lat_deg, c->datum_lon_deg, c->datum_h_m, err);
}

dbw_status_t dbw_est_compass(struct dbw_est *e, double heading_deg, dbw_time_ns t_ns)
{
    if (!e || !isfinite(heading_deg))
        return DBW_E_INVALID_ARG;
    double th = dbw_est_compass_to_theta(heading_deg + e->cfg.compass_offset_deg);
    if (e->have_compass && t_ns > e->compass_t_ns) {
        double dt = ns_to_s(t_ns - e->compass_t_ns);
        double raw = dbw_est_wrap_pi(th - e->theta_rad) / dt;
        if (!e->have_yaw_rate || e->cfg.yaw_rate_tau_s <= 0.0) {
            e->yaw_rate_rad_s = raw;
        } else {
            double a = dt / (e->cfg.yaw_rate_tau_s + dt);
            e->yaw_rate_rad_s += a * (raw - e->yaw_rate_rad_s);
        }
        e->have_yaw_rate = true;
    }
    if (!e->have_compass || t_ns >= e->compass_t_ns) {
        e->theta_rad = th;
        e->compass_t_ns = t_ns;
    }
    e->have_compass = true;
    return DBW_OK;
}

dbw_status_t dbw_est_wheel_speed(struct dbw_est *e, double v_m_s, dbw_time_ns t_ns)
{
    if (!e || !isfinite(v_m_s))
        return DBW_E_INVALID_ARG;
    if (e->have_speed && t_ns < e->speed_t_ns)
        return DBW_OK; /* older than what we have */
    e->speed_m_s = v_m_s * e->cfg.speed_scale;
    e->speed_t_ns = t_ns;
    e->have_speed = true;
    return DBW_OK;
}

static struct dbw_est_hist *newest(struct dbw_est *e)
{
    return &e->hist[e->hist_head];
}

static struct dbw_est_hist *hist_at(struct dbw_est *e, unsigned age)
{
    return &e->hist[(e->hist_head + DBW_EST_HISTORY - age) % DBW_EST_HISTORY];
}

static void push(struct dbw_est *e, const struct dbw_est_hist *h)
{
    if (e->hist_len > 0)
        e->hist_head = (e->hist_head + 1) % DBW_EST_HISTORY;
    e->hist[e->hist_head] = *h;
    if (e->hist_len < DBW_EST_HISTORY)
        e->hist_len++;
}

/* P += R(theta) diag(qa, qc) R(theta)^T */
static void add_track_noise(struct dbw_est_hist *h, double theta, double qa, double qc)
{
    double c = cos(theta), s = sin(theta);
    h->pxx += c * c * qa + s * s * qc;
    h->pxy += c * s * (qa - qc);
    h->pyy += s * s * qa + c * c * qc;
}

static dbw_status_t reject(struct dbw_est *e, enum dbw_est_reject r, dbw_status_t st,
                           struct dbw_error *err, const char *why, double a, double b)
{
    e->rejected[r]++;
    e->consecutive_rejects++;
    return dbw_error_set(err, st, "gps fix rejected (%s): %s %g, %g", dbw_est_reject_name(r), why,
                         a, b);
}

dbw_status_t dbw_est_gps(struct dbw_est *e, const struct dbw_est_gps_fix *fix, dbw_time_ns now,
                         struct dbw_error *err)
{
    if (!e || !fix)
        return dbw_error_set(err, DBW_E_INVALID_ARG, "gps fix: NULL");
    const struct dbw_est_config *c = &e->cfg;
    double zx, zy;
    if (dbw_est_geo_to_local(&e->datum, fix->lat_deg, fix->lon_deg, &zx, &zy) != DBW_OK)
        return reject(e, DBW_EST_REJ_INVALID, DBW_E_RANGE, err,
                      "lat/lon invalid or > 100 km from the datum:", fix->lat_deg, fix->lon_deg);
    if (fix->quality < c->gps_quality_min)
        return reject(e, DBW_EST_REJ_NO_FIX, DBW_E_RANGE, err, "quality, minimum",
                      (double)fix->quality, (double)c->gps_quality_min);
    double hdop = (isfinite(fix->hdop) && fix->hdop > 0.0) ? fix->hdop : 1.0;
    if (hdop > c->gps_hdop_max)
        return reject(e, DBW_EST_REJ_HDOP, DBW_E_RANGE, err, "hdop, maximum", hdop,
                      c->gps_hdop_max);
    dbw_time_ns t_meas = fix->t_rx_ns - (dbw_time_ns)llround(c->gps_latency_s * 1e9);
    if (t_meas > now)
        return reject(e, DBW_EST_REJ_FUTURE, DBW_E_STATE, err, "measurement time after now (s)",
                      ns_to_s(t_meas), ns_to_s(now));
    if (e->fixes_accepted > 0 && t_meas <= e->last_fix_t_ns)
        return reject(e, DBW_EST_REJ_ORDER, DBW_E_STATE, err,
                      "not newer than the last accepted fix (s)", ns_to_s(t_meas),
                      ns_to_s(e->last_fix_t_ns));
    double sig = c->gps_sigma_m * (hdop > 1.0 ? hdop : 1.0);
    double afwd = c->antenna_fwd_m + e->rear_to_guide_m; /* antenna ahead of the rear point */
    double r = sig * sig;

    if (e->hist_len == 0) {
        /* no step yet: the fix becomes the first pose; heading from the compass */
        double th = e->have_compass ? e->theta_rad : 0.0;
        struct dbw_est_hist h = {
            .t_ns = t_meas,
            .x_m = zx - (cos(th) * afwd - sin(th) * c->antenna_left_m),
            .y_m = zy - (sin(th) * afwd + cos(th) * c->antenna_left_m),
            .theta_rad = th,
            .pxx = r,
            .pxy = 0.0,
            .pyy = r,
        };
        push(e, &h);
        e->have_t = true;
        e->step_theta_rad = th;
        e->step_speed_m_s = e->have_speed ? e->speed_m_s : 0.0;
        e->initialised = true;
        e->last_fix_t_ns = t_meas;
        e->fixes_accepted++;
        e->consecutive_rejects = 0;
        e->last_innovation_m = 0.0;
        return DBW_OK;
    }

    /* the newest entry at or before t_meas (age j), interpolated towards the
     * next one when there is one */
    unsigned j = 0;
    while (j < e->hist_len && hist_at(e, j)->t_ns > t_meas)
        j++;
    if (j == e->hist_len)
        return reject(e, DBW_EST_REJ_TOO_OLD, DBW_E_STATE, err,
                      "measurement time before the history (s)", ns_to_s(t_meas),
                      ns_to_s(hist_at(e, e->hist_len - 1)->t_ns));
    const struct dbw_est_hist *h0 = hist_at(e, j);
    struct dbw_est_hist p = *h0;
    if (j > 0) {
        const struct dbw_est_hist *h1 = hist_at(e, j - 1);
        double a = (double)(t_meas - h0->t_ns) / (double)(h1->t_ns - h0->t_ns);
        p.x_m += a * (h1->x_m - h0->x_m);
        p.y_m += a * (h1->y_m - h0->y_m);
        p.theta_rad += a * dbw_est_wrap_pi(h1->theta_rad - h0->theta_rad);
        p.pxx += a * (h1->pxx - h0->pxx);
        p.pxy += a * (h1->pxy - h0->pxy);
        p.pyy += a * (h1->pyy - h0->pyy);
    } else {
        /* after the newest step: extrapolate along the current heading */
        double dt = ns_to_s(t_meas - h0->t_ns);
        p.x_m += e->step_speed_m_s * dt * cos(h0->theta_rad);
        p.y_m += e->step_speed_m_s * dt * sin(h0->theta_rad);
    }
    /* the rear point according to the fix */
    double cth = cos(p.theta_rad), sth = sin(p.theta_rad);
    zx -= cth * afwd - sth * c->antenna_left_m;
    zy -= sth * afwd + cth * c->antenna_left_m;
    double nx = zx - p.x_m, ny = zy - p.y_m;
    e->last_innovation_m = hypot(nx, ny);

    double kxx, kxy, kyx, kyy; /* gain K = P S^-1 */
    double npxx, npxy, npyy;   /* P after the update */
    if (!e->initialised) {
        kxx = kyy = 1.0;
        kxy = kyx = 0.0;
        npxx = npyy = r;
        npxy = 0.0;
    } else {
        double sxx = p.pxx + r, sxy = p.pxy, syy = p.pyy + r;
        double det = sxx * syy - sxy * sxy;
        if (!(det > 0.0) || !isfinite(det))
            return dbw_error_set(err, DBW_E_NUMERIC, "gps update: innovation covariance det %g",
                                 det);
        double ixx = syy / det, ixy = -sxy / det, iyy = sxx / det;
        double d2 = nx * (ixx * nx + ixy * ny) + ny * (ixy * nx + iyy * ny);
        if (d2 > c->gate_sigma * c->gate_sigma)
            return reject(e, DBW_EST_REJ_GATE, DBW_E_RANGE, err,
                          "innovation (m) and Mahalanobis distance", e->last_innovation_m,
                          sqrt(d2));
        kxx = p.pxx * ixx + p.pxy * ixy;
        kxy = p.pxx * ixy + p.pxy * iyy;
        kyx = p.pxy * ixx + p.pyy * ixy;
        kyy = p.pxy * ixy + p.pyy * iyy;
        /* (I - K) P, symmetrised */
        npxx = (1.0 - kxx) * p.pxx - kxy * p.pxy;
        npyy = -kyx * p.pxy + (1.0 - kyy) * p.pyy;
        double a = (1.0 - kxx) * p.pxy - kxy * p.pyy;
        double b = -kyx * p.pxx + (1.0 - kyy) * p.pxy;
        npxy = 0.5 * (a + b);
    }
    double dx = kxx * nx + kxy * ny, dy = kyx * nx + kyy * ny;
    double dpxx = npxx - p.pxx, dpxy = npxy - p.pxy, dpyy = npyy - p.pyy;
    /* shift the poses after the fix (and the newest in any case) */
    unsigned last = j > 0 ? j - 1 : 0;
    for (unsigned k = 0; k <= last; k++) {
        struct dbw_est_hist *h = hist_at(e, k);
        h->x_m += dx;
        h->y_m += dy;
        h->pxx += dpxx;
        h->pxy += dpxy;
        h->pyy += dpyy;
        /* keep P positive semi-definite against rounding */
        if (h->pxx < 0.0)
            h->pxx = 0.0;
        if (h->pyy < 0.0)
            h->pyy = 0.0;
    }
    e->initialised = true;
    e->last_fix_t_ns = t_meas;
    e->fixes_accepted++;
    e->consecutive_rejects = 0;
    return DBW_OK;
}

dbw_status_t dbw_est_step(struct dbw_est *e, dbw_time_ns now, struct dbw_est_out *out,
                          struct dbw_error *err)
{
    if (!e)
        return dbw_error_set(err, DBW_E_INVALID_ARG, "estimator: NULL");
    const struct dbw_est_config *c = &e->cfg;
    double th = e->have_compass ? e->theta_rad : 0.0;
    double v = e->have_speed ? e->speed_m_s : 0.0;
    if (!e->have_t) {
        struct dbw_est_hist h = {.t_ns = now, .theta_rad = th};
        push(e, &h);
        e->have_t = true;
        e->step_theta_rad = th;
        e->step_speed_m_s = v;
    } else if (now > newest(e)->t_ns) {
        struct dbw_est_hist h = *newest(e);
        double dt = ns_to_s(now - h.t_ns);
        double dth = dbw_est_wrap_pi(th - e->step_theta_rad);
        double vm = 0.5 * (v + e->step_speed_m_s);
        double ds = vm * dt;
        /* chord of the arc from the previous heading to the current one */
        double chord = fabs(dth) < 1e-9 ? ds : ds * sin(0.5 * dth) / (0.5 * dth);
        double dir = e->step_theta_rad + 0.5 * dth;
        h.x_m += chord * cos(dir);
        h.y_m += chord * sin(dir);
        h.theta_rad = th;
        h.t_ns = now;
        double ads = fabs(ds);
        add_track_noise(&h, dir, c->dr_along_sigma * c->dr_along_sigma * ads,
                        c->dr_cross_sigma * c->dr_cross_sigma * ads);
        push(e, &h);
        e->step_theta_rad = th;
        e->step_speed_m_s = v;
    }

    const struct dbw_est_hist *h = newest(e);
    double compass_age = e->have_compass ? ns_to_s(now - e->compass_t_ns) : INFINITY;
    double speed_age = e->have_speed ? ns_to_s(now - e->speed_t_ns) : INFINITY;
    double gps_age = e->fixes_accepted ? ns_to_s(now - e->last_fix_t_ns) : INFINITY;
    if (compass_age < 0.0)
        compass_age = 0.0;
    if (speed_age < 0.0)
        speed_age = 0.0;
    if (gps_age < 0.0)
        gps_age = 0.0;
    bool compass_stale = !(compass_age <= c->compass_timeout_s);
    bool speed_stale = !(speed_age <= c->speed_timeout_s);
    bool gps_lost = e->initialised && !(gps_age <= c->gps_timeout_s);
    if (out) {
        out->t_ns = h->t_ns;
        out->x_m = h->x_m + e->rear_to_guide_m * cos(h->theta_rad);
        out->y_m = h->y_m + e->rear_to_guide_m * sin(h->theta_rad);
        out->theta_rad = h->theta_rad;
        out->speed_m_s = v;
        out->yaw_rate_rad_s = e->have_yaw_rate ? e->yaw_rate_rad_s : 0.0;
        out->pxx = h->pxx;
        out->pxy = h->pxy;
        out->pyy = h->pyy;
        double tr = 0.5 * (h->pxx + h->pyy);
        double dd = 0.5 * (h->pxx - h->pyy);
        double lmax = tr + sqrt(dd * dd + h->pxy * h->pxy);
        out->pos_sigma_m = sqrt(lmax > 0.0 ? lmax : 0.0);
        out->gps_age_s = gps_age;
        out->compass_age_s = compass_age;
        out->speed_age_s = speed_age;
        out->initialised = e->initialised;
        out->dead_reckoning = !(gps_age <= c->gps_latency_s + 1.5 * c->gps_period_s);
        out->compass_stale = compass_stale;
        out->speed_stale = speed_stale;
        out->gps_lost = gps_lost;
        out->fixes_accepted = e->fixes_accepted;
        memcpy(out->rejected, e->rejected, sizeof out->rejected);
        out->consecutive_rejects = e->consecutive_rejects;
    }
    if (!e->have_compass)
        return dbw_error_set(err, DBW_E_TIMEOUT, "no compass reading yet");
    if (compass_stale)
        return dbw_error_set(err, DBW_E_TIMEOUT, "compass stale for %.3f s (timeout %g s)",
                             compass_age, c->compass_timeout_s);
    if (!e->have_speed)
        return dbw_error_set(err, DBW_E_TIMEOUT, "no wheel speed reading yet");
    if (speed_stale)
        return dbw_error_set(err, DBW_E_TIMEOUT, "wheel speed stale for %.3f s (timeout %g s)",
                             speed_age, c->speed_timeout_s);
    if (!e->initialised)
        return dbw_error_set(err, DBW_E_STATE, "no accepted gps fix yet (%u rejected in a row)",
                             e->consecutive_rejects);
    if (gps_lost)
        return dbw_error_set(err, DBW_E_TIMEOUT, "gps lost for %.3f s (dead reckoning limit %g s)",
                             gps_age, c->gps_timeout_s);
    return DBW_OK;
}
