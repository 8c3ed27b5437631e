/* test_sim_tune.c: dbw-sim --tune (src/sim/dbw_sim_tune): tune-file errors
 * name file, line and key and run nothing; vehicle, case and metrics keys
 * are refused; on a real tiny suite (one short S path to train on, one
 * rounded-rectangle lap held out) the tuned training objective is never above
 * the start's, for each of the three NLopt methods; the start's objective is
 * the formula applied to an independent dbw_sim_run; held-out cases run only
 * after the fit, exactly twice (shipped, tuned), training cases once per
 * evaluation; the reported snippet reproduces the tuned numbers; the command
 * line and --tune-out. Run from the top of the tree (tools/run-tests.sh). */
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

#include "sim/dbw_sim.h"
#include "sim/dbw_sim_tune.h"

static char tmpdir[64];
static char vehicle[512];

static const char *write_tmp(const char *name, const char *text)
{
    static char path[4][160];
    static int k;
    char *p = path[k++ % 4];
    snprintf(p, 160, "%s/%s", tmpdir, name);
    FILE *f = fopen(p, "w");
    assert_non_null(f);
    fputs(text, f);
    fclose(f);
    return p;
}

/* a short S path (about 16 m) and a small rounded rectangle (about 26 m) */
static int setup_dir(void **state)
{
    (void)state;
    strcpy(tmpdir, "/tmp/test_sim_tune_XXXXXX");
    if (!mkdtemp(tmpdir))
        return -1;
    char cwd[400];
    if (!getcwd(cwd, sizeof cwd))
        return -1;
    snprintf(vehicle, sizeof vehicle, "%s/src/control/params/minibaja.ini", cwd);
    char text[2048];
    snprintf(text, sizeof text,
             "[scenario]\nname = short-s\nvehicle_file = %s\nplant = dynamic\n"
             "duration_max_s = 60\n"
             "[path]\ntype = s_path\namplitude_m = 2\nlength_m = 10\nlead_in_m = 2\n"
             "lead_out_m = 4\n"
             "[initial]\nx_m = 0\ny_m = 0.5\nspeed_m_s = 1\n[speed]\nsetpoint_m_s = 1\n",
             vehicle);
    write_tmp("short-s.ini", text);
    snprintf(text, sizeof text,
             "[scenario]\nname = small-rr\nvehicle_file = %s\nplant = dynamic\n"
             "duration_max_s = 60\n"
             "[path]\ntype = rounded_rect\nwidth_m = 8\nheight_m = 6\ncorner_radius_m = 2.5\n"
             "[initial]\nx_m = 0\ny_m = 0\nspeed_m_s = 1\n[speed]\nsetpoint_m_s = 1\n",
             vehicle);
    write_tmp("small-rr.ini", text);
    write_tmp("suite.tsv", "name\tscenario\tsplit\tkind\n"
                           "# a comment line\n"
                           "s\tshort-s.ini\ttrain\tlane_change\n"
                           "rr\tsmall-rr.ini\theldout\ttight_turn\n");
    write_tmp("controllers.tsv", "name\toverrides\n"
                                 "lgpc\tcontrol.controller=lgpc lgpc.q_y=1 lgpc.q_theta=1 "
                                 "lgpc.r=10 lookahead.ld0_m=2.5 lookahead.k_lat=2\n"
                                 "essp\tcontrol.controller=essp\n");
    return 0;
}

static int teardown_dir(void **state)
{
    (void)state;
    char cmd[128];
    snprintf(cmd, sizeof cmd, "rm -rf '%s'", tmpdir);
    return system(cmd) == 0 ? 0 : -1;
}

static const char *head = "[tune]\nsuite = suite.tsv\ncontroller = lgpc\n";

/* load text as a tune file: must fail, message containing every needle */
static void expect_error(const char *name, const char *text, const char *n1, const char *n2)
{
    const char *p = write_tmp(name, text);
    struct dbw_sim_tune *t = (struct dbw_sim_tune *)0x1;
    struct dbw_error e;
    memset(&e, 0, sizeof e);
    assert_int_not_equal(dbw_sim_tune_load(p, &t, &e), DBW_OK);
    assert_null(t);
    if (!strstr(e.msg, n1) || (n2 && !strstr(e.msg, n2)))
        fail_msg("'%s' lacks '%s' / '%s'", e.msg, n1, n2 ? n2 : "");
}

