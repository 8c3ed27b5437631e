/* test_ctl_path.c: reference path (arc length, heading, curvature), windowed
 * projection on a self-crossing path, abs2Local, the Pure-Pursuit approaching
 * path and its N2 local reference points, rejection of bad paths, no
 * allocation in the per-sample calls, and a path of fixed capacity rebuilt in
 * place (the samples of ctl_path_create, refusals that leave it unchanged, no
 * allocation). */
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
    struct ctl_waypoint wp[2] = {{x0, 0.0, 0.0}, {x1, 0.0, 0.0}};
    struct ctl_path *p = NULL;
    struct dbw_error e;
    assert_status_err(ctl_path_create(wp, 2, 0, NULL, &p, &e), DBW_OK, &e);
    return p;
}

static void straight_line_has_its_length_zero_curvature_and_heading(void **state)
{
    (void)state;
    struct ctl_waypoint wp[3] = {{0, 0, 0}, {3, 4, 0}, {6, 8, 0}};
    struct ctl_path *p = NULL;
    struct dbw_error e;
    assert_status_err(ctl_path_create(wp, 3, 0, NULL, &p, &e), DBW_OK, &e);
    assert_near_lt(ctl_path_length_m(p), 10.0, 1e-9);
    for (double s = 0; s <= 10.0; s += 0.37) {
        struct ctl_path_point q;
        ctl_path_point_at(p, s, &q);
        assert_true(fabs(q.x_m - 0.6 * s) < 1e-9 && fabs(q.y_m - 0.8 * s) < 1e-9);
        assert_near_lt(q.heading_rad, atan2(4, 3), 1e-9);
        assert_near_lt(q.curvature_1_m, 0.0, 1e-9);
    }
    ctl_path_destroy(p);
}

static void circle_arc_length_and_curvature_is_one_over_r(void **state)
{
    (void)state;
    const double R = 10.0;
    struct ctl_waypoint wp[28];
    for (int i = 0; i < 28; i++) { /* 270 degrees, one waypoint every 10 degrees */
        double a = i * 10.0 * M_PI / 180.0;
        wp[i].x_m = R * sin(a);
        wp[i].y_m = R * (1 - cos(a)); /* counter-clockwise, starts heading +x */
        wp[i].speed_m_s = 1.0 + i;
    }
    struct ctl_path *p = NULL;
    struct dbw_error e;
    assert_status_err(ctl_path_create(wp, 28, 1, NULL, &p, &e), DBW_OK, &e);
    double L = ctl_path_length_m(p), Lref = R * 270.0 * M_PI / 180.0;
    printf("# circle R=10, 270 deg: length %.5f m (exact %.5f)\n", L, Lref);
    assert_true(fabs(L - Lref) / Lref < 1e-3);
    double kmin = 1e9, kmax = -1e9;
    for (double s = 0.15 * L; s <= 0.85 * L; s += 0.1) { /* away from the natural ends */
        struct ctl_path_point q;
        ctl_path_point_at(p, s, &q);
        kmin = fmin(kmin, q.curvature_1_m);
        kmax = fmax(kmax, q.curvature_1_m);
        assert_near_lt(hypot(q.x_m, q.y_m - R), R, 2e-3); /* on the circle */
        assert_near_lt(q.heading_rad, s / R, 5e-3);       /* unwrapped tangent */
    }
    printf("# curvature in the middle 70%%: [%.5f, %.5f] 1/m (1/R = 0.1)\n", kmin, kmax);
    assert_true(fabs(kmin - 0.1) < 0.002 && fabs(kmax - 0.1) < 0.002);
    struct ctl_path_point q;
    ctl_path_point_at(p, L / 2, &q);
    assert_true(q.speed_m_s > 10.0 && q.speed_m_s < 19.0); /* interpolated waypoint speeds */
    assert_int_equal(ctl_path_has_speed(p), 1);
    ctl_path_destroy(p);
}

static void bad_paths_are_rejected_with_a_reason(void **state)
{
    (void)state;
    struct ctl_path *p = (struct ctl_path *)1;
    struct dbw_error e;
    struct ctl_waypoint one[1] = {{0, 0, 0}};
    assert_status_err(ctl_path_create(one, 1, 0, NULL, &p, &e), DBW_E_INVALID_ARG, &e);
    assert_null(p);
    assert_non_null(strstr(e.msg, "at least 2"));
    struct ctl_waypoint wp[5] = {{0, 0, 1}, {1, 0, 1}, {2, 0, 1}, {3, 0, 1}, {4, 0, 1}};
    wp[2].y_m = NAN;
    assert_status_err(ctl_path_create(wp, 5, 0, NULL, &p, &e), DBW_E_RANGE, &e);
    assert_non_null(strstr(e.msg, "waypoint 2"));
    wp[2].y_m = 0;
    wp[4].x_m = INFINITY;
    assert_status_err(ctl_path_create(wp, 5, 0, NULL, &p, &e), DBW_E_RANGE, &e);
    assert_non_null(strstr(e.msg, "waypoint 4"));
    wp[4].x_m = 4;
    wp[3] = wp[2];
    assert_status_err(ctl_path_create(wp, 5, 0, NULL, &p, &e), DBW_E_RANGE, &e);
    assert_non_null(strstr(e.msg, "waypoint 3 repeats waypoint 2"));
    wp[3].x_m = 3;
    wp[1].speed_m_s = -1;
    assert_status_err(ctl_path_create(wp, 5, 1, NULL, &p, &e), DBW_E_RANGE, &e);
    assert_non_null(strstr(e.msg, "waypoint 1"));
    assert_status_err(ctl_path_create(wp, 5, 0, NULL, &p, &e), DBW_OK, &e); /* speed not read */
    ctl_path_destroy(p);
    struct ctl_path_config cfg;
    ctl_path_config_default(&cfg);
    cfg.ds_m = 0;
    assert_status_err(ctl_path_create(wp, 5, 0, &cfg, &p, &e), DBW_E_RANGE, &e);
    assert_non_null(strstr(e.msg, "ds_m"));
    assert_status_err(ctl_path_create(NULL, 5, 0, NULL, &p, &e), DBW_E_INVALID_ARG, &e);
}

