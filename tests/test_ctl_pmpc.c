/* test_ctl_pmpc.c: the path-frame predictive controller (controller = mpc):
 * its prediction model against the nonlinear model (1) with the steering
 * drive, the step against NLopt on the same nonlinear discrete model, the
 * drive's limits in closed loop with ctl_plant, the curvature feedforward at
 * steady state on a circle, convergence from large initial errors, bad
 * config and input refused, no allocation in the step. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>
#include <math.h>
#include <stdio.h>

#include <cmocka.h>

#include "dbw_test_assert.h"
#include <nlopt.h>

#include "control/ctl.h"
#include "ctl_alloc_count.h"
#include "ctl_test_support.h"

#define PI 3.14159265358979323846

static struct ctl_vehicle_params veh;

static int setup(void **state)
{
    (void)state;
    return ctl_test_load_minibaja(&veh);
}

/* ---- paths ---------------------------------------------------------------- */

static struct ctl_waypoint wp[4000];

/* straight line along +x from x0 to x1, 0.25 m spacing */
static struct ctl_path *straight_path(double x0, double x1)
{
    size_t n = 0;
    for (double x = x0; x <= x1 + 1e-9; x += 0.25)
        wp[n++] = (struct ctl_waypoint){x, 0.0, 0.0};
    struct ctl_path *p = NULL;
    assert_status(ctl_path_create(wp, n, 0, NULL, &p, NULL), DBW_OK);
    return p;
}

/* counter-clockwise circle of radius r from the origin heading +x, centre
 * (0, r), over `turns` turns */
static struct ctl_path *circle_path(double r, double turns)
{
    size_t n = 0;
    int k = (int)ceil(2 * PI * r * turns / 0.2);
    for (int i = 0; i <= k; i++) {
        double a = -PI / 2 + 2 * PI * turns * i / k;
        wp[n++] = (struct ctl_waypoint){r * cos(a), r + r * sin(a), 0.0};
    }
    struct ctl_path *p = NULL;
    assert_status(ctl_path_create(wp, n, 0, NULL, &p, NULL), DBW_OK);
    return p;
}

/* straight 10 m, left half circle of radius r (near the 3.34 m minimum of the
 * front axle), straight 15 m back */
static struct ctl_path *hairpin_path(double r)
{
    size_t n = 0;
    for (double x = -5.0; x < 10.0; x += 0.25)
        wp[n++] = (struct ctl_waypoint){x, 0.0, 0.0};
    int k = (int)ceil(PI * r / 0.2);
    for (int i = 0; i <= k; i++) {
        double a = -PI / 2 + PI * i / k;
        wp[n++] = (struct ctl_waypoint){10.0 + r * cos(a), r + r * sin(a), 0.0};
    }
    for (double x = 9.75; x > -5.0; x -= 0.25)
        wp[n++] = (struct ctl_waypoint){x, 2 * r, 0.0};
    struct ctl_path *p = NULL;
    assert_status(ctl_path_create(wp, n, 0, NULL, &p, NULL), DBW_OK);
    return p;
}

static struct ctl_pmpc_config base_config(double period_s)
{
    struct ctl_pmpc_config c;
    ctl_pmpc_config_default(&c, &veh, period_s);
    return c;
}

/* ---- model ----------------------------------------------------------------- */

/* World model (1) with the drive's lag (exact first-order response of the
 * steering to a command held over T), integrated in 400 sub-steps per T by
 * ctl_kin_step (exact arcs): the reference the path-frame model must match. */
static void world_step(const struct ctl_vehicle_params *p, struct ctl_pose *s, double *d, double v,
                       double u, double T)
{
    const int n = 400;
    const double h = T / n;
    for (int i = 0; i < n; i++) {
        double t_mid = (i + 0.5) * h, t0 = i * h;
        double dm = u + (*d - u) * exp(-(t_mid - t0) / p->steer_lag_s);
        ctl_kin_step(p, s, v, dm, h, s);
        *d = u + (*d - u) * exp(-h / p->steer_lag_s);
    }
}

