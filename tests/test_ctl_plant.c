/* test_ctl_plant.c: the nonlinear plant shared by dbw-sim and dbw-plant:
 * steering drive (delay, lag, rate limit), kinematic variant = model (1),
 * dynamic plant at low speed = kinematic bicycle, steady circle, side slip
 * sign around vmax (Ks_beta), linear regime = (7)/(8), traction without
 * reversing, determinism, bad input, no allocation per step. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <math.h>
#include <stdio.h>
#include <string.h>

#include <cmocka.h>

#include "dbw_test_assert.h"

#include "ctl_alloc_count.h"
#include "ctl_test_support.h"

static struct ctl_vehicle_params veh;

static int setup(void **state)
{
    (void)state;
    return ctl_test_load_minibaja(&veh);
}

static struct ctl_plant *mk(const struct ctl_vehicle_params *p, enum ctl_plant_kind k)
{
    struct ctl_plant *pl = NULL;
    struct dbw_error e;
    assert_status_err(ctl_plant_create(p, k, &pl, &e), DBW_OK, &e);
    return pl;
}

/* throttle that holds speed v_target: feed-forward on the rolling resistance
 * plus a proportional term (test-local, not the product's speed loop) */
static double hold_throttle(const struct ctl_plant_state *s, double v_target)
{
    double f = veh.rolling_resist_n + veh.mass_kg * 3.0 * (v_target - s->speed_m_s);
    double th = f / veh.drive_force_max_n;
    return th < 0 ? 0 : th > 1 ? 1 : th;
}

/* Analytic step response of delay + rate-limited first-order lag from 0 to
 * the step c (c > rate * lag). */
static double steer_analytic(double t, double c)
{
    double td = veh.steer_delay_s, tau = veh.steer_lag_s, r = veh.steer_rate_max_rad_s;
    if (t <= td)
        return 0.0;
    double t1 = (c - r * tau) / r; /* end of the rate-limited ramp */
    double tt = t - td;
    if (tt <= t1)
        return r * tt;
    return c - r * tau * exp(-(tt - t1) / tau);
}

static void steering_drive_step_matches_delay_rate_limit_and_lag(void **state)
{
    (void)state;
    const enum ctl_plant_kind kinds[] = {CTL_PLANT_KINEMATIC, CTL_PLANT_DYNAMIC};
    for (int k = 0; k < 2; k++) {
        struct ctl_plant *pl = mk(&veh, kinds[k]);
        struct ctl_pose z = {0, 0, 0};
        ctl_plant_reset(pl, &z, 0.0);
        const double c = 0.45, dt = 0.001;
        double worst = 0, max_rate = 0;
        for (int i = 1; i <= 4000; i++) {
            assert_status(ctl_plant_step(pl, c, 0.0, 1.0, dt), DBW_OK);
            struct ctl_plant_state s;
            ctl_plant_state(pl, &s);
            worst = fmax(worst, fabs(s.steer_rad - steer_analytic(i * dt, c)));
            max_rate = fmax(max_rate, fabs(s.steer_rate_rad_s));
        }
        printf("# steering step 0.45 rad: max |delta - analytic| = %.2e rad, max rate %.4f rad/s\n",
               worst, max_rate);
        assert_true(worst < 1e-9);
        assert_true(max_rate <= veh.steer_rate_max_rad_s * (1 + 1e-9));
        /* a command beyond the limit is clamped by the drive */
        for (int i = 0; i < 5000; i++)
            ctl_plant_step(pl, 2.0, 0.0, 1.0, 0.001);
        struct ctl_plant_state s;
        ctl_plant_state(pl, &s);
        assert_near_lt(s.steer_rad, veh.steer_max_rad, 1e-6);
        assert_true(s.steer_rad <= veh.steer_max_rad);
        ctl_plant_destroy(pl);
    }
}

