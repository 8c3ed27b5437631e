/* test_ctl_stanley.c: the Stanley baseline (ctl_stanley_*, ctl.h "geometric
 * baselines"): delta = -k_heading heading_err - atan2(k e, v + v0) with its
 * signs on a straight path (e > 0 left of the path steers right), the
 * softening speed, the steering clamp, bad configurations named, non-finite
 * input refused, and the kinematic stage with controller stanley converging
 * from a 3 m offset in closed loop. */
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

static struct ctl_stanley_config cfg_default(void)
{
    struct ctl_stanley_config c;
    ctl_stanley_config_default(&c, &veh);
    return c;
}

/* the step on the projection of front onto p (a fresh tracker) */
static dbw_status_t step_on(const struct ctl_stanley_config *c, const struct ctl_path *p,
                            struct ctl_pose front, double v, struct ctl_stanley_output *o)
{
    struct ctl_path_tracker t;
    ctl_path_tracker_reset(&t);
    struct ctl_path_proj pr;
    struct dbw_error e;
    assert_status(ctl_path_project(p, &t, front.x_m, front.y_m, &pr), DBW_OK);
    return ctl_stanley_step(c, &front, v, &pr, o, &e);
}

static void defaults_are_python_robotics(void **state)
{
    (void)state;
    struct ctl_stanley_config c = cfg_default();
    assert_true(c.k == 0.5 && c.k_heading == 1.0 && c.v0_m_s == 0.0);
    assert_true(c.steer_max_rad == veh.steer_max_rad);
    struct dbw_error e;
    assert_status_err(ctl_stanley_check(&c, &e), DBW_OK, &e);
}

/* e > 0 (left of the path): delta = -atan(k e / v) < 0, right; e < 0: left. */
static void straight_offset_command_is_the_formula_with_its_sign(void **state)
{
    (void)state;
    struct ctl_path *p = make_line(-10, 60);
    struct ctl_stanley_config c = cfg_default();
    const double offs[] = {0.5, -0.5, 0.2, -0.9, 0.0};
    for (size_t i = 0; i < sizeof offs / sizeof offs[0]; i++) {
        struct ctl_stanley_output o;
        double v = 1.0;
        assert_status(step_on(&c, p, (struct ctl_pose){3.0, offs[i], 0.0}, v, &o), DBW_OK);
        double want = -atan(0.5 * offs[i] / v);
        assert_float_equal(o.steer_rad, want, 1e-9);
        assert_float_equal(o.heading_term_rad, 0.0, 1e-9);
        if (offs[i] > 0)
            assert_true(o.steer_rad < 0);
        if (offs[i] < 0)
            assert_true(o.steer_rad > 0);
    }
    /* the term shrinks with speed: at 2.5 m/s, 0.4 m left */
    struct ctl_stanley_output o;
    assert_status(step_on(&c, p, (struct ctl_pose){3.0, 0.4, 0.0}, 2.5, &o), DBW_OK);
    assert_float_equal(o.steer_rad, -atan(0.5 * 0.4 / 2.5), 1e-9);
    ctl_path_destroy(p);
}

/* on the path, turned left of it by h: delta = -k_heading h (steer back right) */
static void heading_error_is_steered_back(void **state)
{
    (void)state;
    struct ctl_path *p = make_line(-10, 60);
    struct ctl_stanley_config c = cfg_default();
    struct ctl_stanley_output o;
    assert_status(step_on(&c, p, (struct ctl_pose){3.0, 0.0, 0.2}, 1.0, &o), DBW_OK);
    assert_float_equal(o.steer_rad, -0.2, 1e-9);
    assert_status(step_on(&c, p, (struct ctl_pose){3.0, 0.0, -0.3}, 1.0, &o), DBW_OK);
    assert_float_equal(o.steer_rad, 0.3, 1e-9);
    c.k_heading = 0.5;
    assert_status(step_on(&c, p, (struct ctl_pose){3.0, 0.3, 0.1}, 1.5, &o), DBW_OK);
    assert_float_equal(o.steer_rad, -0.05 - atan2(0.15, 1.5), 1e-9);
    /* the path heading wraps: a path along -x, vehicle heading pi - 0.1 */
    struct ctl_waypoint wp[3] = {{10, 0, 0}, {0, 0, 0}, {-10, 0, 0}};
    struct ctl_path *q = NULL;
    struct dbw_error e;
    assert_status_err(ctl_path_create(wp, 3, 0, NULL, &q, &e), DBW_OK, &e);
    c = cfg_default();
    assert_int_equal(step_on(&c, q, (struct ctl_pose){0.0, 0.0, -3.14159265358979 + 0.1}, 1.0, &o),
                     DBW_OK);
    assert_float_equal(o.steer_rad, -0.1, 1e-6);
    ctl_path_destroy(q);
    ctl_path_destroy(p);
}

