/* test_ctl_qp.c: the dense QP solver (Goldfarb-Idnani dual active set)
 * against NLopt's SLSQP on random feasible problems, its KKT conditions,
 * the unconstrained shortcut, failure statuses, the warm start (same
 * solution from any guess), the kept factor, and no allocation per solve. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <malloc.h>

#include <cmocka.h>

#include "dbw_test_assert.h"
#include <nlopt.h>

#include "control/ctl.h"
#include "ctl_alloc_count.h"

#define NM CTL_HORIZON_MAX
#define MM CTL_QP_ROWS_MAX

static uint64_t rng_state = 0x9e3779b97f4a7c15ull;
static double urand(void) /* [0, 1) */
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

struct prob {
    int n, m;
    double H[NM * NM], g[NM], lb[NM], ub[NM], A[MM * NM], lbA[MM], ubA[MM];
    struct ctl_qp_problem p;
};

/* A random strictly convex problem with a known interior-ish feasible point
 * and a gradient pushing the unconstrained optimum outside the bounds. */
static void make_random(struct prob *P, int n, int m, double push)
{
    double M[NM * NM], xf[NM];
    P->n = n;
    P->m = m;
    for (int i = 0; i < n * n; i++)
        M[i] = srand1();
    for (int i = 0; i < n; i++)
        for (int j = 0; j < n; j++) {
            double s = (i == j) ? 0.1 * n : 0.0;
            for (int k = 0; k < n; k++)
                s += M[i * n + k] * M[j * n + k];
            P->H[i * n + j] = s;
        }
    for (int i = 0; i < n; i++) {
        xf[i] = 0.5 * srand1();
        P->lb[i] = xf[i] - 0.05 - urand();
        P->ub[i] = xf[i] + 0.05 + urand();
        P->g[i] = push * srand1() * n;
    }
    for (int j = 0; j < m; j++) {
        double s = 0.0;
        for (int i = 0; i < n; i++) {
            P->A[j * n + i] = (urand() < 0.6) ? srand1() : 0.0;
            s += P->A[j * n + i] * xf[i];
        }
        P->lbA[j] = s - 0.02 - 0.5 * urand();
        P->ubA[j] = s + 0.02 + 0.5 * urand();
    }
    P->p = (struct ctl_qp_problem){n, m, P->H, P->g, P->lb, P->ub, P->A, P->lbA, P->ubA};
}

/* ---- NLopt SLSQP reference ---------------------------------------------- */
static double nl_obj(unsigned n, const double *x, double *grad, void *data)
{
    const struct prob *P = data;
    double f = 0.0;
    for (unsigned i = 0; i < n; i++) {
        double hx = 0.0;
        for (unsigned j = 0; j < n; j++)
            hx += P->H[i * n + j] * x[j];
        f += 0.5 * x[i] * hx + P->g[i] * x[i];
        if (grad)
            grad[i] = hx + P->g[i];
    }
    return f;
}
/* c(x) <= 0: rows 0..m-1: A x - ubA, rows m..2m-1: lbA - A x */
static void nl_cons(unsigned mm, double *res, unsigned n, const double *x, double *grad, void *data)
{
    const struct prob *P = data;
    unsigned m = mm / 2;
    for (unsigned j = 0; j < m; j++) {
        double s = 0.0;
        for (unsigned i = 0; i < n; i++)
            s += P->A[j * n + i] * x[i];
        res[j] = s - P->ubA[j];
        res[m + j] = P->lbA[j] - s;
        if (grad)
            for (unsigned i = 0; i < n; i++) {
                grad[j * n + i] = P->A[j * n + i];
                grad[(m + j) * n + i] = -P->A[j * n + i];
            }
    }
}

static int nlopt_solve(struct prob *P, double *x)
{
    nlopt_opt o = nlopt_create(NLOPT_LD_SLSQP, (unsigned)P->n);
    nlopt_set_min_objective(o, nl_obj, P);
    nlopt_set_lower_bounds(o, P->lb);
    nlopt_set_upper_bounds(o, P->ub);
    if (P->m > 0) {
        double tol[2 * MM];
        for (int j = 0; j < 2 * P->m; j++)
            tol[j] = 0.0;
        nlopt_add_inequality_mconstraint(o, (unsigned)(2 * P->m), nl_cons, P, tol);
    }
    /* Tight tolerances: only the step criterion, at rounding level. */
    nlopt_set_xtol_rel(o, 1e-16);
    nlopt_set_xtol_abs1(o, 1e-15);
    nlopt_set_maxeval(o, 100000);
    for (int i = 0; i < P->n; i++)
        x[i] = 0.5 * (P->lb[i] + P->ub[i]);
    double f;
    nlopt_result r = nlopt_optimize(o, x, &f);
    /* SLSQP's line search can stop early on these; restarting it from its own
     * answer (a fresh quasi-Newton model) converges to rounding level. */
    for (int again = 0; again < 3 && (r > 0 || r == NLOPT_ROUNDOFF_LIMITED); again++)
        r = nlopt_optimize(o, x, &f);
    nlopt_destroy(o);
    return r > 0 || r == NLOPT_ROUNDOFF_LIMITED;
}

