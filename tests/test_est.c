/* test_est.c: tau4 dead reckoning, GPS correction, outliers, GPS loss, staleness. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <math.h>
#include <string.h>

#include <cmocka.h>

#include "dbw_test_assert.h"

#include <stdio.h>
#include <stdlib.h>
#include <unistd.h>

#include "config/dbw_cfg.h"
#include "control/ctl.h"
#include "estimation/dbw_est.h"
#include "estimation/dbw_est_cfg.h"
#include "estimation/dbw_est_geo.h"

#define MS DBW_NS_PER_MS
#define LAT0 (-27.6)
#define LON0 (-48.52)
#define PERIOD_NS (10 * MS)
#define GPS_EVERY 20 /* steps: 5 Hz */
#define LATENCY_NS (100 * MS)

/* A vehicle on a straight line (radius 0) or a circle, with exact or biased
 * sensors, fed to the estimator at a 10 ms tau4 period. */
struct sim {
    struct dbw_est est;
    struct dbw_est_geo_datum datum;
    double v_m_s, radius_m, th0_rad, x0_m, y0_m;
    double compass_err_deg;
    double antenna_fwd_m;
    double ell_m; /* rear axle to guiding point */
    dbw_time_ns t0;
    long lat_steps;     /* fix latency in steps */
    long every;         /* steps between fixes */
    long k;             /* next step index */
    bool gps;           /* fixes are sent */
    double fix_dx_m;    /* error added to the next fix (once) */
    double fix_noise_m; /* Gaussian noise per axis on every fix */
    double compass_noise_deg;
    uint64_t rng;
    dbw_status_t last_fix_status;
    struct dbw_error last_fix_err;
};

/* Deterministic standard normal (LCG + Box-Muller). */
static double gauss(struct sim *s)
{
    double u[2];
    for (int i = 0; i < 2; i++) {
        s->rng = s->rng * 6364136223846793005ULL + 1442695040888963407ULL;
        u[i] = ((double)(s->rng >> 11) + 0.5) / 9007199254740992.0;
    }
    return sqrt(-2.0 * log(u[0])) * cos(2.0 * M_PI * u[1]);
}

static void truth(const struct sim *s, dbw_time_ns t, double *x, double *y, double *th)
{
    double ts = (double)(t - s->t0) / 1e9;
    if (s->radius_m == 0.0) {
        *th = s->th0_rad;
        *x = s->x0_m + s->v_m_s * ts * cos(s->th0_rad);
        *y = s->y0_m + s->v_m_s * ts * sin(s->th0_rad);
    } else {
        double w = s->v_m_s / s->radius_m;
        *th = s->th0_rad + w * ts;
        *x = s->x0_m + s->radius_m * (sin(*th) - sin(s->th0_rad));
        *y = s->y0_m - s->radius_m * (cos(*th) - cos(s->th0_rad));
    }
}

/* The guiding point, ell ahead of the rear point along the heading. */
static void guide(const struct sim *s, dbw_time_ns t, double *x, double *y, double *th)
{
    truth(s, t, x, y, th);
    *x += s->ell_m * cos(*th);
    *y += s->ell_m * sin(*th);
}

static void sim_init(struct sim *s, struct dbw_est_config *cfg, double v, double radius,
                     double compass_deg)
{
    memset(s, 0, sizeof *s);
    s->v_m_s = v;
    s->radius_m = radius;
    s->th0_rad = dbw_est_compass_to_theta(compass_deg);
    s->x0_m = 12.0;
    s->y0_m = -7.0;
    s->t0 = 1000 * MS;
    s->lat_steps = LATENCY_NS / PERIOD_NS;
    s->every = GPS_EVERY;
    s->gps = true;
    s->antenna_fwd_m = cfg->antenna_fwd_m;
    s->ell_m = 1.6;
    assert_status(dbw_est_geo_datum(&s->datum, LAT0, LON0, 0.0, NULL), DBW_OK);
    struct dbw_error e;
    if (dbw_est_init(&s->est, cfg, s->ell_m, &e) != DBW_OK)
        fail_msg("%s", e.msg);
}