/* Lemniscate of Gerono x = a sin t, y = a sin t cos t, t in
 * [-pi/2 + 0.2, 3pi/2 - 0.2] (open, so the ends do not meet): a figure eight
 * crossing itself at the origin (t = 0 and t = pi). */
#define FIG8_N 400
static struct ctl_path *make_figure_eight(double a)
{
    static struct ctl_waypoint wp[FIG8_N];
    for (int i = 0; i < FIG8_N; i++) {
        double t = -M_PI / 2 + 0.2 + (2 * M_PI - 0.4) * i / (FIG8_N - 1);
        wp[i].x_m = a * sin(t);
        wp[i].y_m = a * sin(t) * cos(t);
    }
    struct ctl_path *p = NULL;
    struct dbw_error e;
    assert_status_err(ctl_path_create(wp, FIG8_N, 0, NULL, &p, &e), DBW_OK, &e);
    return p;
}

static void projection_stays_on_the_near_branch_at_a_figure_eight_crossing(void **state)
{
    (void)state;
    struct ctl_path *p = make_figure_eight(20.0);
    const double L = ctl_path_length_m(p);
    struct ctl_path_tracker tr;
    ctl_path_tracker_reset(&tr);
    double worst = 0, worst_global = 0;
    int crossings_seen = 0;
    /* walk along the path 0.3 m to its left, 0.25 m per sample */
    for (double s = 0.0; s < L; s += 0.25) {
        struct ctl_path_point q;
        ctl_path_point_at(p, s, &q);
        double x = q.x_m - 0.3 * sin(q.heading_rad), y = q.y_m + 0.3 * cos(q.heading_rad);
        struct ctl_path_proj pr, pg;
        assert_status(ctl_path_project(p, &tr, x, y, &pr), DBW_OK);
        worst = fmax(worst, fabs(pr.pt.s_m - s));
        assert_near_lt(pr.lateral_m, 0.3, 0.01);
        struct ctl_path_tracker fresh;
        ctl_path_tracker_reset(&fresh);
        assert_status(ctl_path_project(p, &fresh, x, y, &pg), DBW_OK);
        if (hypot(q.x_m, q.y_m) < 0.5)
            crossings_seen++;
        worst_global = fmax(worst_global, fabs(pg.pt.s_m - s));
    }
    printf("# figure eight L=%.1f m: windowed |s err| max %.3f m, global search max %.1f m, "
           "samples near the crossing %d\n",
           L, worst, worst_global, crossings_seen);
    assert_true(crossings_seen >= 4);
    assert_true(worst < 0.1);
    /* the hazard is real: a global search jumps to the other branch there */
    assert_true(worst_global > 10.0);
    ctl_path_destroy(p);
}

static void pure_pursuit_drives_through_the_figure_eight_crossing_without_jumps(void **state)
{
    (void)state;
    struct ctl_path *p = make_figure_eight(20.0);
    const double L = ctl_path_length_m(p);
    struct ctl_path_point q0;
    ctl_path_point_at(p, 0.0, &q0);
    struct ctl_pose v = {q0.x_m - 0.5 * sin(q0.heading_rad), q0.y_m + 0.5 * cos(q0.heading_rad),
                         q0.heading_rad};
    struct ctl_path_tracker tr;
    ctl_path_tracker_reset(&tr);
    struct ctl_lookahead la = {2.0, 1.0, 2.0, 8.0};
    static struct ctl_local_ref ref;
    double s_prev = -1, emax = 0, ds_max = 0;
    int k = 0;
    for (; k < 2000 && tr.s_m < L - 3.0; k++) { /* 1 m/s, T = 0.1 s */
        assert_status(ctl_path_reference(p, &tr, &v, 1.0, 0.1, 30, &la, &ref), DBW_OK);
        if (s_prev >= 0) {
            double ds = ref.proj.pt.s_m - s_prev;
            assert_true(ds > -1e-9 && ds < 0.2); /* never a jump to the other branch */
            ds_max = fmax(ds_max, ds);
        }
        s_prev = ref.proj.pt.s_m;
        if (k > 50)
            emax = fmax(emax, fabs(ref.proj.lateral_m));
        double d = atan(veh.kin_length_m * ref.arc_curvature_1_m);
        d = fmax(-veh.steer_max_rad, fmin(veh.steer_max_rad, d));
        ctl_kin_step(&veh, &v, 1.0, d, 0.1, &v);
    }
    printf("# pure pursuit on the figure eight (L %.1f m): %d samples, |e| max %.3f m after 5 m, "
           "ds per sample max %.3f m\n",
           L, k, emax, ds_max);
    assert_true(tr.s_m >= L - 3.0);
    assert_true(emax < 1.0);
    ctl_path_destroy(p);
}

