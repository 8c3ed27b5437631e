/* test_ctl_essp.c: E-SSPC (11)-(16): the unconstrained step against a
 * brute-force least-squares solution built by simulating the error model,
 * zero error gives the reference input, the constrained step meets its
 * bounds, bad input, no allocation, and its operation count against the
 * LGPC's at the same horizons (counted operations, not wall time). */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>
#include <math.h>
#include <stdio.h>

#include <cmocka.h>

#include "dbw_test_assert.h"

#include "control/ctl.h"
#include "ctl_alloc_count.h"
#include "ctl_test_support.h"

#define HM CTL_HORIZON_MAX

/* The Mini-Baja of src/control/params/minibaja.ini, loaded once by setup();
 * each test takes its own copy. */
static struct ctl_vehicle_params veh;

static int setup(void **state)
{
    (void)state;
    return ctl_test_load_minibaja(&veh);
}

/* a reference robot on a circle of radius R at speed vf, sample T */
static void circle_ref(double R, double vf, double T, int n2, struct ctl_pose *ref, double *dr,
                       double L)
{
    double w = vf / R;
    for (int i = 0; i <= n2; i++) {
        double a = w * T * i;
        ref[i] = (struct ctl_pose){R * sin(a), R * (1 - cos(a)), a};
        if (i < n2)
            dr[i] = atan(L / R) + 0.01 * sin(0.3 * i); /* a slightly varying input */
    }
}

/* min sum_i x^(i)' Qa x^(i) + r |u|^2, x^ from simulating the linearised
 * model (ctl_error_model) column by column; normal equations solved by
 * Gaussian elimination with partial pivoting (test-only). */
static void brute_force(const struct ctl_vehicle_params *vp, const struct ctl_essp_config *c,
                        double vf, const struct ctl_pose *ref, const double *dr, const double *x0,
                        double *u)
{
    static double Hx[3 * HM][HM], w[3 * HM], M[HM][HM + 1];
    int n2 = c->n2, nu = c->nu;
    for (int col = -1; col < nu; col++) {
        double x[3] = {col < 0 ? x0[0] : 0, col < 0 ? x0[1] : 0, col < 0 ? x0[2] : 0};
        for (int i = 0; i < n2; i++) {
            double A[9], B[3];
            ctl_error_model(vp, vf, c->sample_s, ref[i].theta_rad, dr[i], A, B);
            double ui = 0.0;
            if (col >= 0)
                ui = (i == col || (col == nu - 1 && i > col)) ? 1.0 : 0.0;
            double xn[3];
            for (int r = 0; r < 3; r++)
                xn[r] = A[3 * r] * x[0] + A[3 * r + 1] * x[1] + A[3 * r + 2] * x[2] + B[r] * ui;
            memcpy(x, xn, sizeof x);
            for (int r = 0; r < 3; r++) {
                if (col < 0)
                    w[3 * i + r] = x[r];
                else
                    Hx[3 * i + r][col] = x[r];
            }
        }
    }
    double q[3] = {c->q_x, c->q_y, c->q_theta};
    for (int a = 0; a < nu; a++) {
        for (int b = 0; b < nu; b++) {
            double s = (a == b) ? c->r : 0.0;
            for (int t = 0; t < 3 * n2; t++)
                s += Hx[t][a] * q[t % 3] * Hx[t][b];
            M[a][b] = s;
        }
        double g = 0.0;
        for (int t = 0; t < 3 * n2; t++)
            g += Hx[t][a] * q[t % 3] * w[t];
        M[a][nu] = -g;
    }
    for (int k = 0; k < nu; k++) {
        int p = k;
        for (int i = k + 1; i < nu; i++)
            if (fabs(M[i][k]) > fabs(M[p][k]))
                p = i;
        for (int j = 0; j <= nu; j++) {
            double t = M[k][j];
            M[k][j] = M[p][j];
            M[p][j] = t;
        }
        for (int i = k + 1; i < nu; i++) {
            double f = M[i][k] / M[k][k];
            for (int j = k; j <= nu; j++)
                M[i][j] -= f * M[k][j];
        }
    }
    for (int k = nu - 1; k >= 0; k--) {
        double s = M[k][nu];
        for (int j = k + 1; j < nu; j++)
            s -= M[k][j] * u[j];
        u[k] = s / M[k][k];
    }
}

static struct ctl_pose ref[HM + 1];
static double dr[HM];