/* KKT residuals of (x, lam_box, lam_A): stationarity, primal feasibility,
 * dual sign + complementarity. Returns the worst. */
static double kkt_worst(const struct prob *P, const double *x, const double *lb_, const double *la)
{
    int n = P->n, m = P->m;
    double worst = 0.0;
    for (int i = 0; i < n; i++) {
        double s = P->g[i] + lb_[i];
        for (int j = 0; j < n; j++)
            s += P->H[i * n + j] * x[j];
        for (int j = 0; j < m; j++)
            s += P->A[j * n + i] * la[j];
        worst = fmax(worst, fabs(s));
        /* primal */
        worst = fmax(worst, fmax(P->lb[i] - x[i], x[i] - P->ub[i]));
        /* dual sign and complementarity */
        if (lb_[i] > 0)
            worst = fmax(worst, fabs(lb_[i] * (P->ub[i] - x[i])));
        if (lb_[i] < 0)
            worst = fmax(worst, fabs(lb_[i] * (x[i] - P->lb[i])));
    }
    for (int j = 0; j < m; j++) {
        double ax = 0.0;
        for (int i = 0; i < n; i++)
            ax += P->A[j * n + i] * x[i];
        worst = fmax(worst, fmax(P->lbA[j] - ax, ax - P->ubA[j]));
        if (la[j] > 0)
            worst = fmax(worst, fabs(la[j] * (P->ubA[j] - ax)));
        if (la[j] < 0)
            worst = fmax(worst, fabs(la[j] * (ax - P->lbA[j])));
    }
    return worst;
}

static double infeas(const struct prob *P, const double *x)
{
    double w = 0.0;
    for (int i = 0; i < P->n; i++)
        w = fmax(w, fmax(P->lb[i] - x[i], x[i] - P->ub[i]));
    for (int j = 0; j < P->m; j++) {
        double ax = 0.0;
        for (int i = 0; i < P->n; i++)
            ax += P->A[j * P->n + i] * x[i];
        w = fmax(w, fmax(P->lbA[j] - ax, ax - P->ubA[j]));
    }
    return w;
}

static struct prob P; /* large: keep off the stack */

/* Generic dense problems with many active constraints. Our answer must
 * satisfy KKT (which for a strictly convex QP certifies the unique optimum);
 * NLopt's SLSQP, with tolerances at rounding level, agrees to 1e-6 on most of
 * them but stalls short of the optimum on some (ROUNDOFF_LIMITED with up to
 * ~25 of 30 constraints active): there its objective is worse than ours and
 * its point is not a KKT point, so the disagreement is SLSQP's. The test
 * requires: KKT <= 1e-8 everywhere, agreement to 1e-6 on at least 50 of 70,
 * and in every disagreement SLSQP's point either has a higher objective than
 * ours or violates a constraint (by ~1e-10, which buys it a lower objective). */
static void random_problems_satisfy_kkt_and_match_nlopt_slsqp(void **state)
{
    (void)state;
    struct ctl_qp *qp = ctl_qp_create();
    assert_non_null(qp);
    int agree = 0, constrained_cases = 0, active_total = 0;
    const int total = 70;
    double worst_kkt = 0.0, worst_agree = 0.0;
    for (int t = 0; t < total; t++) {
        int n = 3 + (int)(urand() * 28);  /* 3 .. 30 */
        int m = (int)(urand() * (n + 1)); /* 0 .. n   */
        make_random(&P, n, m, 0.3 + 1.5 * urand());
        double x[NM], xr[NM], lbx[NM], la[MM];
        struct ctl_qp_info info;
        struct dbw_error err = {0};
        dbw_status_t st = ctl_qp_solve(qp, &P.p, x, lbx, la, &info, &err);
        if (st != DBW_OK)
            fail_msg("problem %d (n=%d m=%d): %s", t, n, m, err.msg);
        if (!info.unconstrained_feasible)
            constrained_cases++;
        active_total += info.active_set_size;
        double k = kkt_worst(&P, x, lbx, la);
        worst_kkt = fmax(worst_kkt, k);
        if (k > 1e-8)
            fail_msg("problem %d (n=%d m=%d): KKT residual %.3g", t, n, m, k);
        assert_true(nlopt_solve(&P, xr));
        double d = 0.0;
        for (int i = 0; i < n; i++)
            d = fmax(d, fabs(x[i] - xr[i]));
        double f = nl_obj((unsigned)n, x, NULL, &P), fr = nl_obj((unsigned)n, xr, NULL, &P);
        if (d <= 1e-6) {
            agree++;
            worst_agree = fmax(worst_agree, d);
        } else {
            printf("# problem %d (n=%d m=%d active=%d): |x - x_slsqp| = %.2e, f_slsqp - f = %.2e, "
                   "slsqp infeasibility %.1e\n",
                   t, n, m, info.active_set_size, d, fr - f, infeas(&P, xr));
            /* A disagreement is SLSQP's only if its point is no better
             * feasible point than ours: higher objective, or infeasible. */
            if (!(fr > f || infeas(&P, xr) > 1e-12))
                fail_msg("problem %d: SLSQP differs by %.3g with a feasible objective %.17g <= "
                         "ours %.17g",
                         t, d, fr, f);
        }
    }
    printf("# %d problems (%d with active constraints, mean active set %.1f): KKT max %.2e; "
           "%d agree with SLSQP to 1e-6 (max diff %.2e)\n",
           total, constrained_cases, (double)active_total / total, worst_kkt, agree, worst_agree);
    assert_true(constrained_cases >= 50);
    assert_true(agree >= 50);
    ctl_qp_destroy(qp);
}