static void steering_delay_holds_with_coarse_steps(void **state)
{
    (void)state;
    /* 10 ms steps (as dbw-sim may call it): the command acts after the delay */
    struct ctl_plant *pl = mk(&veh, CTL_PLANT_KINEMATIC);
    struct ctl_pose z = {0, 0, 0};
    ctl_plant_reset(pl, &z, 0.0);
    struct ctl_plant_state s;
    for (int i = 0; i < 4; i++) { /* 40 ms = the delay */
        ctl_plant_step(pl, 0.3, 0, 1, 0.01);
        ctl_plant_state(pl, &s);
        assert_near_lt(s.steer_rad, 0.0, 1e-12);
    }
    ctl_plant_step(pl, 0.3, 0, 1, 0.01);
    ctl_plant_state(pl, &s);
    assert_near_lt(s.steer_rad, veh.steer_rate_max_rad_s * 0.01, 1e-9);
    ctl_plant_destroy(pl);
}

/* settle the steering at delta with the car braked at rest */
static void settle_steer(struct ctl_plant *pl, double delta)
{
    for (int i = 0; i < 8000; i++)
        ctl_plant_step(pl, delta, 0.0, 1.0, 0.001);
}

static void kinematic_plant_front_point_moves_on_the_model_1_circle(void **state)
{
    (void)state;
    struct ctl_plant *pl = mk(&veh, CTL_PLANT_KINEMATIC);
    struct ctl_pose z = {2.0, 3.0, 0.4};
    ctl_plant_reset(pl, &z, 0.0);
    const double d = 0.3;
    settle_steer(pl, d);
    struct ctl_plant_state s;
    ctl_plant_state(pl, &s);
    assert_true(fabs(s.x_m - 2.0) < 1e-12 && fabs(s.speed_m_s) < 1e-12); /* did not creep */
    /* model (1): the front point turns on a circle of radius L / sin(delta)
     * around a centre to the left of its velocity (theta + delta) */
    double R = veh.kin_length_m / sin(d);
    double cx = s.x_m - R * sin(s.theta_rad + d), cy = s.y_m + R * cos(s.theta_rad + d);
    struct ctl_pose kin = {s.x_m, s.y_m, s.theta_rad};
    double worst = 0, worst_traj = 0;
    for (int i = 0; i < 20000; i++) { /* 20 s with a varying speed */
        ctl_plant_state(pl, &s);
        double th = i < 1500 ? 0.6 : hold_throttle(&s, 1.5);
        double vf0 = s.vf_m_s;
        ctl_plant_step(pl, d, th, 0.0, 0.001);
        ctl_plant_state(pl, &s);
        worst = fmax(worst, fabs(hypot(s.x_m - cx, s.y_m - cy) - R));
        ctl_kin_step(&veh, &kin, 0.5 * (vf0 + s.vf_m_s), d, 0.001, &kin);
        worst_traj = fmax(worst_traj, hypot(s.x_m - kin.x_m, s.y_m - kin.y_m));
    }
    printf("# kinematic plant: |radius - L/sin(delta)| max %.2e m, |p - ctl_kin_step| max %.2e m, "
           "v %.3f\n",
           worst, worst_traj, s.speed_m_s);
    assert_true(worst < 1e-9);
    assert_true(worst_traj < 1e-4);
    assert_near_lt(s.speed_m_s, 1.5, 0.02);
    ctl_plant_destroy(pl);
}

