/* test_ctl_lgpc.c: the kinematic LGPC (17)-(21): G against the simulated
 * model (6), the gain row against a brute-force least-squares solution of
 * (20), the exact constrained step against NLopt's SLSQP and KKT, the
 * unconstrained shortcut, bad input, delay compensation, law copy/validity,
 * and no allocation in any step after design. */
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

#define HM CTL_HORIZON_MAX
#define YM (2 * CTL_HORIZON_MAX)

static uint64_t rng_state = 0x2545f4914f6cdd1dull;
static double urand(void)
{
    rng_state ^= rng_state << 13;
    rng_state ^= rng_state >> 7;
    rng_state ^= rng_state << 17;
    return (double)(rng_state >> 11) * (1.0 / 9007199254740992.0);
}
static double srand1(void)
{
    return 2.0 * urand() - 1.0;
}

/* The Mini-Baja of src/control/params/minibaja.ini, loaded once by setup();
 * each test takes its own copy. */
static struct ctl_vehicle_params veh;

static int setup(void **state)
{
    (void)state;
    return ctl_test_load_minibaja(&veh);
}

static double G[YM * HM];

static void step_matrix_equals_simulated_step_response_of_model_6(void **state)
{
    (void)state;
    struct ctl_vehicle_params vp = veh;
    struct ctl_lgpc_config cfg;
    ctl_lgpc_config_default(&cfg, &vp, 0.1);
    cfg.n2_y = 30;
    cfg.n2_theta = 25;
    cfg.nu = 20;
    struct ctl_lgpc_law *law = ctl_lgpc_law_create();
    const double vf = 1.3;
    assert_status(ctl_lgpc_law_design(law, &cfg, vf, NULL), DBW_OK);
    int rows, cols;
    assert_status(ctl_lgpc_law_step_matrix(law, G, sizeof G / sizeof G[0], &rows, &cols), DBW_OK);
    assert_int_equal(rows, 55);
    assert_int_equal(cols, 20);
    /* Column c: a unit step of delta applied at k + c (d_delta(k+c) = 1),
     * simulated with the library's model (6) from the origin. */
    double worst = 0.0;
    for (int c = 0; c < cols; c++) {
        struct ctl_pose s = {0, 0, 0};
        for (int j = 0; j < 30; j++) {
            double delta = (j >= c) ? 1.0 : 0.0;
            ctl_local_step(&vp, &s, vf, delta, 0.1, &s);
            worst = fmax(worst, fabs(G[j * cols + c] - s.y_m));
            if (j < 25)
                worst = fmax(worst, fabs(G[(30 + j) * cols + c] - s.theta_rad));
        }
    }
    assert_true(worst < 1e-12);
    ctl_lgpc_law_destroy(law);
}

static void delay_compensated_step_matrix_equals_simulated_delayed_lagged_model(void **state)
{
    (void)state;
    struct ctl_vehicle_params vp = veh;
    struct ctl_lgpc_config cfg;
    ctl_lgpc_config_default(&cfg, &vp, 0.05);
    cfg.n2_y = cfg.n2_theta = 20;
    cfg.nu = 10;
    cfg.delay_comp = 1;
    cfg.steer_lag_s = 0.25;
    cfg.steer_delay_s = 0.15; /* 3 samples */
    struct ctl_lgpc_law *law = ctl_lgpc_law_create();
    assert_status(ctl_lgpc_law_design(law, &cfg, 1.0, NULL), DBW_OK);
    int rows, cols;
    assert_status(ctl_lgpc_law_step_matrix(law, G, sizeof G / sizeof G[0], &rows, &cols), DBW_OK);
    double worst = 0.0;
    for (int c = 0; c < cols; c++) {
        struct ctl_steer_model m;
        assert_status(ctl_steer_model_init(&m, 0.05, 0.25, 0.15, 0.0, NULL), DBW_OK);
        assert_int_equal(m.delay_n, 3);
        struct ctl_pose s = {0, 0, 0};
        for (int j = 0; j < 20; j++) {
            double act = ctl_steer_model_push(&m, (j >= c) ? 1.0 : 0.0);
            ctl_local_step(&vp, &s, 1.0, act, 0.05, &s);
            worst = fmax(worst, fabs(G[j * cols + c] - s.y_m));
            worst = fmax(worst, fabs(G[(20 + j) * cols + c] - s.theta_rad));
        }
        /* nothing moves before the delay has passed */
        for (int j = 0; j < 3 + c && j < 20; j++)
            assert_true(G[j * cols + c] == 0.0);
    }
    assert_true(worst < 1e-12);
    ctl_lgpc_law_destroy(law);
}

/* Brute force: min ||Q^1/2 (G du - e)||^2 + r ||du||^2 as the stacked least-
 * squares problem [Q^1/2 G; sqrt(r) I] du = [Q^1/2 e; 0], by Householder QR. */
static void stacked_ls(const double *Gm, int ny, int nu, const double *q, double r, const double *e,
                       double *du)
{
    static double M[(YM + HM) * HM], b[YM + HM];
    int rows = ny + nu;
    for (int i = 0; i < rows; i++) {
        for (int c = 0; c < nu; c++)
            M[i * nu + c] =
                (i < ny) ? sqrt(q[i]) * Gm[i * nu + c] : ((i - ny == c) ? sqrt(r) : 0.0);
        b[i] = (i < ny) ? sqrt(q[i]) * e[i] : 0.0;
    }
    for (int c = 0; c < nu; c++) {
        double nrm = 0.0;
        for (int i = c; i < rows; i++)
            nrm += M[i * nu + c] * M[i * nu + c];
        nrm = sqrt(nrm);
        double alpha = (M[c * nu + c] > 0) ? -nrm : nrm;
        double v0 = M[c * nu + c] - alpha;
        double vnorm2 = v0 * v0;
        for (int i = c + 1; i < rows; i++)
            vnorm2 += M[i * nu + c] * M[i * nu + c];
        for (int k = c; k < nu; k++) {
            double s = v0 * M[c * nu + k];
            for (int i = c + 1; i < rows; i++)
                s += M[i * nu + c] * M[i * nu + k];
            double f = 2.0 * s / vnorm2;
            M[c * nu + k] -= f * v0;
            for (int i = c + 1; i < rows; i++)
                if (k != c)
                    M[i * nu + k] -= f * M[i * nu + c];
        }
        double s = v0 * b[c];
        for (int i = c + 1; i < rows; i++)
            s += M[i * nu + c] * b[i];
        double f = 2.0 * s / vnorm2;
        b[c] -= f * v0;
        for (int i = c + 1; i < rows; i++)
            b[i] -= f * M[i * nu + c];
        M[c * nu + c] = alpha;
    }
    for (int c = nu - 1; c >= 0; c--) {
        double s = b[c];
        for (int k = c + 1; k < nu; k++)
            s -= M[c * nu + k] * du[k];
        du[c] = s / M[c * nu + c];
    }
}