static void feasible_unconstrained_minimiser_is_returned_and_flagged(void **state)
{
    (void)state;
    struct ctl_qp *qp = ctl_qp_create();
    make_random(&P, 12, 6, 0.0);
    for (int i = 0; i < 12; i++) {
        P.lb[i] = -1e3;
        P.ub[i] = 1e3;
        P.g[i] = srand1();
    }
    for (int j = 0; j < 6; j++) {
        P.lbA[j] = -1e3;
        P.ubA[j] = 1e3;
    }
    double x[NM], lbx[NM], la[MM];
    struct ctl_qp_info info;
    assert_status(ctl_qp_solve(qp, &P.p, x, lbx, la, &info, NULL), DBW_OK);
    assert_true(info.unconstrained_feasible);
    assert_int_equal(info.active_set_size, 0);
    assert_int_equal(info.iterations, 0);
    /* H x = -g */
    for (int i = 0; i < 12; i++) {
        double s = P.g[i];
        for (int j = 0; j < 12; j++)
            s += P.H[i * 12 + j] * x[j];
        assert_near_lt(s, 0.0, 1e-10);
        assert_true(lbx[i] == 0.0);
    }
    ctl_qp_destroy(qp);
}

static void infeasible_constraints_give_status_reason_and_no_nan(void **state)
{
    (void)state;
    struct ctl_qp *qp = ctl_qp_create();
    double H[4] = {2, 0, 0, 2}, g[2] = {0, 0}, lb[2] = {0, 0}, ub[2] = {1, 1};
    double A[2] = {1, 1}, lbA[1] = {5}, ubA[1] = {6};
    struct ctl_qp_problem p = {2, 1, H, g, lb, ub, A, lbA, ubA};
    double x[2] = {NAN, NAN};
    struct ctl_qp_info info;
    struct dbw_error err = {0};
    assert_status_err(ctl_qp_solve(qp, &p, x, NULL, NULL, &info, &err), DBW_E_INFEASIBLE, &err);
    assert_int_equal(info.reason, CTL_QP_INFEASIBLE);
    assert_true(strstr(err.msg, "infeasible") != NULL);
    assert_true(x[0] == 0.0 && x[1] == 0.0);
    ctl_qp_destroy(qp);
}

static void nan_and_bad_bounds_are_rejected_with_reason(void **state)
{
    (void)state;
    struct ctl_qp *qp = ctl_qp_create();
    double H[4] = {2, 0, 0, 2}, g[2] = {NAN, 0}, lb[2] = {0, 0}, ub[2] = {1, 1};
    struct ctl_qp_problem p = {2, 0, H, g, lb, ub, NULL, NULL, NULL};
    double x[2] = {NAN, NAN};
    struct ctl_qp_info info;
    struct dbw_error err = {0};
    assert_status_err(ctl_qp_solve(qp, &p, x, NULL, NULL, &info, &err), DBW_E_INVALID_ARG, &err);
    assert_int_equal(info.reason, CTL_QP_BAD_INPUT);
    assert_true(strstr(err.msg, "g[0]") != NULL);
    assert_false(isnan(x[0]) || isnan(x[1]));
    g[0] = 0;
    lb[1] = 2;
    assert_status_err(ctl_qp_solve(qp, &p, x, NULL, NULL, &info, &err), DBW_E_RANGE, &err);
    assert_true(strstr(err.msg, "box 1") != NULL);
    lb[1] = 0;
    H[3] = -1; /* not positive definite */
    assert_status_err(ctl_qp_solve(qp, &p, x, NULL, NULL, &info, &err), DBW_E_NUMERIC, &err);
    assert_int_equal(info.reason, CTL_QP_NOT_CONVEX);
    /* n out of range: refused before anything is written (x holds 2, not 51) */
    p.n = CTL_HORIZON_MAX + 1;
    x[0] = x[1] = 7.0;
    assert_status_err(ctl_qp_solve(qp, &p, x, NULL, NULL, &info, &err), DBW_E_INVALID_ARG, &err);
    assert_true(x[0] == 7.0 && x[1] == 7.0);
    ctl_qp_destroy(qp);
}