static void softening_speed_and_standstill(void **state)
{
    (void)state;
    struct ctl_path *p = make_line(-10, 60);
    struct ctl_stanley_config c = cfg_default();
    c.steer_max_rad = 1.2;
    struct ctl_stanley_output o;
    /* v = 0, v0 = 0: atan2 gives the full -pi/2 (clamped), no division by 0 */
    assert_status(step_on(&c, p, (struct ctl_pose){3.0, 0.1, 0.0}, 0.0, &o), DBW_OK);
    assert_float_equal(o.cross_term_rad, -1.5707963267948966, 1e-12);
    assert_float_equal(o.steer_rad, -1.2, 0.0);
    c.v0_m_s = 1.0;
    assert_status(step_on(&c, p, (struct ctl_pose){3.0, 0.1, 0.0}, 0.0, &o), DBW_OK);
    assert_float_equal(o.steer_rad, -atan(0.05), 1e-9);
    ctl_path_destroy(p);
}

static void command_is_clamped_to_the_steering_limit(void **state)
{
    (void)state;
    struct ctl_path *p = make_line(-10, 60);
    struct ctl_stanley_config c = cfg_default();
    struct ctl_stanley_output o;
    assert_status(step_on(&c, p, (struct ctl_pose){3.0, 3.0, 0.3}, 1.0, &o), DBW_OK);
    assert_true(o.steer_unclamped_rad < -c.steer_max_rad);
    assert_float_equal(o.steer_rad, -c.steer_max_rad, 0.0);
    assert_true(o.saturated);
    assert_status(step_on(&c, p, (struct ctl_pose){3.0, -3.0, -0.3}, 1.0, &o), DBW_OK);
    assert_float_equal(o.steer_rad, c.steer_max_rad, 0.0);
    ctl_path_destroy(p);
}

static void expect_bad(struct ctl_stanley_config c, const char *field)
{
    struct dbw_error e;
    assert_status_err(ctl_stanley_check(&c, &e), DBW_E_RANGE, &e);
    if (!strstr(e.msg, field))
        fail_msg("'%s' does not name %s", e.msg, field);
}

static void bad_config_is_refused_with_the_field_named(void **state)
{
    (void)state;
    struct ctl_stanley_config c = cfg_default();
    c.k = 0.0;
    expect_bad(c, "stanley k =");
    c = cfg_default();
    c.k_heading = NAN;
    expect_bad(c, "k_heading");
    c = cfg_default();
    c.v0_m_s = -1;
    expect_bad(c, "v0_m_s");
    c = cfg_default();
    c.steer_max_rad = 0;
    expect_bad(c, "steer_max_rad");
    struct dbw_error e;
    assert_status_err(ctl_stanley_check(NULL, &e), DBW_E_INVALID_ARG, &e);
}

static void non_finite_input_is_refused(void **state)
{
    (void)state;
    struct ctl_stanley_config c = cfg_default();
    struct ctl_path_proj pr;
    memset(&pr, 0, sizeof pr);
    struct ctl_pose f = {0, 0, 0};
    struct ctl_stanley_output o;
    struct dbw_error e;
    assert_status_err(ctl_stanley_step(&c, &f, 1.0, &pr, &o, &e), DBW_OK, &e);
    f.theta_rad = NAN;
    assert_status_err(ctl_stanley_step(&c, &f, 1.0, &pr, &o, &e), DBW_E_INVALID_ARG, &e);
    f.theta_rad = 0;
    assert_status_err(ctl_stanley_step(&c, &f, NAN, &pr, &o, &e), DBW_E_INVALID_ARG, &e);
    assert_status_err(ctl_stanley_step(&c, &f, -0.1, &pr, &o, &e), DBW_E_INVALID_ARG, &e);
    pr.lateral_m = INFINITY;
    assert_status_err(ctl_stanley_step(&c, &f, 1.0, &pr, &o, &e), DBW_E_INVALID_ARG, &e);
    pr.lateral_m = 0;
    pr.pt.heading_rad = NAN;
    assert_status_err(ctl_stanley_step(&c, &f, 1.0, &pr, &o, &e), DBW_E_INVALID_ARG, &e);
    assert_status_err(ctl_stanley_step(&c, NULL, 1.0, &pr, &o, &e), DBW_E_INVALID_ARG, &e);
}