static void gain_row_equals_brute_force_least_squares_of_20(void **state)
{
    (void)state;
    struct ctl_vehicle_params vp = veh;
    for (int trial = 0; trial < 6; trial++) {
        struct ctl_lgpc_config cfg;
        ctl_lgpc_config_default(&cfg, &vp, 0.1);
        cfg.n2_y = 5 + (int)(urand() * 26);
        cfg.n2_theta = (int)(urand() * 31);
        int n2max = cfg.n2_y > cfg.n2_theta ? cfg.n2_y : cfg.n2_theta;
        cfg.nu = 1 + (int)(urand() * n2max);
        cfg.q_y = 0.2 + urand();
        cfg.q_theta = urand();
        cfg.r = 0.5 + 100.0 * urand();
        cfg.constrained = 0;
        double vf = 0.5 + 9.0 * urand();
        struct ctl_lgpc_law *law = ctl_lgpc_law_create();
        assert_status(ctl_lgpc_law_design(law, &cfg, vf, NULL), DBW_OK);
        int rows, cols, nk;
        double k[YM], q[YM], e[YM], du[HM];
        assert_status(ctl_lgpc_law_step_matrix(law, G, sizeof G / sizeof G[0], &rows, &cols),
                      DBW_OK);
        assert_status(ctl_lgpc_law_gain(law, k, YM, &nk), DBW_OK);
        assert_int_equal(nk, rows);
        for (int j = 0; j < rows; j++)
            q[j] = (j < cfg.n2_y) ? cfg.q_y : cfg.q_theta;
        double scale = 0.0, worst = 0.0;
        for (int j = 0; j < rows; j++) { /* k_j = first move for e = unit vector j */
            for (int i = 0; i < rows; i++)
                e[i] = (i == j) ? 1.0 : 0.0;
            stacked_ls(G, rows, cols, q, cfg.r, e, du);
            worst = fmax(worst, fabs(du[0] - k[j]));
            scale = fmax(scale, fabs(k[j]));
        }
        if (worst > 1e-10 * fmax(1.0, scale))
            fail_msg("trial %d (n2 %d/%d nu %d r %g vf %g): |k - k_ls| = %.3g (|k| %.3g)", trial,
                     cfg.n2_y, cfg.n2_theta, cfg.nu, cfg.r, vf, worst, scale);
        ctl_lgpc_law_destroy(law);
    }
}

/* The unconstrained step is delta(k-1) + k (yr - f), f the free response of
 * (6) from the local state with delta held at delta(k-1). */
static void unconstrained_step_is_gain_row_times_error_to_free_response(void **state)
{
    (void)state;
    struct ctl_vehicle_params vp = veh;
    struct ctl_lgpc_config cfg;
    ctl_lgpc_config_default(&cfg, &vp, 0.1);
    cfg.constrained = 0;
    struct ctl_lgpc_law *law = ctl_lgpc_law_create();
    assert_status(ctl_lgpc_law_design(law, &cfg, 1.0, NULL), DBW_OK);
    struct ctl_lgpc *c = ctl_lgpc_create();
    double k[YM], yr[HM], tr[HM];
    int nk;
    ctl_lgpc_law_gain(law, k, YM, &nk);
    double u_prev = 0.07;
    ctl_lgpc_reset(c, u_prev);
    for (int j = 0; j < 30; j++) {
        yr[j] = 0.02 * (j + 1) + 0.01 * srand1();
        tr[j] = 0.01 * srand1();
    }
    struct ctl_lgpc_input in = {.y_m = 0.1, .theta_rad = -0.05, .y_ref_m = yr, .theta_ref_rad = tr};
    struct ctl_lgpc_output out;
    assert_status(ctl_lgpc_step(c, law, &in, &out, NULL), DBW_OK);
    struct ctl_pose s = {0, 0.1, -0.05};
    double expect = 0.0;
    for (int j = 0; j < 30; j++) {
        ctl_local_step(&vp, &s, 1.0, u_prev, 0.1, &s);
        expect += k[j] * (yr[j] - s.y_m) + k[30 + j] * (tr[j] - s.theta_rad);
    }
    assert_near_lt(out.steer_step_rad, expect, 1e-12);
    assert_near_lt(out.steer_rad, (u_prev + expect), 1e-12);
    assert_int_equal(out.flops, ctl_lgpc_flops_unconstrained(&cfg));
    assert_int_equal(out.n_plan, 0);
    ctl_lgpc_destroy(c);
    ctl_lgpc_law_destroy(law);
}

/* ---- constrained step vs NLopt SLSQP ---------------------------------- */
static struct ctl_qp_buffers qb;
static struct ctl_qp_problem qp_p;

static double nl_scale = 1.0; /* SLSQP sees f / nl_scale (same minimiser) */
static double qp_obj(unsigned n, const double *x, const struct ctl_qp_problem *p)
{
    double f = 0.0;
    for (unsigned i = 0; i < n; i++) {
        double hx = 0.0;
        for (unsigned j = 0; j < n; j++)
            hx += p->H[i * n + j] * x[j];
        f += 0.5 * x[i] * hx + p->g[i] * x[i];
    }
    return f;
}
static double nl_obj(unsigned n, const double *x, double *grad, void *data)
{
    const struct ctl_qp_problem *p = data;
    double f = 0.0;
    for (unsigned i = 0; i < n; i++) {
        double hx = 0.0;
        for (unsigned j = 0; j < n; j++)
            hx += p->H[i * n + j] * x[j];
        f += 0.5 * x[i] * hx + p->g[i] * x[i];
        if (grad)
            grad[i] = (hx + p->g[i]) / nl_scale;
    }
    return f / nl_scale;
}
static void nl_cons(unsigned mm, double *res, unsigned n, const double *x, double *grad, void *data)
{
    const struct ctl_qp_problem *p = data;
    unsigned m = mm / 2;
    for (unsigned j = 0; j < m; j++) {
        double s = 0.0;
        for (unsigned i = 0; i < n; i++)
            s += p->A[j * n + i] * x[i];
        res[j] = s - p->ubA[j];
        res[m + j] = p->lbA[j] - s;
        if (grad)
            for (unsigned i = 0; i < n; i++) {
                grad[j * n + i] = p->A[j * n + i];
                grad[(m + j) * n + i] = -p->A[j * n + i];
            }
    }
}
static int slsqp(const struct ctl_qp_problem *p, double *x)
{
    /* The LGPC Hessian is O(1e3) while SLSQP starts its quasi-Newton model
     * from the identity; scaling the objective by the largest diagonal of H
     * (same minimiser) keeps its first steps inside the trust of its line
     * search (unscaled, it stops ROUNDOFF_LIMITED at the start on ~10%). */
    nl_scale = 0.0;
    for (int i = 0; i < p->n; i++)
        nl_scale = fmax(nl_scale, p->H[i * p->n + i]);
    nlopt_opt o = nlopt_create(NLOPT_LD_SLSQP, (unsigned)p->n);
    nlopt_set_min_objective(o, nl_obj, (void *)p);
    nlopt_set_lower_bounds(o, p->lb);
    nlopt_set_upper_bounds(o, p->ub);
    double tol[2 * HM] = {0};
    nlopt_add_inequality_mconstraint(o, (unsigned)(2 * p->m), nl_cons, (void *)p, tol);
    nlopt_set_xtol_rel(o, 1e-16);
    nlopt_set_xtol_abs1(o, 1e-15);
    nlopt_set_maxeval(o, 100000);
    for (int i = 0; i < p->n; i++) /* an interior start off the constraint planes */
        x[i] = p->ub[i] * 0.1 * sin(1.0 + i);
    double f;
    nlopt_result r = nlopt_optimize(o, x, &f);
    nlopt_destroy(o);
    return r > 0 || r == NLOPT_ROUNDOFF_LIMITED;
}

