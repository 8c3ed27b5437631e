/* test_ctl_loop.c: the kinematic stage (tau1's core, ctl_kin_stage_*) keeps
 * the steering rate limit: its step bound is steer_rate_max_rad_s times the
 * tau1 period (kin_period_s, the real time between two commands, ctl.h), not
 * times the model sample kin_sample_s; the bound reaches the QP (the applied
 * step and every move of the planned horizon respect it, and it binds when
 * the unconstrained law would step further), for both controllers. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <math.h>
#include <stdio.h>
#include <string.h>

#include <cmocka.h>

#include "dbw_test_assert.h"

#include "ctl_test_support.h"

static struct ctl_vehicle_params veh;

static int setup(void **state)
{
    (void)state;
    return ctl_test_load_minibaja(&veh);
}

/* A straight 105 m path along x from (-5, 0). */
static struct ctl_path *make_line(void)
{
    struct ctl_waypoint wp[2] = {{-5.0, 0.0, 0.0}, {100.0, 0.0, 0.0}};
    struct ctl_path *p = NULL;
    struct dbw_error e;
    assert_status_err(ctl_path_create(wp, 2, 0, NULL, &p, &e), DBW_OK, &e);
    return p;
}

static struct ctl_kin_stage *make_stage(const struct ctl_path *p, enum ctl_loop_controller c,
                                        int constrained, double period_s, double sample_s)
{
    struct ctl_loop_config cfg;
    ctl_loop_config_default(&cfg, &veh);
    cfg.controller = c;
    cfg.constrained = constrained;
    cfg.kin_period_s = period_s;
    cfg.kin_sample_s = sample_s;
    cfg.dyn_period_s = period_s < 0.01 ? period_s : 0.01;
    struct ctl_kin_stage *k = NULL;
    struct dbw_error e;
    dbw_status_t st = ctl_kin_stage_create(&cfg, &veh, p, 2.0, &k, &e);
    if (st != DBW_OK)
        fail_msg("ctl_kin_stage_create: %s", e.msg);
    return k;
}

/* The Mini-Baja's drive: steer_rate_max_rad_s = 0.4 (minibaja.ini). By hand:
 * tau1 every 50 ms -> 0.4 * 0.05 = 0.02 rad per command; every 20 ms -> 0.008
 * rad; the model sample (0.1 s) would give 0.04 rad, twice the drive's rate. */
static void the_law_is_designed_with_rate_times_the_tau1_period(void **state)
{
    (void)state;
    assert_near_lt(veh.steer_rate_max_rad_s, 0.4, 1e-12);
    static const struct {
        double period_s, sample_s, step_rad;
    } c[] = {{0.05, 0.1, 0.02}, {0.02, 0.1, 0.008}, {0.05, 0.05, 0.02}, {0.1, 0.2, 0.04}};
    struct ctl_path *p = make_line();
    for (size_t i = 0; i < sizeof c / sizeof c[0]; i++) {
        struct ctl_kin_stage *k = make_stage(p, CTL_LOOP_LGPC, 1, c[i].period_s, c[i].sample_s);
        struct ctl_lgpc_config lc;
        assert_status(ctl_kin_stage_lgpc_config(k, &lc, NULL), DBW_OK);
        assert_near_lt(lc.steer_step_max_rad, c[i].step_rad, 1e-12);
        assert_near_lt(lc.sample_s, c[i].sample_s, 1e-12);
        assert_near_lt(lc.steer_max_rad, veh.steer_max_rad, 1e-12);
        assert_int_equal(lc.constrained, 1);
        ctl_kin_stage_destroy(k);
    }
    ctl_path_destroy(p);
}

struct run_stats {
    double first_step_rad;    /* steer_step_rad of the first call */
    double max_step_rad;      /* max |steer_step_rad| over the run */
    double max_plan_move_rad; /* max |plan[j+1] - plan[j]| and |plan[0] - previous command| */
    double max_cmd_rad;
    int at_bound;            /* calls whose step is at the bound */
    int first_active;        /* active constraints of the first call's QP */
    int first_unconstrained; /* out.unconstrained of the first call */
    double final_lateral_m;
};

/* Closed loop on the kinematic model: 2 m from the path, heading along it,
 * 2 m/s; tau1 every period_s for n calls, the command held for one period. */