static void config(struct dbw_est_config *c)
{
    dbw_est_config_default(c);
    c->datum_lat_deg = LAT0;
    c->datum_lon_deg = LON0;
    c->period_s = 0.01;
    c->gps_period_s = 0.2;
    c->gps_latency_s = 0.1;
    c->gps_timeout_s = 2.0;
}

static struct dbw_est_gps_fix make_fix(struct sim *s, dbw_time_ns t_meas)
{
    double x, y, th, lat, lon;
    guide(s, t_meas, &x, &y, &th);
    x += s->antenna_fwd_m * cos(th) + s->fix_dx_m;
    y += s->antenna_fwd_m * sin(th);
    if (s->fix_noise_m > 0.0) {
        x += s->fix_noise_m * gauss(s);
        y += s->fix_noise_m * gauss(s);
    }
    s->fix_dx_m = 0.0;
    assert_status(dbw_est_geo_from_local(&s->datum, x, y, &lat, &lon), DBW_OK);
    struct dbw_est_gps_fix f = {lat, lon, 1.0, 1, t_meas + s->lat_steps * PERIOD_NS};
    return f;
}

/* Run n steps; returns the status of the last step, its output in out. */
static dbw_status_t run(struct sim *s, long n, struct dbw_est_out *out, struct dbw_error *err)
{
    dbw_status_t st = DBW_OK;
    for (long i = 0; i < n; i++, s->k++) {
        dbw_time_ns t = s->t0 + s->k * PERIOD_NS;
        double x, y, th;
        truth(s, t, &x, &y, &th);
        double noise = s->compass_noise_deg > 0.0 ? s->compass_noise_deg * gauss(s) : 0.0;
        assert_int_equal(
            dbw_est_compass(&s->est, dbw_est_theta_to_compass(th) + s->compass_err_deg + noise, t),
            DBW_OK);
        assert_status(dbw_est_wheel_speed(&s->est, s->v_m_s, t), DBW_OK);
        st = dbw_est_step(&s->est, t, out, err);
        /* a fix measured LATENCY ago at a 5 Hz grid arrives now */
        long km = s->k - s->lat_steps;
        if (s->gps && km >= 0 && km % s->every == 0) {
            struct dbw_est_gps_fix f = make_fix(s, s->t0 + km * PERIOD_NS);
            s->last_fix_status = dbw_est_gps(&s->est, &f, t, &s->last_fix_err);
            st = dbw_est_step(&s->est, t, out, err); /* same time: no integration */
        }
    }
    return st;
}

static double pos_err(const struct sim *s, const struct dbw_est_out *o)
{
    double x, y, th;
    guide(s, o->t_ns, &x, &y, &th);
    return hypot(o->x_m - x, o->y_m - y);
}

static void dead_reckoning_straight_line_exact(void **state)
{
    (void)state;
    struct dbw_est_config c;
    config(&c);
    c.gps_timeout_s = 30.0;
    struct sim s;
    sim_init(&s, &c, 2.0, 0.0, 30.0);
    struct dbw_est_out o;
    struct dbw_error e;
    run(&s, 11, &o, &e); /* the first fix (measured at t0) initialises */
    assert_true(o.initialised);
    s.gps = false;
    assert_status_err(run(&s, 2000, &o, &e), DBW_OK, &e); /* 20 s, 40 m */
    assert_true(o.dead_reckoning);
    double x, y, th;
    guide(&s, o.t_ns, &x, &y, &th);
    if (!(pos_err(&s, &o) < 1e-9))
        fail_msg("straight line: error %.3g m", pos_err(&s, &o));
    assert_near_lt(o.theta_rad, dbw_est_compass_to_theta(30.0), 1e-12);
    assert_near_lt(o.speed_m_s, 2.0, 1e-12);
    assert_near_lt(o.yaw_rate_rad_s, 0.0, 1e-9);
    /* uncertainty grew with the distance since the fix: R (0.5^2 per axis),
     * then cross 0.1^2 and along 0.05^2 per metre */
    double dist = 2.0 * (double)(o.t_ns - s.t0) / 1e9;
    double tr = o.pxx + o.pyy;
    if (!(fabs(tr - (2 * 0.25 + (0.01 + 0.0025) * dist)) < 1e-9))
        fail_msg("trace P %.9f after %.2f m", tr, dist);
}