/* Each malformed problem is refused whole with the reason naming it, x
 * zeroed (with n in range): sizes outside [1, NMAX] / [0, MMAX], rows without their arrays,
 * a box with one side, H not symmetric or not finite, A not finite, an
 * empty row interval; and a positive definite H whose Cholesky factor has a
 * diagonal ratio below 1e-7 (condition beyond ~1e14) is refused as not
 * convex (H = diag(1, 1e-15): factor diagonal 1 and 3.2e-8). */
static void malformed_problems_are_refused_with_their_reason(void **state)
{
    (void)state;
    struct ctl_qp *qp = ctl_qp_create();
    static double A[(MM + 1) * 2], lbA[MM + 1], ubA[MM + 1];
    for (int j = 0; j < MM + 1; j++) {
        A[2 * j] = 1.0;
        A[2 * j + 1] = 0.0;
        lbA[j] = -1.0;
        ubA[j] = 1.0;
    }
    double H[4] = {2, 0, 0, 2}, g[2] = {1, 1}, lb[2] = {-1, -1}, ub[2] = {1, 1};
    double x[2];
    struct ctl_qp_info info;
    struct dbw_error err = {0};
    struct ctl_qp_problem ok = {2, 1, H, g, lb, ub, A, lbA, ubA}, p;
    assert_status_err(ctl_qp_solve(qp, &ok, x, NULL, NULL, &info, &err), DBW_OK, &err);
    assert_true(fabs(x[0] + 0.5) < 1e-12 && fabs(x[1] + 0.5) < 1e-12);
    static const struct {
        const char *what, *msg;
        dbw_status_t st;
    } want[] = {
        {"m above MMAX", "m = ", DBW_E_INVALID_ARG},
        {"m negative", "m = -1", DBW_E_INVALID_ARG},
        {"n zero", "n = 0", DBW_E_INVALID_ARG},
        {"one row, A NULL", "NULL H, g, A", DBW_E_INVALID_ARG},
        {"one row, lbA NULL", "NULL H, g, A", DBW_E_INVALID_ARG},
        {"lb without ub", "NULL H, g, A", DBW_E_INVALID_ARG},
        {"H not symmetric", "not symmetric", DBW_E_INVALID_ARG},
        {"H not finite", "H[1][1] not finite", DBW_E_INVALID_ARG},
        {"A not finite", "A[0][1] not finite", DBW_E_INVALID_ARG},
        {"empty row interval", "row 0", DBW_E_RANGE},
        {"ill-conditioned H", "not positive definite", DBW_E_NUMERIC},
    };
    for (size_t c = 0; c < sizeof want / sizeof want[0]; c++) {
        double Hc[4] = {2, 0, 0, 2}, Ac[2] = {1, 0}, lbc[1] = {-1}, ubc[1] = {1};
        p = ok;
        p.H = Hc;
        p.A = Ac;
        p.lbA = lbc;
        p.ubA = ubc;
        switch (c) {
        case 0:
            p.m = MM + 1;
            p.A = A;
            p.lbA = lbA;
            p.ubA = ubA;
            break;
        case 1: p.m = -1; break;
        case 2: p.n = 0; break;
        case 3: p.A = NULL; break;
        case 4: p.lbA = NULL; break;
        case 5: p.ub = NULL; break;
        case 6: Hc[1] = 0.5; break;
        case 7: Hc[3] = INFINITY; break;
        case 8: Ac[1] = NAN; break;
        case 9: lbc[0] = 1; break;
        case 10:
            Hc[0] = 1;
            Hc[3] = 1e-15;
            break;
        }
        x[0] = x[1] = NAN;
        err.msg[0] = 0;
        dbw_status_t st = ctl_qp_solve(qp, &p, x, NULL, NULL, &info, &err);
        if (st != want[c].st || !strstr(err.msg, want[c].msg))
            fail_msg("%s: %s (%s)", want[c].what, dbw_status_name(st), err.msg);
        /* info.status is the return status except for DBW_E_RANGE, where it stays
         * DBW_E_INVALID_ARG (as set before the checks): not asserted equal here */
        assert_int_not_equal(info.status, DBW_OK);
        assert_int_equal(info.reason, st == DBW_E_NUMERIC ? CTL_QP_NOT_CONVEX : CTL_QP_BAD_INPUT);
        if (p.n >= 1)
            assert_true(x[0] == 0.0 && x[1] == 0.0);
    }
    /* the same ill-conditioned H scaled to a condition of 1e12 is solved */
    double Hw[4] = {1, 0, 0, 1e-12};
    p = ok;
    p.H = Hw;
    p.m = 0;
    p.lb = p.ub = NULL;
    assert_status_err(ctl_qp_solve(qp, &p, x, NULL, NULL, &info, &err), DBW_OK, &err);
    assert_true(fabs(x[0] + 1.0) < 1e-9);
    ctl_qp_destroy(qp);
}