static void dynamic_plant_at_low_speed_agrees_with_the_kinematic_model(void **state)
{
    (void)state;
    struct ctl_plant *dyn = mk(&veh, CTL_PLANT_DYNAMIC);
    struct ctl_pose z = {0.0, 0.0, 0.0};
    ctl_plant_reset(dyn, &z, 0.0);
    const double d = 0.35;
    settle_steer(dyn, d);
    struct ctl_plant_state s;
    ctl_plant_state(dyn, &s);
    struct ctl_pose kin = {s.x_m, s.y_m, s.theta_rad};
    double worst = 0;
    for (int i = 0; i < 60000; i++) { /* 60 s at up to 0.25 m/s: 15 m, 1.5 turns */
        ctl_plant_state(dyn, &s);
        double vf0 = s.vf_m_s;
        ctl_plant_step(dyn, d, hold_throttle(&s, 0.25), 0.0, 0.001);
        ctl_plant_state(dyn, &s);
        ctl_kin_step(&veh, &kin, 0.5 * (vf0 + s.vf_m_s), d, 0.001, &kin);
        worst = fmax(worst, hypot(s.x_m - kin.x_m, s.y_m - kin.y_m));
    }
    printf("# dynamic plant at 0.25 m/s vs model (1): max |p - p_kin| = %.2e m over %.1f m\n",
           worst, 0.25 * 60);
    assert_near_lt(s.speed_m_s, 0.25, 0.01);
    assert_true(worst < 5e-3);
    /* and through the blend region to 1 m/s and back to rest, no NaN, no reversing */
    for (int i = 0; i < 20000; i++) {
        ctl_plant_state(dyn, &s);
        assert_true(ctl_plant_step(dyn, d, i < 10000 ? hold_throttle(&s, 1.0) : 0.0,
                                   i < 10000 ? 0.0 : 0.5, 0.001) == DBW_OK);
        ctl_plant_state(dyn, &s);
        assert_true(s.speed_m_s >= 0.0);
    }
    assert_true(s.speed_m_s == 0.0 && s.yaw_rate_rad_s == 0.0);
    ctl_plant_destroy(dyn);
}

/* Fit the centre of a full circle as the mean of equally spaced samples. */
static void steady_circle(double v, double d, double *R_out, double *V_out, double *r_out,
                          double *beta_out)
{
    struct ctl_plant *pl = mk(&veh, CTL_PLANT_DYNAMIC);
    struct ctl_pose z = {0, 0, 0};
    ctl_plant_reset(pl, &z, v);
    struct ctl_plant_state s;
    for (int i = 0; i < 15000; i++) { /* 15 s to settle */
        ctl_plant_state(pl, &s);
        ctl_plant_step(pl, d, hold_throttle(&s, v), 0.0, 0.001);
    }
    ctl_plant_state(pl, &s);
    double T = 2 * M_PI / fabs(s.yaw_rate_rad_s);
    int n = (int)(T / 0.001);
    double sx = 0, sy = 0, sr = 0, sV = 0, sb = 0;
    static double xs[200000], ys[200000];
    assert_true(n < 200000);
    for (int i = 0; i < n; i++) {
        ctl_plant_step(pl, d, hold_throttle(&s, v), 0.0, 0.001);
        ctl_plant_state(pl, &s);
        xs[i] = s.cg_x_m;
        ys[i] = s.cg_y_m;
        sx += xs[i];
        sy += ys[i];
        sr += s.yaw_rate_rad_s;
        sV += hypot(s.speed_m_s, s.lat_vel_m_s);
        sb += s.beta_rad;
    }
    double cx = sx / n, cy = sy / n, R = 0;
    for (int i = 0; i < n; i++)
        R += hypot(xs[i] - cx, ys[i] - cy);
    *R_out = R / n;
    *V_out = sV / n;
    *r_out = sr / n;
    *beta_out = sb / n;
    ctl_plant_destroy(pl);
}

static void steady_circle_yaw_rate_is_speed_over_radius(void **state)
{
    (void)state;
    double R, V, r, b;
    steady_circle(2.0, 0.2, &R, &V, &r, &b);
    double R_kin = (veh.cg_to_front_m + veh.cg_to_rear_m) / tan(0.2);
    printf("# steady circle at 2 m/s, delta 0.2: R_cg = %.3f m (kinematic rear-axle %.3f), "
           "yaw rate %.5f, V/R %.5f rad/s, beta %.4f rad\n",
           R, R_kin, r, V / R, b);
    assert_true(fabs(r - V / R) / (V / R) < 1e-3);
    assert_true(R > 0.9 * R_kin && R < 1.2 * R_kin);
}

/* steady side slip at speed v and steering d: settle 15 s, average 1 s */
static double steady_beta(double v, double d)
{
    struct ctl_plant *pl = mk(&veh, CTL_PLANT_DYNAMIC);
    struct ctl_pose z = {0, 0, 0};
    ctl_plant_reset(pl, &z, v);
    struct ctl_plant_state s;
    double sb = 0;
    for (int i = 0; i < 16000; i++) {
        ctl_plant_state(pl, &s);
        ctl_plant_step(pl, d, hold_throttle(&s, v), 0.0, 0.001);
        if (i >= 15000) {
            ctl_plant_state(pl, &s);
            sb += s.beta_rad;
        }
    }
    assert_near_lt(s.speed_m_s, v, 0.01 * v);
    ctl_plant_destroy(pl);
    return sb / 1000;
}