static void tune_file_errors_name_line_and_key(void **state)
{
    (void)state;
    char text[1024], want[256];
    /* line 4: unknown [tune] key */
    snprintf(text, sizeof text, "%sbogus = 1\n[params]\nlgpc.r = 1 10 100\n", head);
    snprintf(want, sizeof want, "%s/t1.ini:4: [tune] bogus: unknown key", tmpdir);
    expect_error("t1.ini", text, want, NULL);
    /* line 4: bad method names the value */
    snprintf(text, sizeof text, "%smethod = simplex\n[params]\nlgpc.r = 1 10 100\n", head);
    expect_error("t2.ini", text, "t2.ini:4: [tune] method: 'simplex' unknown", NULL);
    /* line 5: malformed parameter */
    snprintf(text, sizeof text, "%s[params]\nlgpc.r = 1 10\n", head);
    expect_error("t3.ini", text, "t3.ini:5: [params] lgpc.r: expected 'lo start hi'", NULL);
    /* line 5: bounds outside the key table's range (r >= 1e-6) */
    snprintf(text, sizeof text, "%s[params]\nlgpc.r = 0 10 100\n", head);
    expect_error("t4.ini", text, "t4.ini:5: [params] lgpc.r: bounds [0, 100] outside the key's",
                 NULL);
    /* line 6: start outside the bounds */
    snprintf(text, sizeof text, "%s[params]\nlgpc.r = 1 10 100\nlgpc.q_y = 1 5 3\n", head);
    expect_error("t5.ini", text, "t5.ini:6: [params] lgpc.q_y: start = 5 outside [1, 3]", NULL);
    /* line 5: no such scenario key */
    snprintf(text, sizeof text, "%s[params]\nlgpc.qq = 1 2 3\n", head);
    expect_error("t6.ini", text, "t6.ini:5: [params] lgpc.qq: not a scenario key", NULL);
    /* line 4: unknown section */
    snprintf(text, sizeof text, "%s[param]\nlgpc.r = 1 10 100\n", head);
    expect_error("t7.ini", text, "t7.ini:4: [param]: unknown section", NULL);
    /* duplicate parameter names both lines */
    snprintf(text, sizeof text, "%s[params]\nlgpc.r = 1 10 100\nlgpc.r = 1 10 100\n", head);
    expect_error("t8.ini", text, "t8.ini:6: [params] lgpc.r: duplicate key (first set at line 5)",
                 NULL);
    /* missing required key */
    expect_error("t9.ini", "[tune]\ncontroller = lgpc\n[params]\nlgpc.r = 1 10 100\n",
                 "[tune] suite: missing", NULL);
    /* log scale needs lo > 0 */
    snprintf(text, sizeof text, "%s[params]\nlookahead.k_lat = 0 1 3 log\n", head);
    expect_error("t10.ini", text, "t10.ini:5: [params] lookahead.k_lat: log scale needs lo > 0",
                 NULL);
    /* a boolean key cannot be tuned */
    snprintf(text, sizeof text, "%s[params]\ncontrol.delay_comp = 0 0 1\n", head);
    expect_error("t11.ini", text, "control.delay_comp: not a number key", NULL);
    /* speeds above the vehicle's top speed (2.77 m/s), named with the suite row */
    snprintf(text, sizeof text, "%sspeeds = 1 4\n[params]\nlgpc.r = 1 10 100\n", head);
    expect_error("t12.ini", text, "suite.tsv:3: s: speed 4 m/s exceeds the vehicle's",
                 "speed_max_m_s = 2.77");
}

static void suite_and_controller_errors_name_their_file(void **state)
{
    (void)state;
    char text[1024];
    write_tmp("bad-suite.tsv", "name\tscenario\tsplit\n"
                               "s\tshort-s.ini\ttrain\n"
                               "rr\tsmall-rr.ini\ttest\n");
    snprintf(text, sizeof text,
             "[tune]\nsuite = bad-suite.tsv\ncontroller = lgpc\n[params]\nlgpc.r = 1 10 100\n");
    expect_error("s1.ini", text, "bad-suite.tsv:3: split 'test': expected train or heldout", NULL);
    write_tmp("no-heldout.tsv", "name\tscenario\tsplit\ns\tshort-s.ini\ttrain\n");
    snprintf(text, sizeof text,
             "[tune]\nsuite = no-heldout.tsv\ncontroller = lgpc\n[params]\nlgpc.r = 1 10 100\n");
    expect_error("s2.ini", text, "no-heldout.tsv: no heldout rows", NULL);
    write_tmp("missing-scen.tsv", "name\tscenario\tsplit\ns\tnone.ini\ttrain\n"
                                  "rr\tsmall-rr.ini\theldout\n");
    snprintf(text, sizeof text,
             "[tune]\nsuite = missing-scen.tsv\ncontroller = lgpc\n[params]\nlgpc.r = 1 10 100\n");
    expect_error("s3.ini", text, "missing-scen.tsv:2: s:", "none.ini");
    snprintf(text, sizeof text,
             "[tune]\nsuite = none.tsv\ncontroller = lgpc\n[params]\nlgpc.r = 1 10 100\n");
    expect_error("s5.ini", text, "none.tsv: cannot open the suite", NULL);
    snprintf(text, sizeof text,
             "[tune]\nsuite = suite.tsv\ncontroller = pid\n[params]\nlgpc.r = 1 10 100\n");
    expect_error("s4.ini", text, "controller = pid: no such row", "controllers.tsv");
}