static void dead_reckoning_circle_exact(void **state)
{
    (void)state;
    struct dbw_est_config c;
    config(&c);
    c.gps_timeout_s = 60.0;
    struct sim s;
    sim_init(&s, &c, 1.5, 6.0, 200.0);
    struct dbw_est_out o;
    struct dbw_error e;
    run(&s, 11, &o, &e);
    s.gps = false;
    /* 40 s at 1.5 m/s on R = 6 m: 1.6 turns, through the +-pi wrap */
    for (int lap = 0; lap < 8; lap++) {
        assert_status_err(run(&s, 500, &o, &e), DBW_OK, &e);
        if (!(pos_err(&s, &o) < 1e-8))
            fail_msg("circle after %d s: error %.3g m", 5 * (lap + 1), pos_err(&s, &o));
    }
    if (!(fabs(o.yaw_rate_rad_s - 1.5 / 6.0) < 1e-9))
        fail_msg("yaw rate %.12f want %.12f", o.yaw_rate_rad_s, 0.25);
}

static void guiding_point_matches_kinematic_model(void **state)
{
    (void)state;
    /* the control library's model (1): the guiding point moves along
     * theta + delta at vf; the rear wheels read vf cos(delta). Dead reckoning
     * the rear point and publishing the point L ahead reproduces it exactly. */
    struct ctl_vehicle_params p;
    memset(&p, 0, sizeof p);
    p.cg_to_front_m = 0.9;
    p.cg_to_rear_m = 0.7;
    p.kin_length_m = 1.6;
    struct dbw_est_config c;
    config(&c);
    c.gps_timeout_s = 30.0;
    struct dbw_est est;
    struct dbw_error e;
    assert_status_err(dbw_est_init(&est, &c, p.kin_length_m, &e), DBW_OK, &e);
    struct dbw_est_geo_datum d;
    assert_status(dbw_est_geo_datum(&d, LAT0, LON0, 0.0, NULL), DBW_OK);
    struct ctl_pose f = {3.0, 4.0, 0.3};
    const double vf = 2.0, delta = 0.2, dt = 0.01;
    dbw_time_ns t = 0;
    struct dbw_est_out o;
    for (int k = 0; k <= 2000; k++) {
        t = (dbw_time_ns)k * PERIOD_NS;
        dbw_est_compass(&est, dbw_est_theta_to_compass(f.theta_rad), t);
        dbw_est_wheel_speed(&est, vf * cos(delta), t);
        dbw_status_t st = dbw_est_step(&est, t, &o, &e);
        if (k == 0) {
            double lat, lon;
            assert_status(dbw_est_geo_from_local(&d, f.x_m, f.y_m, &lat, &lon), DBW_OK);
            struct dbw_est_gps_fix fix = {lat, lon, 1.0, 1, t + LATENCY_NS};
            assert_status_err(dbw_est_gps(&est, &fix, t + LATENCY_NS, &e), DBW_OK, &e);
        } else {
            assert_status(st, DBW_OK);
            if (!(hypot(o.x_m - f.x_m, o.y_m - f.y_m) < 1e-6))
                fail_msg("step %d: estimate (%.6f, %.6f), model (%.6f, %.6f)", k, o.x_m, o.y_m,
                         f.x_m, f.y_m);
        }
        ctl_kin_step(&p, &f, vf, delta, dt, &f);
    }
    /* 20 s at 2 m/s on a radius L / tan(delta) = 7.9 m: several laps */
    assert_near_lt(o.yaw_rate_rad_s, vf * sin(delta) / p.kin_length_m, 1e-9);
}