static struct run_stats run(enum ctl_loop_controller c, int constrained, double period_s,
                            double sample_s, int n)
{
    struct ctl_path *p = make_line();
    struct ctl_kin_stage *k = make_stage(p, c, constrained, period_s, sample_s);
    struct ctl_pose pose = {0.0, 2.0, 0.0};
    struct run_stats r = {0};
    const double bound = veh.steer_rate_max_rad_s * period_s;
    static struct ctl_kin_output out;
    double prev = 0.0;
    for (int i = 0; i < n; i++) {
        struct ctl_kin_input in = {i * period_s, pose, 2.0, 0, 0.0};
        struct dbw_error e;
        dbw_status_t st = ctl_kin_stage_step(k, &in, &out, &e);
        if (st != DBW_OK)
            fail_msg("call %d: %s", i, e.msg);
        assert_false(out.held);
        assert_near_lt(out.steer_step_rad, (out.steer_cmd_rad - prev), 1e-12);
        if (i == 0) {
            r.first_step_rad = out.steer_step_rad;
            r.first_active = out.qp.active_set_size;
            r.first_unconstrained = out.unconstrained;
        }
        r.max_step_rad = fmax(r.max_step_rad, fabs(out.steer_step_rad));
        r.max_cmd_rad = fmax(r.max_cmd_rad, fabs(out.steer_cmd_rad));
        if (fabs(fabs(out.steer_step_rad) - bound) < 1e-9)
            r.at_bound++;
        if (c == CTL_LOOP_LGPC) { /* the LGPC's whole plan is the QP's solution */
            assert_true(out.horizon.valid && out.horizon.n >= 2);
            double mv = fabs(out.horizon.steer_rad[0] - prev);
            for (int j = 0; j + 1 < out.horizon.n; j++)
                mv = fmax(mv, fabs(out.horizon.steer_rad[j + 1] - out.horizon.steer_rad[j]));
            r.max_plan_move_rad = fmax(r.max_plan_move_rad, mv);
        }
        prev = out.steer_cmd_rad;
        ctl_kin_step(&veh, &pose, 2.0, out.steer_cmd_rad, period_s, &pose);
    }
    r.final_lateral_m = out.lateral_err_m;
    ctl_kin_stage_destroy(k);
    ctl_path_destroy(p);
    return r;
}

static void check_rate_limited(const char *what, struct run_stats r, double bound)
{
    printf("# %s: bound %.4f rad, first step %.5f rad (QP active set %d), max step %.5f rad, "
           "max plan move %.5f rad, %d calls at the bound, |delta| max %.3f rad, e(end) %.3f m\n",
           what, bound, r.first_step_rad, r.first_active, r.max_step_rad, r.max_plan_move_rad,
           r.at_bound, r.max_cmd_rad, r.final_lateral_m);
    assert_true(r.max_step_rad <= bound + 1e-9);
    assert_true(r.max_cmd_rad <= veh.steer_max_rad + 1e-9);
    /* 2 m off the path the law wants more: the first step is at the bound, toward the path
     * (right, delta < 0), and the QP says it held a constraint */
    assert_true(fabs(r.first_step_rad + bound) < 1e-9);
    assert_true(r.first_active >= 1);
    assert_int_equal(r.first_unconstrained, 0);
    /* and the loop still converges */
    assert_near_lt(r.final_lateral_m, 0.0, 0.1);
}

static void lgpc_step_per_call_is_at_most_rate_times_period(void **state)
{
    (void)state;
    struct run_stats r = run(CTL_LOOP_LGPC, 1, 0.05, 0.1, 400); /* 20 s */
    check_rate_limited("lgpc, tau1 50 ms, T 0.1 s", r, 0.02);
    /* the QP's plan respects the bound on every move (conservative on the
     * model's later samples, ctl.h) */
    assert_true(r.max_plan_move_rad <= 0.02 + 1e-9);
}

static void lgpc_step_bound_follows_a_shorter_tau1_period(void **state)
{
    (void)state;
    struct run_stats r = run(CTL_LOOP_LGPC, 1, 0.02, 0.1, 1000); /* 20 s */
    check_rate_limited("lgpc, tau1 20 ms, T 0.1 s", r, 0.008);
    assert_true(r.max_plan_move_rad <= 0.008 + 1e-9);
}