static void projection_gives_signed_lateral_distance(void **state)
{
    (void)state;
    struct ctl_path *p = make_line(-10, 10);
    struct ctl_path_tracker tr;
    ctl_path_tracker_reset(&tr);
    struct ctl_path_proj pr;
    assert_status(ctl_path_project(p, &tr, 2.0, 1.5, &pr), DBW_OK);
    assert_true(fabs(pr.lateral_m - 1.5) < 1e-9 && fabs(pr.pt.s_m - 12.0) < 1e-9);
    assert_status(ctl_path_project(p, &tr, 2.5, -0.5, &pr), DBW_OK);
    assert_true(fabs(pr.lateral_m + 0.5) < 1e-9 && fabs(pr.dist_m - 0.5) < 1e-9);
    assert_status(ctl_path_project(p, &tr, NAN, 0, &pr), DBW_E_INVALID_ARG);
    ctl_path_destroy(p);
}

/* The last dense segment belongs to every search: the global one (fresh
 * tracker) and a window that reaches the path's end. A query beyond the end
 * projects onto the end point itself with at_end set; a query on the last
 * segment projects onto it (not onto the sample before it). */
static void projection_reaches_the_last_segment_and_the_end_point(void **state)
{
    (void)state;
    struct ctl_path *p = make_line(0, 10); /* dense samples every 0.05 m */
    const double L = ctl_path_length_m(p);
    assert_near_lt(L, 10.0, 1e-9);
    struct ctl_path_tracker tr;
    struct ctl_path_proj pr;
    /* global search (fresh tracker), beyond the end and left of the axis */
    ctl_path_tracker_reset(&tr);
    assert_status(ctl_path_project(p, &tr, 12.0, 0.5, &pr), DBW_OK);
    assert_near_lt(pr.pt.s_m, L, 1e-9);
    assert_true(fabs(pr.pt.x_m - 10.0) < 1e-9 && fabs(pr.pt.y_m) < 1e-9);
    assert_near_lt(pr.dist_m, hypot(2.0, 0.5), 1e-9);
    assert_int_equal(pr.at_end, 1);
    /* global search, on the last segment [9.95, 10] */
    ctl_path_tracker_reset(&tr);
    assert_status(ctl_path_project(p, &tr, 9.99, 0.3, &pr), DBW_OK);
    assert_near_lt(pr.pt.s_m, 9.99, 1e-9);
    assert_near_lt(pr.lateral_m, 0.3, 1e-9);
    assert_int_equal(pr.at_end, 0);
    /* windowed search (tracker at s = 8: the window reaches the end) */
    ctl_path_tracker_reset(&tr);
    assert_status(ctl_path_project(p, &tr, 8.0, 0.0, &pr), DBW_OK);
    assert_true(tr.initialised && fabs(tr.s_m - 8.0) < 1e-9);
    assert_status(ctl_path_project(p, &tr, 9.98, -0.2, &pr), DBW_OK);
    assert_near_lt(pr.pt.s_m, 9.98, 1e-9);
    assert_true(fabs(pr.lateral_m + 0.2) < 1e-9);
    assert_int_equal(pr.at_end, 0);
    assert_status(ctl_path_project(p, &tr, 10.5, -0.2, &pr), DBW_OK);
    assert_near_lt(pr.pt.s_m, L, 1e-9);
    assert_int_equal(pr.at_end, 1);
    ctl_path_destroy(p);
}

/* In the middle of a path the window [s - back, s + fwd] ends inside a dense
 * segment: that segment is searched too. window_fwd_m = 6.025 puts the window's
 * end in the middle of the segment [26.00, 26.05] when the tracker is at 20. */
static void projection_searches_the_last_segment_of_its_window(void **state)
{
    (void)state;
    struct ctl_waypoint wp[2] = {{0.0, 0.0, 0.0}, {100.0, 0.0, 0.0}};
    struct ctl_path_config cfg;
    ctl_path_config_default(&cfg);
    cfg.window_fwd_m = 6.025;
    struct ctl_path *p = NULL;
    struct dbw_error e;
    assert_status_err(ctl_path_create(wp, 2, 0, &cfg, &p, &e), DBW_OK, &e);
    struct ctl_path_tracker tr;
    struct ctl_path_proj pr;
    ctl_path_tracker_reset(&tr);
    assert_status(ctl_path_project(p, &tr, 20.0, 0.0, &pr), DBW_OK);
    assert_status(ctl_path_project(p, &tr, 26.04, 0.4, &pr), DBW_OK);
    assert_near_lt(pr.pt.s_m, 26.04, 1e-9);
    assert_near_lt(pr.dist_m, 0.4, 1e-9);
    /* beyond the window: the window's far end, not a point outside it */
    ctl_path_tracker_reset(&tr);
    assert_status(ctl_path_project(p, &tr, 20.0, 0.0, &pr), DBW_OK);
    assert_status(ctl_path_project(p, &tr, 30.0, 0.0, &pr), DBW_OK);
    assert_true(pr.pt.s_m >= 26.0 - 1e-9 && pr.pt.s_m <= 26.05 + 1e-9);
    ctl_path_destroy(p);
}