/* worst differences between the path-frame model and the world model over
 * 2 s at sample T (kappa = 0 for R = INFINITY) */
static void model_vs_world(double R, double T, double worst[3])
{
    const double v = 2.5, L = veh.kin_length_m, lag = veh.steer_lag_s;
    const double kap = isinf(R) ? 0.0 : 1.0 / R;
    /* 0.2 m left of the path (inside the circle centred (0, R)), 0.05 rad
     * off, steering at 0.03 */
    double x[3] = {0.2, 0.05, 0.03};
    struct ctl_pose w = {0.0, 0.2, 0.05};
    double d = 0.03;
    worst[0] = worst[1] = worst[2] = 0.0;
    const int n = (int)lround(2.0 / T);
    for (int j = 0; j < n; j++) {
        double u = asin(L * kap) + 0.05 * sin(0.7 * j * T / 0.1); /* a varying command */
        double xn[3];
        ctl_pmpc_model_step(L, lag, v, kap, T, x, u, xn);
        memcpy(x, xn, sizeof x);
        world_step(&veh, &w, &d, v, u, T);
        double ey, ep;
        if (isinf(R)) {
            ey = w.y_m;
            ep = w.theta_rad;
        } else {
            double rx = w.x_m, ry = w.y_m - R;
            ey = R - hypot(rx, ry);
            ep = w.theta_rad - (atan2(ry, rx) + PI / 2);
            ep = atan2(sin(ep), cos(ep));
        }
        worst[0] = fmax(worst[0], fabs(x[0] - ey));
        worst[1] = fmax(worst[1], fabs(x[1] - ep));
        worst[2] = fmax(worst[2], fabs(x[2] - d));
    }
}

static void prediction_model_matches_nonlinear_model_1_with_the_drive_for_small_errors(void **state)
{
    (void)state;
    const double radii[2] = {INFINITY, 8.0};
    for (int c = 0; c < 2; c++) {
        double w1[3], w2[3];
        model_vs_world(radii[c], 0.1, w1);
        model_vs_world(radii[c], 0.05, w2);
        print_message("# R = %g over 5 m: T = 0.1 s: |e_y| %.2e m, |e_psi| %.2e rad, |d_a| %.1e; "
                      "T = 0.05 s: %.2e m, %.2e rad\n",
                      radii[c], w1[0], w1[1], w1[2], w2[0], w2[1]);
        /* millimetres over 5 m of travel at the controller's T = 0.1 s ... */
        assert_true(w1[0] < 2e-3);
        assert_true(w1[1] < 1e-3);
        assert_true(w1[2] < 1e-12); /* the lag is exact */
        /* ... and the error of a second-order rule: about 4x smaller at T / 2 */
        assert_true(w2[0] < w1[0] / 3.0);
        assert_true(w2[1] < w1[1] / 3.0);
    }
}

/* ---- the step against NLopt ------------------------------------------------ */

struct nl_prob {
    struct ctl_pmpc_config cfg;
    double x0[3], up;
};

static double nl_cost_of(const struct nl_prob *p, const double *du)
{
    const struct ctl_pmpc_config *g = &p->cfg;
    double x[3] = {p->x0[0], p->x0[1], p->x0[2]}, u = p->up, J = 0.0;
    for (int j = 0; j < g->n2; j++) {
        if (j < g->nu) {
            u += du[j];
            J += g->r_du * du[j] * du[j];
        }
        double xn[3];
        ctl_pmpc_model_step(g->length_m, g->steer_lag_s, 1.5, 0.0, g->sample_s, x, u, xn);
        memcpy(x, xn, sizeof x);
        double w = j == g->n2 - 1 ? g->term_factor : 1.0;
        J += w * (g->q_y * x[0] * x[0] + g->q_psi * x[1] * x[1]) + g->r_ff * u * u;
    }
    return J;
}