static double kkt(const struct ctl_qp_problem *p, const double *x, const double *lb_,
                  const double *la)
{
    int n = p->n;
    double w = 0.0;
    for (int i = 0; i < n; i++) {
        double s = p->g[i] + lb_[i];
        for (int j = 0; j < n; j++)
            s += p->H[i * n + j] * x[j] + p->A[j * n + i] * la[j];
        w = fmax(w, fabs(s));
        w = fmax(w, fmax(p->lb[i] - x[i], x[i] - p->ub[i]));
        if (lb_[i] > 0)
            w = fmax(w, fabs(lb_[i] * (p->ub[i] - x[i])));
        if (lb_[i] < 0)
            w = fmax(w, fabs(lb_[i] * (x[i] - p->lb[i])));
        double ax = 0.0;
        for (int j = 0; j < n; j++)
            ax += p->A[i * n + j] * x[j];
        w = fmax(w, fmax(p->lbA[i] - ax, ax - p->ubA[i]));
        if (la[i] > 0)
            w = fmax(w, fabs(la[i] * (p->ubA[i] - ax)));
        if (la[i] < 0)
            w = fmax(w, fabs(la[i] * (ax - p->lbA[i])));
    }
    return w;
}

/* Random LGPC problems (speeds, horizons, weights, tight limits, curved
 * references). The step's solution must satisfy KKT to 1e-8 on every one
 * (for this strictly convex QP that certifies the optimum), equal NLopt's
 * SLSQP to 1e-6 on at least 50 of 60, and where SLSQP differs its objective
 * must be worse than ours: measured, SLSQP (tolerances at rounding level,
 * objective scaled) stops early on about 1 in 30 of these problems, all with
 * every constraint active at the optimum (XTOL_REACHED / ROUNDOFF_LIMITED a
 * few evaluations from its start). */
static void constrained_step_satisfies_kkt_and_equals_nlopt_on_random_problems(void **state)
{
    (void)state;
    struct ctl_vehicle_params vp = veh;
    struct ctl_lgpc_law *law = ctl_lgpc_law_create();
    struct ctl_lgpc *c = ctl_lgpc_create();
    struct ctl_qp *qp = ctl_qp_create();
    int n_active = 0, agree = 0, total = 60;
    double worst_d = 0.0, worst_k = 0.0;
    for (int t = 0; t < total; t++) {
        struct ctl_lgpc_config cfg;
        ctl_lgpc_config_default(&cfg, &vp, 0.1);
        cfg.n2_y = cfg.n2_theta = 5 + (int)(urand() * 26);
        cfg.nu = 1 + (int)(urand() * cfg.n2_y);
        cfg.q_y = 1.0;
        cfg.q_theta = 0.5 + urand();
        cfg.r = 1.0 + 100.0 * urand();
        cfg.steer_max_rad = 0.1 + 0.3 * urand();
        cfg.steer_step_max_rad = 0.005 + 0.03 * urand();
        double vf = 0.5 + 3.0 * urand();
        assert_status(ctl_lgpc_law_design(law, &cfg, vf, NULL), DBW_OK);
        double u0 = cfg.steer_max_rad * 0.9 * srand1();
        ctl_lgpc_reset(c, u0);
        double yr[HM], tr[HM], off = 2.0 * srand1(), curv = 0.3 * srand1();
        for (int j = 0; j < cfg.n2_y; j++) {
            double xj = vf * 0.1 * (j + 1);
            yr[j] = off * (1 - exp(-xj)) + 0.5 * curv * xj * xj;
            tr[j] = atan(off * exp(-xj) + curv * xj);
        }
        struct ctl_lgpc_input in = {.y_ref_m = yr, .theta_ref_rad = tr};
        assert_status(ctl_lgpc_qp(c, law, &in, &qb, &qp_p, NULL), DBW_OK);
        struct ctl_lgpc_output out;
        struct dbw_error err = {0};
        if (ctl_lgpc_step(c, law, &in, &out, &err) != DBW_OK)
            fail_msg("trial %d: %s", t, err.msg);
        if (!out.qp.unconstrained_feasible)
            n_active++;
        /* the step's plan is the solution du (as cumulative steering) */
        double du[HM], x[HM], lbx[HM], la[HM], xr[HM];
        for (int i = 0; i < cfg.nu; i++)
            du[i] = out.steer_plan_rad[i] - (i ? out.steer_plan_rad[i - 1] : u0);
        struct ctl_qp_info info;
        assert_status(ctl_qp_solve(qp, &qp_p, x, lbx, la, &info, NULL), DBW_OK);
        double dd = 0.0;
        for (int i = 0; i < cfg.nu; i++)
            dd = fmax(dd, fabs(du[i] - x[i]));
        assert_true(dd < 1e-12); /* the hot path and the generic solve agree */
        double k = kkt(&qp_p, du, lbx, la);
        worst_k = fmax(worst_k, k);
        if (k > 1e-8)
            fail_msg("trial %d: KKT residual %.3g", t, k);
        assert_true(slsqp(&qp_p, xr));
        double d = 0.0;
        for (int i = 0; i < cfg.nu; i++)
            d = fmax(d, fabs(du[i] - xr[i]));
        double fgap = qp_obj((unsigned)cfg.nu, xr, &qp_p) - qp_obj((unsigned)cfg.nu, du, &qp_p);
        if (d <= 1e-6) {
            agree++;
            worst_d = fmax(worst_d, d);
        } else if (!(fgap > 0.0)) /* a disagreement must be SLSQP stopping short */
            fail_msg("trial %d: SLSQP differs by %.3g with an objective not above ours (%.3g)", t,
                     d, fgap);
        else
            printf("# trial %d (nu %d, active %d): |du - du_slsqp| = %.2e, f_slsqp - f = %.2e\n", t,
                   cfg.nu, out.qp.active_set_size, d,
                   qp_obj((unsigned)cfg.nu, xr, &qp_p) - qp_obj((unsigned)cfg.nu, du, &qp_p));
    }
    printf("# %d LGPC problems, %d with active constraints, KKT max %.2e, %d agree with SLSQP to "
           "1e-6 (max diff among them %.2e)\n",
           total, n_active, worst_k, agree, worst_d);
    assert_true(n_active >= 50);
    assert_true(agree >= 50);
    ctl_qp_destroy(qp);
    ctl_lgpc_destroy(c);
    ctl_lgpc_law_destroy(law);
}