/* Path completion: pure pursuit on the kinematic model from 0.5 m off a 20 m
 * line reaches the path's end (at_end, s = L) in bounded time, as the
 * closed loop's stop at the end needs. 1 m/s, T = 0.1 s: about 200 samples. */
static void pure_pursuit_reaches_the_end_of_the_path(void **state)
{
    (void)state;
    struct ctl_path *p = make_line(0, 20);
    const double L = ctl_path_length_m(p);
    struct ctl_path_tracker tr;
    ctl_path_tracker_reset(&tr);
    struct ctl_lookahead la = {2.5, 2.0, 2.5, 6.0};
    struct ctl_pose v = {0.0, 0.5, 0.0};
    static struct ctl_local_ref ref;
    int k = 0, reached = -1;
    for (; k < 400 && reached < 0; k++) {
        assert_status(ctl_path_reference(p, &tr, &v, 1.0, 0.1, 30, &la, &ref), DBW_OK);
        if (ref.proj.at_end)
            reached = k;
        double d = atan(veh.kin_length_m * ref.arc_curvature_1_m);
        d = fmax(-veh.steer_max_rad, fmin(veh.steer_max_rad, d));
        ctl_kin_step(&veh, &v, 1.0, d, 0.1, &v);
    }
    printf("# pure pursuit on a 20 m line from 0.5 m off: at_end after %d samples, x = %.3f m\n",
           reached, v.x_m);
    assert_true(reached >= 199 && reached < 230); /* 20 m at 0.1 m per sample, plus the approach */
    assert_near_lt(ref.proj.pt.s_m, L, 1e-9);
    assert_true(v.x_m >= 20.0 - 0.1);
    ctl_path_destroy(p);
}

/* The global search (fresh tracker) covers exactly the path's segments: the
 * first one (a query next to the start projects onto it, not onto the
 * second sample) and nothing past the last (a point below a line y = 5 whose
 * nearest path point is straight above it). */
static void global_projection_covers_the_first_segment_and_nothing_past_the_last(void **state)
{
    (void)state;
    struct ctl_path *p = make_line(0, 10);
    struct ctl_path_tracker tr;
    struct ctl_path_proj pr;
    ctl_path_tracker_reset(&tr);
    assert_status(ctl_path_project(p, &tr, 0.02, 0.3, &pr), DBW_OK); /* on [0, 0.05] */
    assert_near_lt(pr.pt.s_m, 0.02, 1e-9);
    assert_near_lt(pr.dist_m, 0.3, 1e-9);
    ctl_path_tracker_reset(&tr);
    assert_status(ctl_path_project(p, &tr, -1.0, 0.0, &pr), DBW_OK); /* before the start */
    assert_true(fabs(pr.pt.s_m) < 1e-12 && fabs(pr.dist_m - 1.0) < 1e-9);
    ctl_path_destroy(p);

    struct ctl_waypoint wp[2] = {{0.0, 5.0, 0.0}, {10.0, 5.0, 0.0}};
    struct dbw_error e;
    assert_status_err(ctl_path_create(wp, 2, 0, NULL, &p, &e), DBW_OK, &e);
    for (double x = 0.5; x < 10.0; x += 0.5) {
        ctl_path_tracker_reset(&tr);
        assert_status(ctl_path_project(p, &tr, x, 5.0 - 0.5 * x, &pr), DBW_OK);
        assert_near_lt(pr.pt.s_m, x, 1e-9);
        assert_near_lt(pr.pt.y_m, 5.0, 1e-9);
        assert_true(fabs(pr.lateral_m + 0.5 * x) < 1e-9);
        assert_int_equal(pr.at_end, 0);
    }
    ctl_path_destroy(p);
}

/* A path with speeds: the speed is linear in the chord parameter between
 * waypoints, so on a straight line 1 m/s at x = 0, 3 m/s at x = 10 and
 * 3 m/s at x = 20 gives 1 + 0.2 x on the first leg, 3 on the second. */
