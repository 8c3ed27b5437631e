/* test_ctl_models.c: the paper's models (1), (5)/(6), (9), (10), (15)/(16),
 * (7)/(8), (22) and the vehicle parameter check, against finite differences,
 * independent re-statements and the shipped Mini-Baja file. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <math.h>
#include <stdio.h>
#include <string.h>
#include <complex.h>

#include <cmocka.h>

#include "dbw_test_assert.h"

#include "ctl_test_support.h"

static struct ctl_vehicle_params veh;

static int setup(void **state)
{
    (void)state;
    return ctl_test_load_minibaja(&veh);
}

static void shipped_vehicle_file_gives_vmax_9_44(void **state)
{
    (void)state;
    double vmax = ctl_vmax_m_s(&veh);
    printf("# vmax of %s = %.5f m/s\n", CTL_TEST_VEHICLE_FILE, vmax);
    assert_near_lt(vmax, 9.44, 0.005);
}

static void shipped_vehicle_is_valid_and_plausible(void **state)
{
    (void)state;
    struct dbw_error e = {0};
    assert_status_err(ctl_vehicle_validate(&veh, &e), DBW_OK, &e);
    double wb = veh.cg_to_front_m + veh.cg_to_rear_m;
    assert_true(veh.mass_kg >= 200 && veh.mass_kg <= 300);
    assert_true(wb >= 1.5 && wb <= 1.7);
    assert_near_lt(veh.kin_length_m, wb, 1e-12); /* the documented default */
    assert_near_lt(veh.speed_max_m_s, 2.77, 1e-12);
    assert_true(veh.steer_rate_max_rad_s >= 0.3 && veh.steer_rate_max_rad_s <= 0.6);
    assert_true(veh.steer_lag_s >= 0.2 && veh.steer_lag_s <= 0.3);
}

static void validate_names_the_bad_field(void **state)
{
    (void)state;
    struct dbw_error e;
    struct ctl_vehicle_params p = veh;
    p.mass_kg = -1;
    assert_status_err(ctl_vehicle_validate(&p, &e), DBW_E_RANGE, &e);
    assert_non_null(strstr(e.msg, "mass_kg"));
    p = veh;
    p.cornering_rear_n_rad = NAN;
    assert_status_err(ctl_vehicle_validate(&p, &e), DBW_E_RANGE, &e);
    assert_non_null(strstr(e.msg, "cornering_rear_n_rad"));
    p = veh;
    p.yaw_inertia_kg_m2 = INFINITY;
    assert_status_err(ctl_vehicle_validate(&p, &e), DBW_E_RANGE, &e);
    assert_non_null(strstr(e.msg, "yaw_inertia_kg_m2"));
    p = veh;
    p.steer_max_rad = 30.0; /* degrees by mistake */
    assert_status_err(ctl_vehicle_validate(&p, &e), DBW_E_RANGE, &e);
    assert_non_null(strstr(e.msg, "steer_max_rad"));
    p = veh;
    p.steer_lag_s = -0.1;
    assert_status_err(ctl_vehicle_validate(&p, &e), DBW_E_RANGE, &e);
    assert_non_null(strstr(e.msg, "steer_lag_s"));
    p = veh;
    p.kin_length_m = 0.1;
    assert_status_err(ctl_vehicle_validate(&p, &e), DBW_E_RANGE, &e);
    assert_non_null(strstr(e.msg, "kin_length_m"));
    p = veh;
    p.steer_delay_s = 0.0; /* zero delay is allowed */
    assert_status_err(ctl_vehicle_validate(&p, &e), DBW_OK, &e);
    assert_status_err(ctl_vehicle_validate(NULL, &e), DBW_E_INVALID_ARG, &e);
}

