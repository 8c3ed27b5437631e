/* test_sim.c: dbw-sim's scenario handling (file:line/key/reason errors, --set,
 * exit status 2), the path CSV parser, the path generators, determinism of
 * the closed loop, and no heap allocation in the closed-loop stages' steps.
 * Everything in-process through the dbw_sim library. Run from the top of the
 * tree (tools/run-tests.sh does). */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>

#include <cmocka.h>

#include "dbw_test_assert.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "config/dbw_cfg_path.h"
#include "config/dbw_cfg_vehicle.h"
#include "ctl_alloc_count.h"
#include "ctl_test_support.h"
#include "sim/dbw_sim.h"

#define EXP2 "hil/scenarios/exp2-s-path-r10.ini"

static char tmpdir[64];

static const char *write_tmp(const char *name, const char *text)
{
    static char path[160];
    snprintf(path, sizeof path, "%s/%s", tmpdir, name);
    FILE *f = fopen(path, "w");
    assert_non_null(f);
    fputs(text, f);
    fclose(f);
    return path;
}

static int setup_dir(void **state)
{
    (void)state;
    strcpy(tmpdir, "/tmp/test_sim_XXXXXX");
    return mkdtemp(tmpdir) ? 0 : -1;
}

static int teardown_dir(void **state)
{
    (void)state;
    char cmd[128];
    snprintf(cmd, sizeof cmd, "rm -rf '%s'", tmpdir);
    return system(cmd) == 0 ? 0 : -1;
}

static const char *good_head = "[scenario]\nname = t\n"
                               "vehicle_file = /work/none.ini\n"
                               "[path]\ntype = s_path\n"
                               "[speed]\nsetpoint_m_s = 1\n";

static void bad_key_names_file_line_key(void **state)
{
    (void)state;
    char text[512];
    snprintf(text, sizeof text, "%s[control]\nbogus_key = 1\n", good_head);
    const char *p = write_tmp("bad_key.ini", text);
    struct dbw_sim_scenario sc;
    struct dbw_error e;
    assert_int_not_equal(dbw_sim_scenario_load(p, &sc, &e), DBW_OK);
    assert_non_null(strstr(e.msg, p));
    assert_non_null(strstr(e.msg, ":9:"));
    assert_non_null(strstr(e.msg, "bogus_key"));
}

static void bad_value_names_key_and_reason(void **state)
{
    (void)state;
    char text[512];
    snprintf(text, sizeof text, "%s[lgpc]\nr = ten\n", good_head);
    const char *p = write_tmp("bad_val.ini", text);
    struct dbw_sim_scenario sc;
    struct dbw_error e;
    assert_int_not_equal(dbw_sim_scenario_load(p, &sc, &e), DBW_OK);
    assert_non_null(strstr(e.msg, p));
    assert_non_null(strstr(e.msg, ":9:"));
    assert_non_null(strstr(e.msg, "[lgpc] r"));
    /* out of range and cross-field */
    snprintf(text, sizeof text, "%s[lgpc]\nn2_y = 10\nn2_theta = 10\nnu = 20\n", good_head);
    p = write_tmp("bad_nu.ini", text);
    assert_int_not_equal(dbw_sim_scenario_load(p, &sc, &e), DBW_OK);
    assert_non_null(strstr(e.msg, "nu = 20"));
    snprintf(text, sizeof text, "%s[control]\nkin_period_s = 0.0505\n", good_head);
    p = write_tmp("bad_period.ini", text);
    assert_int_not_equal(dbw_sim_scenario_load(p, &sc, &e), DBW_OK);
    assert_non_null(strstr(e.msg, "kin_period_s"));
}

static void missing_required_key(void **state)
{
    (void)state;
    const char *p = write_tmp("missing.ini", "[scenario]\nname = t\n[path]\ntype = s_path\n");
    struct dbw_sim_scenario sc;
    struct dbw_error e;
    assert_int_not_equal(dbw_sim_scenario_load(p, &sc, &e), DBW_OK);
    assert_non_null(strstr(e.msg, "setpoint_m_s"));
    assert_non_null(strstr(e.msg, "missing"));
}

static void set_errors_leave_the_scenario_unchanged(void **state)
{
    (void)state;
    struct dbw_sim_scenario sc, before;
    struct dbw_error e;
    assert_status_err(dbw_sim_scenario_load(EXP2, &sc, &e), DBW_OK, &e);
    before = sc;
    assert_int_not_equal(dbw_sim_scenario_set(&sc, "control.nope=1", &e), DBW_OK);
    assert_non_null(strstr(e.msg, "control.nope"));
    assert_int_not_equal(dbw_sim_scenario_set(&sc, "lgpc.r=-1", &e), DBW_OK);
    assert_non_null(strstr(e.msg, "lgpc.r"));
    assert_int_not_equal(dbw_sim_scenario_set(&sc, "lgpc.nu=45", &e), DBW_OK);
    assert_non_null(strstr(e.msg, "nu"));
    assert_int_not_equal(dbw_sim_scenario_set(&sc, "control.controller=nmpc", &e), DBW_OK);
    assert_non_null(strstr(e.msg, "controller"));
    assert_int_not_equal(dbw_sim_scenario_set(&sc, "control.delay_comp=maybe", &e), DBW_OK);
    assert_status_err(dbw_sim_scenario_set(&sc, "control.controller=essp", &e), DBW_OK, &e);
    assert_int_not_equal(dbw_sim_scenario_set(&sc, "control.delay_comp=yes", &e), DBW_OK);
    assert_non_null(strstr(e.msg, "delay_comp"));
    assert_status_err(dbw_sim_scenario_set(&sc, "control.controller=lgpc", &e), DBW_OK, &e);
    assert_memory_equal(&sc, &before, sizeof sc);
    assert_status_err(dbw_sim_scenario_set(&sc, "lgpc.r=40", &e), DBW_OK, &e);
    assert_true(sc.ctl.r == 40.0);
    /* [lgpc] qp_warm: same (the default) | shift | off, to the loop's LGPC */
    assert_int_equal(sc.ctl.qp_warm, CTL_QP_WARM_SAME);
    before = sc;
    assert_int_not_equal(dbw_sim_scenario_set(&sc, "lgpc.qp_warm=fast", &e), DBW_OK);
    assert_non_null(strstr(e.msg, "qp_warm"));
    assert_non_null(strstr(e.msg, "fast"));
    assert_memory_equal(&sc, &before, sizeof sc);
    assert_status_err(dbw_sim_scenario_set(&sc, "lgpc.qp_warm=off", &e), DBW_OK, &e);
    struct ctl_loop_config lc;
    struct ctl_vehicle_params vp;
    assert_int_equal(ctl_test_load_minibaja(&vp), 0);
    dbw_cfg_ctl_to_loop(&sc.ctl, &vp, sc.kin_period_s, sc.dyn_period_s, sc.speed_period_s, &lc);
    assert_int_equal(lc.lgpc.qp_warm, CTL_QP_WARM_OFF);
}