/* One-sided boxes: lb = -inf keeps the finite upper side, ub = +inf the
 * finite lower side. min (x - 2)^2 + (y + 2)^2 with x <= 1 (lb -inf) and
 * y >= -1 (ub +inf): x = 1, y = -1, both sides active with multiplier 2. */
static void one_sided_boxes_keep_their_finite_side(void **state)
{
    (void)state;
    struct ctl_qp *qp = ctl_qp_create();
    double H[4] = {2, 0, 0, 2}, g[2] = {-4, 4}, lb[2] = {-HUGE_VAL, -1}, ub[2] = {1, HUGE_VAL};
    struct ctl_qp_problem p = {2, 0, H, g, lb, ub, NULL, NULL, NULL};
    double x[2], lam[2];
    struct ctl_qp_info info;
    struct dbw_error err = {0};
    assert_status_err(ctl_qp_solve(qp, &p, x, lam, NULL, &info, &err), DBW_OK, &err);
    assert_true(fabs(x[0] - 1.0) < 1e-12 && fabs(x[1] + 1.0) < 1e-12);
    assert_int_equal(info.active_set_size, 2);
    assert_int_equal(info.unconstrained_feasible, 0);
    assert_true(fabs(fabs(lam[0]) - 2.0) < 1e-9 && fabs(fabs(lam[1]) - 2.0) < 1e-9);
    /* the open sides never bind: the minimiser inside them is returned as is */
    g[0] = 4;
    g[1] = -4; /* minimiser (-2, 2): x <= 1 and y >= -1 hold */
    assert_status_err(ctl_qp_solve(qp, &p, x, lam, NULL, &info, &err), DBW_OK, &err);
    assert_true(fabs(x[0] + 2.0) < 1e-12 && fabs(x[1] - 2.0) < 1e-12);
    assert_int_equal(info.unconstrained_feasible, 1);
    ctl_qp_destroy(qp);
}

static void iteration_bound_stops_with_reason(void **state)
{
    (void)state;
    struct ctl_qp *qp = ctl_qp_create();
    make_random(&P, 20, 10, 3.0);
    double x[NM];
    struct ctl_qp_info info;
    assert_status(ctl_qp_solve(qp, &P.p, x, NULL, NULL, &info, NULL), DBW_OK);
    assert_true(info.iterations > 1);
    ctl_qp_set_max_iter(qp, 1);
    struct dbw_error err = {0};
    assert_status_err(ctl_qp_solve(qp, &P.p, x, NULL, NULL, &info, &err), DBW_E_NUMERIC, &err);
    assert_int_equal(info.reason, CTL_QP_MAX_ITER);
    assert_true(strstr(err.msg, "iteration") != NULL);
    for (int i = 0; i < 20; i++)
        assert_true(x[i] == 0.0);
    ctl_qp_destroy(qp);
}

/* The counter itself (tests/ctl_alloc_count.h: a malloc override, or under
 * ASan/TSan the sanitizer allocator's hook) sees every allocation form of
 * this build, so the "does not allocate" tests cannot pass vacuously. */
static void alloc_counter_sees_every_allocation_form(void **state)
{
    (void)state;
    size_t a0 = ctl_alloc_count();
    void *volatile p = malloc(24);
    assert_non_null(p);
    assert_int_equal(ctl_alloc_count() - a0, 1);
    void *volatile q = calloc(3, 8);
    assert_non_null(q);
    assert_int_equal(ctl_alloc_count() - a0, 2);
    p = realloc(p, 4096);
    assert_non_null(p);
    assert_int_equal(ctl_alloc_count() - a0, 3);
    void *r = NULL;
    assert_int_equal(posix_memalign(&r, 64, 128), 0);
    assert_int_equal(ctl_alloc_count() - a0, 4);
    void *volatile s = aligned_alloc(64, 128);
    assert_non_null(s);
    assert_int_equal(ctl_alloc_count() - a0, 5);
    void *volatile m = memalign(64, 128);
    assert_non_null(m);
    assert_int_equal(ctl_alloc_count() - a0, 6);
    struct ctl_qp *qp = ctl_qp_create(); /* operator new inside the C++ library */
    assert_non_null(qp);
    assert_true(ctl_alloc_count() - a0 > 6);
    ctl_qp_destroy(qp);
    free(m);
    free(s);
    free(r);
    free(q);
    free(p);
}