static void gps_fixes_with_latency_keep_exact_pose(void **state)
{
    (void)state;
    /* exact sensors, exact fixes of an antenna 0.8 m ahead, 0.1 s late, at
     * 2 m/s (0.2 m of travel): history matching makes every innovation 0 */
    struct dbw_est_config c;
    config(&c);
    c.antenna_fwd_m = 0.8;
    struct sim s;
    sim_init(&s, &c, 2.0, 8.0, 10.0);
    struct dbw_est_out o;
    struct dbw_error e;
    for (int i = 0; i < 10; i++) {
        assert_status_err(run(&s, 100, &o, &e), DBW_OK, &e);
        assert_status(s.last_fix_status, DBW_OK);
        if (!(s.est.last_innovation_m < 1e-6))
            fail_msg("innovation %.3g m", s.est.last_innovation_m);
        assert_true(pos_err(&s, &o) < 1e-6);
    }
    assert_int_equal(o.fixes_accepted, 50);
    assert_false(o.dead_reckoning);
    assert_true(o.gps_age_s <= 0.1 + 0.2 + 1e-9);

    /* the same without compensation: the latest pose is 0.2 m ahead of a
     * fix measured 0.1 s ago (what a latency-blind filter would compare) */
    double x, y, th, xm, ym;
    guide(&s, o.t_ns, &x, &y, &th);
    guide(&s, o.t_ns - LATENCY_NS, &xm, &ym, &th);
    assert_true(hypot(x - xm, y - ym) > 0.19);
}

static void late_fix_shifts_every_later_pose(void **state)
{
    (void)state;
    /* latency 0.25 s > fix interval 0.1 s: each fix arrives after the next
     * one was measured, so a correction must move the stored poses after its
     * measurement time too, or the next fix is compared with a stale pose */
    struct dbw_est_config c;
    config(&c);
    c.gps_latency_s = 0.25;
    c.gps_period_s = 0.1;
    struct sim s;
    sim_init(&s, &c, 1.0, 0.0, 120.0);
    s.lat_steps = 25;
    s.every = 10;
    struct dbw_est_out o;
    struct dbw_error e;
    assert_status_err(run(&s, 400, &o, &e), DBW_OK, &e);
    /* one fix 1 m east of the truth, the following ones exact */
    long to_fix = (s.every - (s.k - s.lat_steps) % s.every) % s.every + 1;
    s.fix_dx_m = 1.0;
    run(&s, to_fix, &o, &e);
    assert_status(s.last_fix_status, DBW_OK);
    double x, y, th;
    guide(&s, o.t_ns, &x, &y, &th);
    double shift = hypot(o.x_m - x, o.y_m - y);
    print_message("# a 1 m fix error moves the pose %.3f m\n", shift);
    assert_true(shift > 0.01 && shift < 1.0);
    /* the next fix was measured 0.15 s before the correction arrived: it sees
     * the same shift in the pose at its time */
    run(&s, s.every, &o, &e);
    assert_status(s.last_fix_status, DBW_OK);
    if (!(fabs(s.est.last_innovation_m - shift) < 1e-3))
        fail_msg("next innovation %.6f m, shift of the pose %.6f m", s.est.last_innovation_m,
                 shift);
}