static int run_cli(int argc, char **argv, char *errbuf, size_t cap)
{
    FILE *out = tmpfile(), *err = tmpfile();
    assert_non_null(out);
    assert_non_null(err);
    int rc = dbw_sim_cli(argc, argv, out, err);
    rewind(err);
    size_t n = fread(errbuf, 1, cap - 1, err);
    errbuf[n] = 0;
    fclose(out);
    fclose(err);
    return rc;
}

static void cli_exit_status_2_with_file_key_reason(void **state)
{
    (void)state;
    char buf[1024];
    char *a1[] = {"dbw-sim", EXP2, "--set", "lgpc.r=abc", NULL};
    assert_int_equal(run_cli(4, a1, buf, sizeof buf), 2);
    assert_non_null(strstr(buf, EXP2));
    assert_non_null(strstr(buf, "lgpc.r"));
    char *a2[] = {"dbw-sim", "hil/scenarios/no-such.ini", NULL};
    assert_int_equal(run_cli(2, a2, buf, sizeof buf), 2);
    assert_non_null(strstr(buf, "no-such.ini"));
    char text[512];
    snprintf(text, sizeof text, "%s[initial]\nspeed_m_s = abc\n", good_head);
    char *a3[] = {"dbw-sim", (char *)write_tmp("cli_bad.ini", text), NULL};
    assert_int_equal(run_cli(2, a3, buf, sizeof buf), 2);
    assert_non_null(strstr(buf, ":9:"));
    assert_non_null(strstr(buf, "[initial] speed_m_s"));
    /* a set-up failure (the vehicle file does not exist) is a scenario error too */
    snprintf(text, sizeof text, "%s", good_head);
    char *a4[] = {"dbw-sim", (char *)write_tmp("cli_noveh.ini", text), NULL};
    assert_int_equal(run_cli(2, a4, buf, sizeof buf), 2);
    assert_non_null(strstr(buf, "/work/none.ini"));
    char *a5[] = {"dbw-sim", EXP2, "--bogus", NULL};
    assert_int_equal(run_cli(3, a5, buf, sizeof buf), 2);
    /* delay compensation on a multi-rate loop whose delay spans a model sample */
    char *a6[] = {
        "dbw-sim", EXP2, "--set", "control.delay_comp=true", "--set", "vehicle.steer_delay_s=0.2",
        NULL};
    assert_int_equal(run_cli(6, a6, buf, sizeof buf), 2);
    assert_non_null(strstr(buf, "delay_comp"));
    assert_non_null(strstr(buf, EXP2));
}

static void path_csv_parser(void **state)
{
    (void)state;
    struct ctl_waypoint wp[16];
    size_t n;
    int hs;
    struct dbw_error e;
    assert_int_equal(dbw_cfg_path_parse("# c\nx,y,speed\n0,0,1\n\n 1 , 0 ,1.5\n2,1,0\n", "p.csv",
                                        wp, 16, &n, &hs, &e),
                     DBW_OK);
    assert_int_equal(n, 3);
    assert_int_equal(hs, 1);
    assert_true(wp[1].x_m == 1.0 && wp[1].speed_m_s == 1.5);
    assert_status_err(dbw_cfg_path_parse("0,0\n1,0\n", "p.csv", wp, 16, &n, &hs, &e), DBW_OK, &e);
    assert_int_equal(hs, 0);
    static const struct {
        const char *text, *want;
    } bad[] = {
        {"0,0\n1,nan\n", "p.csv:2: y 'nan' is not a finite number"},
        {"0,0\ninf,1\n", "p.csv:2: x 'inf' is not a finite number"},
        {"0,0\n", "p.csv: 1 point(s)"},
        {"x,y\n", "p.csv: 0 point(s)"},
        {"0,0\n1,1\n1,1\n", "p.csv:3: (1, 1) repeats the previous point"},
        {"0,0,1\n1,1\n", "p.csv:2: 2 fields where"},
        {"0,0\n1,1,1,1\n", "p.csv:2: too many fields"},
        {"0,0,1\n1,1,-2\n", "p.csv:2: speed -2 m/s is negative"},
        {"0,0\n1,x\n", "p.csv:2: y 'x' is not a number"},
        {"0,0\n5\n", "p.csv:2: too few fields"},
        {"x,y\n0,0\nx,y\n", "p.csv:3: x 'x' is not a number"},
    };
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++) {
        assert_int_not_equal(dbw_cfg_path_parse(bad[i].text, "p.csv", wp, 16, &n, &hs, &e), DBW_OK);
        if (!strstr(e.msg, bad[i].want))
            fail_msg("case %zu: '%s' lacks '%s'", i, e.msg, bad[i].want);
        assert_int_equal(n, 0);
    }
    assert_int_not_equal(dbw_cfg_path_parse("0,0\n1,0\n2,0\n", "p.csv", wp, 2, &n, &hs, &e),
                         DBW_OK);
    assert_non_null(strstr(e.msg, "p.csv:3: more than 2 points"));
    assert_status_err(dbw_cfg_path_load("/nonexistent/p.csv", wp, 16, &n, &hs, &e), DBW_E_IO, &e);
    assert_non_null(strstr(e.msg, "/nonexistent/p.csv"));
}

static void csv_path_scenario_runs(void **state)
{
    (void)state;
    /* a straight path given as CSV, the vehicle 0.3 m beside it */
    char csv[2048] = "x,y,speed\n";
    for (int i = 0; i <= 30; i++)
        snprintf(csv + strlen(csv), sizeof csv - strlen(csv), "%d,0,1\n", i);
    write_tmp("straight.csv", csv);
    char text[1024];
    snprintf(text, sizeof text,
             "[scenario]\nname = csv\nvehicle_file = %s/src/control/params/minibaja.ini\n"
             "duration_max_s = 60\n[path]\ntype = csv\nfile = straight.csv\n"
             "[initial]\ny_m = 0.3\n[speed]\nsetpoint_m_s = 1\n",
             getcwd((char[512]){0}, 512));
    struct dbw_sim_scenario sc;
    struct dbw_error e;
    assert_status_err(dbw_sim_scenario_load(write_tmp("csv.ini", text), &sc, &e), DBW_OK, &e);
    struct dbw_sim_metrics m;
    int sf;
    dbw_status_t st = dbw_sim_run(&sc, NULL, &m, &sf, &e);
    if (st != DBW_OK)
        fail_msg("%s", e.msg);
    assert_int_equal(m.path_completed, 1);
    assert_true(m.lateral_max_m <= 0.3 + 1e-6);
    assert_true(m.lateral_rms_m < 0.3);
    assert_int_equal(m.constraint_violations, 0);
}