static void side_slip_sign_follows_ks_beta_around_vmax(void **state)
{
    (void)state;
    const double vmax = ctl_vmax_m_s(&veh), d = 0.01;
    const double vs[] = {2.0, 5.0, 8.0, 9.0, 10.0, 11.0, 14.0};
    for (int i = 0; i < 7; i++) {
        double b = steady_beta(vs[i], d);
        double ks = ctl_ks_beta(&veh, vs[i]);
        printf("# v = %5.2f m/s (vmax %.2f): beta/delta plant %+.4f, Ks_beta (9) %+.4f\n", vs[i],
               vmax, b / d, ks);
        if (vs[i] < vmax)
            assert_true(b > 0.0);
        else
            assert_true(b < 0.0);
        assert_near_lt(b / d, ks, 0.05 * fabs(ctl_ks_beta(&veh, 0)));
    }
}

static void dynamic_plant_small_steps_follow_the_linear_model_7_8(void **state)
{
    (void)state;
    /* at 5 m/s, a 0.02 rad steering step: the plant's beta and yaw rate versus
     * (7)/(8) driven by the plant's own steering angle */
    const double v = 5.0;
    struct ctl_plant *pl = mk(&veh, CTL_PLANT_DYNAMIC);
    struct ctl_pose z = {0, 0, 0};
    ctl_plant_reset(pl, &z, v);
    struct ctl_plant_state s;
    double beta = 0, r = 0, worst_b = 0, worst_r = 0, bmax = 0, rmax = 0;
    for (int i = 0; i < 4000; i++) {
        ctl_plant_state(pl, &s);
        double d0 = s.steer_rad;
        ctl_plant_step(pl, 0.02, hold_throttle(&s, v), 0.0, 0.001);
        ctl_plant_state(pl, &s);
        double dm = 0.5 * (d0 + s.steer_rad), h = 0.001;
        /* RK4 of the linear model at constant speed v */
        double k1b, k1r, k2b, k2r, k3b, k3r, k4b, k4r;
        ctl_dyn_deriv(&veh, v, 0, beta, r, d0, &k1b, &k1r);
        ctl_dyn_deriv(&veh, v, 0, beta + h / 2 * k1b, r + h / 2 * k1r, dm, &k2b, &k2r);
        ctl_dyn_deriv(&veh, v, 0, beta + h / 2 * k2b, r + h / 2 * k2r, dm, &k3b, &k3r);
        ctl_dyn_deriv(&veh, v, 0, beta + h * k3b, r + h * k3r, s.steer_rad, &k4b, &k4r);
        beta += h / 6 * (k1b + 2 * k2b + 2 * k3b + k4b);
        r += h / 6 * (k1r + 2 * k2r + 2 * k3r + k4r);
        worst_b = fmax(worst_b, fabs(s.beta_rad - beta));
        worst_r = fmax(worst_r, fabs(s.yaw_rate_rad_s - r));
        bmax = fmax(bmax, fabs(beta));
        rmax = fmax(rmax, fabs(r));
    }
    printf("# 0.02 rad step at 5 m/s: |beta - (7)| max %.2e of %.2e rad, |r - (8)| max %.2e of "
           "%.2e rad/s\n",
           worst_b, bmax, worst_r, rmax);
    assert_true(worst_b < 0.03 * bmax);
    assert_true(worst_r < 0.03 * rmax);
    ctl_plant_destroy(pl);
}