static void gps_corrects_integrated_drift(void **state)
{
    (void)state;
    struct dbw_est_config c;
    config(&c);
    c.gps_timeout_s = 60.0;
    /* the compass reads 3 deg off: pure dead reckoning drifts sideways */
    struct sim a, b;
    sim_init(&a, &c, 1.0, 0.0, 75.0);
    sim_init(&b, &c, 1.0, 0.0, 75.0);
    a.compass_err_deg = b.compass_err_deg = 3.0;
    struct dbw_est_out oa, ob;
    struct dbw_error e;
    run(&a, 11, &oa, &e);
    a.gps = false;
    run(&a, 3000, &oa, &e); /* 30 s without GPS */
    run(&b, 3011, &ob, &e); /* 30 s with 5 Hz GPS */
    double drift = pos_err(&a, &oa), corrected = pos_err(&b, &ob);
    print_message("# 3 deg compass error over 30 m: dead reckoning %.3f m, with GPS %.3f m\n",
                  drift, corrected);
    double dist = (double)(oa.t_ns - a.t0) / 1e9;
    assert_near_lt(drift, dist * 2.0 * sin(1.5 * M_PI / 180.0), 1e-6);
    assert_true(corrected < 0.3);
    assert_true(corrected < drift / 5.0);

    /* one fix after the drift pulls the pose back by the Kalman gain */
    a.gps = true;
    double before = drift;
    run(&a, 20, &oa, &e);
    assert_status(a.last_fix_status, DBW_OK);
    double after = pos_err(&a, &oa);
    print_message("# one fix after the drift: %.3f m -> %.3f m\n", before, after);
    assert_true(after < 0.7 * before);
}

static void noisy_fixes_filtered_without_false_rejections(void **state)
{
    (void)state;
    /* fixes with 0.5 m noise per axis (the configured sigma), compass noise
     * 0.5 deg and a 1 deg bias, 10 Hz GPS, 1 m/s on a 10 m circle for 120 s */
    struct dbw_est_config c;
    config(&c);
    c.gps_period_s = 0.1;
    struct sim s;
    sim_init(&s, &c, 1.0, 10.0, 0.0);
    s.every = 10;
    s.fix_noise_m = 0.5;
    s.compass_noise_deg = 0.5;
    s.compass_err_deg = 1.0;
    s.rng = 12345;
    struct dbw_est_out o;
    struct dbw_error e;
    assert_status_err(run(&s, 500, &o, &e), DBW_OK, &e); /* settle */
    double sum2 = 0.0, max = 0.0;
    long n = 0;
    for (int i = 0; i < 12000; i++) {
        assert_status_err(run(&s, 1, &o, &e), DBW_OK, &e);
        double err = pos_err(&s, &o);
        sum2 += err * err;
        max = fmax(max, err);
        n++;
    }
    double rms = sqrt(sum2 / (double)n);
    double raw_rms = 0.5 * sqrt(2.0); /* of a fix, 2-D */
    print_message("# noisy GPS (0.5 m/axis, raw 2-D RMS %.3f m): estimate RMS %.3f m, max %.3f m, "
                  "%u accepted, %u gated\n",
                  raw_rms, rms, max, o.fixes_accepted, o.rejected[DBW_EST_REJ_GATE]);
    assert_true(rms < 0.5 * raw_rms);
    assert_int_equal(o.rejected[DBW_EST_REJ_GATE], 0);
}

static void outlier_fix_rejected_and_counted(void **state)
{
    (void)state;
    struct dbw_est_config c;
    config(&c);
    struct sim s;
    sim_init(&s, &c, 1.0, 0.0, 0.0);
    struct dbw_est_out o;
    struct dbw_error e;
    run(&s, 200, &o, &e);
    assert_status(s.last_fix_status, DBW_OK);
    uint32_t acc = o.fixes_accepted;

    /* the next fix is 15 m off (multipath): gated out, pose untouched */
    s.fix_dx_m = 15.0;
    long to_fix = (s.every - (s.k - s.lat_steps) % s.every) % s.every + 1;
    run(&s, to_fix, &o, &e);
    assert_status(s.last_fix_status, DBW_E_RANGE);
    assert_non_null(strstr(s.last_fix_err.msg, "gps fix rejected (gate)"));
    assert_int_equal(s.est.rejected[DBW_EST_REJ_GATE], 1);
    assert_int_equal(o.rejected[DBW_EST_REJ_GATE], 1);
    assert_int_equal(o.consecutive_rejects, 1);
    assert_int_equal(o.fixes_accepted, acc);
    assert_true(pos_err(&s, &o) < 1e-6);
    assert_near_lt(s.est.last_innovation_m, 15.0, 1e-6);

    /* the following good fixes are accepted again */
    run(&s, GPS_EVERY, &o, &e);
    assert_status(s.last_fix_status, DBW_OK);
    assert_int_equal(o.consecutive_rejects, 0);
    assert_int_equal(o.rejected[DBW_EST_REJ_GATE], 1);

    /* a 1 m error is within the gate and pulls the pose partly */
    s.fix_dx_m = 1.0;
    run(&s, GPS_EVERY, &o, &e);
    assert_status(s.last_fix_status, DBW_OK);
    double x, y, th;
    guide(&s, o.t_ns, &x, &y, &th);
    assert_true(o.x_m - x > 0.0 && o.x_m - x < 1.0);
}