static void dump_path_writes_the_generated_waypoints(void **state)
{
    (void)state;
    /* dbw-sim --dump-path: the file reloads to exactly the generator's waypoints */
    static struct ctl_waypoint gen[4000], back[4000];
    size_t ng, nb;
    int hs = -1;
    struct dbw_error e;
    struct dbw_sim_scenario sc;
    assert_status_err(dbw_sim_scenario_load(EXP2, &sc, &e), DBW_OK, &e);
    assert_int_equal(dbw_sim_path_s(sc.path_x0_m, sc.path_y0_m, sc.path_heading_rad,
                                    sc.s_amplitude_m, sc.s_length_m, sc.s_lead_in_m,
                                    sc.s_lead_out_m, sc.spacing_m, gen, 4000, &ng, &e),
                     DBW_OK);
    const char *out = write_tmp("dumped-path.csv", "");
    char buf[1024];
    char *a[] = {"dbw-sim", "--dump-path", (char *)out, EXP2, NULL};
    assert_int_equal(run_cli(4, a, buf, sizeof buf), 0);
    assert_status_err(dbw_cfg_path_load(out, back, 4000, &nb, &hs, &e), DBW_OK, &e);
    assert_int_equal(nb, ng);
    assert_int_equal(hs, 0);
    for (size_t i = 0; i < ng; i++)
        assert_true(fabs(back[i].x_m - gen[i].x_m) < 1e-6 && fabs(back[i].y_m - gen[i].y_m) < 1e-6);
    char *b[] = {"dbw-sim", "--dump-path", NULL};
    assert_int_equal(run_cli(2, b, buf, sizeof buf), 2);
}

/* dbw-sim --dump-qp: one block per constrained LGPC step in the documented
 * form (dbw_sim.h), each a QP of the vehicle's limits (|d_delta| <=
 * steer_rate_max_rad_s * T, |delta| <= steer_max_rad around the previous
 * command) that the solver takes, some with active constraints (the hairpin
 * of the track suite); a scenario whose controller has no such QP is refused
 * naming the need. */
static void dump_qp_writes_each_constrained_lgpc_step(void **state)
{
    (void)state;
    const char *out = write_tmp("hairpin.qp", "");
    char buf[1024];
    char *a[] = {"dbw-sim", "hil/track/hairpin_r3p5.ini", "--dump-qp", (char *)out, NULL};
    assert_int_equal(run_cli(4, a, buf, sizeof buf), 0);
    struct ctl_vehicle_params vp;
    assert_int_equal(ctl_test_load_minibaja(&vp), 0);
    FILE *f = fopen(out, "r");
    assert_non_null(f);
    static char line[65536];
    static double H[CTL_HORIZON_MAX * CTL_HORIZON_MAX], A[CTL_HORIZON_MAX * CTL_HORIZON_MAX];
    double g[CTL_HORIZON_MAX], lb[CTL_HORIZON_MAX], ub[CTL_HORIZON_MAX], lbA[CTL_HORIZON_MAX],
        ubA[CTL_HORIZON_MAX];
    double *vec[] = {g, lb, ub, NULL, lbA, ubA};
    const char *key[] = {"g", "lb", "ub", "A", "lbA", "ubA"};
    int blocks = 0, full_h = 0, active = 0, n = 0, m = 0;
    struct ctl_qp *qp = ctl_qp_create();
    while (fgets(line, sizeof line, f)) {
        if (line[0] == '#')
            continue;
        long step;
        double t;
        assert_int_equal(sscanf(line, "qp %ld %lf %d %d", &step, &t, &n, &m), 4);
        assert_int_equal(n, 30);
        assert_int_equal(m, n);
        assert_non_null(fgets(line, sizeof line, f));
        if (strcmp(line, "H =\n") != 0) {
            char *c = line + 1;
            for (int i = 0; i < n * n; i++)
                H[i] = strtod(c, &c);
            full_h++;
        }
        assert_true(full_h > 0);
        for (int k = 0; k < 6; k++) {
            assert_non_null(fgets(line, sizeof line, f));
            assert_int_equal(strncmp(line, key[k], strlen(key[k])), 0);
            if (!vec[k]) {
                assert_string_equal(line, "A cumsum\n");
                continue;
            }
            char *c = line + strlen(key[k]);
            for (int i = 0; i < n; i++)
                vec[k][i] = strtod(c, &c);
        }
        for (int j = 0; j < n; j++)
            for (int i = 0; i < n; i++)
                A[j * n + i] = i <= j ? 1.0 : 0.0;
        for (int i = 0; i < n; i++) {
            assert_near(ub[i], vp.steer_rate_max_rad_s * 0.05, 1e-12);
            assert_near(lb[i], -ub[i], 0.0);
            assert_near(ubA[i] - lbA[i], 2.0 * vp.steer_max_rad, 1e-12);
        }
        struct ctl_qp_problem p = {n, m, H, g, lb, ub, A, lbA, ubA};
        double x[CTL_HORIZON_MAX];
        struct ctl_qp_info info;
        struct dbw_error e = {0};
        assert_status_err(ctl_qp_solve(qp, &p, x, NULL, NULL, &info, &e), DBW_OK, &e);
        active += !info.unconstrained_feasible;
        blocks++;
    }
    fclose(f);
    ctl_qp_destroy(qp);
    printf("# %d QPs (%d with active constraints), %d distinct Hessians written in full\n", blocks,
           active, full_h);
    assert_true(blocks > 300);
    assert_true(active > 50);
    assert_true(full_h < blocks / 10); /* the law changes rarely: "H =" */
    char *b[] = {"dbw-sim",   "hil/track/hairpin_r3p5.ini",
                 "--set",     "control.controller=stanley",
                 "--dump-qp", (char *)out,
                 NULL};
    assert_int_equal(run_cli(6, b, buf, sizeof buf), 2);
    assert_non_null(strstr(buf, "--dump-qp needs [control] controller = lgpc"));
    char *c[] = {"dbw-sim", "hil/track/hairpin_r3p5.ini", "--dump-qp", NULL};
    assert_int_equal(run_cli(3, c, buf, sizeof buf), 2);
}