static double nl_obj(unsigned n, const double *x, double *grad, void *data)
{
    const struct nl_prob *p = data;
    double f = nl_cost_of(p, x);
    if (grad) {
        double xx[CTL_HORIZON_MAX];
        memcpy(xx, x, n * sizeof *x);
        for (unsigned i = 0; i < n; i++) {
            const double h = 1e-7;
            xx[i] = x[i] + h;
            double fp = nl_cost_of(p, xx);
            xx[i] = x[i] - h;
            double fm = nl_cost_of(p, xx);
            xx[i] = x[i];
            grad[i] = (fp - fm) / (2 * h);
        }
    }
    return f;
}

static void unconstrained_step_on_a_straight_path_equals_nlopt_on_the_nonlinear_model(void **state)
{
    (void)state;
    struct ctl_path *path = straight_path(-10, 60);
    struct ctl_pmpc_config cfg = base_config(0.1);
    cfg.n2 = 20;
    cfg.nu = 8;
    cfg.sample_s = 0.1;
    cfg.steer_delay_s = 0.0; /* the prediction starts now: same x0 as below */
    cfg.steer_max_rad = 1.5; /* limits far away: the unconstrained optimum */
    cfg.steer_rate_max_rad_s = 100.0;
    cfg.iterations = 5; /* sequential QP to convergence */
    cfg.term_factor = 3.0;
    struct ctl_pmpc *c = NULL;
    assert_status(ctl_pmpc_create(&cfg, &c, NULL), DBW_OK);
    const double e_y = 0.3, e_psi = -0.05, d_a = 0.02;
    ctl_pmpc_reset(c, d_a);
    struct ctl_pmpc_input in = {path, 10.0, e_y, e_psi, 1.5, 1, d_a};
    struct ctl_pmpc_output out;
    struct dbw_error err;
    assert_status_err(ctl_pmpc_step(c, &in, &out, &err), DBW_OK, &err);
    assert_int_equal(out.qp.unconstrained_feasible, 1);
    assert_int_equal(out.iterations, 5);

    struct nl_prob p = {cfg, {e_y, e_psi, d_a}, d_a};
    double du[CTL_HORIZON_MAX] = {0};
    nlopt_opt o = nlopt_create(NLOPT_LD_LBFGS, (unsigned)cfg.nu);
    nlopt_set_min_objective(o, nl_obj, &p);
    nlopt_set_ftol_rel(o, 1e-15);
    nlopt_set_xtol_abs1(o, 1e-12);
    nlopt_set_maxeval(o, 20000);
    double f = 0.0;
    nlopt_result r = nlopt_optimize(o, du, &f);
    nlopt_destroy(o);
    assert_true(r > 0);
    double u = d_a, worst = 0.0;
    for (int j = 0; j < cfg.nu; j++) {
        u += du[j];
        worst = fmax(worst, fabs(u - out.steer_plan_rad[j]));
    }
    print_message("# NLopt cost %.9g, plan difference %.2e rad (first move %.6f vs %.6f)\n", f,
                  worst, out.steer_rad, d_a + du[0]);
    assert_true(worst < 1e-5);
    assert_near_lt(out.steer_rad, (d_a + du[0]), 1e-5);
    ctl_pmpc_destroy(c);
    ctl_path_destroy(path);
}

/* ---- closed loop with ctl_plant -------------------------------------------- */

struct loop_stats {
    double max_abs_cmd, max_cmd_step, max_plan_act_rate, max_plan_abs, max_abs_act;
    double final_abs_e, overshoot, ss_steer, ss_e, ff;
    int crossings, failures, steps;
    size_t allocs;
};

/* pmpc on the plant (dynamic or kinematic): projection of the guiding point
 * every 50 ms, the speed stage holding v, 1 ms plant steps. Records the
 * limits seen in the commands and plans, the zero crossings of the lateral
 * error (|e| > 0.02 on both sides), the overshoot past the path and the mean
 * steering / error over the last 5 s. */