static void vehicle_case_and_metrics_keys_are_refused(void **state)
{
    (void)state;
    char text[1024];
    snprintf(text, sizeof text, "%s[params]\nvehicle.steer_rate_max_rad_s = 0.1 0.4 1\n", head);
    expect_error("v1.ini", text, "v1.ini:5: [params] vehicle.steer_rate_max_rad_s: refused",
                 "vehicle's limits");
    snprintf(text, sizeof text, "%s[params]\nlgpc.r = 1 10 100\nvehicle.steer_lag_s = 0 0.2 1\n",
             head);
    expect_error("v2.ini", text, "v2.ini:6: [params] vehicle.steer_lag_s: refused", NULL);
    snprintf(text, sizeof text, "%s[params]\nmetrics.sample_s = 0.01 0.01 0.1\n", head);
    expect_error("v3.ini", text, "metrics.sample_s: refused", "measurement");
    snprintf(text, sizeof text, "%s[params]\nspeed.setpoint_m_s = 0.5 1 2\n", head);
    expect_error("v4.ini", text, "speed.setpoint_m_s: refused", "defines the case");
    snprintf(text, sizeof text, "%s[params]\ninitial.y_m = 0 0.5 1\n", head);
    expect_error("v5.ini", text, "initial.y_m: refused", NULL);
}

static struct dbw_sim_tune *load_ok(const char *name, const char *text)
{
    const char *p = write_tmp(name, text);
    struct dbw_sim_tune *t = NULL;
    struct dbw_error e;
    if (dbw_sim_tune_load(p, &t, &e) != DBW_OK)
        fail_msg("%s", e.msg);
    return t;
}

static const char *fit_text(const char *method)
{
    static char text[1024];
    snprintf(text, sizeof text,
             "%smethod = %s\nmax_evals = 7\nsteer_rate_weight = 0.5\n[params]\n"
             "lgpc.r = 0.1 shipped 1000 log\nlookahead.ld0_m = 1 shipped 6\n",
             head, method);
    return text;
}

/* the start's objective, from an independent run of the case */
static double start_objective(const struct dbw_sim_tune *t)
{
    struct dbw_sim_scenario sc;
    struct dbw_error e;
    char p[200];
    snprintf(p, sizeof p, "%s/short-s.ini", tmpdir);
    assert_status_err(dbw_sim_scenario_load(p, &sc, &e), DBW_OK, &e);
    const char *sets[] = {"control.controller=lgpc", "lgpc.q_y=1",
                          "lgpc.q_theta=1",          "lgpc.r=10",
                          "lookahead.ld0_m=2.5",     "lookahead.k_lat=2"};
    for (size_t i = 0; i < sizeof sets / sizeof sets[0]; i++)
        assert_status_err(dbw_sim_scenario_set(&sc, sets[i], &e), DBW_OK, &e);
    struct dbw_sim_metrics m;
    assert_status_err(dbw_sim_run(&sc, NULL, &m, NULL, &e), DBW_OK, &e);
    assert_true(m.path_completed);
    assert_int_equal(m.constraint_violations, 0);
    (void)t;
    return m.lateral_rms_m + 0.5 * m.steer_rate_rms_rad_s;
}

static void tuned_objective_never_above_start_for_each_method(void **state)
{
    (void)state;
    const char *methods[] = {"bobyqa", "cobyla", "neldermead"};
    for (int mi = 0; mi < 3; mi++) {
        char name[32];
        snprintf(name, sizeof name, "fit-%s.ini", methods[mi]);
        struct dbw_sim_tune *t = load_ok(name, fit_text(methods[mi]));
        /* 'shipped' starts are the controller row's values */
        assert_true(t->x_start[0] == 10.0);
        assert_true(t->x_start[1] == 2.5);
        struct dbw_error e;
        assert_status_err(dbw_sim_tune_run(t, NULL, &e), DBW_OK, &e);
        assert_true(t->done);
        assert_true(t->evals >= 2 && t->evals <= 7);
        assert_true(t->j_best <= t->j_start);
        assert_true(isfinite(t->j_start) && t->j_start > 0);
        assert_near_lt(t->j_start, start_objective(t), 1e-12);
        for (int i = 0; i < t->n_params; i++)
            assert_true(t->x_best[i] >= t->params[i].lo && t->x_best[i] <= t->params[i].hi);
        dbw_sim_tune_free(t);
    }
}