static void other_rejections_counted(void **state)
{
    (void)state;
    struct dbw_est_config c;
    config(&c);
    c.gps_hdop_max = 4.0;
    struct sim s;
    sim_init(&s, &c, 1.0, 0.0, 0.0);
    struct dbw_est_out o;
    struct dbw_error e;
    run(&s, 100, &o, &e);
    dbw_time_ns now = s.t0 + (s.k - 1) * PERIOD_NS;
    struct dbw_est_gps_fix f = make_fix(&s, now - LATENCY_NS);
    struct dbw_est_gps_fix g = f;

    g.quality = 0;
    assert_status_err(dbw_est_gps(&s.est, &g, now, &e), DBW_E_RANGE, &e);
    assert_int_equal(s.est.rejected[DBW_EST_REJ_NO_FIX], 1);
    g = f;
    g.hdop = 6.0;
    assert_status_err(dbw_est_gps(&s.est, &g, now, &e), DBW_E_RANGE, &e);
    assert_int_equal(s.est.rejected[DBW_EST_REJ_HDOP], 1);
    g = f;
    g.lat_deg = NAN;
    assert_status_err(dbw_est_gps(&s.est, &g, now, &e), DBW_E_RANGE, &e);
    assert_int_equal(s.est.rejected[DBW_EST_REJ_INVALID], 1);
    g = f;
    g.t_rx_ns = now + 200 * MS;
    assert_status_err(dbw_est_gps(&s.est, &g, now, &e), DBW_E_STATE, &e);
    assert_int_equal(s.est.rejected[DBW_EST_REJ_FUTURE], 1);
    g = f;
    g.t_rx_ns = s.t0 - 5000 * MS;
    assert_status_err(dbw_est_gps(&s.est, &g, now, &e), DBW_E_STATE, &e);
    /* older than the last accepted fix: order (checked before the history) */
    assert_int_equal(s.est.rejected[DBW_EST_REJ_ORDER], 1);
    /* the good one, then the same again */
    assert_status_err(dbw_est_gps(&s.est, &f, now, &e), DBW_OK, &e);
    assert_status_err(dbw_est_gps(&s.est, &f, now, &e), DBW_E_STATE, &e);
    assert_int_equal(s.est.rejected[DBW_EST_REJ_ORDER], 2);
    assert_non_null(strstr(e.msg, "(order)"));
    for (int r = 0; r < DBW_EST_REJ_COUNT; r++)
        assert_string_not_equal(dbw_est_reject_name((enum dbw_est_reject)r), "unknown-reject");

    /* older than the history (256 steps = 2.56 s) before any accepted fix */
    struct sim t;
    sim_init(&t, &c, 1.0, 0.0, 0.0);
    t.gps = false;
    run(&t, 400, &o, &e);
    now = t.t0 + (t.k - 1) * PERIOD_NS;
    f = make_fix(&t, now - 3000 * MS);
    f.t_rx_ns = now - 3000 * MS + LATENCY_NS;
    assert_status_err(dbw_est_gps(&t.est, &f, now, &e), DBW_E_STATE, &e);
    assert_int_equal(t.est.rejected[DBW_EST_REJ_TOO_OLD], 1);
    assert_false(t.est.initialised);
}