/* P as a horizon problem: rows are the cumulative sums (A lower triangle of
 * ones, m = n), tight box and row bounds, the gradient drifting with k. */
static void make_horizon(struct prob *Q, int n, int k)
{
    if (k == 0)
        make_random(Q, n, n, 0.0);
    for (int j = 0; j < n; j++) {
        for (int i = 0; i < n; i++)
            Q->A[j * n + i] = i <= j ? 1.0 : 0.0;
        Q->lbA[j] = -0.3;
        Q->ubA[j] = 0.3;
    }
    for (int i = 0; i < n; i++) {
        Q->lb[i] = -0.05;
        Q->ub[i] = 0.05;
        Q->g[i] = 0.04 * n * sin(0.04 * k + 0.2 * i) + 0.01 * n * cos(0.11 * k - 0.3 * i);
    }
    Q->p = (struct ctl_qp_problem){n, n, Q->H, Q->g, Q->lb, Q->ub, Q->A, Q->lbA, Q->ubA};
}

/* A warm start only changes where the solve starts: on a sequence of
 * problems that drift (the closed loop's case), the solution from the
 * previous active set (CTL_QP_WARM_SAME) is the cold solution, a KKT point,
 * and most constrained steps are solved from the guess. Cumulative-sum rows
 * are taken by their structure (the KKT check reads them as dense). */
static void warm_start_gives_the_cold_solution_on_a_drifting_sequence(void **state)
{
    (void)state;
    struct ctl_qp *cold = ctl_qp_create(), *warm = ctl_qp_create();
    assert_non_null(cold);
    assert_non_null(warm);
    ctl_qp_set_warm(warm, CTL_QP_WARM_SAME);
    const int n = 30, steps = 120;
    int constrained = 0, from_guess = 0, rejected = 0, active_max = 0;
    double worst_dx = 0.0, worst_kkt = 0.0;
    for (int k = 0; k < steps; k++) {
        make_horizon(&P, n, k);
        double xc[NM], xw[NM], lbx[NM], la[MM];
        struct ctl_qp_info ic, iw;
        struct dbw_error err = {0};
        assert_status_err(ctl_qp_solve(cold, &P.p, xc, NULL, NULL, &ic, &err), DBW_OK, &err);
        assert_status_err(ctl_qp_solve(warm, &P.p, xw, lbx, la, &iw, &err), DBW_OK, &err);
        assert_int_equal(ic.warm_start, CTL_QP_START_COLD);
        for (int i = 0; i < n; i++)
            worst_dx = fmax(worst_dx, fabs(xw[i] - xc[i]));
        worst_kkt = fmax(worst_kkt, kkt_worst(&P, xw, lbx, la));
        if (!ic.unconstrained_feasible)
            constrained++;
        from_guess += iw.warm_start == CTL_QP_START_GUESS;
        rejected += iw.warm_start == CTL_QP_START_GUESS_REJECTED;
        if (iw.warm_start == CTL_QP_START_GUESS)
            assert_int_equal(iw.active_set_size, ic.active_set_size);
        if (ic.active_set_size > active_max)
            active_max = ic.active_set_size;
    }
    printf("# %d steps, %d constrained (active sets up to %d): %d solved from the guess, %d "
           "guesses rejected; max |x_warm - x_cold| %.2e, KKT max %.2e\n",
           steps, constrained, active_max, from_guess, rejected, worst_dx, worst_kkt);
    assert_near(worst_dx, 0.0, 1e-8);
    assert_near(worst_kkt, 0.0, 1e-8);
    assert_true(constrained >= steps / 2);
    assert_true(active_max >= 10);
    assert_true(2 * from_guess >= constrained);
    ctl_qp_destroy(cold);
    ctl_qp_destroy(warm);
}

/* A guess that is wrong everywhere (the gradient reversed, so every active
 * bound is on the other side now) is rejected and the solve starts cold:
 * the same solution as a cold solver's. */