static void path_speed_is_interpolated_between_waypoints(void **state)
{
    (void)state;
    struct ctl_waypoint wp[3] = {{0.0, 0.0, 1.0}, {10.0, 0.0, 3.0}, {20.0, 0.0, 3.0}};
    struct ctl_path *p = NULL;
    struct dbw_error e;
    assert_status_err(ctl_path_create(wp, 3, 1, NULL, &p, &e), DBW_OK, &e);
    assert_int_equal(ctl_path_has_speed(p), 1);
    for (double s = 0.0; s <= 20.0; s += 0.37) {
        struct ctl_path_point q;
        ctl_path_point_at(p, s, &q);
        double want = s < 10.0 ? 1.0 + 0.2 * s : 3.0;
        assert_near_lt(q.speed_m_s, want, 1e-6);
        assert_near_lt(q.x_m, s, 1e-6);
    }
    struct ctl_path_tracker tr;
    struct ctl_path_proj pr;
    ctl_path_tracker_reset(&tr);
    assert_status(ctl_path_project(p, &tr, 2.5, 1.0, &pr), DBW_OK);
    assert_near_lt(pr.pt.speed_m_s, 1.5, 1e-6);
    ctl_path_destroy(p);
}

static void abs2local_known_values_and_round_trip(void **state)
{
    (void)state;
    struct ctl_pose veh_pose = {1.0, 2.0, M_PI / 2}, w, l, back;
    w = (struct ctl_pose){1.0, 5.0, M_PI / 2};
    ctl_abs2local(&veh_pose, &w, &l);
    assert_true(fabs(l.x_m - 3.0) < 1e-12 && fabs(l.y_m) < 1e-12 && fabs(l.theta_rad) < 1e-12);
    w = (struct ctl_pose){0.0, 2.0, M_PI};
    ctl_abs2local(&veh_pose, &w, &l);
    assert_true(fabs(l.x_m) < 1e-12 && fabs(l.y_m - 1.0) < 1e-12);
    assert_near_lt(l.theta_rad, M_PI / 2, 1e-12);
    w = (struct ctl_pose){4.0, -3.0, -3.0};
    ctl_abs2local(&veh_pose, &w, &l);
    assert_true(fabs(l.x_m + 5.0) < 1e-12 && fabs(l.y_m + 3.0) < 1e-12);
    assert_true(l.theta_rad > -M_PI && l.theta_rad <= M_PI);
    ctl_local2abs(&veh_pose, &l, &back);
    assert_true(fabs(back.x_m - w.x_m) < 1e-12 && fabs(back.y_m - w.y_m) < 1e-12);
    assert_near_lt(remainder(back.theta_rad - w.theta_rad, 2 * M_PI), 0.0, 1e-12);
}

static void pure_pursuit_points_on_an_offset_straight_path_converge_toward_it(void **state)
{
    (void)state;
    struct ctl_path *p = make_line(-10, 200);
    struct ctl_path_tracker tr;
    ctl_path_tracker_reset(&tr);
    struct ctl_lookahead la = {5.0, 0.0, 5.0, 5.0}; /* fixed 5 m (exp1) */
    struct ctl_pose v = {0.0, 1.0, 0.0};
    static struct ctl_local_ref ref;
    assert_status(ctl_path_reference(p, &tr, &v, 1.0, 0.1, 30, &la, &ref), DBW_OK);
    assert_int_equal(ref.n, 30);
    assert_near_lt(ref.lookahead_m, 5.0, 1e-12);
    assert_true(fabs(ref.look_local.y_m + 1.0) < 1e-9);
    assert_near_lt(hypot(ref.look_local.x_m, ref.look_local.y_m), 5.0, 1e-6);
    assert_true(fabs(ref.arc_curvature_1_m - 2.0 * -1.0 / 25.0) < 1e-6);
    double prev_y = 0.0;
    for (int j = 0; j < 30; j++) {
        /* points spaced vf T = 0.1 m along the arc, heading toward the path */
        double dx = ref.xL_m[j] - (j ? ref.xL_m[j - 1] : 0), dy = ref.yL_m[j] - prev_y;
        assert_near_lt(hypot(dx, dy), 0.1, 1e-3);
        assert_true(ref.yL_m[j] < prev_y && ref.yL_m[j] >= -1.0 - 1e-9);
        assert_true(ref.theta_rad[j] < 0.0);
        prev_y = ref.yL_m[j];
    }
    /* Closed loop: the kinematic model steered by the arc's curvature
     * (delta = atan(L kappa), |delta| <= steer_max) converges to the path. */
    double e_prev = 1.0;
    for (int k = 0; k < 400; k++) { /* 40 s at 1 m/s */
        assert_status(ctl_path_reference(p, &tr, &v, 1.0, 0.1, 30, &la, &ref), DBW_OK);
        double d = atan(veh.kin_length_m * ref.arc_curvature_1_m);
        d = fmax(-veh.steer_max_rad, fmin(veh.steer_max_rad, d));
        ctl_kin_step(&veh, &v, 1.0, d, 0.1, &v);
        if (k % 50 == 49) {
            double e = fabs(ref.proj.lateral_m);
            assert_true(e < e_prev + 1e-3);
            e_prev = e;
        }
    }
    printf("# pure pursuit, 1 m offset, Ld = 5 m: |e| after 40 m = %.4f m\n", fabs(v.y_m));
    assert_near_lt(v.y_m, 0.0, 0.02);
    ctl_path_destroy(p);
}