static void rounded_rect_generator(void **state)
{
    (void)state;
    static struct ctl_waypoint wp[4000];
    size_t n;
    struct dbw_error e;
    double w = 24, h = 14, rc = 4;
    assert_status_err(dbw_sim_path_rounded_rect(1, 1, 0, w, h, rc, 0.25, wp, 4000, &n, &e), DBW_OK,
                      &e);
    assert_true(n > 100);
    assert_true(fabs(wp[n - 1].x_m - 1) < 1e-9 && fabs(wp[n - 1].y_m - 1) < 1e-9); /* closed */
    double len = 0, want = 2 * (w - 2 * rc) + 2 * (h - 2 * rc) + 2 * M_PI * rc;
    for (size_t i = 1; i < n; i++)
        len += hypot(wp[i].x_m - wp[i - 1].x_m, wp[i].y_m - wp[i - 1].y_m);
    assert_near_lt(len, want, 0.01 * want);
    for (size_t i = 0; i < n; i++) /* inside the bounding box */
        assert_true(wp[i].x_m > 1 - rc - 1e-9 && wp[i].x_m < 1 + w - rc + 1e-9 &&
                    wp[i].y_m > 1 - 1e-9 && wp[i].y_m < 1 + h + 1e-9);
    assert_int_not_equal(dbw_sim_path_rounded_rect(0, 0, 0, 4, 4, 3, 0.25, wp, 4000, &n, &e),
                         DBW_OK);
    assert_int_not_equal(dbw_sim_path_rounded_rect(0, 0, 0, 400, 400, 3, 0.25, wp, 100, &n, &e),
                         DBW_OK);
    /* S-path: shifts by the amplitude, zero slope at the ends */
    assert_status_err(dbw_sim_path_s(1, 1, 0, 8, 24, 4, 10, 0.25, wp, 4000, &n, &e), DBW_OK, &e);
    assert_true(fabs(wp[n - 1].y_m - 9) < 1e-9 && fabs(wp[n - 1].x_m - 39) < 1e-9);
}

/* Found by tests/fuzz/fuzz_sim_scenario (the scenario's largest S-path took
 * 0.2 s natively to be refused, generating 4.6 million points past the cap)
 * and by reading it: a count beyond int was cast to int (undefined; on x86 the
 * S was skipped and a 1-point "path" returned DBW_OK). */
static void generators_refuse_too_many_points_before_generating(void **state)
{
    (void)state;
    static struct ctl_waypoint wp[100];
    size_t n = 7;
    struct dbw_error e;
    /* the scenario schema's extremes: 1 + 1e6 + 2.6e6 + 1e6 points */
    assert_status_err(dbw_sim_path_s(0, 0, 0, -1e4, 1e4, 1e4, 1e4, 0.01, wp, 100, &n, &e),
                      DBW_E_RANGE, &e);
    assert_int_equal(n, 0);
    assert_non_null(strstr(e.msg, "s_path: 4600001 waypoints at spacing 0.01 m, more than 100"));
    /* 1e13 points: more than an int counts */
    assert_status_err(dbw_sim_path_s(0, 0, 0, 1, 1e4, 0, 0, 1e-9, wp, 100, &n, &e), DBW_E_RANGE,
                      &e);
    assert_non_null(strstr(e.msg, "more than 100"));
    /* the start, 2 straights of 1e4 m at 0.01 m (1e6 each), 2 of 0, 4 quarter arcs of r = 1 m (158
     * each) */
    assert_int_equal(dbw_sim_path_rounded_rect(0, 0, 0, 1e4 + 2, 2, 1, 0.01, wp, 100, &n, &e),
                     DBW_E_RANGE);
    assert_non_null(
        strstr(e.msg, "rounded_rect: 2000633 waypoints at spacing 0.01 m, more than 100"));
    assert_int_equal(
        dbw_sim_path_rounded_rect(0, 0, 0, INFINITY, INFINITY, 1, 0.25, wp, 100, &n, &e),
        DBW_E_RANGE);
    assert_int_equal(n, 0);
    /* exactly cap points still fit: 1 + 4 arcs of 4 (w = h = 2 rc, no straights) */
    assert_status_err(dbw_sim_path_rounded_rect(0, 0, 0, 2, 2, 1, 1, wp, 17, &n, &e), DBW_OK, &e);
    assert_int_equal(n, 17);
    assert_status_err(dbw_sim_path_rounded_rect(0, 0, 0, 2, 2, 1, 1, wp, 16, &n, &e), DBW_E_RANGE,
                      &e);
}

static void same_scenario_same_metrics(void **state)
{
    (void)state;
    struct dbw_sim_scenario sc;
    struct dbw_error e;
    assert_status_err(dbw_sim_scenario_load(EXP2, &sc, &e), DBW_OK, &e);
    struct dbw_sim_metrics a, b;
    int sf;
    assert_status_err(dbw_sim_run(&sc, NULL, &a, &sf, &e), DBW_OK, &e);
    assert_status_err(dbw_sim_run(&sc, NULL, &b, &sf, &e), DBW_OK, &e);
    a.step_us_p50 = b.step_us_p50 = a.step_us_p99 = b.step_us_p99 = 0; /* wall time */
    char ja[2048], jb[2048];
    dbw_sim_metrics_json(&a, ja, sizeof ja);
    dbw_sim_metrics_json(&b, jb, sizeof jb);
    assert_string_equal(ja, jb);
    assert_true(a.lateral_rms_m == b.lateral_rms_m && a.steer_rms_rad == b.steer_rms_rad);
    assert_true(a.kin_steps > 100);
}

/* control.controller = pure_pursuit | stanley through the shared keys: the
 * closed loop on exp2 (dynamic plant, the Mini-Baja drive) completes the
 * path with no failed step and no redesign, the JSON names the controller,
 * and delay compensation is refused for them with the reason. */
static void geometric_baselines_run_in_dbw_sim(void **state)
{
    (void)state;
    const char *names[] = {"pure_pursuit", "stanley"};
    for (int i = 0; i < 2; i++) {
        struct dbw_sim_scenario sc;
        struct dbw_error e;
        assert_status_err(dbw_sim_scenario_load(EXP2, &sc, &e), DBW_OK, &e);
        char set[64];
        snprintf(set, sizeof set, "control.controller=%s", names[i]);
        assert_status_err(dbw_sim_scenario_set(&sc, set, &e), DBW_OK, &e);
        struct dbw_sim_metrics m;
        int sf;
        assert_status_err(dbw_sim_run(&sc, NULL, &m, &sf, &e), DBW_OK, &e);
        char j[2048];
        dbw_sim_metrics_json(&m, j, sizeof j);
        print_message("# %s\n", j);
        char want[64];
        snprintf(want, sizeof want, "\"controller\":\"%s\"", names[i]);
        assert_non_null(strstr(j, want));
        assert_true(m.path_completed);
        assert_int_equal(m.step_failures, 0);
        assert_int_equal(m.redesigns, 0);
        /* exp2's S within a few tenths of a metre (LGPC: 0.136 m) */
        assert_true(m.lateral_rms_m < 0.3);
        assert_status_err(dbw_sim_scenario_set(&sc, "control.delay_comp=true", &e), DBW_E_RANGE,
                          &e);
        assert_non_null(strstr(e.msg, names[i]));
    }
}