static void essp_step_per_call_is_at_most_rate_times_period(void **state)
{
    (void)state;
    struct run_stats r = run(CTL_LOOP_ESSP, 1, 0.05, 0.1, 400);
    check_rate_limited("essp, tau1 50 ms, T 0.1 s", r, 0.02);
}

/* The case above is one where the limit matters: without the constrained
 * QP the same first call steps by more than the bound. */
static void unconstrained_stage_steps_past_the_bound_in_the_same_case(void **state)
{
    (void)state;
    struct run_stats r = run(CTL_LOOP_LGPC, 0, 0.05, 0.1, 1);
    printf("# lgpc unconstrained, same start: first step %.4f rad (bound 0.02)\n",
           r.first_step_rad);
    assert_true(fabs(r.first_step_rad) > 0.02 + 1e-6);
    assert_int_equal(r.first_unconstrained, 1);
}

/* The stage reports where it is: on a 20 m line along x from the origin,
 * driven from (0, 0.3) heading 0.05 rad at 2 m/s, s_m = x, |lateral error| =
 * |y| with its sign, heading error = theta, zero curvature, a lookahead
 * within the law's bounds, and at_end exactly once the projection reaches
 * the path's end (x >= 20), never before. */
static void stage_reports_projection_errors_and_the_path_end(void **state)
{
    (void)state;
    struct ctl_waypoint wp[2] = {{0.0, 0.0, 0.0}, {20.0, 0.0, 0.0}};
    struct ctl_path *p = NULL;
    struct dbw_error e;
    assert_status_err(ctl_path_create(wp, 2, 0, NULL, &p, &e), DBW_OK, &e);
    struct ctl_kin_stage *k = make_stage(p, CTL_LOOP_LGPC, 1, 0.05, 0.1);
    struct ctl_kin_output out;
    struct ctl_pose pose = {0.0, 0.3, 0.05};
    int first_end = -1, i = 0;
    for (; i < 400; i++) {
        struct ctl_kin_input in = {i * 0.05, pose, 2.0, 0, 0.0};
        assert_status_err(ctl_kin_stage_step(k, &in, &out, &e), DBW_OK, &e);
        if (pose.x_m < 20.0) {
            assert_int_equal(out.at_end, 0);
            assert_near_lt(out.s_m, pose.x_m, 1e-6);
            assert_near_lt(fabs(out.lateral_err_m), fabs(pose.y_m), 1e-6);
            if (fabs(pose.y_m) > 1e-6)
                assert_true((out.lateral_err_m > 0) == (pose.y_m > 0));
        } else {
            assert_int_equal(out.at_end, 1);
            assert_near_lt(out.s_m, 20.0, 1e-9);
            if (first_end < 0)
                first_end = i;
        }
        assert_near_lt(out.heading_err_rad, pose.theta_rad, 1e-9);
        assert_near_lt(out.curvature_1_m, 0.0, 1e-9);
        assert_true(out.lookahead_m >= 2.5 - 1e-12 && out.lookahead_m <= 6.0 + 1e-12);
        ctl_kin_step(&veh, &pose, 2.0, out.steer_cmd_rad, 0.05, &pose);
        if (first_end >= 0 && i > first_end + 5)
            break;
    }
    printf("# stage at_end first at call %d (x = 20 m at 2 m/s: about 200)\n", first_end);
    assert_true(first_end >= 199 && first_end < 230);
    ctl_kin_stage_destroy(k);
    ctl_path_destroy(p);
}

/* A failed controller step holds: the previous command 0.8 rad is beyond
 * |delta| <= 0.5 and one step of 0.02 cannot bring it back, so the QP is
 * infeasible; the stage returns that status, repeats 0.8 with a zero step
 * and leaves the horizon as it was (invalid after the reset). */
