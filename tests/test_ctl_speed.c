/* test_ctl_speed.c: tau9, the ACC-style speed loop: reference acceleration and
 * jerk limits, closed loop on the nonlinear plant, obstacle stop at a bounded
 * deceleration, anti-windup, never throttle and brake at once, bad input,
 * no allocation per step. */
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

static void reference_respects_acceleration_and_jerk_limits(void **state)
{
    (void)state;
    struct ctl_speed sp;
    struct dbw_error e;
    assert_status_err(ctl_speed_init(&sp, &veh, NULL, &e), DBW_OK, &e);
    const double dt = 0.02;
    double a_prev = 0, amax = 0, amin = 0, jmax = 0, vmax_ref = 0;
    /* up to 2.77, down to 1.0, up to a setpoint beyond the top speed */
    for (int k = 0; k < 3000; k++) {
        double t = k * dt;
        struct ctl_speed_input in = {t < 20 ? 2.77 : t < 40 ? 1.0 : 50.0, 0.0, 0, 0};
        struct ctl_speed_output out;
        in.measured_m_s = sp.v_ref_m_s; /* ideal tracking: isolate the reference */
        assert_status(ctl_speed_step(&sp, &in, dt, &out), DBW_OK);
        amax = fmax(amax, out.a_ref_m_s2);
        amin = fmin(amin, out.a_ref_m_s2);
        jmax = fmax(jmax, fabs(out.a_ref_m_s2 - a_prev) / dt);
        a_prev = out.a_ref_m_s2;
        vmax_ref = fmax(vmax_ref, out.v_ref_m_s);
        if (fabs(t - 19.98) < 1e-9)
            assert_near_lt(out.v_ref_m_s, 2.77, 1e-9); /* arrived, no overshoot */
        if (fabs(t - 39.98) < 1e-9)
            assert_near_lt(out.v_ref_m_s, 1.0, 1e-9);
    }
    printf("# reference: a in [%.3f, %.3f] m/s^2 (limits -%.2f, %.2f), |jerk| max %.4f m/s^3 "
           "(limit %.2f), v_ref max %.4f\n",
           amin, amax, veh.decel_max_m_s2, veh.accel_max_m_s2, jmax, veh.jerk_max_m_s3, vmax_ref);
    assert_true(amax <= veh.accel_max_m_s2 + 1e-12);
    assert_true(amin >= -veh.decel_max_m_s2 - 1e-12);
    assert_true(jmax <= veh.jerk_max_m_s3 * (1 + 1e-9));
    assert_true(vmax_ref <= veh.speed_max_m_s + 1e-3);
}

struct loop_stats {
    double v_end, overshoot, a_min, a_max, dist, both, max_err_late;
};

/* run speed loop (50 Hz as tau9) + dynamic plant (1 ms inside) */
static void closed_loop(struct ctl_plant *pl, struct ctl_speed *sp, double T_s, double setpoint,
                        int obstacle, double obst_x, struct loop_stats *st)
{
    const double dt = 0.02;
    struct ctl_plant_state s;
    ctl_plant_state(pl, &s);
    double x0 = s.x_m;
    st->overshoot = 0;
    st->a_min = 0;
    st->a_max = 0;
    st->both = 0;
    st->max_err_late = 0;
    for (int k = 0; k < (int)(T_s / dt); k++) {
        ctl_plant_state(pl, &s);
        struct ctl_speed_input in = {setpoint, s.speed_m_s, obstacle,
                                     obstacle && obst_x > 0 ? obst_x - s.x_m : 0};
        struct ctl_speed_output out;
        assert_status(ctl_speed_step(sp, &in, dt, &out), DBW_OK);
        if (out.throttle > 0 && out.brake > 0)
            st->both++;
        double v0 = s.speed_m_s;
        for (int i = 0; i < 20; i++) {
            assert_status(ctl_plant_step(pl, 0.0, out.throttle, out.brake, 0.001), DBW_OK);
            ctl_plant_state(pl, &s);
            st->a_min = fmin(st->a_min, s.accel_m_s2);
            st->a_max = fmax(st->a_max, s.accel_m_s2);
        }
        (void)v0;
        st->overshoot = fmax(st->overshoot, s.speed_m_s - setpoint);
        if (k * dt > T_s - 5.0)
            st->max_err_late = fmax(st->max_err_late, fabs(s.speed_m_s - setpoint));
    }
    ctl_plant_state(pl, &s);
    st->v_end = s.speed_m_s;
    st->dist = s.x_m - x0;
}