static void obstacle_stops_the_vehicle_before_it(void **state)
{
    (void)state;
    struct dbw_sim_scenario sc;
    struct dbw_error e;
    assert_status_err(dbw_sim_scenario_load(EXP2, &sc, &e), DBW_OK, &e);
    assert_status_err(dbw_sim_scenario_set(&sc, "obstacle.enabled=true", &e), DBW_OK, &e);
    assert_status_err(dbw_sim_scenario_set(&sc, "obstacle.s_m=20", &e), DBW_OK, &e);
    assert_status_err(dbw_sim_scenario_set(&sc, "scenario.duration_max_s=40", &e), DBW_OK, &e);
    FILE *csv = tmpfile();
    assert_non_null(csv);
    struct dbw_sim_metrics m;
    int sf;
    assert_status_err(dbw_sim_run(&sc, csv, &m, &sf, &e), DBW_OK, &e);
    assert_int_equal(m.path_completed, 0);
    /* the last CSV row: standing still, before the obstacle */
    rewind(csv);
    char line[512], last[512] = "";
    while (fgets(line, sizeof line, csv))
        strcpy(last, line);
    fclose(csv);
    double v[12];
    assert_int_equal(sscanf(last, "%lf,%lf,%lf,%lf,%lf,%lf,%lf,%lf,%lf,%lf,%lf,%lf", &v[0], &v[1],
                            &v[2], &v[3], &v[4], &v[5], &v[6], &v[7], &v[8], &v[9], &v[10], &v[11]),
                     12);
    assert_true(v[4] < 0.05);                  /* speed */
    assert_true(v[11] < 20.0 && v[11] > 14.0); /* s: stopped within the sensor range, before it */
}

/* ---- metrics: rates from every tick, nothing past the end, convergence -- */

/* the CSV rows of a run: t, steering, lateral error (nan past the end) */
struct csv_rows {
    double t[20000], steer[20000], lat[20000];
    int n;
};

static void read_rows(FILE *csv, struct csv_rows *r)
{
    rewind(csv);
    char line[512];
    r->n = 0;
    assert_non_null(fgets(line, sizeof line, csv)); /* header */
    assert_non_null(strstr(line, "steer_rad") ? line : NULL);
    while (fgets(line, sizeof line, csv) && r->n < 20000) {
        double v[12];
        char *p = line;
        for (int k = 0; k < 12; k++) {
            char *end;
            v[k] = strtod(p, &end); /* strtod reads "nan" */
            assert_true(end != p);
            p = *end == ',' ? end + 1 : end;
        }
        r->t[r->n] = v[0];
        r->steer[r->n] = v[6];
        r->lat[r->n] = v[9];
        r->n++;
    }
}

/* a straight CSV path (0, 0) .. (len, 0) and a scenario on it */
static void straight_scenario(struct dbw_sim_scenario *sc, int len, const char *extra)
{
    char path[4096] = "x,y\n";
    for (int i = 0; i <= len; i++)
        snprintf(path + strlen(path), sizeof path - strlen(path), "%d,0\n", i);
    write_tmp("straight-m.csv", path);
    char text[2048];
    snprintf(text, sizeof text,
             "[scenario]\nname = straight\nvehicle_file = %s/src/control/params/minibaja.ini\n"
             "duration_max_s = 120\n[path]\ntype = csv\nfile = straight-m.csv\n"
             "[speed]\nsetpoint_m_s = 1\n%s",
             getcwd((char[512]){0}, 512), extra);
    struct dbw_error e;
    if (dbw_sim_scenario_load(write_tmp("straight-m.ini", text), sc, &e) != DBW_OK)
        fail_msg("%s", e.msg);
}

/* An ideal drive (no delay, no lag, 20 rad/s) on exp2: the wheel follows each
 * 50 ms command within a tick, so a 10 ms sample of its rate sees 0 (measured
 * before: 0.00000 rad/s, 0 sign changes). The 1 ms rate RMS is bounded below
 * by the steering's total variation over the run (Cauchy-Schwarz: TV =
 * sum |r| dt <= sqrt(sum r^2 dt) sqrt(T)), and the CSV's 10 ms samples give a
 * lower bound of TV. Same bound on the Mini-Baja's own drive. */
static void moving_wheel_gives_nonzero_steer_rate(void **state)
{
    (void)state;
    static struct csv_rows r;
    const char *drives[][3] = {
        {"vehicle.steer_lag_s=0", "vehicle.steer_delay_s=0", "vehicle.steer_rate_max_rad_s=20"},
        {NULL, NULL, NULL}};
    for (int d = 0; d < 2; d++) {
        struct dbw_sim_scenario sc;
        struct dbw_error e;
        assert_status_err(dbw_sim_scenario_load(EXP2, &sc, &e), DBW_OK, &e);
        for (int k = 0; k < 3 && drives[d][k]; k++)
            assert_status_err(dbw_sim_scenario_set(&sc, drives[d][k], &e), DBW_OK, &e);
        FILE *csv = tmpfile();
        assert_non_null(csv);
        struct dbw_sim_metrics m;
        int sf;
        assert_status_err(dbw_sim_run(&sc, csv, &m, &sf, &e), DBW_OK, &e);
        read_rows(csv, &r);
        fclose(csv);
        assert_true(r.n > 100);
        double tv = 0.0;
        for (int i = 1; i < r.n; i++)
            tv += fabs(r.steer[i] - r.steer[i - 1]);
        double span = r.t[r.n - 1] - r.t[0];
        print_message("# drive %s: TV %.4f rad over %.2f s, rate RMS %.5f (bound %.5f), cmd rate "
                      "RMS %.5f rad/s, %ld sign changes\n",
                      d == 0 ? "ideal" : "Mini-Baja", tv, span, m.steer_rate_rms_rad_s, tv / span,
                      m.steer_cmd_rate_rms_rad_s, m.steer_sign_changes);
        assert_true(tv > 0.1); /* the wheel moves */
        assert_true(m.steer_rate_rms_rad_s >= tv / span * (1 - 1e-3));
        assert_true(m.steer_cmd_rate_rms_rad_s > 0.0);
        assert_true(m.steer_sign_changes >= 1); /* left bend, then right bend */
    }
}