static void ks_beta_positive_below_vmax_negative_above(void **state)
{
    (void)state;
    double vmax = ctl_vmax_m_s(&veh);
    for (double v = 0.0; v < vmax - 1e-3; v += 0.25)
        assert_true(ctl_ks_beta(&veh, v) > 0.0);
    assert_near_lt(ctl_ks_beta(&veh, vmax), 0.0, 1e-9);
    for (double v = vmax + 0.05; v < 30.0; v += 0.5)
        assert_true(ctl_ks_beta(&veh, v) < 0.0);
    /* at rest the side slip is the kinematic one: beta = dr / L * delta */
    double L = veh.cg_to_front_m + veh.cg_to_rear_m;
    assert_near_lt(ctl_ks_beta(&veh, 0.0), veh.cg_to_rear_m / L, 1e-12);
}

static void ks_beta_is_the_dc_gain_of_the_transfer_matrix(void **state)
{
    (void)state;
    for (double v = 0.5; v < 20.0; v += 0.7) {
        struct ctl_tf22 tf;
        assert_status(ctl_tf22_compute(&veh, v, 0.0, &tf), DBW_OK);
        double g0 = tf.num_beta[1] / tf.den[2];
        assert_near_lt(g0, ctl_ks_beta(&veh, v), 1e-9 * (1 + fabs(g0)));
    }
}

static void kin_deriv_matches_finite_differences_of_the_exact_step(void **state)
{
    (void)state;
    const struct ctl_pose s0 = {1.0, -2.0, 0.7};
    const double cases[][2] = {{1.0, 0.0}, {1.0, 0.3}, {9.0, -0.2}, {2.5, 0.5}};
    for (size_t c = 0; c < 4; c++) {
        double vf = cases[c][0], d = cases[c][1], h = 1e-6;
        struct ctl_pose a, b, dot;
        ctl_kin_step(&veh, &s0, vf, d, h, &a);
        ctl_kin_step(&veh, &s0, vf, d, -h, &b);
        ctl_kin_deriv(&veh, &s0, vf, d, &dot);
        assert_near_lt((a.x_m - b.x_m) / (2 * h), dot.x_m, 1e-6);
        assert_near_lt((a.y_m - b.y_m) / (2 * h), dot.y_m, 1e-6);
        assert_near_lt((a.theta_rad - b.theta_rad) / (2 * h), dot.theta_rad, 1e-6);
        /* the theta rate uses the named length */
        assert_near_lt(dot.theta_rad, vf / veh.kin_length_m * sin(d), 1e-12);
    }
}

static void kin_exact_step_agrees_with_fine_rk4_and_composes(void **state)
{
    (void)state;
    struct ctl_pose s0 = {0.0, 0.0, -1.0}, ex, rk = s0, half;
    ctl_kin_step(&veh, &s0, 3.0, 0.35, 2.0, &ex);
    for (int i = 0; i < 2000; i++)
        ctl_kin_step_rk4(&veh, &rk, 3.0, 0.35, 1e-3, &rk);
    assert_near_lt(ex.x_m, rk.x_m, 1e-9);
    assert_near_lt(ex.y_m, rk.y_m, 1e-9);
    assert_near_lt(ex.theta_rad, rk.theta_rad, 1e-9);
    ctl_kin_step(&veh, &s0, 3.0, 0.35, 1.0, &half);
    ctl_kin_step(&veh, &half, 3.0, 0.35, 1.0, &half);
    assert_true(fabs(ex.x_m - half.x_m) < 1e-12 && fabs(ex.y_m - half.y_m) < 1e-12);
    /* a full turn of the front point comes back to the start */
    double w = 3.0 / veh.kin_length_m * sin(0.35);
    ctl_kin_step(&veh, &s0, 3.0, 0.35, 2 * M_PI / w, &ex);
    assert_true(fabs(ex.x_m - s0.x_m) < 1e-9 && fabs(ex.y_m - s0.y_m) < 1e-9);
}