static void adaptive_lookahead_follows_its_bounded_law(void **state)
{
    (void)state;
    struct ctl_path *p = make_line(-10, 200);
    struct ctl_lookahead la = {2.0, 1.5, 2.5, 8.0};
    static struct ctl_local_ref ref;
    const double offs[] = {0.0, 0.2, 1.0, 3.0, 10.0};
    const double want[] = {2.5, 2.5, 3.5, 6.5, 8.0};
    for (int i = 0; i < 5; i++) {
        struct ctl_path_tracker tr;
        ctl_path_tracker_reset(&tr);
        struct ctl_pose v = {0.0, offs[i], 0.0};
        assert_status(ctl_path_reference(p, &tr, &v, 1.0, 0.1, 10, &la, &ref), DBW_OK);
        assert_near_lt(ref.lookahead_m, want[i], 1e-12);
        if (offs[i] < want[i])
            assert_near_lt(hypot(ref.look_local.x_m, ref.look_local.y_m), want[i], 1e-6);
    }
    struct ctl_path_tracker tr;
    ctl_path_tracker_reset(&tr);
    struct ctl_pose v = {0, 0, 0};
    la.ld_min_m = 0.0;
    assert_status(ctl_path_reference(p, &tr, &v, 1.0, 0.1, 10, &la, &ref), DBW_E_RANGE);
    la.ld_min_m = 2.5;
    assert_int_equal(ctl_path_reference(p, &tr, &v, 1.0, 0.1, CTL_HORIZON_MAX + 1, &la, &ref),
                     DBW_E_RANGE);
    v.theta_rad = NAN;
    assert_status(ctl_path_reference(p, &tr, &v, 1.0, 0.1, 10, &la, &ref), DBW_E_INVALID_ARG);
    ctl_path_destroy(p);
}

static void reference_beyond_the_path_end_extends_straight(void **state)
{
    (void)state;
    struct ctl_path *p = make_line(0, 10);
    struct ctl_path_tracker tr;
    ctl_path_tracker_reset(&tr);
    struct ctl_lookahead la = {3.0, 0.0, 3.0, 3.0};
    struct ctl_pose v = {9.0, 0.0, 0.0};
    static struct ctl_local_ref ref;
    assert_status(ctl_path_reference(p, &tr, &v, 1.0, 0.1, 50, &la, &ref), DBW_OK);
    assert_int_equal(ref.past_end, 1);
    assert_near_lt(ref.look_local.x_m, 3.0, 1e-6);
    for (int j = 0; j < 50; j++) {
        assert_true(fabs(ref.yL_m[j]) < 1e-9 && fabs(ref.theta_rad[j]) < 1e-9);
        assert_near_lt(ref.xL_m[j], 0.1 * (j + 1), 1e-9);
    }
    ctl_path_destroy(p);
}

static void reference_on_a_curve_is_continuous_in_heading(void **state)
{
    (void)state;
    /* a U-turn of radius 4 m: heading changes by pi within the horizon */
    struct ctl_waypoint wp[40];
    int n = 0;
    for (int i = 0; i < 10; i++, n++)
        wp[n] = (struct ctl_waypoint){-10.0 + i, 0.0, 0};
    for (int i = 0; i <= 20; i++, n++) {
        double a = -M_PI / 2 + M_PI * i / 20.0;
        wp[n] = (struct ctl_waypoint){4.0 * cos(a), 4.0 + 4.0 * sin(a), 0};
    }
    for (int i = 1; i <= 9; i++, n++)
        wp[n] = (struct ctl_waypoint){-1.0 * i, 8.0, 0};
    struct ctl_path *p = NULL;
    struct dbw_error e;
    assert_status_err(ctl_path_create(wp, (size_t)n, 0, NULL, &p, &e), DBW_OK, &e);
    struct ctl_path_tracker tr;
    ctl_path_tracker_reset(&tr);
    struct ctl_lookahead la = {2.0, 1.0, 2.0, 6.0};
    struct ctl_pose v = {-2.0, 0.1, 0.0};
    static struct ctl_local_ref ref;
    assert_status(ctl_path_reference(p, &tr, &v, 1.0, 0.4, 50, &la, &ref), DBW_OK);
    for (int j = 1; j < 50; j++)
        assert_near_lt(ref.theta_rad[j], ref.theta_rad[j - 1], 0.4);
    assert_near_lt(ref.theta_rad[49], M_PI, 0.05); /* 20 m along: on the return leg */
    ctl_path_destroy(p);
}

static void per_sample_path_calls_do_not_allocate(void **state)
{
    (void)state;
    struct ctl_path *p = make_figure_eight(15.0);
    struct ctl_path_tracker tr;
    ctl_path_tracker_reset(&tr);
    struct ctl_lookahead la = {2.0, 1.0, 2.0, 8.0};
    static struct ctl_local_ref ref;
    struct ctl_pose v = {-15.0, 0.5, M_PI / 2};
    size_t a0 = ctl_alloc_count();
    for (int k = 0; k < 2000; k++) {
        assert_true(ctl_path_reference(p, &tr, &v, 1.0, 0.1, 30, &la, &ref) == DBW_OK);
        double d = atan(veh.kin_length_m * ref.arc_curvature_1_m);
        d = fmax(-veh.steer_max_rad, fmin(veh.steer_max_rad, d));
        ctl_kin_step(&veh, &v, 1.0, d, 0.1, &v);
        struct ctl_path_point q;
        ctl_path_point_at(p, ref.proj.pt.s_m, &q);
    }
    size_t a1 = ctl_alloc_count();
    printf("# allocations in 2000 reference samples: %zu\n", a1 - a0);
    assert_true(a1 == a0);
    /* the hook counts: a create allocates */
    struct ctl_path *p2 = make_line(0, 1);
    assert_true(ctl_alloc_count() > a1);
    ctl_path_destroy(p2);
    ctl_path_destroy(p);
}