static struct loop_stats run_loop(const struct ctl_pmpc_config *cfg, const struct ctl_path *path,
                                  enum ctl_plant_kind kind, struct ctl_pose p0, double v,
                                  double duration_s)
{
    struct loop_stats st;
    memset(&st, 0, sizeof st);
    struct ctl_pmpc *c = NULL;
    assert_status(ctl_pmpc_create(cfg, &c, NULL), DBW_OK);
    struct ctl_plant *pl = NULL;
    assert_status(ctl_plant_create(&veh, kind, &pl, NULL), DBW_OK);
    assert_status(ctl_plant_reset(pl, &p0, v), DBW_OK);
    struct ctl_spd_stage spd;
    assert_status(ctl_spd_stage_init(&spd, &veh, NULL, 0.02, v, NULL), DBW_OK);
    struct ctl_path_tracker tr = {0.0, 0};
    struct ctl_speed_output so;
    memset(&so, 0, sizeof so);
    double cmd = 0.0, prev = 0.0, e0 = NAN, last_e = 0.0, ss_n = 0;
    const long nk = lround(cfg->period_s / 0.001), n = lround(duration_s / 0.001);
    const double T = cfg->sample_s, a = exp(-T / cfg->steer_lag_s);
    struct ctl_pmpc_output out;
    size_t a0 = ctl_alloc_count();
    for (long i = 0; i < n; i++) {
        struct ctl_plant_state ps;
        ctl_plant_state(pl, &ps);
        if (i % nk == 0) {
            struct ctl_path_proj pr;
            assert_status(ctl_path_project(path, &tr, ps.x_m, ps.y_m, &pr), DBW_OK);
            double he = ps.theta_rad - pr.pt.heading_rad;
            he = atan2(sin(he), cos(he));
            struct ctl_pmpc_input in = {path,      pr.pt.s_m, pr.lateral_m, he,
                                        ps.vf_m_s, 1,         ps.steer_rad};
            if (ctl_pmpc_step(c, &in, &out, NULL) != DBW_OK) {
                st.failures++;
            } else {
                cmd = out.steer_rad;
                /* the plan's limits: |u| and the modelled actual steering's rate */
                double da = out.steer_act0_rad;
                for (int j = 0; j < out.n_plan; j++) {
                    st.max_plan_abs = fmax(st.max_plan_abs, fabs(out.steer_plan_rad[j]));
                    double dn = a * da + (1 - a) * out.steer_plan_rad[j];
                    st.max_plan_act_rate = fmax(st.max_plan_act_rate, fabs(dn - da) / T);
                    da = dn;
                }
                st.ff = out.steer_ff_rad;
            }
            st.steps++;
            st.max_abs_cmd = fmax(st.max_abs_cmd, fabs(cmd));
            if (i > 0)
                st.max_cmd_step = fmax(st.max_cmd_step, fabs(cmd - prev));
            prev = cmd;
            double e = pr.lateral_m;
            if (isnan(e0))
                e0 = e;
            if (fabs(e) > 0.02) {
                if (last_e != 0.0 && e * last_e < 0)
                    st.crossings++;
                last_e = e;
            }
            if (e0 != 0.0 && e * e0 < 0)
                st.overshoot = fmax(st.overshoot, fabs(e));
            st.final_abs_e = fabs(e);
            if (i * 0.001 > duration_s - 5.0) {
                st.ss_steer += ps.steer_rad;
                st.ss_e += e;
                ss_n++;
            }
        }
        if (i % 20 == 0) {
            struct ctl_spd_stage_input si = {i * 0.001, v, ps.speed_m_s, NULL, 0.0, 0, 0, 0.0};
            assert_status(ctl_spd_stage_step(&spd, &si, &so, NULL), DBW_OK);
        }
        st.max_abs_act = fmax(st.max_abs_act, fabs(ps.steer_rad));
        assert_status(ctl_plant_step(pl, cmd, so.throttle, so.brake, 0.001), DBW_OK);
    }
    st.allocs = ctl_alloc_count() - a0;
    if (ss_n > 0) {
        st.ss_steer /= ss_n;
        st.ss_e /= ss_n;
    }
    ctl_plant_destroy(pl);
    ctl_pmpc_destroy(c);
    return st;
}