static void gps_loss_dead_reckons_then_times_out(void **state)
{
    (void)state;
    struct dbw_est_config c;
    config(&c);
    struct sim s;
    sim_init(&s, &c, 1.0, 10.0, 45.0);
    struct dbw_est_out o;
    struct dbw_error e;
    assert_status_err(run(&s, 300, &o, &e), DBW_OK, &e);
    assert_false(o.dead_reckoning);
    s.gps = false;
    dbw_status_t st = DBW_OK;
    long n = 0;
    bool saw_dr = false;
    while ((st = run(&s, 1, &o, &e)) == DBW_OK && n < 1000) {
        n++;
        saw_dr |= o.dead_reckoning;
        assert_true(o.gps_age_s <= 2.0);
        assert_true(pos_err(&s, &o) < 1e-6); /* exact inputs: dead reckoning is exact */
    }
    assert_true(saw_dr);
    assert_status(st, DBW_E_TIMEOUT);
    assert_true(o.gps_lost);
    assert_true(o.gps_age_s > 2.0 && o.gps_age_s <= 2.0 + 0.01 + 1e-9);
    assert_non_null(strstr(e.msg, "gps lost for 2.0"));
    print_message("# %s (after %ld steps of dead reckoning)\n", e.msg, n);
    /* fixes again: recovered */
    s.gps = true;
    run(&s, 40, &o, &e);
    assert_status_err(run(&s, 1, &o, &e), DBW_OK, &e);
    assert_false(o.gps_lost);
}

static void stale_inputs_reported(void **state)
{
    (void)state;
    struct dbw_est_config c;
    config(&c);
    struct dbw_est est;
    struct dbw_est_out o;
    struct dbw_error e;
    assert_status_err(dbw_est_init(&est, &c, 1.6, &e), DBW_OK, &e);
    dbw_time_ns t = 5000 * MS;
    assert_status_err(dbw_est_step(&est, t, &o, &e), DBW_E_TIMEOUT, &e);
    assert_string_equal(e.msg, "no compass reading yet");
    assert_status(dbw_est_compass(&est, 90.0, t), DBW_OK);
    assert_status_err(dbw_est_step(&est, t, &o, &e), DBW_E_TIMEOUT, &e);
    assert_string_equal(e.msg, "no wheel speed reading yet");
    assert_status(dbw_est_wheel_speed(&est, 1.0, t), DBW_OK);
    assert_status_err(dbw_est_step(&est, t, &o, &e), DBW_E_STATE, &e);
    assert_non_null(strstr(e.msg, "no accepted gps fix yet"));
    assert_false(o.initialised);
    assert_status(dbw_est_compass(&est, NAN, t), DBW_E_INVALID_ARG);
    assert_status(dbw_est_wheel_speed(&est, INFINITY, t), DBW_E_INVALID_ARG);

    /* initialise, then let the compass go quiet while the speed keeps coming */
    struct sim s;
    sim_init(&s, &c, 1.0, 0.0, 90.0);
    assert_status_err(run(&s, 100, &o, &e), DBW_OK, &e);
    dbw_time_ns last_compass = s.est.compass_t_ns;
    dbw_status_t st = DBW_OK;
    for (int i = 1; i <= 40 && st == DBW_OK; i++) {
        t = last_compass + i * PERIOD_NS;
        dbw_est_wheel_speed(&s.est, 1.0, t);
        st = dbw_est_step(&s.est, t, &o, &e);
    }
    assert_status(st, DBW_E_TIMEOUT);
    assert_true(o.compass_stale && !o.speed_stale);
    assert_true(o.compass_age_s > 0.3 && o.compass_age_s <= 0.31 + 1e-9);
    assert_non_null(strstr(e.msg, "compass stale for 0.31"));

    /* and the wheel speed */
    sim_init(&s, &c, 1.0, 0.0, 90.0);
    assert_status_err(run(&s, 100, &o, &e), DBW_OK, &e);
    dbw_time_ns last_speed = s.est.speed_t_ns;
    st = DBW_OK;
    for (int i = 1; i <= 40 && st == DBW_OK; i++) {
        t = last_speed + i * PERIOD_NS;
        dbw_est_compass(&s.est, 0.0, t);
        st = dbw_est_step(&s.est, t, &o, &e);
    }
    assert_status(st, DBW_E_TIMEOUT);
    assert_true(o.speed_stale && !o.compass_stale);
    assert_non_null(strstr(e.msg, "wheel speed stale for 0.31"));
}