static void closed_loop_reaches_the_setpoint_within_the_limits(void **state)
{
    (void)state;
    struct ctl_plant *pl = NULL;
    struct dbw_error e;
    assert_status_err(ctl_plant_create(&veh, CTL_PLANT_DYNAMIC, &pl, &e), DBW_OK, &e);
    struct ctl_pose z = {0, 0, 0};
    ctl_plant_reset(pl, &z, 0.0);
    struct ctl_speed sp;
    assert_status_err(ctl_speed_init(&sp, &veh, NULL, &e), DBW_OK, &e);
    struct loop_stats st;
    closed_loop(pl, &sp, 20.0, 2.77, 0, 0, &st);
    printf(
        "# 0 -> 2.77 m/s on the plant: v_end %.4f, overshoot %.4f m/s, plant accel [%.3f, %.3f], "
        "late |err| %.4f\n",
        st.v_end, st.overshoot, st.a_min, st.a_max, st.max_err_late);
    assert_near_lt(st.v_end, 2.77, 0.01);
    assert_true(st.max_err_late < 0.02);
    assert_true(st.overshoot < 0.05 * 2.77);
    /* the force bounds keep the plant's own acceleration within the limit */
    assert_true(st.a_max <= veh.accel_max_m_s2 * (1 + 1e-6));
    assert_true(st.both == 0);
    /* slow down to 1 m/s */
    closed_loop(pl, &sp, 15.0, 1.0, 0, 0, &st);
    printf("# 2.77 -> 1 m/s: v_end %.4f, plant accel [%.3f, %.3f]\n", st.v_end, st.a_min, st.a_max);
    assert_near_lt(st.v_end, 1.0, 0.01);
    assert_true(st.a_min >= -veh.decel_max_m_s2 * (1 + 1e-6));
    assert_true(st.both == 0);
    ctl_plant_destroy(pl);
}

static void obstacle_stops_the_car_before_it_at_bounded_deceleration(void **state)
{
    (void)state;
    struct ctl_plant *pl = NULL;
    struct dbw_error e;
    assert_status_err(ctl_plant_create(&veh, CTL_PLANT_DYNAMIC, &pl, &e), DBW_OK, &e);
    struct ctl_pose z = {0, 0, 0};
    ctl_plant_reset(pl, &z, 2.77);
    struct ctl_speed sp;
    assert_status_err(ctl_speed_init(&sp, &veh, NULL, &e), DBW_OK, &e);
    /* obstacles 4 to 12 m ahead (known distance; from 2.77 m/s the jerk- and
     * decel-limited stop needs about 3.2 m, so 3 m cannot be met); the loop keeps
     * stop_margin_m = 1 m; without a distance it brakes at decel_max */
    const double dists[] = {4.0, 6.0, 8.0, 12.0, 20.0, -1.0};
    for (int i = 0; i < 6; i++) {
        ctl_plant_reset(pl, &z, 2.77);
        ctl_speed_reset(&sp, 2.77);
        struct loop_stats st;
        double d = dists[i] > 0 ? dists[i] : 8.0;
        closed_loop(pl, &sp, 15.0, 2.77, 1, dists[i] > 0 ? d : -1e9, &st);
        printf("# obstacle at %s%.0f m from 2.77 m/s: stopped after %.3f m, plant decel max "
               "%.3f m/s^2 (decel_max %.2f)\n",
               dists[i] > 0 ? "" : "unknown distance, ", d, st.dist, -st.a_min, veh.decel_max_m_s2);
        assert_true(st.v_end == 0.0);
        if (dists[i] > 0)
            assert_true(st.dist < d);
        /* the brake force bound keeps the plant's deceleration <= decel_max */
        assert_true(-st.a_min <= veh.decel_max_m_s2 * (1 + 1e-6));
        assert_true(st.both == 0);
    }
    /* the reference never asks for more than decel_max, even when the
     * obstacle is too close to stop in front of it */
    ctl_speed_reset(&sp, 2.77);
    double a_prev = 0;
    for (int k = 0; k < 200; k++) {
        struct ctl_speed_input in = {2.77, sp.v_ref_m_s, 1, 0.5};
        struct ctl_speed_output out;
        assert_status(ctl_speed_step(&sp, &in, 0.02, &out), DBW_OK);
        assert_true(out.a_ref_m_s2 >= -veh.decel_max_m_s2 - 1e-12);
        /* braking sets in jerk-limited; it ends when the reference stops */
        if (out.v_ref_m_s > 0.0)
            assert_near(out.a_ref_m_s2, a_prev, veh.jerk_max_m_s3 * 0.02 * (1 + 1e-9));
        a_prev = out.a_ref_m_s2;
    }
    assert_true(sp.v_ref_m_s == 0.0);
    /* stopped with a held brake */
    struct ctl_speed_input in = {2.77, 0.0, 1, 0.5};
    struct ctl_speed_output out;
    assert_status(ctl_speed_step(&sp, &in, 0.02, &out), DBW_OK);
    assert_true(out.throttle == 0.0 && out.brake > 0.0);
    ctl_plant_destroy(pl);
}