static void infeasible_step_holds_the_previous_command(void **state)
{
    (void)state;
    struct ctl_path *p = make_line();
    struct ctl_kin_stage *k = make_stage(p, CTL_LOOP_LGPC, 1, 0.05, 0.1);
    ctl_kin_stage_reset(k, 0.8);
    struct ctl_kin_input in = {0.0, {0.0, 2.0, 0.0}, 2.0, 0, 0.0};
    struct ctl_kin_output out;
    memset(&out, 0x5A, sizeof out);
    struct dbw_error e = {0};
    assert_status_err(ctl_kin_stage_step(k, &in, &out, &e), DBW_E_INFEASIBLE, &e);
    assert_true(strlen(e.msg) > 0);
    assert_true(out.steer_cmd_rad == 0.8);
    assert_true(out.steer_step_rad == 0.0);
    assert_int_equal(out.horizon.valid, 0);
    assert_int_equal(out.unconstrained, 0); /* nothing was applied */
    assert_int_equal(out.held, 0);
    assert_int_equal(out.qp.reason, CTL_QP_INFEASIBLE);
    /* NULL arguments and non-finite input are refused, nothing written */
    assert_status_err(ctl_kin_stage_step(k, &in, NULL, &e), DBW_E_INVALID_ARG, &e);
    assert_status_err(ctl_kin_stage_step(k, NULL, &out, &e), DBW_E_INVALID_ARG, &e);
    in.pose.x_m = NAN;
    assert_status_err(ctl_kin_stage_step(k, &in, &out, &e), DBW_E_INVALID_ARG, &e);
    in.pose.x_m = 0.0;
    in.vf_m_s = -1.0;
    assert_status_err(ctl_kin_stage_step(k, &in, &out, &e), DBW_E_INVALID_ARG, &e);
    ctl_kin_stage_destroy(k);
    ctl_path_destroy(p);
}

/* A lateral-only LGPC (n2_theta = 0) is a valid stage: it converges to the path. */
static void lateral_only_lgpc_stage_has_the_lateral_horizon(void **state)
{
    (void)state;
    struct ctl_path *p = make_line();
    struct ctl_loop_config cfg;
    ctl_loop_config_default(&cfg, &veh);
    cfg.lgpc.n2_theta = 0;
    struct ctl_kin_stage *k = NULL;
    struct dbw_error e;
    if (ctl_kin_stage_create(&cfg, &veh, p, 2.0, &k, &e) != DBW_OK)
        fail_msg("%s", e.msg);
    struct ctl_pose pose = {0.0, 1.0, 0.0};
    struct ctl_kin_output out;
    for (int i = 0; i < 400; i++) {
        struct ctl_kin_input in = {i * 0.05, pose, 2.0, 0, 0.0};
        assert_status_err(ctl_kin_stage_step(k, &in, &out, &e), DBW_OK, &e);
        assert_near(out.steer_step_rad, 0.0, 0.02 + 1e-9);
        ctl_kin_step(&veh, &pose, 2.0, out.steer_cmd_rad, 0.05, &pose);
    }
    printf("# lateral-only LGPC (N2y 30, N2theta 0): |e| after 20 s %.4f m\n",
           fabs(out.lateral_err_m));
    assert_near_lt(out.lateral_err_m, 0.0, 0.1);
    ctl_kin_stage_destroy(k);
    ctl_path_destroy(p);
}

/* Below speed_min_m_s (0.2 m/s) the stage holds its command and runs no
 * MPC step (held, no QP, no operations), its one-entry horizon being the
 * held command at this sample, planned at speed_min for the spread of the
 * reference points; at speed again it steps from the held command. */
static void below_speed_min_the_command_is_held_without_a_step(void **state)
{
    (void)state;
    struct ctl_path *p = make_line();
    struct ctl_kin_stage *k = make_stage(p, CTL_LOOP_LGPC, 1, 0.05, 0.1);
    ctl_kin_stage_reset(k, 0.1);
    struct ctl_kin_input in = {3.25, {0.0, 2.0, 0.0}, 0.1, 0, 0.0};
    struct ctl_kin_output out;
    memset(&out, 0x5A, sizeof out);
    struct dbw_error e;
    assert_status_err(ctl_kin_stage_step(k, &in, &out, &e), DBW_OK, &e);
    assert_int_equal(out.held, 1);
    assert_true(out.steer_cmd_rad == 0.1 && out.steer_step_rad == 0.0);
    assert_int_equal(out.qp.active_set_size, 0);
    assert_int_equal(out.qp.iterations, 0);
    assert_true(out.flops == 0);
    assert_int_equal(out.horizon.valid, 1);
    assert_int_equal(out.horizon.n, 1);
    assert_true(out.horizon.t_s == 3.25);
    assert_near_lt(out.horizon.vf_m_s, 0.2, 1e-12);
    assert_true(out.horizon.steer_rad[0] == 0.1);
    /* 2 m left of the path: the errors are still reported while held */
    assert_near_lt(out.lateral_err_m, 2.0, 1e-9);
    in.t_s += 0.05;
    in.vf_m_s = 2.0;
    assert_status_err(ctl_kin_stage_step(k, &in, &out, &e), DBW_OK, &e);
    assert_int_equal(out.held, 0);
    assert_true(fabs(out.steer_step_rad + 0.02) < 1e-9); /* toward the path, from 0.1 */
    assert_near_lt(out.steer_cmd_rad, 0.08, 1e-9);
    ctl_kin_stage_destroy(k);
    ctl_path_destroy(p);
}