/* [metrics] rate_deadband_rad_s, the old name of sign_change_deadband_rad_s,
 * still loads (scenario files written before the rename) and counts; set
 * together with a different new value, the run refuses, naming both. */
static void old_deadband_name_still_counts(void **state)
{
    (void)state;
    struct dbw_sim_scenario sc;
    struct dbw_error e;
    struct dbw_sim_metrics a, b;
    int sf;
    assert_status_err(dbw_sim_scenario_load(EXP2, &sc, &e), DBW_OK, &e);
    assert_status_err(dbw_sim_run(&sc, NULL, &a, &sf, &e), DBW_OK, &e);
    assert_true(a.steer_sign_changes >= 1);
    assert_status_err(dbw_sim_scenario_set(&sc, "metrics.rate_deadband_rad_s=5", &e), DBW_OK, &e);
    assert_status_err(dbw_sim_run(&sc, NULL, &b, &sf, &e), DBW_OK, &e);
    assert_int_equal(b.steer_sign_changes, 0); /* no tick's rate reaches 5 rad/s */
    assert_int_equal(dbw_sim_scenario_set(&sc, "metrics.sign_change_deadband_rad_s=0.03", &e),
                     DBW_OK);
    assert_status_err(dbw_sim_run(&sc, NULL, &b, &sf, &e), DBW_E_RANGE, &e);
    assert_int_equal(sf, 1);
    assert_non_null(strstr(e.msg, "rate_deadband_rad_s"));
    assert_non_null(strstr(e.msg, "sign_change_deadband_rad_s"));
}

/* The vehicle starts 2 m past the end of a 4 m straight path (0.5 m beside
 * it; the whole path inside the evaluation projection's first window, which
 * starts at s = 0): the projection is clamped to the last point, whose
 * distance (2.06 m) is no lateral error. Nothing is counted; the CSV says nan. */
static void past_the_end_is_not_counted(void **state)
{
    (void)state;
    static struct csv_rows r;
    struct dbw_sim_scenario sc;
    straight_scenario(&sc, 4, "[initial]\nx_m = 6\ny_m = 0.5\n");
    FILE *csv = tmpfile();
    assert_non_null(csv);
    struct dbw_sim_metrics m;
    int sf;
    struct dbw_error e;
    assert_status_err(dbw_sim_run(&sc, csv, &m, &sf, &e), DBW_OK, &e);
    read_rows(csv, &r);
    fclose(csv);
    assert_int_equal(r.n, 1);
    assert_true(isnan(r.lat[0]));
    assert_int_equal(m.lateral_samples, 0);
    assert_true(m.lateral_max_m == 0.0 && m.lateral_rms_m == 0.0);
    assert_true(isnan(m.converge_time_s));
    char js[2048];
    dbw_sim_metrics_json(&m, js, sizeof js);
    assert_non_null(strstr(js, "\"converge_time_s\":null"));
    assert_non_null(strstr(js, "\"lateral_samples\":0,"));
}

/* From 1.5 m beside a straight path: converge_time_s is the first sample
 * time from which every |lateral| of the CSV is below 0.2 m; every non-nan
 * row is a counted sample. */
static void converge_time_matches_the_csv(void **state)
{
    (void)state;
    static struct csv_rows r;
    struct dbw_sim_scenario sc;
    straight_scenario(&sc, 40, "[initial]\ny_m = 1.5\n");
    FILE *csv = tmpfile();
    assert_non_null(csv);
    struct dbw_sim_metrics m;
    int sf;
    struct dbw_error e;
    assert_status_err(dbw_sim_run(&sc, csv, &m, &sf, &e), DBW_OK, &e);
    read_rows(csv, &r);
    fclose(csv);
    assert_int_equal(m.path_completed, 1);
    int counted = 0, last_out = -1;
    double lmax = 0.0;
    for (int i = 0; i < r.n; i++) {
        if (isnan(r.lat[i]))
            continue;
        counted++;
        lmax = fmax(lmax, fabs(r.lat[i]));
        if (fabs(r.lat[i]) >= 0.2)
            last_out = i;
    }
    assert_int_equal(counted, m.lateral_samples);
    assert_near_lt(lmax, m.lateral_max_m, 2e-6);
    assert_true(last_out >= 0 && last_out + 1 < r.n);
    print_message("# converge_time_s %.3f, CSV %.3f\n", m.converge_time_s, r.t[last_out + 1]);
    assert_true(isfinite(m.converge_time_s));
    assert_near_lt(m.converge_time_s, r.t[last_out + 1], 1e-6);
    assert_true(m.converge_time_s > 0.0 && m.converge_time_s < m.sim_time_s);
}

/* tau8 at 10 ms with the dynamic GPC sampled at 50 ms: the GPC runs on every
 * fifth call, the command is held in between; a bad multiple is rejected. */
static void dyn_stage_subsamples(void **state)
{
    (void)state;
    struct ctl_vehicle_params vp;
    struct dbw_error e;
    assert_int_equal(ctl_test_load_minibaja(&vp), 0);
    /* deliberately not the file's 2.77 m/s: the cascade runs at 6-8 m/s here
     * (the paper's cascade simulations go to 15 m/s), so the dynamic GPC's
     * speed schedule must reach that far (ctl_loop_config_default takes its
     * top from speed_max_m_s) */
    vp.speed_max_m_s = 16;
    struct ctl_loop_config lc;
    ctl_loop_config_default(&lc, &vp);
    lc.cascade = 1;
    lc.dyn_sample_s = 0.035;
    struct ctl_dyn_stage *d;
    assert_int_not_equal(ctl_dyn_stage_create(&lc, &vp, &d, &e), DBW_OK);
    assert_non_null(strstr(e.msg, "dyn_sample_s"));
    lc.dyn_sample_s = 0.05;
    assert_status_err(ctl_dyn_stage_create(&lc, &vp, &d, &e), DBW_OK, &e);
    struct ctl_kin_horizon h;
    memset(&h, 0, sizeof h);
    h.valid = 1;
    h.vf_m_s = 8.0;
    h.kin_sample_s = 0.1;
    h.n = 30;
    for (int i = 0; i < 30; i++)
        h.steer_rad[i] = 0.02;
    int steps = 0;
    double held = NAN;
    for (int i = 0; i < 20; i++) {
        struct ctl_dyn_stage_input di = {0.01 * i, 8.0, 0.0, 0.1, &h, 0.02};
        struct ctl_dyn_stage_output o;
        assert_status_err(ctl_dyn_stage_step(d, &di, &o, &e), DBW_OK, &e);
        assert_int_equal(o.dynamic_active, 1);
        assert_int_equal(o.stepped, i % 5 == 0);
        if (o.stepped) {
            steps++;
            held = o.steer_cmd_rad;
        } else {
            assert_true(o.steer_cmd_rad == held);
        }
    }
    assert_int_equal(steps, 4);
    ctl_dyn_stage_destroy(d);
}