static void a_wrong_guess_is_rejected_and_the_cold_solution_returned(void **state)
{
    (void)state;
    struct ctl_qp *cold = ctl_qp_create(), *warm = ctl_qp_create();
    ctl_qp_set_warm(warm, CTL_QP_WARM_SAME);
    const int n = 30;
    make_horizon(&P, n, 0);
    double xc[NM], xw[NM], lbx[NM], la[MM];
    struct ctl_qp_info ic, iw;
    assert_status(ctl_qp_solve(warm, &P.p, xw, NULL, NULL, &iw, NULL), DBW_OK);
    assert_int_equal(iw.warm_start, CTL_QP_START_COLD); /* nothing remembered yet */
    int first_active = iw.active_set_size;
    for (int i = 0; i < n; i++)
        P.g[i] = -P.g[i];
    assert_status(ctl_qp_solve(cold, &P.p, xc, NULL, NULL, &ic, NULL), DBW_OK);
    assert_status(ctl_qp_solve(warm, &P.p, xw, lbx, la, &iw, NULL), DBW_OK);
    printf("# first solve %d active; reversed: %d active, warm start %d after %d rounds\n",
           first_active, ic.active_set_size, (int)iw.warm_start, iw.warm_rounds);
    assert_true(first_active >= 10);
    assert_int_equal(iw.warm_start, CTL_QP_START_GUESS_REJECTED);
    assert_true(iw.warm_rounds >= 1);
    for (int i = 0; i < n; i++)
        assert_near(xw[i], xc[i], 1e-10);
    assert_near(kkt_worst(&P, xw, lbx, la), 0.0, 1e-8);
    /* CTL_QP_WARM_OFF again: cold, the remembered set forgotten */
    ctl_qp_set_warm(warm, CTL_QP_WARM_OFF);
    assert_status(ctl_qp_solve(warm, &P.p, xw, NULL, NULL, &iw, NULL), DBW_OK);
    assert_int_equal(iw.warm_start, CTL_QP_START_COLD);
    assert_int_equal(iw.warm_rounds, 0);
    ctl_qp_destroy(cold);
    ctl_qp_destroy(warm);
}

/* The factor of H is kept while H is the same (the second solve counts no
 * Cholesky), and a changed H is factorised again: both answers KKT points. */
static void the_factor_of_an_unchanged_hessian_is_reused(void **state)
{
    (void)state;
    struct ctl_qp *qp = ctl_qp_create();
    const int n = 20;
    make_horizon(&P, n, 0);
    double x[NM], lbx[NM], la[MM];
    struct ctl_qp_info i1, i2, i3;
    assert_status(ctl_qp_solve(qp, &P.p, x, lbx, la, &i1, NULL), DBW_OK);
    assert_status(ctl_qp_solve(qp, &P.p, x, lbx, la, &i2, NULL), DBW_OK);
    assert_near(kkt_worst(&P, x, lbx, la), 0.0, 1e-8);
    /* the Cholesky of a 20 x 20 H and its inverse factor: > n^3 / 3 operations */
    assert_true(i1.flops > i2.flops + (uint64_t)(n * n * n / 3));
    P.H[0] += 1.0;
    assert_status(ctl_qp_solve(qp, &P.p, x, lbx, la, &i3, NULL), DBW_OK);
    assert_near(kkt_worst(&P, x, lbx, la), 0.0, 1e-8);
    assert_true(i3.flops > i2.flops + (uint64_t)(n * n * n / 3));
    ctl_qp_destroy(qp);
}

/* ctl_qp_prepare does a new H's work ahead (the daemon's J2 with a new law):
 * the warm solve after it counts neither the Cholesky nor the warm-start
 * cache of the new factor (the Gram matrix of all 2n normals: >= 2n n (n + 1)
 * operations), which an unprepared solver does in the solve; both give the
 * same answer. Preparing an unchanged H does nothing; a bad H is refused. */