static void drive_limits_hold_in_closed_loop_on_a_hairpin_from_a_large_offset(void **state)
{
    (void)state;
    struct ctl_path *path = hairpin_path(3.6);
    for (int mode = 0; mode < 2; mode++) {
        struct ctl_pmpc_config cfg = base_config(0.05);
        cfg.rate_on_actual = mode;
        struct ctl_pose p0 = {0.0, -3.0, 0.4};
        struct loop_stats s = run_loop(&cfg, path, CTL_PLANT_DYNAMIC, p0, 2.77,
                                       12.0); /* from s = 5 m on a 41 m path: 3 m before its end */
        print_message("# rate_on_actual %d: max |u| %.4f, max command step %.4f rad per 50 ms, max "
                      "planned actual rate %.4f rad/s, max |actual| %.4f, final |e| %.3f m\n",
                      mode, s.max_abs_cmd, s.max_cmd_step, s.max_plan_act_rate, s.max_abs_act,
                      s.final_abs_e);
        assert_int_equal(s.failures, 0);
        assert_true(s.max_abs_cmd <= veh.steer_max_rad + 1e-9);
        assert_true(s.max_plan_abs <= veh.steer_max_rad + 1e-9);
        assert_true(s.max_abs_act <= veh.steer_max_rad + 1e-9);
        if (mode == 0) /* the command's increments are the bound */
            assert_true(s.max_cmd_step <= veh.steer_rate_max_rad_s * 0.05 + 1e-9);
        else /* the modelled actual steering's rate is */
            assert_true(s.max_plan_act_rate <= veh.steer_rate_max_rad_s + 1e-6);
        assert_true(s.final_abs_e < 0.1); /* back on the path after the hairpin */
    }
    ctl_path_destroy(path);
}

static void
curvature_feedforward_gives_sin_delta_equal_L_kappa_at_steady_state_on_a_circle(void **state)
{
    (void)state;
    const double R = 6.0, L = veh.kin_length_m;
    struct ctl_path *path = circle_path(R, 1.6);
    struct ctl_pmpc_config cfg = base_config(0.05);
    struct ctl_pose p0 = {0.0, 0.0, 0.0};
    struct loop_stats s = run_loop(&cfg, path, CTL_PLANT_KINEMATIC, p0, 1.5, 35.0);
    print_message("# circle R = %g: steady steering %.5f rad, sin = %.5f vs L kappa = %.5f, "
                  "feedforward %.5f vs asin(L kappa) = %.5f, mean e %.2e m\n",
                  R, s.ss_steer, sin(s.ss_steer), L / R, s.ff, asin(L / R), s.ss_e);
    assert_int_equal(s.failures, 0);
    assert_near_lt(sin(s.ss_steer), L / R, 1e-3);
    assert_near_lt(s.ff, asin(L / R), 1e-3);
    assert_near_lt(s.ss_e, 0.0, 2e-3);
    ctl_path_destroy(path);
}

static void large_initial_errors_converge_without_oscillation(void **state)
{
    (void)state;
    struct ctl_path *path = straight_path(-10, 60);
    const struct {
        struct ctl_pose p0;
        const char *what;
    } cases[] = {
        {{0.0, 3.0, 0.0}, "3 m left, parallel"},
        {{0.0, 3.0, -PI / 2}, "3 m left, 90 deg toward the path"},
        {{0.0, -3.0, -PI / 2}, "3 m right, 90 deg away from the path"},
    };
    for (size_t k = 0; k < sizeof cases / sizeof cases[0]; k++) {
        struct ctl_pmpc_config cfg = base_config(0.05);
        struct loop_stats s = run_loop(&cfg, path, CTL_PLANT_DYNAMIC, cases[k].p0, 1.0, 40.0);
        print_message("# %s at 1 m/s: final |e| %.4f m, overshoot %.4f m, crossings %d\n",
                      cases[k].what, s.final_abs_e, s.overshoot, s.crossings);
        assert_int_equal(s.failures, 0);
        assert_true(s.final_abs_e < 0.02);
        assert_true(s.crossings <= 1);
        assert_true(s.overshoot < 0.1);
    }
    ctl_path_destroy(path);
}