static void
saturating_tires_bound_lateral_accel_and_push_side_slip_off_the_linear_model(void **state)
{
    (void)state;
    /* 9 m/s with 0.15 rad: far beyond the 4 m/s^2 of the linear model; the
     * saturating tires give less lateral acceleration than the linear gain
     * predicts and a larger side slip magnitude than Ks_beta * delta */
    double R, V, r, b;
    steady_circle(9.0, 0.15, &R, &V, &r, &b);
    double ay = V * r;
    struct ctl_tf22 tf;
    ctl_tf22_compute(&veh, 9.0, 0.0, &tf);
    double r_lin = tf.num_yaw[1] / tf.den[2] * 0.15;
    printf("# 9 m/s, delta 0.15: ay %.2f m/s^2 (mu g = %.2f), yaw rate %.3f (linear %.3f), "
           "beta %.4f (linear %.4f)\n",
           ay, veh.tire_mu * 9.80665, r, r_lin, b, ctl_ks_beta(&veh, 9.0) * 0.15);
    assert_true(ay < veh.tire_mu * 9.80665 * 1.001);
    assert_true(r < r_lin);
    assert_true(fabs(b) > fabs(ctl_ks_beta(&veh, 9.0) * 0.15));
}

static void traction_brakes_to_rest_without_reversing(void **state)
{
    (void)state;
    struct ctl_plant *pl = mk(&veh, CTL_PLANT_DYNAMIC);
    struct ctl_pose z = {0, 0, 0};
    ctl_plant_reset(pl, &z, 2.77);
    struct ctl_plant_state s;
    double prev_x = -1;
    for (int i = 0; i < 10000; i++) {
        assert_status(ctl_plant_step(pl, 0.0, 0.0, 1.0, 0.001), DBW_OK);
        ctl_plant_state(pl, &s);
        assert_true(s.speed_m_s >= 0.0);
        assert_true(s.cg_x_m >= prev_x - 1e-12);
        prev_x = s.cg_x_m;
    }
    assert_true(s.speed_m_s == 0.0);
    /* held by the brake and rolling resistance: a throttle below them does not move it */
    double x0 = s.cg_x_m;
    for (int i = 0; i < 3000; i++)
        ctl_plant_step(pl, 0.0, 0.5, 1.0, 0.001);
    ctl_plant_state(pl, &s);
    assert_true(s.cg_x_m == x0 && s.speed_m_s == 0.0);
    /* full throttle accelerates at (F - roll) / m after the lag */
    for (int i = 0; i < 3000; i++)
        ctl_plant_step(pl, 0.0, 1.0, 0.0, 0.001);
    ctl_plant_state(pl, &s);
    double a_exp = (veh.drive_force_max_n - veh.rolling_resist_n) / veh.mass_kg;
    assert_near_lt(s.accel_m_s2, a_exp, 0.01 * a_exp);
    ctl_plant_destroy(pl);
}

static void plant_is_deterministic(void **state)
{
    (void)state;
    struct ctl_plant *a = mk(&veh, CTL_PLANT_DYNAMIC), *b = mk(&veh, CTL_PLANT_DYNAMIC);
    struct ctl_pose z = {1, 2, 0.3};
    ctl_plant_reset(a, &z, 1.0);
    ctl_plant_reset(b, &z, 1.0);
    for (int i = 0; i < 3000; i++) {
        double d = 0.4 * sin(i * 0.01), th = 0.3 + 0.2 * sin(i * 0.003);
        ctl_plant_step(a, d, th, 0.0, 0.01);
        ctl_plant_step(b, d, th, 0.0, 0.01);
    }
    struct ctl_plant_state sa, sb;
    ctl_plant_state(a, &sa);
    ctl_plant_state(b, &sb);
    assert_memory_equal(&sa, &sb, sizeof sa);
    ctl_plant_destroy(a);
    ctl_plant_destroy(b);
}