static void unconstrained_step_equals_brute_force_least_squares(void **state)
{
    (void)state;
    struct ctl_vehicle_params vp = veh;
    int sizes[3][2] = {{30, 30}, {20, 8}, {10, 1}};
    for (int s = 0; s < 3; s++) {
        struct ctl_essp_config c = {.n2 = sizes[s][0],
                                    .nu = sizes[s][1],
                                    .q_x = 1,
                                    .q_y = 1,
                                    .q_theta = 0.5,
                                    .r = 2,
                                    .sample_s = 0.1};
        struct ctl_essp *e;
        assert_status(ctl_essp_create(&c, &vp, &e, NULL), DBW_OK);
        circle_ref(8.0, 1.5, 0.1, c.n2, ref, dr, 1.6);
        struct ctl_essp_input in = {
            .vf_m_s = 1.5, .vehicle = {0.2, -0.3, 0.05}, .ref = ref, .ref_steer_rad = dr};
        struct ctl_essp_output out;
        assert_status(ctl_essp_step(e, &in, &out, NULL), DBW_OK);
        double x0[3] = {0.2, -0.3, 0.05}, u[HM];
        brute_force(&vp, &c, 1.5, ref, dr, x0, u);
        assert_near_lt(out.steer_err_rad, u[0], 1e-10);
        assert_near_lt(out.steer_rad, (dr[0] + u[0]), 1e-10);
        ctl_essp_destroy(e);
    }
}

static void zero_error_gives_the_reference_input(void **state)
{
    (void)state;
    struct ctl_vehicle_params vp = veh;
    struct ctl_essp_config c = {
        .n2 = 20, .nu = 20, .q_x = 1, .q_y = 1, .q_theta = 1, .r = 1, .sample_s = 0.1};
    struct ctl_essp *e;
    assert_status(ctl_essp_create(&c, &vp, &e, NULL), DBW_OK);
    circle_ref(5.0, 1.0, 0.1, 20, ref, dr, 1.6);
    struct ctl_essp_input in = {.vf_m_s = 1.0, .vehicle = ref[0], .ref = ref, .ref_steer_rad = dr};
    struct ctl_essp_output out;
    assert_status(ctl_essp_step(e, &in, &out, NULL), DBW_OK);
    assert_near_lt(out.steer_err_rad, 0.0, 1e-14);
    assert_near_lt(out.steer_rad, dr[0], 1e-14);
    ctl_essp_destroy(e);
}

static void constrained_step_meets_steering_and_rate_bounds(void **state)
{
    (void)state;
    struct ctl_vehicle_params vp = veh;
    struct ctl_essp_config c = {.n2 = 30,
                                .nu = 30,
                                .q_x = 1,
                                .q_y = 1,
                                .q_theta = 1,
                                .r = 1,
                                .sample_s = 0.1,
                                .constrained = 1,
                                .steer_max_rad = 0.3,
                                .steer_step_max_rad = 0.02};
    struct ctl_essp *e, *eu;
    assert_status(ctl_essp_create(&c, &vp, &e, NULL), DBW_OK);
    c.constrained = 0;
    assert_status(ctl_essp_create(&c, &vp, &eu, NULL), DBW_OK);
    circle_ref(6.0, 1.0, 0.1, 30, ref, dr, 1.6);
    double prev = 0.0;
    int active = 0;
    for (int k = 0; k < 20; k++) {
        struct ctl_essp_input in = {
            .vf_m_s = 1.0, .vehicle = {0.0, -1.5, 0.0}, .ref = ref, .ref_steer_rad = dr};
        struct ctl_essp_output out, ou;
        struct dbw_error err = {0};
        if (ctl_essp_step(e, &in, &out, &err) != DBW_OK)
            fail_msg("%s", err.msg);
        assert_status(ctl_essp_step(eu, &in, &ou, NULL), DBW_OK);
        assert_near(out.steer_rad, 0.0, 0.3 + 1e-12);
        assert_near(out.steer_rad, prev, 0.02 + 1e-12);
        if (!out.qp.unconstrained_feasible) {
            active++;
            assert_true(fabs(ou.steer_rad - prev) > 0.02 || fabs(ou.steer_rad) > 0.3 ||
                        out.qp.active_set_size > 0);
        }
        prev = out.steer_rad;
    }
    assert_true(active > 0);
    ctl_essp_destroy(e);
    ctl_essp_destroy(eu);
}

static void bad_input_is_rejected_with_reason_and_no_nan(void **state)
{
    (void)state;
    struct ctl_vehicle_params vp = veh;
    struct ctl_essp_config c = {
        .n2 = 10, .nu = 10, .q_x = 1, .q_y = 1, .q_theta = 1, .r = 1, .sample_s = 0.1};
    struct ctl_essp *e;
    struct dbw_error err = {0};
    c.nu = 11;
    assert_status_err(ctl_essp_create(&c, &vp, &e, &err), DBW_E_RANGE, &err);
    assert_null(e);
    assert_true(strstr(err.msg, "nu = 11") != NULL);
    c.nu = 10;
    assert_status(ctl_essp_create(&c, &vp, &e, NULL), DBW_OK);
    circle_ref(5.0, 1.0, 0.1, 10, ref, dr, 1.6);
    ref[4].theta_rad = NAN;
    struct ctl_essp_input in = {
        .vf_m_s = 1.0, .vehicle = {0, 0, 0}, .ref = ref, .ref_steer_rad = dr};
    struct ctl_essp_output out;
    assert_status_err(ctl_essp_step(e, &in, &out, &err), DBW_E_INVALID_ARG, &err);
    assert_true(strstr(err.msg, "ref[4]") != NULL);
    assert_false(isnan(out.steer_rad));
    ref[4].theta_rad = 0;
    in.vf_m_s = 0;
    assert_status_err(ctl_essp_step(e, &in, &out, &err), DBW_E_RANGE, &err);
    ctl_essp_destroy(e);
}