static void plan_keeps_the_lateral_acceleration_bound_at_speed(void **state)
{
    (void)state;
    struct ctl_path *path = straight_path(-10, 400);
    struct ctl_pmpc_config cfg = base_config(0.05);
    cfg.steer_rate_max_rad_s = 2.0; /* a fast drive: the |u| bound is the one that binds */
    cfg.steer_lag_s = 0.0;
    cfg.steer_delay_s = 0.0;
    struct ctl_pmpc *c = NULL;
    assert_status(ctl_pmpc_create(&cfg, &c, NULL), DBW_OK);
    const double v = 15.0, bound = asin(cfg.lat_accel_max_m_s2 * cfg.length_m / (v * v));
    /* 5 m off: the unconstrained plan would steer hard */
    struct ctl_pmpc_input in = {path, 10.0, -5.0, 0.0, v, 1, 0.0};
    struct ctl_pmpc_output out;
    double worst = 0.0;
    for (int i = 0; i < 20; i++) {
        assert_status(ctl_pmpc_step(c, &in, &out, NULL), DBW_OK);
        for (int j = 0; j < out.n_plan; j++)
            worst = fmax(worst, fabs(out.steer_plan_rad[j]));
        in.steer_measured_rad = out.steer_rad;
    }
    print_message("# 15 m/s: max |u| in the plans %.5f rad, bound asin(%g L / v^2) = %.5f rad\n",
                  worst, cfg.lat_accel_max_m_s2, bound);
    assert_true(worst <= bound + 1e-9);
    assert_true(worst > 0.9 * bound); /* and it is the binding one */
    /* at the Mini-Baja's 2.77 m/s the bound is above steer_max_rad: inactive */
    assert_true(cfg.lat_accel_max_m_s2 * cfg.length_m / (2.77 * 2.77) > sin(cfg.steer_max_rad));
    ctl_pmpc_destroy(c);
    ctl_path_destroy(path);
}

/* ---- refusals ----------------------------------------------------------------- */

static void bad_config_is_refused_naming_the_field(void **state)
{
    (void)state;
    /* the field each case breaks (set in the switch below), named in the reason */
    const char *cases[] = {"n2",        "nu",         "sample_s",          "q_y and q_psi",
                           "r_du",      "iterations", "steer_delay_s",     "term_factor",
                           "horizon_m", "r_ff",       "lat_accel_max_m_s2"};
    for (size_t k = 0; k < sizeof cases / sizeof cases[0]; k++) {
        struct ctl_pmpc_config c = base_config(0.05);
        switch (k) {
        case 0: c.n2 = 0; break;
        case 1: c.nu = c.n2 + 1; break;
        case 2: c.sample_s = 0.01; break;
        case 3:
            c.q_y = 0;
            c.q_psi = 0;
            break;
        case 4: c.r_du = 0; break;
        case 5: c.iterations = 9; break;
        case 6: c.steer_delay_s = 10.0; break;
        case 7: c.term_factor = 0.5; break;
        case 8: c.horizon_m = NAN; break;
        case 10: c.lat_accel_max_m_s2 = -1; break;
        default: c.r_ff = -1; break;
        }
        struct dbw_error err;
        memset(&err, 0, sizeof err);
        struct ctl_pmpc *p = (struct ctl_pmpc *)&err; /* not NULL: create must clear it */
        assert_status_err(ctl_pmpc_create(&c, &p, &err), DBW_E_RANGE, &err);
        assert_null(p);
        if (!strstr(err.msg, cases[k]))
            print_message("# reason '%s' does not name '%s'\n", err.msg, cases[k]);
        assert_non_null(strstr(err.msg, cases[k]));
    }
    /* and through the stage: the loop config's pmpc section */
    struct ctl_loop_config lc;
    ctl_loop_config_default(&lc, &veh);
    lc.controller = CTL_LOOP_MPC;
    lc.pmpc.r_du = -1;
    struct ctl_path *path = straight_path(0, 20);
    struct ctl_kin_stage *k = NULL;
    struct dbw_error err;
    assert_status_err(ctl_kin_stage_create(&lc, &veh, path, 1.0, &k, &err), DBW_E_RANGE, &err);
    assert_null(k);
    assert_non_null(strstr(err.msg, "r_du"));
    lc.pmpc.r_du = 100;
    lc.delay_comp = 1;
    assert_status_err(ctl_kin_stage_create(&lc, &veh, path, 1.0, &k, &err), DBW_E_RANGE, &err);
    assert_non_null(strstr(err.msg, "delay_comp"));
    ctl_path_destroy(path);
}

