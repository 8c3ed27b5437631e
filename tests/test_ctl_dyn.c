/* test_ctl_dyn.c: the dynamic cascade GPC on [beta; yaw rate]: the ZOH
 * discretisation against a fine integration of (7)/(8), offset-free
 * tracking of consistent references in closed loop with that model, the
 * speed grid and the low-speed status, references from a kinematic plan,
 * bad input, and no allocation in the step or the schedule copy. */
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

/* The Mini-Baja of src/control/params/minibaja.ini, loaded once by setup();
 * each test takes its own copy. */
static struct ctl_vehicle_params veh;

static int setup(void **state)
{
    (void)state;
    return ctl_test_load_minibaja(&veh);
}

/* (7)/(8) integrated by RK4 with fine sub-steps over T, delta held. */
static void integrate(const struct ctl_vehicle_params *vp, double v, double T, double delta,
                      double *beta, double *r)
{
    const int sub = 2000;
    double h = T / sub;
    for (int i = 0; i < sub; i++) {
        double k1b, k1r, k2b, k2r, k3b, k3r, k4b, k4r;
        ctl_dyn_deriv(vp, v, 0.0, *beta, *r, delta, &k1b, &k1r);
        ctl_dyn_deriv(vp, v, 0.0, *beta + 0.5 * h * k1b, *r + 0.5 * h * k1r, delta, &k2b, &k2r);
        ctl_dyn_deriv(vp, v, 0.0, *beta + 0.5 * h * k2b, *r + 0.5 * h * k2r, delta, &k3b, &k3r);
        ctl_dyn_deriv(vp, v, 0.0, *beta + h * k3b, *r + h * k3r, delta, &k4b, &k4r);
        *beta += h / 6 * (k1b + 2 * k2b + 2 * k3b + k4b);
        *r += h / 6 * (k1r + 2 * k2r + 2 * k3r + k4r);
    }
}

static void zoh_step_response_equals_integrated_bicycle_model(void **state)
{
    (void)state;
    struct ctl_vehicle_params vp = veh;
    struct ctl_dyn_config cfg;
    ctl_dyn_config_default(&cfg, &vp, 0.02);
    struct ctl_dyn_schedule *s = ctl_dyn_schedule_create();
    struct dbw_error err = {0};
    if (ctl_dyn_schedule_design(s, &cfg, &vp, &err) != DBW_OK)
        fail_msg("%s", err.msg);
    int idx[3] = {0, 16, 30};
    for (int k = 0; k < 3; k++) {
        double v =
            cfg.speed_min_m_s + (cfg.speed_max_m_s - cfg.speed_min_m_s) * idx[k] / (cfg.grid_n - 1);
        assert_int_equal(ctl_dyn_schedule_index(s, v), idx[k]);
        double gb[10], gy[10];
        assert_status(ctl_dyn_schedule_step_response(s, idx[k], gb, gy, 10), DBW_OK);
        double beta = 0, r = 0, worst = 0, scale = 0;
        for (int j = 0; j < 10; j++) {
            integrate(&vp, v, 0.02, 1.0, &beta, &r);
            worst = fmax(worst, fmax(fabs(beta - gb[j]), fabs(r - gy[j])));
            scale = fmax(scale, fabs(r));
        }
        if (worst > 1e-9 * fmax(1.0, scale))
            fail_msg("v = %g: step response differs by %.3g", v, worst);
    }
    ctl_dyn_schedule_destroy(s);
}

static void closed_loop_tracks_consistent_references_without_offset(void **state)
{
    (void)state;
    struct ctl_vehicle_params vp = veh;
    struct ctl_dyn_config cfg;
    ctl_dyn_config_default(&cfg, &vp, 0.02);
    struct ctl_dyn_schedule *s = ctl_dyn_schedule_create();
    assert_status(ctl_dyn_schedule_design(s, &cfg, &vp, NULL), DBW_OK);
    double speeds[2] = {5.0, 9.0};
    for (int k = 0; k < 2; k++) {
        double v = speeds[k], d0 = 0.05;
        /* steady state of (7)/(8) for delta = d0 by long integration */
        double bss = 0, rss = 0;
        for (int i = 0; i < 200; i++)
            integrate(&vp, v, 0.05, d0, &bss, &rss);
        double br[10], yr[10];
        for (int j = 0; j < 10; j++) {
            br[j] = bss;
            yr[j] = rss;
        }
        struct ctl_dyn *d = ctl_dyn_create();
        ctl_dyn_reset(d, 0, 0, 0);
        double beta = 0, r = 0;
        struct ctl_dyn_output out;
        for (int t = 0; t < 300; t++) {
            struct ctl_dyn_input in = {.speed_m_s = v,
                                       .beta_rad = beta,
                                       .yaw_rate_rad_s = r,
                                       .beta_ref_rad = br,
                                       .yaw_ref_rad_s = yr};
            assert_status(ctl_dyn_step(d, s, &in, &out, NULL), DBW_OK);
            assert_int_equal(out.grid_index, ctl_dyn_schedule_index(s, v));
            integrate(&vp, v, 0.02, out.steer_rad, &beta, &r);
        }
        printf("# v = %g m/s: delta %.5f (steady state %.5f), beta %.5f/%.5f, yaw rate %.5f/%.5f\n",
               v, out.steer_rad, d0, beta, bss, r, rss);
        assert_near_lt(out.steer_rad, d0, 1e-4);
        assert_near_lt(r, rss, 1e-4 * fmax(1.0, fabs(rss)));
        ctl_dyn_destroy(d);
    }
    ctl_dyn_schedule_destroy(s);
}