/* The law designed for 2 m/s with redesign_tol_m_s 0.1: a step at 2.05 m/s
 * keeps it, one at 2.5 m/s asks J2 for a redesign (and still steps); after
 * ctl_kin_stage_redesign(2.5) it is valid again. */
static void speed_outside_the_law_tolerance_asks_for_a_redesign(void **state)
{
    (void)state;
    struct ctl_path *p = make_line();
    struct ctl_kin_stage *k = make_stage(p, CTL_LOOP_LGPC, 1, 0.05, 0.1);
    assert_near_lt(ctl_kin_stage_design_speed(k), 2.0, 1e-12);
    struct ctl_kin_input in = {0.0, {0.0, 0.5, 0.0}, 2.05, 0, 0.0};
    struct ctl_kin_output out;
    struct dbw_error e;
    assert_status_err(ctl_kin_stage_step(k, &in, &out, &e), DBW_OK, &e);
    assert_int_equal(out.needs_redesign, 0);
    in.vf_m_s = 2.5;
    in.t_s = 0.05;
    assert_status_err(ctl_kin_stage_step(k, &in, &out, &e), DBW_OK, &e);
    assert_int_equal(out.needs_redesign, 1);
    assert_int_equal(out.held, 0);
    assert_status_err(ctl_kin_stage_redesign(k, 2.5, &e), DBW_OK, &e);
    assert_near_lt(ctl_kin_stage_design_speed(k), 2.5, 1e-12);
    in.t_s = 0.1;
    assert_status_err(ctl_kin_stage_step(k, &in, &out, &e), DBW_OK, &e);
    assert_int_equal(out.needs_redesign, 0);
    ctl_kin_stage_destroy(k);
    ctl_path_destroy(p);
}

/* The E-SSPC's failed step holds too (same infeasible start as above). */
static void essp_infeasible_step_holds_the_previous_command(void **state)
{
    (void)state;
    struct ctl_path *p = make_line();
    struct ctl_kin_stage *k = make_stage(p, CTL_LOOP_ESSP, 1, 0.05, 0.1);
    ctl_kin_stage_reset(k, 0.8);
    struct ctl_kin_input in = {0.0, {0.0, 2.0, 0.0}, 2.0, 0, 0.0};
    struct ctl_kin_output out;
    struct dbw_error e = {0};
    assert_status_err(ctl_kin_stage_step(k, &in, &out, &e), DBW_E_INFEASIBLE, &e);
    assert_true(out.steer_cmd_rad == 0.8 && out.steer_step_rad == 0.0);
    assert_int_equal(out.horizon.valid, 0);
    ctl_kin_stage_destroy(k);
    ctl_path_destroy(p);
}

