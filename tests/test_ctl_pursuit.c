/* test_ctl_pursuit.c: the pure-pursuit baseline (ctl_pursuit_*, ctl.h
 * "geometric baselines"): the command's sign and value from the geometry on a
 * straight path with a lateral offset, the arc through the goal point on a
 * circle, the lookahead law and the steering clamp, bad configurations named,
 * non-finite input refused, and the kinematic stage with controller
 * pure_pursuit converging from a 3 m offset in closed loop. */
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

#define PI 3.14159265358979323846

static struct ctl_vehicle_params veh;

static int setup(void **state)
{
    (void)state;
    return ctl_test_load_minibaja(&veh);
}

/* the x axis from x0 to x1, a waypoint per metre */
static struct ctl_path *make_line(double x0, double x1)
{
    struct ctl_waypoint wp[400];
    int n = 0;
    for (double x = x0; x <= x1 + 1e-9 && n < 400; x += 1.0)
        wp[n++] = (struct ctl_waypoint){x, 0.0, 0.0};
    struct ctl_path *p = NULL;
    struct dbw_error e;
    assert_status_err(ctl_path_create(wp, (size_t)n, 0, NULL, &p, &e), DBW_OK, &e);
    return p;
}

/* counter-clockwise circle of radius r through the origin heading +x, centre (0, r) */
static struct ctl_path *make_circle(double r, double turns)
{
    static struct ctl_waypoint wp[4000];
    int n = (int)(turns * 720);
    for (int i = 0; i <= n; i++) {
        double a = 2 * PI * turns * i / n;
        wp[i] = (struct ctl_waypoint){r * sin(a), r - r * cos(a), 0.0};
    }
    struct ctl_path *p = NULL;
    struct dbw_error e;
    assert_status_err(ctl_path_create(wp, (size_t)n + 1, 0, NULL, &p, &e), DBW_OK, &e);
    return p;
}

static struct ctl_pursuit_config cfg_default(void)
{
    struct ctl_pursuit_config c;
    ctl_pursuit_config_default(&c, &veh);
    return c;
}

static void defaults_are_python_robotics_and_the_vehicle(void **state)
{
    (void)state;
    struct ctl_pursuit_config c = cfg_default();
    assert_true(c.k_v_s == 0.1 && c.ld0_m == 2.0);
    assert_true(c.length_m == veh.kin_length_m && c.steer_max_rad == veh.steer_max_rad);
    struct dbw_error e;
    assert_status_err(ctl_pursuit_check(&c, &e), DBW_OK, &e);
}

/* Rear axle at (0, e) heading along the path: Ld = k v + ld0, the goal is
 * (Ld, 0), alpha = atan2(-e, Ld), d = hypot(Ld, e), delta = atan(2 L sin(alpha) / d):
 * left of the path (e > 0) steers right (delta < 0) and vice versa. */
static void straight_offset_command_is_the_formula_with_its_sign(void **state)
{
    (void)state;
    struct ctl_path *p = make_line(-10, 60);
    struct ctl_pursuit_config c = cfg_default();
    const double L = c.length_m;
    const double offs[] = {0.5, -0.5, 0.1, -0.8, 0.0};
    for (size_t i = 0; i < sizeof offs / sizeof offs[0]; i++) {
        double e = offs[i], v = 1.5;
        struct ctl_path_tracker t;
        ctl_path_tracker_reset(&t);
        struct ctl_pose front = {L, e, 0.0}; /* rear at (0, e) */
        struct ctl_pursuit_output o;
        struct dbw_error err;
        assert_status_err(ctl_pursuit_step(&c, p, &t, &front, v, &o, &err), DBW_OK, &err);
        double ld = 0.1 * v + 2.0;
        double alpha = atan2(-e, ld), d = hypot(ld, e);
        double want = atan(2 * L * sin(alpha) / d);
        assert_float_equal(o.lookahead_m, ld, 1e-12);
        assert_float_equal(o.rear.lateral_m, e, 1e-9);
        assert_float_equal(o.goal.x_m, ld, 1e-6);
        assert_float_equal(o.alpha_rad, alpha, 1e-6);
        assert_float_equal(o.steer_rad, want, 1e-6);
        if (e > 0)
            assert_true(o.steer_rad < 0);
        if (e < 0)
            assert_true(o.steer_rad > 0);
        if (e == 0)
            assert_float_equal(o.steer_rad, 0.0, 1e-9);
        assert_false(o.saturated);
    }
    ctl_path_destroy(p);
}

/* Rear axle on a circle of radius R, tangent to it: the goal is Ld of arc
 * ahead, and the command's rear-axle circle tan(delta) / L must be the
 * circle through the goal tangent to the body: the path itself, 1/R. */