static void bad_plant_input_is_rejected_whole(void **state)
{
    (void)state;
    struct ctl_plant *pl = mk(&veh, CTL_PLANT_DYNAMIC);
    struct ctl_pose z = {0, 0, 0};
    ctl_plant_reset(pl, &z, 1.0);
    ctl_plant_step(pl, 0.1, 0.2, 0.0, 0.01);
    struct ctl_plant_state s0, s1;
    ctl_plant_state(pl, &s0);
    assert_status(ctl_plant_step(pl, NAN, 0.2, 0.0, 0.01), DBW_E_INVALID_ARG);
    assert_status(ctl_plant_step(pl, 0.1, 1.5, 0.0, 0.01), DBW_E_RANGE);
    assert_status(ctl_plant_step(pl, 0.1, 0.2, -0.1, 0.01), DBW_E_RANGE);
    assert_status(ctl_plant_step(pl, 0.1, 0.2, 0.0, 0.0), DBW_E_RANGE);
    assert_status(ctl_plant_step(pl, 0.1, 0.2, 0.0, INFINITY), DBW_E_INVALID_ARG);
    ctl_plant_state(pl, &s1);
    assert_memory_equal(&s0, &s1, sizeof s0);
    assert_status(ctl_plant_reset(pl, &z, -1.0), DBW_E_RANGE);
    ctl_plant_destroy(pl);
    struct ctl_vehicle_params bad = veh;
    bad.tire_mu = 0;
    struct ctl_plant *p2 = (struct ctl_plant *)1;
    struct dbw_error e;
    assert_status_err(ctl_plant_create(&bad, CTL_PLANT_DYNAMIC, &p2, &e), DBW_E_RANGE, &e);
    assert_null(p2);
    assert_non_null(strstr(e.msg, "tire_mu"));
}

/* A C caller may pass any int as the kind; it is refused by its number
 * (read as an integer: no out-of-range enum load, clean under UBSan). */
static void unknown_plant_kind_is_refused_by_its_number(void **state)
{
    (void)state;
    struct ctl_plant *p = (struct ctl_plant *)1;
    struct dbw_error e = {0};
    assert_int_equal(ctl_plant_create(&veh, (enum ctl_plant_kind)99, &p, &e), DBW_E_INVALID_ARG);
    assert_null(p);
    assert_non_null(strstr(e.msg, "unknown kind 99"));
}

static void plant_step_does_not_allocate(void **state)
{
    (void)state;
    struct ctl_plant *pl = mk(&veh, CTL_PLANT_DYNAMIC), *pk = mk(&veh, CTL_PLANT_KINEMATIC);
    struct ctl_pose z = {0, 0, 0};
    ctl_plant_reset(pl, &z, 0.0);
    size_t a0 = ctl_alloc_count();
    struct ctl_plant_state s;
    for (int i = 0; i < 5000; i++) {
        ctl_plant_state(pl, &s);
        ctl_plant_step(pl, 0.3 * sin(i * 0.01), hold_throttle(&s, 2.0), 0.0, 0.002);
        ctl_plant_step(pk, 0.3 * sin(i * 0.01), 0.3, 0.0, 0.002);
    }
    ctl_plant_reset(pl, &z, 1.0);
    size_t a1 = ctl_alloc_count();
    printf("# allocations in 10000 plant steps: %zu\n", a1 - a0);
    assert_true(a1 == a0);
    ctl_plant_destroy(pl);
    ctl_plant_destroy(pk);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(steering_drive_step_matches_delay_rate_limit_and_lag),
        cmocka_unit_test(steering_delay_holds_with_coarse_steps),
        cmocka_unit_test(kinematic_plant_front_point_moves_on_the_model_1_circle),
        cmocka_unit_test(dynamic_plant_at_low_speed_agrees_with_the_kinematic_model),
        cmocka_unit_test(steady_circle_yaw_rate_is_speed_over_radius),
        cmocka_unit_test(side_slip_sign_follows_ks_beta_around_vmax),
        cmocka_unit_test(dynamic_plant_small_steps_follow_the_linear_model_7_8),
        cmocka_unit_test(
            saturating_tires_bound_lateral_accel_and_push_side_slip_off_the_linear_model),
        cmocka_unit_test(traction_brakes_to_rest_without_reversing),
        cmocka_unit_test(plant_is_deterministic),
        cmocka_unit_test(bad_plant_input_is_rejected_whole),
        cmocka_unit_test(unknown_plant_kind_is_refused_by_its_number),
        cmocka_unit_test(plant_step_does_not_allocate),
    };
    return cmocka_run_group_tests(tests, setup, NULL);
}