static void config_checked(void **state)
{
    (void)state;
    struct dbw_est_config c;
    struct dbw_est est;
    struct dbw_error e;
    config(&c);
    c.gps_latency_s = 3.0; /* more than 256 steps of 10 ms */
    assert_status_err(dbw_est_init(&est, &c, 1.6, &e), DBW_E_RANGE, &e);
    assert_non_null(strstr(e.msg, "history"));
    config(&c);
    c.gps_sigma_m = NAN;
    assert_status_err(dbw_est_init(&est, &c, 1.6, &e), DBW_E_RANGE, &e);
    assert_non_null(strstr(e.msg, "gps_sigma_m"));
    config(&c);
    c.datum_lat_deg = 91.0;
    assert_status_err(dbw_est_init(&est, &c, 1.6, &e), DBW_E_RANGE, &e);
    config(&c);
    c.period_s = 0.05; /* 12.7 s of history at 50 ms */
    c.gps_latency_s = 3.0;
    assert_status_err(dbw_est_init(&est, &c, 1.6, &e), DBW_OK, &e);
    assert_status_err(dbw_est_init(&est, &c, -0.1, &e), DBW_E_RANGE, &e);
    assert_non_null(strstr(e.msg, "rear_to_guide_m"));
    assert_status_err(dbw_est_init(&est, &c, NAN, &e), DBW_E_RANGE, &e);
}

static void estimation_keys_match_defaults(void **state)
{
    (void)state;
    char path[] = "/tmp/test_est_cfg.XXXXXX";
    int fd = mkstemp(path);
    assert_true(fd >= 0);
    FILE *f = fdopen(fd, "w");
    fputs("[estimation]\ndatum_lat_deg = -27.6\ndatum_lon_deg = -48.52\n", f);
    fclose(f);
    const struct dbw_cfg_schema *s = dbw_est_cfg_schema();
    struct dbw_error e;
    assert_status_err(dbw_cfg_schema_check(s, &e), DBW_OK, &e);
    struct dbw_est_config got, want;
    memset(&got, 0, sizeof got);
    if (dbw_cfg_load(path, s, &got, &e) != DBW_OK)
        fail_msg("%s", e.msg);
    dbw_est_config_default(&want);
    want.datum_lat_deg = -27.6;
    want.datum_lon_deg = -48.52;
    assert_memory_equal(&got, &want, sizeof got);
    /* every field has a key */
    assert_int_equal(s->n_keys, 20);
    /* the cross-key check runs: a latency the history cannot hold */
    struct dbw_est_config before = got;
    assert_status_err(dbw_cfg_apply_set("estimation.gps_latency_s=4", s, &got, &e), DBW_E_RANGE,
                      &e);
    assert_non_null(strstr(e.msg, "--set estimation.gps_latency_s: estimator: gps_latency_s"));
    assert_memory_equal(&got, &before, sizeof got);
    unlink(path);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(dead_reckoning_straight_line_exact),
        cmocka_unit_test(dead_reckoning_circle_exact),
        cmocka_unit_test(guiding_point_matches_kinematic_model),
        cmocka_unit_test(gps_fixes_with_latency_keep_exact_pose),
        cmocka_unit_test(late_fix_shifts_every_later_pose),
        cmocka_unit_test(gps_corrects_integrated_drift),
        cmocka_unit_test(noisy_fixes_filtered_without_false_rejections),
        cmocka_unit_test(outlier_fix_rejected_and_counted),
        cmocka_unit_test(other_rejections_counted),
        cmocka_unit_test(gps_loss_dead_reckons_then_times_out),
        cmocka_unit_test(stale_inputs_reported),
        cmocka_unit_test(config_checked),
        cmocka_unit_test(estimation_keys_match_defaults),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