/* ---- a path of fixed capacity, rebuilt in place (J3) ------------------- */

/* figure-eight waypoints with speeds: n of them on a lobe of size a */
static void fig8_waypoints(struct ctl_waypoint *wp, int n, double a)
{
    for (int i = 0; i < n; i++) {
        double t = -M_PI / 2 + 0.2 + (2 * M_PI - 0.4) * i / (n - 1);
        wp[i].x_m = a * sin(t);
        wp[i].y_m = a * sin(t) * cos(t);
        wp[i].speed_m_s = 1.0 + 0.5 * cos(t);
    }
}

/* every stored sample of a and b equal, bit for bit, and the same length */
static void assert_same_samples(const struct ctl_path *a, const struct ctl_path *b)
{
    assert_int_equal(ctl_path_sample_count(a), ctl_path_sample_count(b));
    assert_true(ctl_path_sample_count(a) >= 2);
    assert_memory_equal(&(double){ctl_path_length_m(a)}, &(double){ctl_path_length_m(b)},
                        sizeof(double));
    assert_int_equal(ctl_path_has_speed(a), ctl_path_has_speed(b));
    for (size_t i = 0; i < ctl_path_sample_count(a); i++) {
        struct ctl_path_point pa, pb;
        ctl_path_sample(a, i, &pa);
        ctl_path_sample(b, i, &pb);
        assert_memory_equal(&pa, &pb, sizeof pa);
    }
}

static void rebuilt_path_has_the_samples_of_a_created_one(void **state)
{
    (void)state;
    struct dbw_error e;
    struct ctl_path *cap = NULL;
    assert_status_err(ctl_path_create_capacity(4096, CTL_PATH_SAMPLES_MAX, &cap, &e), DBW_OK, &e);
    assert_int_equal(ctl_path_sample_count(cap), 0);
    static struct ctl_waypoint big[400],
        small[5] = {{0, 0, 0}, {3, 1, 0}, {5, 4, 0}, {4, 8, 0}, {0, 9, 0}};
    fig8_waypoints(big, 400, 30.0);
    struct ctl_path_config cfg;
    ctl_path_config_default(&cfg);
    cfg.ds_m = 0.1;
    /* a big path with speeds, then a small one without (fewer samples than the
     * big one left behind), then the big one again with another step: each as
     * ctl_path_create makes it */
    const struct {
        const struct ctl_waypoint *wp;
        size_t n;
        int has_speed;
        const struct ctl_path_config *cfg;
    } seq[] = {{big, 400, 1, NULL}, {small, 5, 0, NULL}, {big, 400, 1, &cfg}};
    for (size_t k = 0; k < sizeof seq / sizeof seq[0]; k++) {
        struct ctl_path *ref = NULL;
        assert_status_err(
            ctl_path_create(seq[k].wp, seq[k].n, seq[k].has_speed, seq[k].cfg, &ref, &e), DBW_OK,
            &e);
        assert_status_err(
            ctl_path_rebuild(cap, seq[k].wp, seq[k].n, seq[k].has_speed, seq[k].cfg, &e), DBW_OK,
            &e);
        assert_same_samples(cap, ref);
        /* and queries between the samples agree too */
        for (double s = 0.0; s < ctl_path_length_m(ref); s += 0.37) {
            struct ctl_path_point qa, qb;
            ctl_path_point_at(cap, s, &qa);
            ctl_path_point_at(ref, s, &qb);
            assert_memory_equal(&qa, &qb, sizeof qa);
        }
        ctl_path_destroy(ref);
    }
    ctl_path_destroy(cap);
}