static void heldout_runs_only_after_the_fit_twice(void **state)
{
    (void)state;
    struct dbw_sim_tune *t = load_ok("count.ini", fit_text("bobyqa"));
    assert_int_equal(t->n_train, 1);
    assert_int_equal(t->n_heldout, 1);
    struct dbw_error e;
    assert_status_err(dbw_sim_tune_run(t, NULL, &e), DBW_OK, &e);
    for (int i = 0; i < t->n_cases; i++) {
        if (t->cases[i].heldout) {
            assert_string_equal(t->cases[i].row, "rr");
            assert_int_equal(t->cases[i].runs, 2); /* shipped + tuned */
        } else {
            assert_string_equal(t->cases[i].row, "s");
            assert_int_equal(t->cases[i].runs, t->evals); /* one per distinct evaluation */
        }
    }
    dbw_sim_tune_free(t);
}

static void heldout_rows_do_not_change_the_fit(void **state)
{
    (void)state;
    /* the same training row with a different held-out row: same fit */
    write_tmp("suite2.tsv", "name\tscenario\tsplit\n"
                            "s\tshort-s.ini\ttrain\n"
                            "rr2\tshort-s.ini\theldout\n");
    char text[1024];
    snprintf(text, sizeof text, "%s", fit_text("bobyqa"));
    char *p = strstr(text, "suite.tsv");
    memmove(p + 6, p + 5, strlen(p + 5) + 1);
    memcpy(p, "suite2", 6);
    struct dbw_sim_tune *a = load_ok("h1.ini", fit_text("bobyqa"));
    struct dbw_sim_tune *b = load_ok("h2.ini", text);
    struct dbw_error e;
    assert_status_err(dbw_sim_tune_run(a, NULL, &e), DBW_OK, &e);
    assert_status_err(dbw_sim_tune_run(b, NULL, &e), DBW_OK, &e);
    assert_int_equal(a->evals, b->evals);
    assert_true(a->j_best == b->j_best);
    for (int i = 0; i < a->n_params; i++)
        assert_true(a->x_best[i] == b->x_best[i]);
    dbw_sim_tune_free(a);
    dbw_sim_tune_free(b);
}

static void snippet_reproduces_the_tuned_heldout_numbers(void **state)
{
    (void)state;
    struct dbw_sim_tune *t = load_ok("snip.ini", fit_text("bobyqa"));
    struct dbw_error e;
    assert_status_err(dbw_sim_tune_run(t, NULL, &e), DBW_OK, &e);
    char buf[1024] = {0};
    FILE *f = fmemopen(buf, sizeof buf - 1, "w");
    dbw_sim_tune_snippet(t, f);
    fclose(f);
    /* the held-out case again: controller row, then each snippet line as --set */
    struct dbw_sim_scenario sc;
    char p[200];
    snprintf(p, sizeof p, "%s/small-rr.ini", tmpdir);
    assert_status_err(dbw_sim_scenario_load(p, &sc, &e), DBW_OK, &e);
    const char *sets[] = {"control.controller=lgpc", "lgpc.q_y=1",
                          "lgpc.q_theta=1",          "lgpc.r=10",
                          "lookahead.ld0_m=2.5",     "lookahead.k_lat=2"};
    for (size_t i = 0; i < sizeof sets / sizeof sets[0]; i++)
        assert_status_err(dbw_sim_scenario_set(&sc, sets[i], &e), DBW_OK, &e);
    int lines = 0;
    for (char *sv, *ln = strtok_r(buf, "\n", &sv); ln; ln = strtok_r(NULL, "\n", &sv)) {
        char a[256], k[128], v[64];
        assert_int_equal(sscanf(ln, "%127s = %63s", k, v), 2);
        snprintf(a, sizeof a, "%s=%s", k, v);
        assert_status_err(dbw_sim_scenario_set(&sc, a, &e), DBW_OK, &e);
        lines++;
    }
    assert_int_equal(lines, 2);
    struct dbw_sim_metrics m;
    assert_status_err(dbw_sim_run(&sc, NULL, &m, NULL, &e), DBW_OK, &e);
    const struct dbw_sim_tune_case *h = NULL;
    for (int i = 0; i < t->n_cases; i++)
        if (t->cases[i].heldout)
            h = &t->cases[i];
    assert_non_null(h);
    assert_true(h->tuned.ok);
    assert_true(m.lateral_rms_m == h->tuned.lateral_rms_m);
    assert_true(m.steer_rate_rms_rad_s == h->tuned.steer_rate_rms_rad_s);
    dbw_sim_tune_free(t);
}