static void low_speed_gives_status_with_reason_and_the_previous_command(void **state)
{
    (void)state;
    struct ctl_vehicle_params vp = veh;
    struct ctl_dyn_config cfg;
    ctl_dyn_config_default(&cfg, &vp, 0.02);
    struct ctl_dyn_schedule *s = ctl_dyn_schedule_create();
    struct ctl_dyn *d = ctl_dyn_create();
    double br[10] = {0}, yr[10] = {0};
    struct ctl_dyn_input in = {.speed_m_s = 0.3, .beta_ref_rad = br, .yaw_ref_rad_s = yr};
    struct ctl_dyn_output out;
    struct dbw_error err = {0};
    assert_status_err(ctl_dyn_step(d, s, &in, &out, &err), DBW_E_STATE, &err);
    assert_status(ctl_dyn_schedule_design(s, &cfg, &vp, NULL), DBW_OK);
    ctl_dyn_reset(d, 0.1, 0, 0);
    assert_int_equal(ctl_dyn_schedule_index(s, 0.3), -1);
    assert_status_err(ctl_dyn_step(d, s, &in, &out, &err), DBW_E_RANGE, &err);
    assert_true(strstr(err.msg, "kinematic") != NULL);
    assert_true(out.steer_rad == 0.1);
    assert_int_equal(out.grid_index, -1);
    in.speed_m_s = 100.0; /* above the grid: its top point */
    assert_status_err(ctl_dyn_step(d, s, &in, &out, &err), DBW_OK, &err);
    assert_int_equal(out.grid_index, cfg.grid_n - 1);
    br[3] = NAN;
    assert_status_err(ctl_dyn_step(d, s, &in, &out, &err), DBW_E_INVALID_ARG, &err);
    assert_true(strstr(err.msg, "beta_ref_rad[3]") != NULL);
    assert_false(isnan(out.steer_rad));
    cfg.grid_n = 0;
    assert_status_err(ctl_dyn_schedule_design(s, &cfg, &vp, &err), DBW_E_RANGE, &err);
    assert_true(strstr(err.msg, "grid_n") != NULL);
    ctl_dyn_destroy(d);
    ctl_dyn_schedule_destroy(s);
}

static void references_from_the_kinematic_plan(void **state)
{
    (void)state;
    struct ctl_vehicle_params vp = veh;
    double plan[3] = {0.1, 0.2, -0.1}, br[10], yr[10];
    /* kinematic T = 0.1 s, dynamic T = 0.05 s: each plan value covers two */
    assert_status(ctl_dyn_refs_from_plan(&vp, 2.0, plan, 3, 0.1, 0.05, br, 10, yr, 10), DBW_OK);
    int map[10] = {0, 0, 1, 1, 2, 2, 2, 2, 2, 2};
    for (int j = 0; j < 10; j++) {
        double dl = plan[map[j]];
        assert_near_lt(br[j], atan(0.7 * tan(dl) / 1.6), 1e-15);
        assert_near_lt(yr[j], 2.0 / 1.6 * sin(dl), 1e-15);
    }
}

static void no_allocation_in_step_or_schedule_copy(void **state)
{
    (void)state;
    struct ctl_vehicle_params vp = veh;
    struct ctl_dyn_config cfg;
    ctl_dyn_config_default(&cfg, &vp, 0.02);
    struct ctl_dyn_schedule *s = ctl_dyn_schedule_create(), *slot = ctl_dyn_schedule_create();
    assert_status(ctl_dyn_schedule_design(s, &cfg, &vp, NULL), DBW_OK);
    cfg.constrained = 1;
    struct ctl_dyn_schedule *sc = ctl_dyn_schedule_create();
    assert_status(ctl_dyn_schedule_design(sc, &cfg, &vp, NULL), DBW_OK);
    struct ctl_dyn *d = ctl_dyn_create(), *dc = ctl_dyn_create();
    double br[10], yr[10];
    for (int j = 0; j < 10; j++) {
        br[j] = 0.01;
        yr[j] = 0.5;
    }
    struct ctl_dyn_output out;
    size_t a0 = ctl_alloc_count();
    for (int t = 0; t < 50; t++) {
        struct ctl_dyn_input in = {.speed_m_s = 3.0 + 0.1 * t,
                                   .beta_rad = 0.0,
                                   .yaw_rate_rad_s = 0.01 * t,
                                   .beta_ref_rad = br,
                                   .yaw_ref_rad_s = yr};
        assert_status(ctl_dyn_step(d, s, &in, &out, NULL), DBW_OK);
        assert_status(ctl_dyn_step(dc, sc, &in, &out, NULL), DBW_OK);
        assert_near(out.steer_rad, 0.0, cfg.steer_max_rad + 1e-12);
    }
    ctl_dyn_schedule_copy(slot, s);
    assert_int_equal(ctl_alloc_count() - a0, 0);
    assert_int_equal(ctl_dyn_schedule_index(slot, 5.0), ctl_dyn_schedule_index(s, 5.0));
    ctl_dyn_destroy(d);
    ctl_dyn_destroy(dc);
    ctl_dyn_schedule_destroy(s);
    ctl_dyn_schedule_destroy(sc);
    ctl_dyn_schedule_destroy(slot);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(zoh_step_response_equals_integrated_bicycle_model),
        cmocka_unit_test(closed_loop_tracks_consistent_references_without_offset),
        cmocka_unit_test(low_speed_gives_status_with_reason_and_the_previous_command),
        cmocka_unit_test(references_from_the_kinematic_plan),
        cmocka_unit_test(no_allocation_in_step_or_schedule_copy),
    };
    return cmocka_run_group_tests(tests, setup, NULL);
}