static void circle_steady_state_is_the_arc_through_the_goal(void **state)
{
    (void)state;
    const double radii[] = {4.0, 10.0};
    for (int k = 0; k < 2; k++) {
        double R = radii[k];
        struct ctl_path *p = make_circle(R, 0.9);
        struct ctl_pursuit_config c = cfg_default();
        const double L = c.length_m;
        for (double phi = 0.3; phi < 3.0; phi += 0.7) {
            struct ctl_pose front = {R * sin(phi) + L * cos(phi), R - R * cos(phi) + L * sin(phi),
                                     phi};
            struct ctl_path_tracker t;
            ctl_path_tracker_reset(&t);
            struct ctl_pursuit_output o;
            struct dbw_error e;
            assert_status_err(ctl_pursuit_step(&c, p, &t, &front, 1.0, &o, &e), DBW_OK, &e);
            /* goal on the circle, Ld of arc ahead of the rear axle */
            assert_float_equal(hypot(o.goal.x_m, o.goal.y_m - R), R, 2e-3);
            double ga = atan2(o.goal.x_m, R - o.goal.y_m);
            if (ga < 0)
                ga += 2 * PI;
            assert_float_equal(ga - phi, o.lookahead_m / R, 2e-3);
            assert_float_equal(o.alpha_rad, o.lookahead_m / (2 * R), 2e-3);
            /* the arc through the goal: curvature 2 sin(alpha) / d = 1 / R */
            assert_float_equal(tan(o.steer_rad) / L, 1.0 / R, 1e-3 / R);
            assert_float_equal(o.steer_rad, atan(L / R), 2e-3);
        }
        ctl_path_destroy(p);
    }
}

static void lookahead_law_and_its_bounds(void **state)
{
    (void)state;
    struct ctl_path *p = make_line(-10, 100);
    struct ctl_pursuit_config c = cfg_default();
    c.k_v_s = 1.0;
    c.ld0_m = 2.0;
    c.ld_min_m = 3.0;
    c.ld_max_m = 5.0;
    const double v[] = {0.0, 2.0, 10.0};
    const double want[] = {3.0, 4.0, 5.0};
    for (int i = 0; i < 3; i++) {
        struct ctl_path_tracker t;
        ctl_path_tracker_reset(&t);
        struct ctl_pose front = {c.length_m, 0.2, 0.0};
        struct ctl_pursuit_output o;
        struct dbw_error e;
        assert_status_err(ctl_pursuit_step(&c, p, &t, &front, v[i], &o, &e), DBW_OK, &e);
        assert_float_equal(o.lookahead_m, want[i], 1e-12);
    }
    ctl_path_destroy(p);
}

static void command_is_clamped_to_the_steering_limit(void **state)
{
    (void)state;
    struct ctl_path *p = make_line(-10, 60);
    struct ctl_pursuit_config c = cfg_default();
    const double sign[] = {1.0, -1.0};
    for (int i = 0; i < 2; i++) {
        struct ctl_path_tracker t;
        ctl_path_tracker_reset(&t);
        /* 3 m off, turned 60 deg away from the path */
        struct ctl_pose front = {0.0, 3.0 * sign[i], 1.0 * sign[i]};
        struct ctl_pursuit_output o;
        struct dbw_error e;
        assert_status_err(ctl_pursuit_step(&c, p, &t, &front, 1.0, &o, &e), DBW_OK, &e);
        assert_true(fabs(o.steer_unclamped_rad) > c.steer_max_rad);
        assert_float_equal(o.steer_rad, -sign[i] * c.steer_max_rad, 0.0);
        assert_true(o.saturated);
    }
    ctl_path_destroy(p);
}

static void expect_bad(struct ctl_pursuit_config c, const char *field)
{
    struct dbw_error e;
    assert_status_err(ctl_pursuit_check(&c, &e), DBW_E_RANGE, &e);
    if (!strstr(e.msg, field))
        fail_msg("'%s' does not name %s", e.msg, field);
}

static void bad_config_is_refused_with_the_field_named(void **state)
{
    (void)state;
    struct ctl_pursuit_config c = cfg_default();
    c.k_v_s = -0.1;
    expect_bad(c, "k_v_s");
    c = cfg_default();
    c.ld0_m = NAN;
    expect_bad(c, "ld0_m");
    c = cfg_default();
    c.ld_min_m = 0.0;
    expect_bad(c, "ld_min_m");
    c = cfg_default();
    c.ld_min_m = 6.0;
    c.ld_max_m = 5.0;
    expect_bad(c, "ld_max_m");
    c = cfg_default();
    c.length_m = 0.0;
    expect_bad(c, "length_m");
    c = cfg_default();
    c.steer_max_rad = 1.5;
    expect_bad(c, "steer_max_rad");
    struct dbw_error e;
    assert_status_err(ctl_pursuit_check(NULL, &e), DBW_E_INVALID_ARG, &e);
}