/* tau8 with the cascade on but no valid kinematic horizon passes the
 * kinematic command through and resets the GPC to it (ctl.h), so the first
 * GPC step once a horizon is there again is the same as that of a stage
 * freshly reset to that command: no bump from the GPC's state of before. */
static void dyn_stage_pass_through_resets_the_gpc(void **state)
{
    (void)state;
    struct ctl_vehicle_params vp;
    struct dbw_error e;
    assert_int_equal(ctl_test_load_minibaja(&vp), 0);
    vp.speed_max_m_s = 16; /* as in dyn_stage_subsamples: cascade at 8 m/s */
    struct ctl_loop_config lc;
    ctl_loop_config_default(&lc, &vp);
    lc.cascade = 1;
    struct ctl_dyn_stage *a, *b;
    assert_status_err(ctl_dyn_stage_create(&lc, &vp, &a, &e), DBW_OK, &e);
    assert_status_err(ctl_dyn_stage_create(&lc, &vp, &b, &e), DBW_OK, &e);
    struct ctl_kin_horizon h, none;
    memset(&h, 0, sizeof h);
    h.valid = 1;
    h.vf_m_s = 8.0;
    h.kin_sample_s = 0.1;
    h.n = 30;
    for (int i = 0; i < 30; i++)
        h.steer_rad[i] = 0.02;
    none = h;
    none.valid = 0;
    const double T = lc.dyn_period_s, x = -0.05;
    struct ctl_dyn_stage_output o;
    int i = 0;
    for (; i < 10; i++) { /* the GPC follows the plan: its state is not x */
        struct ctl_dyn_stage_input di = {T * i, 8.0, 0.0, 0.0, &h, 0.02};
        assert_status_err(ctl_dyn_stage_step(a, &di, &o, &e), DBW_OK, &e);
        assert_int_equal(o.stepped, 1);
    }
    assert_true(fabs(o.steer_cmd_rad - x) > 1e-3);
    for (; i < 13; i++) { /* horizon gone: kinematic pass-through */
        struct ctl_dyn_stage_input di = {T * i, 8.0, 0.0, 0.0, &none, x};
        assert_status_err(ctl_dyn_stage_step(a, &di, &o, &e), DBW_OK, &e);
        assert_int_equal(o.dynamic_active, 0);
        assert_true(o.steer_cmd_rad == x);
    }
    h.t_s = T * i;
    struct ctl_dyn_stage_input di = {T * i, 8.0, 0.0, 0.0, &h, x};
    struct ctl_dyn_stage_output oa, ob;
    assert_status_err(ctl_dyn_stage_step(a, &di, &oa, &e), DBW_OK, &e);
    ctl_dyn_stage_reset(b, x);
    assert_status_err(ctl_dyn_stage_step(b, &di, &ob, &e), DBW_OK, &e);
    assert_int_equal(oa.stepped, 1);
    assert_int_equal(ob.stepped, 1);
    printf("# first GPC command after the pass-through: %.6f rad, fresh stage reset to %.3f: %.6f "
           "rad\n",
           oa.steer_cmd_rad, x, ob.steer_cmd_rad);
    assert_true(oa.steer_cmd_rad == ob.steer_cmd_rad);
    ctl_dyn_stage_destroy(a);
    ctl_dyn_stage_destroy(b);
}

/* The stages' steps never allocate (after create), in every controller
 * selection. */
static void stage_steps_do_not_allocate(void **state)
{
    (void)state;
    struct ctl_vehicle_params vp;
    struct dbw_error e;
    assert_int_equal(ctl_test_load_minibaja(&vp), 0);
    /* deliberately not the file's 2.77 m/s: the cascade runs at 6-8 m/s here
     * (the paper's cascade simulations go to 15 m/s), so the dynamic GPC's
     * speed schedule must reach that far (ctl_loop_config_default takes its
     * top from speed_max_m_s) */
    vp.speed_max_m_s = 16;
    static struct ctl_waypoint wp[4000];
    size_t n;
    assert_status_err(dbw_sim_path_rounded_rect(0, 0, 0, 60, 40, 10, 0.5, wp, 4000, &n, &e), DBW_OK,
                      &e);
    struct ctl_path *path;
    assert_status_err(ctl_path_create(wp, n, 0, NULL, &path, &e), DBW_OK, &e);
    for (int sel = 0; sel < 6; sel++) {
        struct ctl_loop_config lc;
        ctl_loop_config_default(&lc, &vp);
        lc.controller = sel >= 4 ? CTL_LOOP_ESSP : CTL_LOOP_LGPC;
        lc.constrained = sel & 1;
        lc.delay_comp = sel == 2 || sel == 3;
        lc.cascade = sel >= 2;
        double v = lc.cascade ? 6.0 : 2.0;
        struct ctl_kin_stage *k;
        struct ctl_dyn_stage *d;
        struct ctl_spd_stage s;
        if (ctl_kin_stage_create(&lc, &vp, path, v, &k, &e) != DBW_OK)
            fail_msg("selection %d: %s", sel, e.msg);
        if (ctl_dyn_stage_create(&lc, &vp, &d, &e) != DBW_OK)
            fail_msg("selection %d: %s", sel, e.msg);
        assert_status_err(ctl_spd_stage_init(&s, &vp, NULL, 0.02, v, &e), DBW_OK, &e);
        struct ctl_kin_output ko;
        struct ctl_dyn_stage_output dout;
        struct ctl_speed_output so;
        size_t a0 = ctl_alloc_count();
        for (int i = 0; i < 40; i++) {
            double t = 0.05 * i;
            struct ctl_kin_input ki = {t, {v * t, 0.3, 0.01}, v, 1, 0.0};
            assert_status_err(ctl_kin_stage_step(k, &ki, &ko, &e), DBW_OK, &e);
            for (int j = 0; j < 5; j++) {
                struct ctl_dyn_stage_input di = {t + 0.01 * j, v,           0.0,
                                                 0.0,          &ko.horizon, ko.steer_cmd_rad};
                assert_status_err(ctl_dyn_stage_step(d, &di, &dout, &e), DBW_OK, &e);
            }
            struct ctl_spd_stage_input si = {t, v, v, path, ko.s_m, 0, 0, 0};
            assert_status_err(ctl_spd_stage_step(&s, &si, &so, &e), DBW_OK, &e);
        }
        assert_int_equal(ctl_alloc_count() - a0, 0);
        if (lc.cascade)
            assert_int_equal(dout.dynamic_active, 1);
        ctl_kin_stage_destroy(k);
        ctl_dyn_stage_destroy(d);
    }
    ctl_path_destroy(path);
}