/* ctl_kin_stage with controller = stanley on the kinematic model (1) with
 * the drive's rate limit: from 3 m right of a straight path at 1 m/s it
 * comes within 0.05 m and stays; the horizon holds the command; no law. */
static void stage_converges_from_an_offset_on_a_straight(void **state)
{
    (void)state;
    struct ctl_path *p = make_line(-5, 200);
    struct ctl_loop_config lc;
    ctl_loop_config_default(&lc, &veh);
    lc.controller = CTL_LOOP_STANLEY;
    struct ctl_kin_stage *k = NULL;
    struct dbw_error e;
    assert_status_err(ctl_kin_stage_create(&lc, &veh, p, 1.0, &k, &e), DBW_OK, &e);
    assert_status_err(ctl_kin_stage_redesign(k, 2.0, &e), DBW_OK, &e);
    struct ctl_lgpc_law *law = ctl_lgpc_law_create();
    assert_status_err(ctl_kin_stage_set_law(k, law, &e), DBW_E_STATE, &e);
    ctl_lgpc_law_destroy(law);
    struct ctl_pose s = {0.0, -3.0, 0.0};
    double steer = 0.0, max_late = 0.0;
    const double dt = lc.kin_period_s, v = 1.0;
    size_t a0 = ctl_alloc_count();
    for (int i = 0; i < 1200; i++) {
        struct ctl_kin_input in = {i * dt, s, v, 1, steer};
        struct ctl_kin_output o;
        assert_status_err(ctl_kin_stage_step(k, &in, &o, &e), DBW_OK, &e);
        assert_true(o.horizon.valid && o.horizon.n == 30);
        assert_true(o.horizon.steer_rad[29] == o.steer_cmd_rad);
        double step = veh.steer_rate_max_rad_s * dt;
        double d = o.steer_cmd_rad - steer;
        steer += d > step ? step : (d < -step ? -step : d);
        ctl_kin_step_rk4(&veh, &s, v, steer, dt, &s);
        if (i * dt > 20.0 && fabs(o.lateral_err_m) > max_late)
            max_late = fabs(o.lateral_err_m);
    }
    assert_int_equal(ctl_alloc_count() - a0, 0);
    print_message("# stanley from 3 m: final y %.4f m, max |e| after 20 s %.4f m\n", s.y_m,
                  max_late);
    assert_near_lt(s.y_m, 0.0, 0.05);
    assert_true(max_late < 0.05);
    ctl_kin_stage_destroy(k);
    lc.delay_comp = 1;
    assert_status_err(ctl_kin_stage_create(&lc, &veh, p, 1.0, &k, &e), DBW_E_RANGE, &e);
    assert_non_null(strstr(e.msg, "stanley"));
    lc.delay_comp = 0;
    lc.stanley.k = -1;
    assert_status_err(ctl_kin_stage_create(&lc, &veh, p, 1.0, &k, &e), DBW_E_RANGE, &e);
    assert_non_null(strstr(e.msg, "stanley k"));
    ctl_path_destroy(p);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(defaults_are_python_robotics),
        cmocka_unit_test(straight_offset_command_is_the_formula_with_its_sign),
        cmocka_unit_test(heading_error_is_steered_back),
        cmocka_unit_test(softening_speed_and_standstill),
        cmocka_unit_test(command_is_clamped_to_the_steering_limit),
        cmocka_unit_test(bad_config_is_refused_with_the_field_named),
        cmocka_unit_test(non_finite_input_is_refused),
        cmocka_unit_test(stage_converges_from_an_offset_on_a_straight),
    };
    return cmocka_run_group_tests(tests, setup, NULL);
}