static void bad_input_is_refused_whole_and_leaves_the_state(void **state)
{
    (void)state;
    struct ctl_path *path = straight_path(-10, 60);
    struct ctl_pmpc_config cfg = base_config(0.05);
    struct ctl_pmpc *a = NULL, *b = NULL;
    assert_status(ctl_pmpc_create(&cfg, &a, NULL), DBW_OK);
    assert_status(ctl_pmpc_create(&cfg, &b, NULL), DBW_OK);
    struct ctl_pmpc_input in = {path, 5.0, 0.4, 0.1, 1.0, 1, 0.0};
    struct ctl_pmpc_output oa, ob;
    struct dbw_error err;
    struct ctl_pmpc_input bad = in;
    bad.lateral_m = NAN;
    assert_status_err(ctl_pmpc_step(a, &bad, &oa, &err), DBW_E_INVALID_ARG, &err);
    assert_non_null(strstr(err.msg, "non-finite"));
    bad = in;
    bad.vf_m_s = 0.0;
    assert_status_err(ctl_pmpc_step(a, &bad, &oa, &err), DBW_E_RANGE, &err);
    assert_non_null(strstr(err.msg, "vf_m_s"));
    bad = in;
    bad.path = NULL;
    assert_status_err(ctl_pmpc_step(a, &bad, &oa, &err), DBW_E_INVALID_ARG, &err);
    /* a refused input changed nothing: a and a fresh b give the same commands */
    for (int i = 0; i < 5; i++) {
        assert_status(ctl_pmpc_step(a, &in, &oa, NULL), DBW_OK);
        assert_status(ctl_pmpc_step(b, &in, &ob, NULL), DBW_OK);
        assert_true(oa.steer_rad == ob.steer_rad);
    }
    ctl_pmpc_destroy(a);
    ctl_pmpc_destroy(b);
    ctl_path_destroy(path);
}

/* ---- hot path ------------------------------------------------------------------ */

static void step_and_the_stage_step_allocate_nothing(void **state)
{
    (void)state;
    struct ctl_path *path = hairpin_path(3.6);
    /* the closed loop of run_loop counts the allocations of its steps */
    struct ctl_pmpc_config cfg = base_config(0.05);
    cfg.iterations = 2;
    struct ctl_pose p0 = {0.0, 1.0, 0.2};
    struct loop_stats s = run_loop(&cfg, path, CTL_PLANT_DYNAMIC, p0, 2.0, 10.0);
    assert_int_equal(s.allocs, 0);
    assert_true(s.steps > 100);
    /* the kinematic stage with controller = mpc */
    struct ctl_loop_config lc;
    ctl_loop_config_default(&lc, &veh);
    lc.controller = CTL_LOOP_MPC;
    struct ctl_kin_stage *k = NULL;
    assert_status(ctl_kin_stage_create(&lc, &veh, path, 2.0, &k, NULL), DBW_OK);
    struct ctl_kin_output ko;
    size_t a0 = ctl_alloc_count();
    for (int i = 0; i < 100; i++) {
        struct ctl_kin_input ki = {i * 0.05, {0.1 * i, 0.3, 0.05}, 2.0, 1, 0.01};
        assert_status(ctl_kin_stage_step(k, &ki, &ko, NULL), DBW_OK);
    }
    assert_int_equal(ctl_alloc_count() - a0, 0);
    ctl_kin_stage_destroy(k);
    ctl_path_destroy(path);
}