static void feasible_unconstrained_case_returns_the_analytic_law(void **state)
{
    (void)state;
    struct ctl_vehicle_params vp = veh;
    struct ctl_lgpc_config cfg;
    ctl_lgpc_config_default(&cfg, &vp, 0.1);
    struct ctl_lgpc_law *lc = ctl_lgpc_law_create(), *lu = ctl_lgpc_law_create();
    assert_status(ctl_lgpc_law_design(lc, &cfg, 1.0, NULL), DBW_OK);
    cfg.constrained = 0;
    assert_status(ctl_lgpc_law_design(lu, &cfg, 1.0, NULL), DBW_OK);
    struct ctl_lgpc *a = ctl_lgpc_create(), *b = ctl_lgpc_create();
    double yr[HM], tr[HM];
    for (int j = 0; j < 30; j++) {
        yr[j] = 0.002 * (j + 1);
        tr[j] = 0.002;
    }
    struct ctl_lgpc_input in = {.y_ref_m = yr, .theta_ref_rad = tr, .want_plan = 1};
    struct ctl_lgpc_output oc, ou;
    for (int k = 0; k < 5; k++) {
        assert_status(ctl_lgpc_step(a, lc, &in, &oc, NULL), DBW_OK);
        assert_status(ctl_lgpc_step(b, lu, &in, &ou, NULL), DBW_OK);
        assert_true(oc.qp.unconstrained_feasible);
        assert_int_equal(oc.qp.active_set_size, 0);
        assert_int_equal(oc.qp.iterations, 0);
        assert_near_lt(oc.steer_rad, ou.steer_rad, 1e-15);
        for (int i = 0; i < 30; i++)
            assert_near_lt(oc.steer_plan_rad[i], ou.steer_plan_rad[i], 1e-14);
    }
    ctl_lgpc_destroy(a);
    ctl_lgpc_destroy(b);
    ctl_lgpc_law_destroy(lc);
    ctl_lgpc_law_destroy(lu);
}

static void tight_limits_are_met_exactly_not_by_clipping(void **state)
{
    (void)state;
    struct ctl_vehicle_params vp = veh;
    struct ctl_lgpc_config cfg;
    ctl_lgpc_config_default(&cfg, &vp, 0.1);
    cfg.steer_max_rad = 0.1;
    cfg.steer_step_max_rad = 0.01;
    struct ctl_lgpc_law *law = ctl_lgpc_law_create();
    assert_status(ctl_lgpc_law_design(law, &cfg, 1.0, NULL), DBW_OK);
    struct ctl_lgpc *c = ctl_lgpc_create();
    double yr[HM], tr[HM];
    for (int j = 0; j < 30; j++) {
        yr[j] = 1.0;
        tr[j] = 0.0;
    }
    struct ctl_lgpc_input in = {.y_ref_m = yr, .theta_ref_rad = tr};
    struct ctl_lgpc_output out;
    double prev = 0.0;
    int active = 0;
    for (int k = 0; k < 40; k++) {
        assert_status(ctl_lgpc_step(c, law, &in, &out, NULL), DBW_OK);
        assert_near(out.steer_rad, 0.0, 0.1 + 1e-12);
        assert_near(out.steer_rad, prev, 0.01 + 1e-12);
        for (int i = 0; i < out.n_plan; i++) {
            assert_near(out.steer_plan_rad[i], 0.0, 0.1 + 1e-12);
            assert_near(out.steer_plan_rad[i], (i ? out.steer_plan_rad[i - 1] : prev),
                        0.01 + 1e-12);
        }
        active += !out.qp.unconstrained_feasible;
        prev = out.steer_rad;
    }
    assert_true(active > 10);
    ctl_lgpc_destroy(c);
    ctl_lgpc_law_destroy(law);
}

static void infeasible_and_nan_inputs_give_status_reason_and_no_nan(void **state)
{
    (void)state;
    struct ctl_vehicle_params vp = veh;
    struct ctl_lgpc_config cfg;
    ctl_lgpc_config_default(&cfg, &vp, 0.1);
    cfg.steer_max_rad = 0.1;
    cfg.steer_step_max_rad = 0.01;
    struct ctl_lgpc_law *law = ctl_lgpc_law_create();
    struct ctl_lgpc *c = ctl_lgpc_create();
    struct dbw_error err = {0};
    double yr[HM] = {0}, tr[HM] = {0};
    struct ctl_lgpc_input in = {.y_ref_m = yr, .theta_ref_rad = tr};
    struct ctl_lgpc_output out;
    /* no law yet */
    assert_status_err(ctl_lgpc_step(c, law, &in, &out, &err), DBW_E_STATE, &err);
    assert_status(ctl_lgpc_law_design(law, &cfg, 1.0, NULL), DBW_OK);
    /* the last command 0.3 rad is outside |delta| <= 0.1 and cannot come back
     * within one step of 0.01: no feasible plan */
    ctl_lgpc_reset(c, 0.3);
    assert_status_err(ctl_lgpc_step(c, law, &in, &out, &err), DBW_E_INFEASIBLE, &err);
    assert_int_equal(out.qp.reason, CTL_QP_INFEASIBLE);
    assert_true(strstr(err.msg, "infeasible") != NULL);
    assert_true(out.steer_rad == 0.3 && out.steer_step_rad == 0.0);
    /* NaN reference: rejected whole, state unchanged */
    ctl_lgpc_reset(c, 0.0);
    yr[7] = NAN;
    assert_status_err(ctl_lgpc_step(c, law, &in, &out, &err), DBW_E_INVALID_ARG, &err);
    assert_true(strstr(err.msg, "y_ref_m[7]") != NULL);
    assert_false(isnan(out.steer_rad));
    yr[7] = 0;
    /* the heading reference (n2_theta entries) is checked the same way, to its last entry */
    assert_true(cfg.n2_theta >= 1);
    tr[cfg.n2_theta - 1] = NAN;
    assert_status_err(ctl_lgpc_step(c, law, &in, &out, &err), DBW_E_INVALID_ARG, &err);
    char want[64];
    snprintf(want, sizeof want, "theta_ref_rad[%d]", cfg.n2_theta - 1);
    assert_true(strstr(err.msg, want) != NULL);
    tr[cfg.n2_theta - 1] = 0;
    in.has_steer_measured = 1;
    in.steer_measured_rad = NAN;
    assert_status_err(ctl_lgpc_step(c, law, &in, &out, &err), DBW_E_INVALID_ARG, &err);
    assert_true(strstr(err.msg, "steer_measured_rad") != NULL);
    in.has_steer_measured = 0;
    in.theta_rad = INFINITY;
    assert_status_err(ctl_lgpc_step(c, law, &in, &out, &err), DBW_E_INVALID_ARG, &err);
    in.theta_rad = 0;
    assert_status_err(ctl_lgpc_step(c, law, &in, &out, &err), DBW_OK, &err);
    assert_true(out.steer_rad == 0.0);
    /* bad designs are rejected with the field named, law unchanged */
    cfg.r = 0;
    assert_status_err(ctl_lgpc_law_design(law, &cfg, 2.0, &err), DBW_E_RANGE, &err);
    assert_true(strstr(err.msg, "r = 0") != NULL);
    assert_true(ctl_lgpc_law_speed(law) == 1.0);
    cfg.r = 1;
    cfg.nu = 31;
    assert_status_err(ctl_lgpc_law_design(law, &cfg, 2.0, &err), DBW_E_RANGE, &err);
    assert_true(strstr(err.msg, "nu = 31") != NULL);
    cfg.nu = 30;
    assert_status_err(ctl_lgpc_law_design(law, &cfg, NAN, &err), DBW_E_RANGE, &err);
    cfg.delay_comp = 1;
    cfg.steer_delay_s = 10.0;
    assert_status_err(ctl_lgpc_law_design(law, &cfg, 1.0, &err), DBW_E_RANGE, &err);
    assert_true(strstr(err.msg, "CTL_DELAY_MAX") != NULL);
    ctl_lgpc_destroy(c);
    ctl_lgpc_law_destroy(law);
}