static void path_too_big_for_its_capacity_is_refused_and_left_unchanged(void **state)
{
    (void)state;
    struct dbw_error e;
    struct ctl_path *p = (struct ctl_path *)1;
    assert_status_err(ctl_path_create_capacity(1, 100, &p, &e), DBW_E_INVALID_ARG, &e);
    assert_null(p);
    assert_status_err(ctl_path_create_capacity(8, CTL_PATH_SAMPLES_MAX + 1, &p, &e), DBW_E_RANGE,
                      &e);
    assert_non_null(strstr(e.msg, "samples outside"));
    assert_status_err(ctl_path_create_capacity(8, 200, &p, &e), DBW_OK, &e);
    struct ctl_waypoint wp[9] = {{0, 0, 1}, {1, 0, 1}, {2, 0.5, 1}, {3, 0, 1}, {4, 0, 1},
                                 {5, 0, 1}, {6, 0, 1}, {7, 0, 1},   {8, 0, 1}};
    assert_status_err(ctl_path_rebuild(p, wp, 5, 1, NULL, &e), DBW_OK, &e);
    struct ctl_path *ref = NULL;
    assert_status_err(ctl_path_create(wp, 5, 1, NULL, &ref, &e), DBW_OK, &e);
    assert_same_samples(p, ref);

    /* more waypoints than it holds */
    assert_status_err(ctl_path_rebuild(p, wp, 9, 1, NULL, &e), DBW_E_RANGE, &e);
    assert_non_null(strstr(e.msg, "9 waypoints: this path holds at most 8"));
    assert_same_samples(p, ref);
    /* more samples than it holds: 2 points 20 m apart are 401 samples */
    struct ctl_waypoint far[2] = {{0, 0, 0}, {20, 0, 0}};
    assert_status_err(ctl_path_rebuild(p, far, 2, 0, NULL, &e), DBW_E_RANGE, &e);
    assert_non_null(strstr(e.msg, "resamples to 401 samples: this path holds at most 200"));
    assert_same_samples(p, ref);
    /* ctl_path_create's rejections leave it unchanged too */
    wp[3].y_m = NAN;
    assert_status_err(ctl_path_rebuild(p, wp, 5, 1, NULL, &e), DBW_E_RANGE, &e);
    assert_non_null(strstr(e.msg, "waypoint 3"));
    assert_same_samples(p, ref);
    assert_status_err(ctl_path_rebuild(p, wp, 1, 1, NULL, &e), DBW_E_INVALID_ARG, &e);
    assert_same_samples(p, ref);
    assert_status_err(ctl_path_rebuild(NULL, wp, 5, 1, NULL, &e), DBW_E_INVALID_ARG, &e);
    ctl_path_destroy(ref);
    ctl_path_destroy(p);
}

static void path_rebuild_allocates_nothing(void **state)
{
    (void)state;
    struct dbw_error e;
    struct ctl_path *p = NULL;
    assert_status_err(ctl_path_create_capacity(4096, CTL_PATH_SAMPLES_MAX, &p, &e), DBW_OK, &e);
    static struct ctl_waypoint wp[4096];
    fig8_waypoints(wp, 4096, 100.0);
    struct ctl_waypoint far[2] = {{0, 0, 0}, {5000, 0, 0}};
    size_t a0 = ctl_alloc_count();
    for (int k = 0; k < 3; k++) {
        assert_status_err(ctl_path_rebuild(p, wp, 4096, 1, NULL, &e), DBW_OK, &e);
        assert_status_err(ctl_path_rebuild(p, wp, 40, 0, NULL, &e), DBW_OK, &e);
        assert_status_err(ctl_path_rebuild(p, far, 2, 0, NULL, &e), DBW_E_RANGE, &e);
    }
    size_t a1 = ctl_alloc_count();
    printf("# allocations in 9 rebuilds (3 refused): %zu\n", a1 - a0);
    assert_int_equal(a1 - a0, 0);
    /* the counter counts: the same path made by ctl_path_create allocates */
    struct ctl_path *q = NULL;
    assert_status_err(ctl_path_create(wp, 40, 0, NULL, &q, &e), DBW_OK, &e);
    assert_true(ctl_alloc_count() > a1);
    assert_same_samples(p, q);
    ctl_path_destroy(q);
    ctl_path_destroy(p);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(straight_line_has_its_length_zero_curvature_and_heading),
        cmocka_unit_test(circle_arc_length_and_curvature_is_one_over_r),
        cmocka_unit_test(bad_paths_are_rejected_with_a_reason),
        cmocka_unit_test(projection_stays_on_the_near_branch_at_a_figure_eight_crossing),
        cmocka_unit_test(pure_pursuit_drives_through_the_figure_eight_crossing_without_jumps),
        cmocka_unit_test(projection_gives_signed_lateral_distance),
        cmocka_unit_test(projection_reaches_the_last_segment_and_the_end_point),
        cmocka_unit_test(projection_searches_the_last_segment_of_its_window),
        cmocka_unit_test(global_projection_covers_the_first_segment_and_nothing_past_the_last),
        cmocka_unit_test(path_speed_is_interpolated_between_waypoints),
        cmocka_unit_test(pure_pursuit_reaches_the_end_of_the_path),
        cmocka_unit_test(abs2local_known_values_and_round_trip),
        cmocka_unit_test(pure_pursuit_points_on_an_offset_straight_path_converge_toward_it),
        cmocka_unit_test(adaptive_lookahead_follows_its_bounded_law),
        cmocka_unit_test(reference_beyond_the_path_end_extends_straight),
        cmocka_unit_test(reference_on_a_curve_is_continuous_in_heading),
        cmocka_unit_test(per_sample_path_calls_do_not_allocate),
        cmocka_unit_test(rebuilt_path_has_the_samples_of_a_created_one),
        cmocka_unit_test(path_too_big_for_its_capacity_is_refused_and_left_unchanged),
        cmocka_unit_test(path_rebuild_allocates_nothing),
    };
    return cmocka_run_group_tests(tests, setup, NULL);
}