static void cli_tune_prints_table_snippet_command_and_writes_tune_out(void **state)
{
    (void)state;
    const char *tf = write_tmp("cli.ini", fit_text("neldermead"));
    char tf_copy[200], out_path[200];
    snprintf(tf_copy, sizeof tf_copy, "%s", tf);
    snprintf(out_path, sizeof out_path, "%s/tuned.ini", tmpdir);
    char *argv[] = {"dbw-sim", "--tune", tf_copy, "--tune-out", out_path, NULL};
    char obuf[16384] = {0}, ebuf[8192] = {0};
    FILE *out = fmemopen(obuf, sizeof obuf - 1, "w");
    FILE *errf = fmemopen(ebuf, sizeof ebuf - 1, "w");
    int rc = dbw_sim_cli(5, argv, out, errf);
    fclose(out);
    fclose(errf);
    assert_int_equal(rc, 0);
    assert_non_null(strstr(obuf, "| held-out case |"));
    assert_non_null(strstr(obuf, "| rr@1 | tight_turn |"));
    assert_non_null(strstr(obuf, "| **mean** |"));
    assert_non_null(strstr(obuf, "lgpc.r = "));
    assert_non_null(strstr(obuf, "lookahead.ld0_m = "));
    char want[512];
    snprintf(want, sizeof want, "Command: `dbw-sim --tune %s --tune-out %s`", tf_copy, out_path);
    assert_non_null(strstr(obuf, want));
    FILE *f = fopen(out_path, "r");
    assert_non_null(f);
    char fbuf[4096] = {0};
    size_t n = fread(fbuf, 1, sizeof fbuf - 1, f);
    fclose(f);
    assert_true(n > 0);
    snprintf(want, sizeof want, "; command: dbw-sim --tune %s --tune-out %s\n", tf_copy, out_path);
    assert_non_null(strstr(fbuf, want));
    assert_non_null(strstr(fbuf, "; training objective J: start "));
    assert_non_null(strstr(fbuf, "; held-out: J shipped "));
    assert_non_null(strstr(fbuf, "\nlgpc.r = "));

    /* a bad tune file: exit 2, the reason on errf, nothing printed on out */
    const char *bad = write_tmp("clibad.ini", "[tune]\nsuite = suite.tsv\ncontroller = lgpc\n"
                                              "[params]\nvehicle.tire_mu = 0.1 0.8 1\n");
    char bad_copy[200];
    snprintf(bad_copy, sizeof bad_copy, "%s", bad);
    char *argv2[] = {"dbw-sim", "--tune", bad_copy, NULL};
    memset(obuf, 0, sizeof obuf);
    memset(ebuf, 0, sizeof ebuf);
    out = fmemopen(obuf, sizeof obuf - 1, "w");
    errf = fmemopen(ebuf, sizeof ebuf - 1, "w");
    rc = dbw_sim_cli(3, argv2, out, errf);
    fclose(out);
    fclose(errf);
    assert_int_equal(rc, 2);
    assert_string_equal(obuf, "");
    assert_non_null(strstr(ebuf, "vehicle.tire_mu: refused"));

    /* --tune with a scenario is a bad command line */
    char *argv3[] = {"dbw-sim", "--tune", tf_copy, "hil/scenarios/exp2-s-path-r10.ini", NULL};
    errf = fopen("/dev/null", "w");
    assert_int_equal(dbw_sim_cli(4, argv3, errf, errf), 2);
    fclose(errf);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(tune_file_errors_name_line_and_key),
        cmocka_unit_test(suite_and_controller_errors_name_their_file),
        cmocka_unit_test(vehicle_case_and_metrics_keys_are_refused),
        cmocka_unit_test(tuned_objective_never_above_start_for_each_method),
        cmocka_unit_test(heldout_runs_only_after_the_fit_twice),
        cmocka_unit_test(heldout_rows_do_not_change_the_fit),
        cmocka_unit_test(snippet_reproduces_the_tuned_heldout_numbers),
        cmocka_unit_test(cli_tune_prints_table_snippet_command_and_writes_tune_out),
    };
    return cmocka_run_group_tests(tests, setup_dir, teardown_dir);
}