static void non_finite_input_is_refused_and_the_tracker_kept(void **state)
{
    (void)state;
    struct ctl_path *p = make_line(-10, 60);
    struct ctl_pursuit_config c = cfg_default();
    struct ctl_path_tracker t = {12.5, 1};
    struct ctl_pursuit_output o;
    struct dbw_error e;
    struct ctl_pose bad[] = {{NAN, 0, 0}, {0, INFINITY, 0}, {0, 0, NAN}};
    for (int i = 0; i < 3; i++) {
        assert_status_err(ctl_pursuit_step(&c, p, &t, &bad[i], 1.0, &o, &e), DBW_E_INVALID_ARG, &e);
        assert_true(t.s_m == 12.5 && t.initialised == 1);
    }
    struct ctl_pose ok = {14, 0, 0};
    assert_status_err(ctl_pursuit_step(&c, p, &t, &ok, NAN, &o, &e), DBW_E_INVALID_ARG, &e);
    assert_status_err(ctl_pursuit_step(&c, p, &t, &ok, -1.0, &o, &e), DBW_E_INVALID_ARG, &e);
    assert_status_err(ctl_pursuit_step(&c, NULL, &t, &ok, 1.0, &o, &e), DBW_E_INVALID_ARG, &e);
    assert_true(t.s_m == 12.5);
    size_t before = ctl_alloc_count();
    assert_status_err(ctl_pursuit_step(&c, p, &t, &ok, 1.0, &o, &e), DBW_OK, &e);
    assert_int_equal(ctl_alloc_count(), before);
    ctl_path_destroy(p);
}

/* ctl_kin_stage with controller = pure_pursuit on the kinematic model (1)
 * with the drive's rate limit: from 3 m left of a straight path at 1 m/s it
 * comes within 0.05 m and stays; the horizon holds the command; J2 has no law. */
static void stage_converges_from_an_offset_on_a_straight(void **state)
{
    (void)state;
    struct ctl_path *p = make_line(-5, 200);
    struct ctl_loop_config lc;
    ctl_loop_config_default(&lc, &veh);
    lc.controller = CTL_LOOP_PURE_PURSUIT;
    struct ctl_kin_stage *k = NULL;
    struct dbw_error e;
    assert_status_err(ctl_kin_stage_create(&lc, &veh, p, 1.0, &k, &e), DBW_OK, &e);
    assert_status_err(ctl_kin_stage_redesign(k, 2.0, &e), DBW_OK, &e);
    assert_true(isnan(ctl_kin_stage_design_speed(k)));
    struct ctl_lgpc_config lg;
    assert_status_err(ctl_kin_stage_lgpc_config(k, &lg, &e), DBW_E_STATE, &e);
    struct ctl_pose s = {0.0, 3.0, 0.0};
    double steer = 0.0, max_late = 0.0;
    const double dt = lc.kin_period_s, v = 1.0;
    for (int i = 0; i < 1200; i++) { /* 60 s, 60 m */
        struct ctl_kin_input in = {i * dt, s, v, 1, steer};
        struct ctl_kin_output o;
        assert_status_err(ctl_kin_stage_step(k, &in, &o, &e), DBW_OK, &e);
        assert_true(o.horizon.valid && o.horizon.n == 30);
        for (int j = 0; j < o.horizon.n; j++)
            assert_true(o.horizon.steer_rad[j] == o.steer_cmd_rad);
        assert_near(o.steer_cmd_rad, 0.0, veh.steer_max_rad);
        double step = veh.steer_rate_max_rad_s * dt;
        double d = o.steer_cmd_rad - steer;
        steer += d > step ? step : (d < -step ? -step : d);
        ctl_kin_step_rk4(&veh, &s, v, steer, dt, &s);
        if (i * dt > 20.0 && fabs(o.lateral_err_m) > max_late)
            max_late = fabs(o.lateral_err_m);
    }
    print_message("# pure pursuit from 3 m: final y %.4f m, max |e| after 20 s %.4f m\n", s.y_m,
                  max_late);
    assert_near_lt(s.y_m, 0.0, 0.05);
    assert_true(max_late < 0.05);
    ctl_kin_stage_destroy(k);
    /* delay compensation is the LGPC's: refused with the reason */
    lc.delay_comp = 1;
    assert_status_err(ctl_kin_stage_create(&lc, &veh, p, 1.0, &k, &e), DBW_E_RANGE, &e);
    assert_non_null(strstr(e.msg, "pure_pursuit"));
    /* a bad pure-pursuit config is refused by the stage with the field */
    lc.delay_comp = 0;
    lc.pursuit.ld_max_m = 0.5;
    assert_status_err(ctl_kin_stage_create(&lc, &veh, p, 1.0, &k, &e), DBW_E_RANGE, &e);
    assert_non_null(strstr(e.msg, "ld_max_m"));
    ctl_path_destroy(p);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(defaults_are_python_robotics_and_the_vehicle),
        cmocka_unit_test(straight_offset_command_is_the_formula_with_its_sign),
        cmocka_unit_test(circle_steady_state_is_the_arc_through_the_goal),
        cmocka_unit_test(lookahead_law_and_its_bounds),
        cmocka_unit_test(command_is_clamped_to_the_steering_limit),
        cmocka_unit_test(bad_config_is_refused_with_the_field_named),
        cmocka_unit_test(non_finite_input_is_refused_and_the_tracker_kept),
        cmocka_unit_test(stage_converges_from_an_offset_on_a_straight),
    };
    return cmocka_run_group_tests(tests, setup, NULL);
}