static void essp_costs_more_operations_per_step_than_lgpc(void **state)
{
    (void)state;
    struct ctl_vehicle_params vp = veh;
    int hs[4][2] = {{30, 30}, {20, 20}, {10, 5}, {5, 5}};
    for (int h = 0; h < 4; h++) {
        for (int cons = 0; cons < 2; cons++) {
            int n2 = hs[h][0], nu = hs[h][1];
            struct ctl_essp_config c = {.n2 = n2,
                                        .nu = nu,
                                        .q_x = 1,
                                        .q_y = 1,
                                        .q_theta = 1,
                                        .r = 5,
                                        .sample_s = 0.1,
                                        .constrained = cons,
                                        .steer_max_rad = 0.5,
                                        .steer_step_max_rad = 0.04};
            struct ctl_essp *e;
            assert_status(ctl_essp_create(&c, &vp, &e, NULL), DBW_OK);
            circle_ref(6.0, 1.0, 0.1, n2, ref, dr, 1.6);
            struct ctl_essp_input in = {
                .vf_m_s = 1.0, .vehicle = {0.1, -0.2, 0.0}, .ref = ref, .ref_steer_rad = dr};
            struct ctl_essp_output eo;
            assert_status(ctl_essp_step(e, &in, &eo, NULL), DBW_OK);

            struct ctl_lgpc_config lc;
            ctl_lgpc_config_default(&lc, &vp, 0.1);
            lc.n2_y = lc.n2_theta = n2;
            lc.nu = nu;
            lc.r = 5;
            lc.constrained = cons;
            lc.steer_max_rad = 0.5;
            lc.steer_step_max_rad = 0.04;
            struct ctl_lgpc_law *law = ctl_lgpc_law_create();
            assert_status(ctl_lgpc_law_design(law, &lc, 1.0, NULL), DBW_OK);
            struct ctl_lgpc *l = ctl_lgpc_create();
            double yr[HM], tr[HM];
            for (int j = 0; j < n2; j++) {
                yr[j] = 0.2 + 0.01 * j;
                tr[j] = 0.01 * j;
            }
            struct ctl_lgpc_input li = {.y_ref_m = yr, .theta_ref_rad = tr};
            struct ctl_lgpc_output lo;
            assert_status(ctl_lgpc_step(l, law, &li, &lo, NULL), DBW_OK);
            printf("# N2 = %d, Nu = %d, %s: E-SSPC %llu flops, LGPC %llu flops per step (ratio "
                   "%.1f)\n",
                   n2, nu, cons ? "constrained" : "unconstrained", (unsigned long long)eo.flops,
                   (unsigned long long)lo.flops, (double)eo.flops / (double)lo.flops);
            assert_true(eo.flops > lo.flops);
            ctl_lgpc_destroy(l);
            ctl_lgpc_law_destroy(law);
            ctl_essp_destroy(e);
        }
    }
}

static void no_allocation_in_the_step(void **state)
{
    (void)state;
    struct ctl_vehicle_params vp = veh;
    struct ctl_essp_config c = {.n2 = 30,
                                .nu = 30,
                                .q_x = 1,
                                .q_y = 1,
                                .q_theta = 1,
                                .r = 1,
                                .sample_s = 0.1,
                                .constrained = 1,
                                .steer_max_rad = 0.3,
                                .steer_step_max_rad = 0.02};
    struct ctl_essp *e;
    assert_status(ctl_essp_create(&c, &vp, &e, NULL), DBW_OK);
    circle_ref(6.0, 1.0, 0.1, 30, ref, dr, 1.6);
    struct ctl_essp_input in = {
        .vf_m_s = 1.0, .vehicle = {0.0, -1.5, 0.0}, .ref = ref, .ref_steer_rad = dr};
    struct ctl_essp_output out;
    size_t a0 = ctl_alloc_count();
    for (int k = 0; k < 20; k++)
        assert_status(ctl_essp_step(e, &in, &out, NULL), DBW_OK);
    assert_int_equal(ctl_alloc_count() - a0, 0);
    ctl_essp_destroy(e);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(unconstrained_step_equals_brute_force_least_squares),
        cmocka_unit_test(zero_error_gives_the_reference_input),
        cmocka_unit_test(constrained_step_meets_steering_and_rate_bounds),
        cmocka_unit_test(bad_input_is_rejected_with_reason_and_no_nan),
        cmocka_unit_test(essp_costs_more_operations_per_step_than_lgpc),
        cmocka_unit_test(no_allocation_in_the_step),
    };
    return cmocka_run_group_tests(tests, setup, NULL);
}