/* J2 redesigns the law on the daemon's aperiodic server, a real-time
 * thread: a redesign (and a refused one) allocates nothing once the handle
 * exists, and a failed design leaves the published law as it was. */
static void law_redesign_allocates_nothing_and_keeps_law_on_failure(void **state)
{
    (void)state;
    struct ctl_vehicle_params vp = veh;
    struct ctl_lgpc_config cfg;
    ctl_lgpc_config_default(&cfg, &vp, 0.1);
    cfg.delay_comp = 1;
    struct ctl_lgpc_law *law = ctl_lgpc_law_create();
    assert_non_null(law);
    assert_status(ctl_lgpc_law_design(law, &cfg, 1.0, NULL), DBW_OK);
    double k1[YM];
    int n1 = 0;
    assert_status(ctl_lgpc_law_gain(law, k1, YM, &n1), DBW_OK);
    size_t a0 = ctl_alloc_count();
    for (int i = 1; i <= 20; i++)
        assert_status(ctl_lgpc_law_design(law, &cfg, 0.2 * i, NULL), DBW_OK);
    struct ctl_lgpc_config bad = cfg;
    bad.r = -1.0;
    struct dbw_error err;
    assert_true(ctl_lgpc_law_design(law, &bad, 1.0, &err) != DBW_OK);
    assert_int_equal(ctl_alloc_count() - a0, 0);
    assert_near(ctl_lgpc_law_speed(law), 4.0, 0.0);
    assert_status(ctl_lgpc_law_design(law, &cfg, 1.0, NULL), DBW_OK);
    double k2[YM];
    int n2 = 0;
    assert_status(ctl_lgpc_law_gain(law, k2, YM, &n2), DBW_OK);
    assert_int_equal(n1, n2);
    assert_memory_equal(k1, k2, sizeof(double) * (size_t)n1);
    ctl_lgpc_law_destroy(law);
}

static void law_copy_and_speed_validity(void **state)
{
    (void)state;
    struct ctl_vehicle_params vp = veh;
    struct ctl_lgpc_config cfg;
    ctl_lgpc_config_default(&cfg, &vp, 0.1);
    struct ctl_lgpc_law *a = ctl_lgpc_law_create(), *b = ctl_lgpc_law_create();
    assert_false(ctl_lgpc_law_valid_for(a, 1.0, 0.1));
    assert_true(isnan(ctl_lgpc_law_speed(a)));
    assert_status(ctl_lgpc_law_design(a, &cfg, 1.0, NULL), DBW_OK);
    assert_true(ctl_lgpc_law_valid_for(a, 1.05, 0.1));
    assert_false(ctl_lgpc_law_valid_for(a, 1.2, 0.1));
    size_t a0 = ctl_alloc_count();
    ctl_lgpc_law_copy(b, a);
    assert_int_equal(ctl_alloc_count() - a0, 0);
    assert_true(ctl_lgpc_law_valid_for(b, 1.0, 0.0));
    double ka[YM], kb[YM];
    int na, nb;
    ctl_lgpc_law_gain(a, ka, YM, &na);
    ctl_lgpc_law_gain(b, kb, YM, &nb);
    assert_int_equal(na, nb);
    assert_memory_equal(ka, kb, sizeof(double) * (size_t)na);
    /* a law designed at another speed has another gain */
    assert_status(ctl_lgpc_law_design(a, &cfg, 3.0, NULL), DBW_OK);
    ctl_lgpc_law_gain(a, ka, YM, &na);
    assert_true(fabs(ka[0] - kb[0]) > 1e-6);
    ctl_lgpc_law_destroy(a);
    ctl_lgpc_law_destroy(b);
}

/* One LGPC sample of the lane-change tests: the reference is the straight
 * line y = 1 seen from the pose s (30 points 0.1 m apart, local frame), the
 * measured steering angle is fed back; returns the commanded angle. */
static double lane_change_step(struct ctl_lgpc *c, const struct ctl_lgpc_law *law,
                               const struct ctl_pose *s, double steer_measured_rad)
{
    double yr[HM], tr[HM];
    for (int j = 0; j < 30; j++) {
        struct ctl_pose w = {s->x_m + 0.1 * (j + 1), 1.0, 0.0}, l;
        ctl_abs2local(s, &w, &l);
        yr[j] = l.y_m;
        tr[j] = l.theta_rad;
    }
    struct ctl_lgpc_input in = {.y_ref_m = yr,
                                .theta_ref_rad = tr,
                                .has_steer_measured = 1,
                                .steer_measured_rad = steer_measured_rad};
    struct ctl_lgpc_output out;
    assert_status(ctl_lgpc_step(c, law, &in, &out, NULL), DBW_OK);
    return out.steer_rad;
}

/* Overshoot over y = 1 and lateral IAE (sample 0.1 s) accumulated over a run. */
static void lane_change_score(double y_m, double *overshoot, double *iae)
{
    *overshoot = fmax(*overshoot, y_m - 1.0);
    *iae += fabs(y_m - 1.0) * 0.1;
}

/* Closed loop on a lane offset of 1 m at 1 m/s with a slow steering drive
 * (delay 0.2 s, lag 0.4 s): the kinematic plant (1) is driven through the
 * drive model; the controller with delay compensation (the drive in its
 * prediction) against the paper's model (6). The compensated loop must
 * overshoot less and settle with a smaller lateral error integral. */