/* An operator's lookahead tuning: a bad law is refused and changes nothing; a
 * good one is used from the next step (Ld = clamp(ld0 + k |e|, min, max)). */
static void kin_stage_lookahead_is_replaced_whole_or_not_at_all(void **state)
{
    (void)state;
    struct ctl_vehicle_params vp;
    struct dbw_error e;
    assert_int_equal(ctl_test_load_minibaja(&vp), 0);
    static struct ctl_waypoint wp[400];
    for (int i = 0; i < 400; i++)
        wp[i] = (struct ctl_waypoint){0.25 * i, 0.0, 0.0};
    struct ctl_path *path;
    assert_status_err(ctl_path_create(wp, 400, 0, NULL, &path, &e), DBW_OK, &e);
    struct ctl_loop_config lc;
    ctl_loop_config_default(&lc, &vp);
    struct ctl_kin_stage *k;
    assert_status_err(ctl_kin_stage_create(&lc, &vp, path, 1.0, &k, &e), DBW_OK, &e);
    struct ctl_kin_output ko;
    struct ctl_kin_input ki = {0.0, {0.5, 0.0, 0.0}, 1.0, 1, 0.0}; /* on the path: Ld = ld0 = 2.5 */
    assert_status_err(ctl_kin_stage_step(k, &ki, &ko, &e), DBW_OK, &e);
    print_message("# lookahead %.6f m, lateral %.6f m\n", ko.lookahead_m, ko.lateral_err_m);
    assert_near_lt(ko.lookahead_m, 2.5, 1e-9);
    struct ctl_lookahead bad = {4.0, 1.0, 5.0, 3.0}; /* min > max */
    assert_status_err(ctl_kin_stage_set_lookahead(k, &bad, &e), DBW_E_RANGE, &e);
    assert_non_null(strstr(e.msg, "ld_min_m <= ld_max_m"));
    ki.t_s = 0.05;
    assert_status_err(ctl_kin_stage_step(k, &ki, &ko, &e), DBW_OK, &e);
    assert_near_lt(ko.lookahead_m, 2.5, 1e-9); /* unchanged */
    struct ctl_lookahead good = {4.0, 0.0, 3.0, 8.0};
    assert_status_err(ctl_kin_stage_set_lookahead(k, &good, &e), DBW_OK, &e);
    ki.t_s = 0.10;
    assert_status_err(ctl_kin_stage_step(k, &ki, &ko, &e), DBW_OK, &e);
    assert_near_lt(ko.lookahead_m, 4.0, 1e-9);
    ctl_kin_stage_destroy(k);
    ctl_path_destroy(path);
}

/* The daemon's start -> stop -> idle -> start: a speed stage stepped again long
 * after its last step refuses the dt, and after ctl_spd_stage_reset steps from
 * the measured speed with its period (regression: the second start of a
 * daemon sent no traction command, the traction PLC refused to engage). */
static void spd_stage_reset_restarts_after_a_long_idle(void **state)
{
    (void)state;
    struct ctl_vehicle_params vp;
    struct dbw_error e;
    assert_int_equal(ctl_test_load_minibaja(&vp), 0);
    struct ctl_spd_stage s;
    struct ctl_speed_output so;
    assert_status_err(ctl_spd_stage_init(&s, &vp, NULL, 0.02, 0.0, &e), DBW_OK, &e);
    struct ctl_spd_stage_input si = {10.0, 1.0, 0.0, NULL, 0.0, 0, 0, 0};
    for (int i = 0; i < 50; i++) {
        si.t_s = 10.0 + 0.02 * i;
        assert_status_err(ctl_spd_stage_step(&s, &si, &so, &e), DBW_OK, &e);
    }
    si.t_s = 25.0; /* stopped, idle for 14 s, started again */
    assert_status_err(ctl_spd_stage_step(&s, &si, &so, &e), DBW_E_RANGE, &e);
    assert_non_null(strstr(e.msg, "dt = "));
    ctl_spd_stage_reset(&s, 0.0);
    assert_status_err(ctl_spd_stage_step(&s, &si, &so, &e), DBW_OK, &e);
    assert_true(so.throttle >= 0.0 && so.brake >= 0.0);
    si.t_s += 0.02;
    assert_status_err(ctl_spd_stage_step(&s, &si, &so, &e), DBW_OK, &e);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(bad_key_names_file_line_key),
        cmocka_unit_test(bad_value_names_key_and_reason),
        cmocka_unit_test(missing_required_key),
        cmocka_unit_test(set_errors_leave_the_scenario_unchanged),
        cmocka_unit_test(cli_exit_status_2_with_file_key_reason),
        cmocka_unit_test(path_csv_parser),
        cmocka_unit_test(csv_path_scenario_runs),
        cmocka_unit_test(dump_path_writes_the_generated_waypoints),
        cmocka_unit_test(dump_qp_writes_each_constrained_lgpc_step),
        cmocka_unit_test(rounded_rect_generator),
        cmocka_unit_test(generators_refuse_too_many_points_before_generating),
        cmocka_unit_test(same_scenario_same_metrics),
        cmocka_unit_test(geometric_baselines_run_in_dbw_sim),
        cmocka_unit_test(obstacle_stops_the_vehicle_before_it),
        cmocka_unit_test(dyn_stage_subsamples),
        cmocka_unit_test(dyn_stage_pass_through_resets_the_gpc),
        cmocka_unit_test(stage_steps_do_not_allocate),
        cmocka_unit_test(spd_stage_reset_restarts_after_a_long_idle),
        cmocka_unit_test(kin_stage_lookahead_is_replaced_whole_or_not_at_all),
        cmocka_unit_test(moving_wheel_gives_nonzero_steer_rate),
        cmocka_unit_test(past_the_end_is_not_counted),
        cmocka_unit_test(old_deadband_name_still_counts),
        cmocka_unit_test(converge_time_matches_the_csv),
    };
    return cmocka_run_group_tests(tests, setup_dir, teardown_dir);
}