static void local_models_5_and_6_agree_to_first_order(void **state)
{
    (void)state;
    struct ctl_pose z = {0, 0, 0}, d5, s6, ex;
    const double vf = 1.0, T = 0.1;
    for (double d = -0.05; d <= 0.05; d += 0.01) {
        ctl_local_deriv(&veh, vf, d, &d5);
        assert_near_lt(d5.x_m, vf * cos(d), 1e-15);
        assert_near_lt(d5.y_m, vf * sin(d), 1e-15);
        ctl_local_step(&veh, &z, vf, d, T, &s6);
        assert_near_lt(s6.x_m, vf * T, 1e-15);
        assert_near_lt(s6.y_m, vf * T * d, 1e-15);
        assert_near_lt(s6.theta_rad, vf * T / veh.kin_length_m * d, 1e-15);
        /* (6) is the small-angle Euler version of the exact (1) in the local
         * frame: the difference is second order in delta and T */
        ctl_kin_step(&veh, &z, vf, d, T, &ex);
        assert_near(ex.x_m, s6.x_m, vf * T * d * d + 1e-12);
        assert_near(ex.y_m, s6.y_m,
                    0.5 * vf * T * vf * T / veh.kin_length_m * fabs(d) + fabs(d * d * d) * vf * T +
                        1e-12);
        assert_near(ex.theta_rad, s6.theta_rad,
                    vf * T / veh.kin_length_m * fabs(d) * d * d + 1e-12);
    }
}

/* Euler discretisation of (1): the system the error model linearises. */
static void euler1(const struct ctl_pose *x, double vf, double d, double T, double out[3])
{
    struct ctl_pose dot;
    ctl_kin_deriv(&veh, x, vf, d, &dot);
    out[0] = x->x_m + T * dot.x_m;
    out[1] = x->y_m + T * dot.y_m;
    out[2] = x->theta_rad + T * dot.theta_rad;
}

static void error_model_is_the_jacobian_of_the_discretised_model(void **state)
{
    (void)state;
    const double vf = 2.0, T = 0.1, th = 0.9, dr = 0.2, h = 1e-6;
    double A[9], B[3], fp[3], fm[3];
    ctl_error_model(&veh, vf, T, th, dr, A, B);
    struct ctl_pose x0 = {3.0, 4.0, th};
    for (int j = 0; j < 3; j++) {
        struct ctl_pose xp = x0, xm = x0;
        double *cp = j == 0 ? &xp.x_m : j == 1 ? &xp.y_m : &xp.theta_rad;
        double *cm = j == 0 ? &xm.x_m : j == 1 ? &xm.y_m : &xm.theta_rad;
        *cp += h;
        *cm -= h;
        euler1(&xp, vf, dr, T, fp);
        euler1(&xm, vf, dr, T, fm);
        for (int i = 0; i < 3; i++)
            assert_near_lt((fp[i] - fm[i]) / (2 * h), A[i * 3 + j], 1e-7);
    }
    euler1(&x0, vf, dr + h, T, fp);
    euler1(&x0, vf, dr - h, T, fm);
    for (int i = 0; i < 3; i++)
        assert_near_lt((fp[i] - fm[i]) / (2 * h), B[i], 1e-7);
}

static void dyn_deriv_equals_the_written_out_equations_7_and_8(void **state)
{
    (void)state;
    const double m = veh.mass_kg, jz = veh.yaw_inertia_kg_m2, df = veh.cg_to_front_m,
                 dr = veh.cg_to_rear_m, cf = veh.cornering_front_n_rad,
                 cr = veh.cornering_rear_n_rad;
    const double vs[] = {0.5, 2.77, 9.0, 15.0};
    for (size_t i = 0; i < 4; i++) {
        double v = vs[i], fxf = 50.0, beta = 0.03, r = -0.2, d = 0.1, bd, rd;
        assert_status(ctl_dyn_deriv(&veh, v, fxf, beta, r, d, &bd, &rd), DBW_OK);
        double bd7 = r * ((cr * dr - cf * df) / (m * v * v) - 1) - beta * (cr + cf) / (m * v) +
                     fxf * d / (m * v) + cf * d / (m * v);
        double rd8 = beta * (cr * dr - cf * df) / jz -
                     r * (cr * dr * dr + cf * df * df) / (jz * v) + cf * df * d / jz +
                     fxf * df * d / jz;
        assert_near_lt(bd, bd7, 1e-9 * (1 + fabs(bd7)));
        assert_near_lt(rd, rd8, 1e-9 * (1 + fabs(rd8)));
    }
    double bd, rd;
    assert_status(ctl_dyn_deriv(&veh, 0.0, 0, 0, 0, 0, &bd, &rd), DBW_E_RANGE);
    assert_status(ctl_dyn_deriv(&veh, 1.0, 0, NAN, 0, 0, &bd, &rd), DBW_E_INVALID_ARG);
}