static void run_lane_change(int delay_comp, double *overshoot, double *iae)
{
    struct ctl_vehicle_params vp = veh;
    struct ctl_lgpc_config cfg;
    ctl_lgpc_config_default(&cfg, &vp, 0.1);
    cfg.r = 10;
    cfg.steer_max_rad = 0.5;
    cfg.steer_step_max_rad = 0.04;
    cfg.delay_comp = delay_comp;
    cfg.steer_lag_s = 0.4;
    cfg.steer_delay_s = 0.2;
    struct ctl_lgpc_law *law = ctl_lgpc_law_create();
    assert_status(ctl_lgpc_law_design(law, &cfg, 1.0, NULL), DBW_OK);
    struct ctl_lgpc *c = ctl_lgpc_create();
    struct ctl_steer_model drive;
    ctl_steer_model_init(&drive, 0.1, 0.4, 0.2, 0.0, NULL);
    struct ctl_pose s = {0, 0, 0};
    *overshoot = 0.0;
    *iae = 0.0;
    for (int k = 0; k < 300; k++) {
        double cmd = lane_change_step(c, law, &s, drive.steer_rad);
        double act = ctl_steer_model_push(&drive, cmd);
        ctl_kin_step(&vp, &s, 1.0, act, 0.1, &s);
        lane_change_score(s.y_m, overshoot, iae);
    }
    ctl_lgpc_destroy(c);
    ctl_lgpc_law_destroy(law);
}

/* The QP's warm start (default CTL_QP_WARM_SAME: the previous sample's
 * active set; CTL_QP_WARM_SHIFT: that set one step on) changes where each
 * solve starts, never the step:
 * in a closed loop with tight limits (a 2 m lane change, |delta| <= 0.15,
 * |d_delta| <= 0.01 per sample) every command equals that of a cold-started
 * controller (CTL_QP_WARM_OFF), and most constrained samples are solved
 * from the guess, in both warm modes. */
/* The 30 references of a straight lane at y = y_m ahead of the pose s, in
 * s's frame (the lane changes of the warm-start tests). */
static void lane_refs(const struct ctl_pose *s, double y_m, double *yr, double *tr)
{
    for (int j = 0; j < 30; j++) {
        struct ctl_pose p = {s->x_m + 0.1 * (j + 1), y_m, 0.0}, l;
        ctl_abs2local(s, &p, &l);
        yr[j] = l.y_m;
        tr[j] = l.theta_rad;
    }
}

/* One closed loop of warm_started_steps_...: the lgpc with cw's warm mode
 * drives, a cold one (CTL_QP_WARM_OFF) steps on the same inputs. */
static void warm_against_cold_run(struct ctl_lgpc_config cw, int *constrained, int *from_guess,
                                  int *rejected, double *worst)
{
    struct ctl_vehicle_params vp = veh;
    struct ctl_lgpc_config cc = cw;
    cc.qp_warm = CTL_QP_WARM_OFF;
    struct ctl_lgpc_law *lw = ctl_lgpc_law_create(), *lc = ctl_lgpc_law_create();
    assert_status(ctl_lgpc_law_design(lw, &cw, 1.0, NULL), DBW_OK);
    assert_status(ctl_lgpc_law_design(lc, &cc, 1.0, NULL), DBW_OK);
    struct ctl_lgpc *w = ctl_lgpc_create(), *c = ctl_lgpc_create();
    struct ctl_pose s = {0, 0, 0};
    *constrained = *from_guess = *rejected = 0;
    *worst = 0.0;
    for (int k = 0; k < 300; k++) {
        double yr[HM], tr[HM];
        lane_refs(&s, 2.0, yr, tr);
        struct ctl_lgpc_input in = {.y_ref_m = yr, .theta_ref_rad = tr};
        struct ctl_lgpc_output ow, oc;
        assert_status(ctl_lgpc_step(w, lw, &in, &ow, NULL), DBW_OK);
        assert_status(ctl_lgpc_step(c, lc, &in, &oc, NULL), DBW_OK);
        assert_int_equal(oc.qp.warm_start, CTL_QP_START_COLD);
        *worst = fmax(*worst, fabs(ow.steer_rad - oc.steer_rad));
        for (int i = 0; i < ow.n_plan; i++)
            *worst = fmax(*worst, fabs(ow.steer_plan_rad[i] - oc.steer_plan_rad[i]));
        if (!oc.qp.unconstrained_feasible)
            (*constrained)++;
        *from_guess += ow.qp.warm_start == CTL_QP_START_GUESS;
        *rejected += ow.qp.warm_start == CTL_QP_START_GUESS_REJECTED;
        ctl_kin_step(&vp, &s, 1.0, ow.steer_rad, 0.1, &s);
    }
    /* a reset forgets the remembered set: the next solve starts cold */
    ctl_lgpc_reset(w, 0.0);
    double yr[HM], tr[HM];
    for (int j = 0; j < 30; j++) {
        yr[j] = 2.0;
        tr[j] = 0.0;
    }
    struct ctl_lgpc_input in = {.y_ref_m = yr, .theta_ref_rad = tr};
    struct ctl_lgpc_output ow;
    assert_status(ctl_lgpc_step(w, lw, &in, &ow, NULL), DBW_OK);
    assert_false(ow.qp.unconstrained_feasible);
    assert_int_equal(ow.qp.warm_start, CTL_QP_START_COLD);
    ctl_lgpc_destroy(w);
    ctl_lgpc_destroy(c);
    ctl_lgpc_law_destroy(lw);
    ctl_lgpc_law_destroy(lc);
}

static void warm_started_steps_equal_cold_ones_in_a_closed_loop(void **state)
{
    (void)state;
    struct ctl_vehicle_params vp = veh;
    struct ctl_lgpc_config cw;
    ctl_lgpc_config_default(&cw, &vp, 0.1);
    assert_int_equal(cw.qp_warm, CTL_QP_WARM_SAME);
    cw.steer_max_rad = 0.15;
    cw.steer_step_max_rad = 0.01;
    for (int mode = 0; mode < 2; mode++) {
        cw.qp_warm = mode ? CTL_QP_WARM_SHIFT : CTL_QP_WARM_SAME;
        int constrained, from_guess, rejected;
        double worst;
        warm_against_cold_run(cw, &constrained, &from_guess, &rejected, &worst);
        printf("# %s: 300 samples, %d constrained: %d solved from the guess, %d guesses "
               "rejected; max |warm - cold| over commands and plans %.2e rad\n",
               mode ? "shift" : "same", constrained, from_guess, rejected, worst);
        assert_near(worst, 0.0, 1e-9);
        assert_true(constrained >= 20);
        assert_true(2 * from_guess >= constrained);
    }
    cw.qp_warm = (enum ctl_qp_warm)7;
    struct ctl_lgpc_law *bad = ctl_lgpc_law_create();
    struct dbw_error err = {0};
    assert_status_err(ctl_lgpc_law_design(bad, &cw, 1.0, &err), DBW_E_RANGE, &err);
    assert_non_null(strstr(err.msg, "qp_warm = 7"));
    ctl_lgpc_law_destroy(bad);
}