/* Every bad loop configuration is refused with the field named, no stage made. */
static void bad_loop_configurations_are_refused_naming_the_field(void **state)
{
    (void)state;
    struct ctl_path *p = make_line();
    static const char *const field[] = {
        "controller",     "kin_period_s",     "kin_period_s",  "kin_sample_s",
        "kin_sample_s",   "dyn_period_s",     "dyn_period_s",  "dyn_sample_s",
        "speed_period_s", "redesign_tol_m_s", "speed_min_m_s", "speed_min_m_s",
        "lookahead",      "delay_comp",       "cascade",       "vf_design_m_s"};
    for (int c = 0; c < (int)(sizeof field / sizeof field[0]); c++) {
        struct ctl_loop_config cfg;
        ctl_loop_config_default(&cfg, &veh);
        double vf = 2.0;
        switch (c) {
        case 0: cfg.controller = (enum ctl_loop_controller)99; break;
        case 1: cfg.kin_period_s = 0.0; break;
        case 2: cfg.kin_period_s = 1.5; break;
        case 3: cfg.kin_sample_s = 0.04; break; /* below the 50 ms period */
        case 4: cfg.kin_sample_s = NAN; break;
        case 5: cfg.dyn_period_s = 0.0; break;
        case 6: cfg.dyn_period_s = 0.06; break;  /* above the 50 ms period */
        case 7: cfg.dyn_sample_s = 0.015; break; /* not a multiple of 10 ms */
        case 8: cfg.speed_period_s = 0.0; break;
        case 9: cfg.redesign_tol_m_s = 0.0; break;
        case 10: cfg.speed_min_m_s = 0.0; break;
        case 11: cfg.speed_min_m_s = INFINITY; break;
        case 12: cfg.lookahead.ld_min_m = 0.0; break;
        case 13:
            cfg.controller = CTL_LOOP_ESSP;
            cfg.delay_comp = 1;
            break;
        case 14: cfg.cascade = 2; break;
        case 15: vf = 0.0; break;
        }
        struct ctl_kin_stage *k = (struct ctl_kin_stage *)p; /* overwritten with NULL on error */
        struct dbw_error e = {0};
        dbw_status_t st = ctl_kin_stage_create(&cfg, &veh, p, vf, &k, &e);
        /* the reason starts with the offending field (not merely mentions it) */
        if (st == DBW_OK || strncmp(e.msg, field[c], strlen(field[c])) != 0)
            fail_msg("case %d (%s): %s, '%s'", c, field[c], dbw_status_name(st), e.msg);
        assert_status(st, DBW_E_RANGE);
        assert_null(k);
    }
    /* and the defaults are accepted */
    struct ctl_loop_config cfg;
    ctl_loop_config_default(&cfg, &veh);
    struct ctl_kin_stage *k = NULL;
    assert_status(ctl_kin_stage_create(&cfg, &veh, p, 2.0, &k, NULL), DBW_OK);
    /* an operator's lookahead: checked first, nothing changes on error */
    struct ctl_lookahead bad = {2.0, -1.0, 2.0, 6.0}, good = {3.0, 1.0, 3.0, 5.0};
    struct dbw_error e;
    assert_status_err(ctl_kin_stage_set_lookahead(k, &bad, &e), DBW_E_RANGE, &e);
    assert_non_null(strstr(e.msg, "k_lat"));
    assert_status_err(ctl_kin_stage_set_lookahead(k, &good, &e), DBW_OK, &e);
    struct ctl_kin_input in = {0.0, {0.0, 0.0, 0.0}, 2.0, 0, 0.0};
    struct ctl_kin_output out;
    assert_status_err(ctl_kin_stage_step(k, &in, &out, &e), DBW_OK, &e);
    assert_near_lt(out.lookahead_m, 3.0, 1e-12); /* clamp(3 + 1 * 0, 3, 5) */
    ctl_kin_stage_destroy(k);
    ctl_path_destroy(p);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(the_law_is_designed_with_rate_times_the_tau1_period),
        cmocka_unit_test(lgpc_step_per_call_is_at_most_rate_times_period),
        cmocka_unit_test(lgpc_step_bound_follows_a_shorter_tau1_period),
        cmocka_unit_test(essp_step_per_call_is_at_most_rate_times_period),
        cmocka_unit_test(unconstrained_stage_steps_past_the_bound_in_the_same_case),
        cmocka_unit_test(stage_reports_projection_errors_and_the_path_end),
        cmocka_unit_test(infeasible_step_holds_the_previous_command),
        cmocka_unit_test(lateral_only_lgpc_stage_has_the_lateral_horizon),
        cmocka_unit_test(below_speed_min_the_command_is_held_without_a_step),
        cmocka_unit_test(speed_outside_the_law_tolerance_asks_for_a_redesign),
        cmocka_unit_test(essp_infeasible_step_holds_the_previous_command),
        cmocka_unit_test(bad_loop_configurations_are_refused_naming_the_field),
    };
    return cmocka_run_group_tests(tests, setup, NULL);
}