static void integral_does_not_wind_up_while_throttle_saturates(void **state)
{
    (void)state;
    struct ctl_speed sp;
    struct dbw_error e;
    assert_status_err(ctl_speed_init(&sp, &veh, NULL, &e), DBW_OK, &e);
    /* the car does not move (blocked): the drive force saturates, the integral freezes */
    double integ_at_sat = NAN;
    int sat = 0;
    for (int k = 0; k < 1500; k++) {
        struct ctl_speed_input in = {2.77, 0.0, 0, 0};
        struct ctl_speed_output out;
        assert_status(ctl_speed_step(&sp, &in, 0.02, &out), DBW_OK);
        assert_true(out.brake == 0.0);
        /* the force bound: the actuator, or the one that keeps the car's
         * acceleration <= accel_max (drive - roll <= m accel_max) */
        double f_hi =
            fmin(veh.drive_force_max_n, veh.mass_kg * veh.accel_max_m_s2 + veh.rolling_resist_n);
        if (out.force_cmd_n >= f_hi - 1e-9 && !sat) {
            sat = 1;
            integ_at_sat = sp.integ_m_s2;
        }
    }
    printf("# blocked car: integral at first saturation %.4f, after 30 s %.4f m/s^2\n",
           integ_at_sat, sp.integ_m_s2);
    assert_true(sat);
    assert_true(sp.integ_m_s2 <= integ_at_sat + 1e-12);
    assert_near(sp.integ_m_s2, 0.0, sp.prm.integ_max_m_s2);
}

static void bad_speed_input_is_rejected(void **state)
{
    (void)state;
    struct ctl_speed sp;
    struct dbw_error e;
    assert_status_err(ctl_speed_init(&sp, &veh, NULL, &e), DBW_OK, &e);
    struct ctl_speed before = sp;
    struct ctl_speed_output out;
    struct ctl_speed_input in = {NAN, 0, 0, 0};
    assert_status(ctl_speed_step(&sp, &in, 0.02, &out), DBW_E_INVALID_ARG);
    in.setpoint_m_s = 1.0;
    in.measured_m_s = INFINITY;
    assert_status(ctl_speed_step(&sp, &in, 0.02, &out), DBW_E_INVALID_ARG);
    in.measured_m_s = 0;
    assert_status(ctl_speed_step(&sp, &in, 0.0, &out), DBW_E_INVALID_ARG);
    assert_memory_equal(&before, &sp, sizeof sp);
    struct ctl_speed_params prm;
    ctl_speed_params_default(&prm);
    prm.hold_brake = 2.0;
    assert_status_err(ctl_speed_init(&sp, &veh, &prm, &e), DBW_E_RANGE, &e);
    assert_non_null(strstr(e.msg, "hold_brake"));
    struct ctl_vehicle_params bad = veh;
    bad.jerk_max_m_s3 = -1;
    assert_status_err(ctl_speed_init(&sp, &bad, NULL, &e), DBW_E_RANGE, &e);
    assert_non_null(strstr(e.msg, "jerk_max_m_s3"));
}

static void speed_step_does_not_allocate(void **state)
{
    (void)state;
    struct ctl_speed sp;
    struct dbw_error e;
    assert_status_err(ctl_speed_init(&sp, &veh, NULL, &e), DBW_OK, &e);
    size_t a0 = ctl_alloc_count();
    for (int k = 0; k < 10000; k++) {
        struct ctl_speed_input in = {2.0 + sin(k * 0.01), sp.v_ref_m_s * 0.98, k > 8000, 5.0};
        struct ctl_speed_output out;
        ctl_speed_step(&sp, &in, 0.02, &out);
    }
    assert_true(ctl_alloc_count() == a0);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(reference_respects_acceleration_and_jerk_limits),
        cmocka_unit_test(closed_loop_reaches_the_setpoint_within_the_limits),
        cmocka_unit_test(obstacle_stops_the_car_before_it_at_bounded_deceleration),
        cmocka_unit_test(integral_does_not_wind_up_while_throttle_saturates),
        cmocka_unit_test(bad_speed_input_is_rejected),
        cmocka_unit_test(speed_step_does_not_allocate),
    };
    return cmocka_run_group_tests(tests, setup, NULL);
}