/* ---- the stage ------------------------------------------------------------------ */

static void stage_fills_the_horizon_and_has_no_law_like_essp(void **state)
{
    (void)state;
    struct ctl_path *path = circle_path(8.0, 0.5);
    struct ctl_loop_config lc;
    ctl_loop_config_default(&lc, &veh);
    lc.controller = CTL_LOOP_MPC;
    struct ctl_kin_stage *k = NULL;
    assert_status(ctl_kin_stage_create(&lc, &veh, path, 2.0, &k, NULL), DBW_OK);
    struct dbw_error err;
    assert_status_err(ctl_kin_stage_redesign(k, 2.5, &err), DBW_OK,
                      &err); /* J2: nothing to design */
    assert_true(isnan(ctl_kin_stage_design_speed(k)));
    struct ctl_lgpc_config lcfg;
    assert_status_err(ctl_kin_stage_lgpc_config(k, &lcfg, &err), DBW_E_STATE, &err);
    assert_non_null(strstr(err.msg, "mpc"));
    /* on the circle, heading along it with the steady steering: the plan
     * stays near asin(L / R) and the predicted pose follows the arc */
    const double d_ss = asin(veh.kin_length_m / 8.0);
    struct ctl_kin_input ki = {0.0, {0.0, 0.0, -d_ss}, 2.0, 1, d_ss};
    ctl_kin_stage_reset(k, d_ss);
    struct ctl_kin_output ko;
    assert_status_err(ctl_kin_stage_step(k, &ki, &ko, &err), DBW_OK, &err);
    assert_int_equal(ko.needs_redesign, 0);
    assert_int_equal(ko.horizon.valid, 1);
    assert_int_equal(ko.horizon.n, lc.pmpc.n2);
    assert_near_lt(ko.horizon.kin_sample_s, lc.pmpc.sample_s, 1e-12);
    double worst = 0.0;
    for (int j = 0; j < ko.horizon.n; j++)
        worst = fmax(worst, fabs(ko.horizon.steer_rad[j] - d_ss));
    print_message("# plan on the circle: worst |u - asin(L/R)| = %.4f rad\n", worst);
    assert_true(worst < 0.01);
    /* the predicted pose turns left along the arc: about 10 m of it on
     * R = 8 m over the horizon (2 m/s, 50 x 0.1 s), a heading change near
     * 10 / 8 rad */
    const int n = ko.horizon.n;
    print_message("# predicted heading change %.3f rad (arc: %.3f)\n", ko.horizon.theta_rad[n - 1],
                  2.0 * lc.pmpc.sample_s * n / 8.0);
    assert_true(ko.horizon.yL_m[n - 1] > ko.horizon.yL_m[n / 2]);
    assert_near_lt(ko.horizon.theta_rad[n - 1], 2.0 * lc.pmpc.sample_s * n / 8.0, 0.1);
    ctl_kin_stage_destroy(k);
    ctl_path_destroy(path);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(
            prediction_model_matches_nonlinear_model_1_with_the_drive_for_small_errors),
        cmocka_unit_test(unconstrained_step_on_a_straight_path_equals_nlopt_on_the_nonlinear_model),
        cmocka_unit_test(drive_limits_hold_in_closed_loop_on_a_hairpin_from_a_large_offset),
        cmocka_unit_test(
            curvature_feedforward_gives_sin_delta_equal_L_kappa_at_steady_state_on_a_circle),
        cmocka_unit_test(large_initial_errors_converge_without_oscillation),
        cmocka_unit_test(plan_keeps_the_lateral_acceleration_bound_at_speed),
        cmocka_unit_test(bad_config_is_refused_naming_the_field),
        cmocka_unit_test(bad_input_is_refused_whole_and_leaves_the_state),
        cmocka_unit_test(step_and_the_stage_step_allocate_nothing),
        cmocka_unit_test(stage_fills_the_horizon_and_has_no_law_like_essp),
    };
    return cmocka_run_group_tests(tests, setup, NULL);
}