static void transfer_matrix_22_equals_the_state_space_model(void **state)
{
    (void)state;
    const double vs[] = {1.0, 5.0, 12.0};
    for (size_t i = 0; i < 3; i++) {
        struct ctl_tf22 tf;
        double Ac[4], Bc[2];
        assert_status(ctl_tf22_compute(&veh, vs[i], 30.0, &tf), DBW_OK);
        assert_status(ctl_dyn_matrices(&veh, vs[i], 30.0, Ac, Bc), DBW_OK);
        const double ws[] = {0.1, 1.0, 7.0};
        for (size_t k = 0; k < 3; k++) {
            double complex s = I * ws[k];
            /* (sI - A)^-1 B for the 2x2 */
            double complex a11 = s - Ac[0], a12 = -Ac[1], a21 = -Ac[2], a22 = s - Ac[3];
            double complex det = a11 * a22 - a12 * a21;
            double complex gb = (a22 * Bc[0] - a12 * Bc[1]) / det;
            double complex gr = (-a21 * Bc[0] + a11 * Bc[1]) / det;
            double complex den = s * s + tf.den[1] * s + tf.den[2];
            double complex tb = (tf.num_beta[0] * s + tf.num_beta[1]) / den;
            double complex tr = (tf.num_yaw[0] * s + tf.num_yaw[1]) / den;
            assert_true(cabs(gb - tb) < 1e-9 * (1 + cabs(tb)));
            assert_true(cabs(gr - tr) < 1e-9 * (1 + cabs(tr)));
        }
        /* the coefficients as the paper writes them */
        assert_near_lt(tf.den[1], (tf.a + tf.d), 1e-12);
        assert_near_lt(tf.e, (veh.cornering_front_n_rad + 30.0) / (veh.mass_kg * vs[i]), 1e-12);
        assert_true(fabs(tf.f - veh.cg_to_front_m * (veh.cornering_front_n_rad + 30.0) /
                                    veh.yaw_inertia_kg_m2) < 1e-9);
        assert_true(tf.den[2] > 0.0); /* understeering car: stable at every speed */
    }
    struct ctl_tf22 tf;
    assert_status(ctl_tf22_compute(&veh, -1.0, 0.0, &tf), DBW_E_RANGE);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(shipped_vehicle_file_gives_vmax_9_44),
        cmocka_unit_test(shipped_vehicle_is_valid_and_plausible),
        cmocka_unit_test(validate_names_the_bad_field),
        cmocka_unit_test(ks_beta_positive_below_vmax_negative_above),
        cmocka_unit_test(ks_beta_is_the_dc_gain_of_the_transfer_matrix),
        cmocka_unit_test(kin_deriv_matches_finite_differences_of_the_exact_step),
        cmocka_unit_test(kin_exact_step_agrees_with_fine_rk4_and_composes),
        cmocka_unit_test(local_models_5_and_6_agree_to_first_order),
        cmocka_unit_test(error_model_is_the_jacobian_of_the_discretised_model),
        cmocka_unit_test(dyn_deriv_equals_the_written_out_equations_7_and_8),
        cmocka_unit_test(transfer_matrix_22_equals_the_state_space_model),
    };
    return cmocka_run_group_tests(tests, setup, NULL);
}