/* A law brings the warm-start cache of its factor (built by
 * ctl_lgpc_law_design, in the daemon's J2): after a redesign in the middle
 * of a constrained closed loop, the warm-started steps use it and build
 * none (ctl_qp_info.cache_built stays 0), where a solver given no cache
 * builds one in the step; the commands equal a cold controller's. */
static void a_new_law_brings_its_warm_start_cache_to_the_step(void **state)
{
    (void)state;
    struct ctl_vehicle_params vp = veh;
    struct ctl_lgpc_config cw;
    ctl_lgpc_config_default(&cw, &vp, 0.1);
    cw.steer_max_rad = 0.15;
    cw.steer_step_max_rad = 0.01;
    struct ctl_lgpc_config cc = cw;
    cc.qp_warm = CTL_QP_WARM_OFF;
    struct ctl_lgpc_law *lw = ctl_lgpc_law_create(), *lc = ctl_lgpc_law_create();
    assert_status(ctl_lgpc_law_design(lw, &cw, 1.0, NULL), DBW_OK);
    assert_status(ctl_lgpc_law_design(lc, &cc, 1.0, NULL), DBW_OK);
    struct ctl_lgpc *w = ctl_lgpc_create(), *c = ctl_lgpc_create();
    struct ctl_pose s = {0, 0, 0};
    int warm_steps = 0, built = 0, warm_after = 0;
    double worst = 0.0;
    for (int k = 0; k < 200; k++) {
        if (k == 60 || k == 120) { /* new laws, as J2 publishes them */
            double v = k == 60 ? 1.3 : 0.8;
            assert_status(ctl_lgpc_law_design(lw, &cw, v, NULL), DBW_OK);
            assert_status(ctl_lgpc_law_design(lc, &cc, v, NULL), DBW_OK);
        }
        double yr[HM], tr[HM];
        lane_refs(&s, k < 100 ? 2.0 : -1.0, yr, tr);
        struct ctl_lgpc_input in = {.y_ref_m = yr, .theta_ref_rad = tr};
        struct ctl_lgpc_output ow, oc;
        assert_status(ctl_lgpc_step(w, lw, &in, &ow, NULL), DBW_OK);
        assert_status(ctl_lgpc_step(c, lc, &in, &oc, NULL), DBW_OK);
        worst = fmax(worst, fabs(ow.steer_rad - oc.steer_rad));
        const int warm = ow.qp.warm_start != CTL_QP_START_COLD;
        warm_steps += warm;
        built += ow.qp.cache_built;
        if (warm && (k >= 60 && k < 70))
            warm_after++;
        ctl_kin_step(&vp, &s, 1.0, ow.steer_rad, 0.1, &s);
    }
    printf("# 200 samples, 2 redesigns: %d warm-started steps (%d in the 10 after the first "
           "redesign), %d built a cache; max |warm - cold| %.2e rad\n",
           warm_steps, warm_after, built, worst);
    assert_true(warm_steps >= 20);
    assert_true(warm_after >= 1);
    assert_int_equal(built, 0);
    assert_near(worst, 0.0, 1e-9);
    ctl_lgpc_destroy(w);
    ctl_lgpc_destroy(c);
    ctl_lgpc_law_destroy(lw);
    ctl_lgpc_law_destroy(lc);
}

static void delay_compensation_reduces_overshoot_with_a_slow_steering_drive(void **state)
{
    (void)state;
    double os0, iae0, os1, iae1;
    run_lane_change(0, &os0, &iae0);
    run_lane_change(1, &os1, &iae1);
    printf("# lane change 1 m, drive delay 0.2 s + lag 0.4 s: overshoot %.3f m -> %.3f m, "
           "IAE %.3f -> %.3f m s (without -> with delay compensation)\n",
           os0, os1, iae0, iae1);
    assert_true(os1 < os0);
    assert_true(iae1 < iae0);
}

/* The same lane change against the library's nonlinear kinematic plant
 * (ctl_plant: continuous first-order lag with rate limit after a pure delay,
 * RK4 sub-steps), the drive slowed to delay 0.2 s, lag 0.4 s, 0.4 rad/s; the
 * controller's drive model has no rate limit, so this is not the model it
 * predicts with. The measured actual steering is fed back. */
static void run_lane_change_plant(int delay_comp, double *overshoot, double *iae)
{
    struct ctl_vehicle_params vp = veh;
    vp.steer_delay_s = 0.2;
    vp.steer_lag_s = 0.4;
    struct ctl_lgpc_config cfg;
    ctl_lgpc_config_default(&cfg, &vp, 0.1);
    cfg.r = 10;
    cfg.delay_comp = delay_comp;
    struct ctl_lgpc_law *law = ctl_lgpc_law_create();
    assert_status(ctl_lgpc_law_design(law, &cfg, 1.0, NULL), DBW_OK);
    struct ctl_lgpc *c = ctl_lgpc_create();
    struct ctl_plant *pl;
    struct dbw_error err = {0};
    if (ctl_plant_create(&vp, CTL_PLANT_KINEMATIC, &pl, &err) != DBW_OK)
        fail_msg("%s", err.msg);
    struct ctl_pose start = {0, 0, 0};
    assert_status(ctl_plant_reset(pl, &start, 1.0), DBW_OK);
    double throttle = vp.rolling_resist_n / vp.drive_force_max_n;
    *overshoot = 0.0;
    *iae = 0.0;
    for (int k = 0; k < 300; k++) {
        struct ctl_plant_state ps;
        ctl_plant_state(pl, &ps);
        struct ctl_pose s = {ps.x_m, ps.y_m, ps.theta_rad};
        double cmd = lane_change_step(c, law, &s, ps.steer_rad);
        assert_status(ctl_plant_step(pl, cmd, throttle, 0.0, 0.1), DBW_OK);
        lane_change_score(ps.y_m, overshoot, iae);
    }
    ctl_plant_destroy(pl);
    ctl_lgpc_destroy(c);
    ctl_lgpc_law_destroy(law);
}

static void delay_compensation_helps_against_the_nonlinear_plant_drive(void **state)
{
    (void)state;
    double os0, iae0, os1, iae1;
    run_lane_change_plant(0, &os0, &iae0);
    run_lane_change_plant(1, &os1, &iae1);
    printf("# ctl_plant lane change 1 m, drive delay 0.2 s + lag 0.4 s + 0.4 rad/s: overshoot %.3f "
           "m -> "
           "%.3f m, IAE %.3f -> %.3f m s (without -> with delay compensation)\n",
           os0, os1, iae0, iae1);
    assert_true(os1 < os0);
    assert_true(iae1 < iae0);
}

/* The largest sizes: N2 = [50 50], Nu = 50 (200 one-sided constraints),
 * tight limits: the step solves it and its solution satisfies KKT. */