static void a_prepared_hessian_costs_the_warm_solve_neither_factor_nor_cache(void **state)
{
    (void)state;
    struct ctl_qp *a = ctl_qp_create(), *b = ctl_qp_create();
    assert_non_null(a);
    assert_non_null(b);
    ctl_qp_set_warm(a, CTL_QP_WARM_SAME);
    ctl_qp_set_warm(b, CTL_QP_WARM_SAME);
    const int n = 30;
    double xa[NM], xb[NM], lbx[NM], la[MM];
    struct ctl_qp_info ia, ib;
    struct dbw_error err = {0};
    for (int k = 0; k < 10; k++) {
        make_horizon(&P, n, k);
        assert_status(ctl_qp_solve(a, &P.p, xa, NULL, NULL, &ia, NULL), DBW_OK);
        assert_status(ctl_qp_solve(b, &P.p, xb, NULL, NULL, &ib, NULL), DBW_OK);
    }
    const uint64_t cache_min = 2u * (uint64_t)n * (uint64_t)n * (uint64_t)(n + 1);
    const uint64_t chol_min = (uint64_t)(n * n * n / 3);
    uint64_t fl = 0;
    assert_status_err(ctl_qp_prepare(a, &P.p, &fl, &err), DBW_OK, &err);
    assert_true(fl >= cache_min && fl < cache_min + chol_min); /* the cache of the kept factor */
    assert_status_err(ctl_qp_prepare(a, &P.p, &fl, &err), DBW_OK, &err);
    assert_int_equal(fl, 0); /* again: nothing to do */
    for (int i = 0; i < n; i++)
        P.H[i * n + i] *= 1.5; /* a new law */
    make_horizon(&P, n, 10);
    assert_status_err(ctl_qp_prepare(a, &P.p, &fl, &err), DBW_OK, &err);
    assert_true(fl >= cache_min + chol_min);
    assert_status(ctl_qp_solve(a, &P.p, xa, NULL, NULL, &ia, NULL), DBW_OK);
    assert_status(ctl_qp_solve(b, &P.p, xb, lbx, la, &ib, NULL), DBW_OK);
    printf("# prepare %llu operations; warm solve after it %llu (%s), unprepared %llu (%s)\n",
           (unsigned long long)fl, (unsigned long long)ia.flops,
           ia.warm_start == CTL_QP_START_GUESS ? "from the guess" : "guess rejected",
           (unsigned long long)ib.flops,
           ib.warm_start == CTL_QP_START_GUESS ? "from the guess" : "guess rejected");
    assert_true(ia.warm_start == CTL_QP_START_GUESS ||
                ia.warm_start == CTL_QP_START_GUESS_REJECTED);
    assert_int_equal(ia.warm_start, ib.warm_start);
    assert_int_equal(ia.cache_built, 0);
    assert_int_equal(ib.cache_built, 1);
    assert_true(ib.flops >= ia.flops + cache_min + chol_min);
    for (int i = 0; i < n; i++)
        assert_near(xa[i], xb[i], 1e-12);
    assert_near(kkt_worst(&P, xb, lbx, la), 0.0, 1e-8);
    /* a bad H is refused, naming the problem */
    P.H[1] += 1.0; /* H[0][1] != H[1][0] */
    assert_status_err(ctl_qp_prepare(a, &P.p, &fl, &err), DBW_E_INVALID_ARG, &err);
    assert_non_null(strstr(err.msg, "not symmetric"));
    assert_status(ctl_qp_prepare(NULL, &P.p, NULL, &err), DBW_E_INVALID_ARG);
    ctl_qp_destroy(a);
    ctl_qp_destroy(b);
}

static void solve_does_not_allocate(void **state)
{
    (void)state;
    struct ctl_qp *qp = ctl_qp_create();
    make_random(&P, 30, 30, 3.0);
    double x[NM], lbx[NM], la[MM];
    struct ctl_qp_info info;
    size_t a0 = ctl_alloc_count();
    for (int r = 0; r < 20; r++)
        assert_status(ctl_qp_solve(qp, &P.p, x, lbx, la, &info, NULL), DBW_OK);
    assert_int_equal(ctl_alloc_count() - a0, 0);
    assert_true(info.active_set_size > 0);
    /* warm-started, from a guess that verifies and from one that does not */
    ctl_qp_set_warm(qp, CTL_QP_WARM_SHIFT);
    a0 = ctl_alloc_count();
    for (int r = 0; r < 20; r++) {
        make_horizon(&P, 30, r);
        assert_status(ctl_qp_solve(qp, &P.p, x, lbx, la, &info, NULL), DBW_OK);
    }
    assert_int_equal(ctl_alloc_count() - a0, 0);
    ctl_qp_destroy(qp);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(random_problems_satisfy_kkt_and_match_nlopt_slsqp),
        cmocka_unit_test(feasible_unconstrained_minimiser_is_returned_and_flagged),
        cmocka_unit_test(infeasible_constraints_give_status_reason_and_no_nan),
        cmocka_unit_test(nan_and_bad_bounds_are_rejected_with_reason),
        cmocka_unit_test(malformed_problems_are_refused_with_their_reason),
        cmocka_unit_test(one_sided_boxes_keep_their_finite_side),
        cmocka_unit_test(iteration_bound_stops_with_reason),
        cmocka_unit_test(alloc_counter_sees_every_allocation_form),
        cmocka_unit_test(warm_start_gives_the_cold_solution_on_a_drifting_sequence),
        cmocka_unit_test(a_wrong_guess_is_rejected_and_the_cold_solution_returned),
        cmocka_unit_test(the_factor_of_an_unchanged_hessian_is_reused),
        cmocka_unit_test(a_prepared_hessian_costs_the_warm_solve_neither_factor_nor_cache),
        cmocka_unit_test(solve_does_not_allocate),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