static void largest_horizon_with_200_constraints_is_solved_exactly(void **state)
{
    (void)state;
    struct ctl_vehicle_params vp = veh;
    struct ctl_lgpc_config cfg;
    ctl_lgpc_config_default(&cfg, &vp, 0.1);
    cfg.n2_y = cfg.n2_theta = cfg.nu = CTL_HORIZON_MAX;
    cfg.steer_max_rad = 0.15;
    cfg.steer_step_max_rad = 0.01;
    struct ctl_lgpc_law *law = ctl_lgpc_law_create();
    assert_status(ctl_lgpc_law_design(law, &cfg, 1.0, NULL), DBW_OK);
    struct ctl_lgpc *c = ctl_lgpc_create();
    struct ctl_qp *qp = ctl_qp_create();
    double yr[HM], tr[HM];
    for (int j = 0; j < HM; j++) {
        double x = 0.1 * (j + 1);
        yr[j] = 2.0 * (1 - exp(-x)) - 0.3 * sin(x);
        tr[j] = 0.2 * sin(x);
    }
    struct ctl_lgpc_input in = {.y_ref_m = yr, .theta_ref_rad = tr};
    for (int k = 0; k < 10; k++) {
        assert_status(ctl_lgpc_qp(c, law, &in, &qb, &qp_p, NULL), DBW_OK);
        double prev_plan0;
        struct ctl_lgpc_output out;
        double x[HM], lbx[HM], la[HM];
        struct ctl_qp_info info;
        assert_status(ctl_qp_solve(qp, &qp_p, x, lbx, la, &info, NULL), DBW_OK);
        double k_res = kkt(&qp_p, x, lbx, la);
        assert_true(k_res < 1e-8);
        struct dbw_error err = {0};
        if (ctl_lgpc_step(c, law, &in, &out, &err) != DBW_OK)
            fail_msg("step %d: %s", k, err.msg);
        prev_plan0 = out.steer_plan_rad[0] - out.steer_step_rad;
        for (int i = 0; i < HM; i++) {
            double du = out.steer_plan_rad[i] - (i ? out.steer_plan_rad[i - 1] : prev_plan0);
            assert_near_lt(du, x[i], 1e-10);
        }
        if (k == 0)
            printf("# N = 50: %d active of 200, %d iterations, %llu flops\n",
                   out.qp.active_set_size, out.qp.iterations, (unsigned long long)out.flops);
        assert_true(k > 0 || out.qp.active_set_size > 0);
    }
    ctl_qp_destroy(qp);
    ctl_lgpc_destroy(c);
    ctl_lgpc_law_destroy(law);
}

static void no_allocation_in_any_step_after_design(void **state)
{
    (void)state;
    struct ctl_vehicle_params vp = veh;
    struct ctl_lgpc_config cfg;
    ctl_lgpc_config_default(&cfg, &vp, 0.1);
    cfg.steer_max_rad = 0.1;
    cfg.steer_step_max_rad = 0.01;
    struct ctl_lgpc_law *lc = ctl_lgpc_law_create(), *lu = ctl_lgpc_law_create(),
                        *ld = ctl_lgpc_law_create(), *slot = ctl_lgpc_law_create();
    assert_status(ctl_lgpc_law_design(lc, &cfg, 1.0, NULL), DBW_OK);
    cfg.delay_comp = 1;
    assert_status(ctl_lgpc_law_design(ld, &cfg, 1.0, NULL), DBW_OK);
    cfg.constrained = 0;
    cfg.delay_comp = 0;
    assert_status(ctl_lgpc_law_design(lu, &cfg, 1.0, NULL), DBW_OK);
    struct ctl_lgpc *c = ctl_lgpc_create(), *cu = ctl_lgpc_create(), *cd = ctl_lgpc_create();
    double yr[HM], tr[HM];
    for (int j = 0; j < 30; j++) {
        yr[j] = 1.0;
        tr[j] = 0.1;
    }
    struct ctl_lgpc_input in = {.y_ref_m = yr, .theta_ref_rad = tr, .want_plan = 1};
    struct ctl_lgpc_output out;
    struct dbw_error err;
    int active = 0;
    size_t a0 = ctl_alloc_count();
    for (int k = 0; k < 50; k++) {
        assert_status_err(ctl_lgpc_step(c, lc, &in, &out, &err), DBW_OK, &err);
        active += out.qp.active_set_size > 0;
        assert_status_err(ctl_lgpc_step(cu, lu, &in, &out, &err), DBW_OK, &err);
        assert_status_err(ctl_lgpc_step(cd, ld, &in, &out, &err), DBW_OK, &err);
        ctl_lgpc_law_copy(slot, (k & 1) ? lc : ld);
        assert_true(ctl_lgpc_law_valid_for(slot, 1.0, 0.1));
    }
    yr[0] = NAN; /* the error path formats a reason: still no allocation */
    assert_status_err(ctl_lgpc_step(c, lc, &in, &out, &err), DBW_E_INVALID_ARG, &err);
    assert_int_equal(ctl_alloc_count() - a0, 0);
    assert_true(active > 0);
    ctl_lgpc_destroy(c);
    ctl_lgpc_destroy(cu);
    ctl_lgpc_destroy(cd);
    ctl_lgpc_law_destroy(lc);
    ctl_lgpc_law_destroy(lu);
    ctl_lgpc_law_destroy(ld);
    ctl_lgpc_law_destroy(slot);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(step_matrix_equals_simulated_step_response_of_model_6),
        cmocka_unit_test(law_redesign_allocates_nothing_and_keeps_law_on_failure),
        cmocka_unit_test(delay_compensated_step_matrix_equals_simulated_delayed_lagged_model),
        cmocka_unit_test(gain_row_equals_brute_force_least_squares_of_20),
        cmocka_unit_test(unconstrained_step_is_gain_row_times_error_to_free_response),
        cmocka_unit_test(constrained_step_satisfies_kkt_and_equals_nlopt_on_random_problems),
        cmocka_unit_test(feasible_unconstrained_case_returns_the_analytic_law),
        cmocka_unit_test(tight_limits_are_met_exactly_not_by_clipping),
        cmocka_unit_test(infeasible_and_nan_inputs_give_status_reason_and_no_nan),
        cmocka_unit_test(law_copy_and_speed_validity),
        cmocka_unit_test(warm_started_steps_equal_cold_ones_in_a_closed_loop),
        cmocka_unit_test(a_new_law_brings_its_warm_start_cache_to_the_step),
        cmocka_unit_test(delay_compensation_reduces_overshoot_with_a_slow_steering_drive),
        cmocka_unit_test(delay_compensation_helps_against_the_nonlinear_plant_drive),
        cmocka_unit_test(largest_horizon_with_200_constraints_is_solved_exactly),
        cmocka_unit_test(no_allocation_in_any_step_after_design),
    };
    return cmocka_run_group_tests(tests, setup, NULL);
}
