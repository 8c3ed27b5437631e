/* test_gw_config.c: dbw-gatewayd's configuration: bad files refused with
 * FILE:LINE and a reason, unknown keys, ranges, --set, the shipped files. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include <cmocka.h>

#include "dbw_test_assert.h"

#include "gateway/dbw_gw.h"
#include "gateway/dbw_gw_config.h"

static const char *base =
    "[can]\ninterface = vcan0\n"
    "[vehicle]\nfile = %s/src/control/params/minibaja.ini\n"
    "[estimation]\ndatum_lat_deg = -30\ndatum_lon_deg = -51\nperiod_s = 0.02\n";

static char tmpl[] = "/tmp/test_gw_config_XXXXXX";
static char dir[64];
static char cwd[160];

static int setup(void **state)
{
    (void)state;
    snprintf(dir, sizeof dir, "%s", tmpl);
    assert_non_null(mkdtemp(dir));
    assert_non_null(getcwd(cwd, sizeof cwd));
    return 0;
}

static int teardown(void **state)
{
    (void)state;
    char cmd[128];
    snprintf(cmd, sizeof cmd, "rm -rf %s", dir);
    return system(cmd);
}

/* write base + extra to dir/name; returns the path in a static buffer */
static const char *write_cfg(const char *name, const char *extra)
{
    static char p[256];
    snprintf(p, sizeof p, "%s/%s", dir, name);
    FILE *f = fopen(p, "w");
    assert_non_null(f);
    fprintf(f, base, cwd);
    fputs(extra, f);
    fclose(f);
    return p;
}

static void minimal_config_loads_with_defaults(void **state)
{
    (void)state;
    struct dbw_gw_config c;
    struct dbw_error e;
    assert_status_err(dbw_gw_config_load(write_cfg("ok.ini", ""), &c, &e), DBW_OK, &e);
    assert_string_equal(c.can_interface, "vcan0");
    assert_false(c.autostart);
    assert_int_equal(c.traction, DBW_GW_TRACTION_THROTTLE_BRAKE);
    assert_int_equal(c.hard_miss_limit, 3);
    assert_int_equal(c.ctl.nu, 30);
    assert_int_equal(c.ctl.controller, CTL_LOOP_LGPC);
    assert_false(c.dds_enabled);
    assert_true(c.dds_security); /* off only when said explicitly */
    assert_int_equal(c.lost_console, DBW_GW_LOST_STOP);
    assert_string_equal(c.dds_vehicle, ""); /* one vehicle on its domain: rt/dbw/... */
    assert_true(c.dds_lease_s == 1.0);
    /* and the daemon builds from it (vehicle, stages, law, estimator) */
    struct dbw_gw *g = NULL;
    assert_status_err(dbw_gw_create(&g, &c, &e), DBW_OK, &e);
    char buf[65536];
    FILE *f = fmemopen(buf, sizeof buf, "w");
    dbw_gw_describe(g, f);
    fclose(f);
    assert_non_null(strstr(buf, "verdict: SCHEDULABLE"));
    assert_non_null(strstr(buf, "[estimation]"));
    assert_non_null(strstr(buf, "path: none"));
    dbw_gw_destroy(g);
}

static void expect_error(const char *extra, dbw_status_t st, const char *line, const char *text)
{
    struct dbw_gw_config c;
    struct dbw_error e;
    const char *p = write_cfg("bad.ini", extra);
    assert_int_equal(dbw_gw_config_load(p, &c, &e), st);
    if (line) {
        char want[300];
        snprintf(want, sizeof want, "%s:%s", p, line);
        if (!strstr(e.msg, want))
            fail_msg("'%s' lacks '%s'", e.msg, want);
    }
    if (!strstr(e.msg, text))
        fail_msg("'%s' lacks '%s'", e.msg, text);
}

static void bad_files_are_refused_with_file_line_reason(void **state)
{
    (void)state;
    /* the base has 8 lines: extras start at line 9 */
    expect_error("[run]\nspeeed_m_s = 1\n", DBW_E_PARSE, "10", "speeed_m_s");
    expect_error("[run]\nspeed_m_s = 9\n", DBW_E_RANGE, "10", "speed_m_s");
    expect_error("[schedule]\nrt = sometimes\n", DBW_E_PARSE, "10", "rt");
    expect_error("[lgpc]\nnu = 0\n", DBW_E_RANGE, "10", "nu");
    expect_error("[bogus]\nx = 1\n", DBW_E_PARSE, "9", "bogus");
    expect_error("[estimation]\ndatum_lat_deg = 5\n", DBW_E_PARSE, "10", "duplicate");
    expect_error("[estimation]\ngps_timeout_s = -1\n", DBW_E_RANGE, "10", "gps_timeout_s");
    expect_error("[run]\nautostart = true\n", DBW_E_RANGE, NULL, "needs [path] file");
    expect_error("[dds]\nenabled = true\n", DBW_E_RANGE, NULL, "needs identity_ca");
    expect_error("[dds]\nlost_console = continue\n", DBW_E_PARSE, NULL, "continue");
    expect_error("[dds]\nlease = 0\n", DBW_E_RANGE, NULL, "lease");
    expect_error("[dds]\nvehicle = baja-1\n", DBW_E_RANGE, NULL,
                 "[dds] vehicle: vehicle name 'baja-1': character 5");
    expect_error("[lookahead]\nld0_m = 10\n", DBW_E_RANGE, NULL, "ld0_m = 10 must be <= ld_max_m");
    expect_error("[pure_pursuit]\nld_min_m = 5\nld_max_m = 4\n", DBW_E_RANGE, NULL,
                 "[pure_pursuit] ld_min_m = 5 must be <= ld_max_m = 4");
    expect_error("[stanley]\nk = 0\n", DBW_E_RANGE, "10", "[stanley] k");
    expect_error("[control]\ncontroller = stanley\ndelay_comp = true\n", DBW_E_RANGE, NULL,
                 "delay_comp = true needs controller = lgpc (stanley");
}

/* The controller keys live in the sections dbw-sim uses (config/dbw_cfg_ctl.h);
 * the flattened [control] names of before are unknown keys, refused with
 * their line. */
static void old_flattened_control_keys_are_refused(void **state)
{
    (void)state;
    const char *old[] = {"n2_y = 30",      "n2_theta = 30", "nu = 30",      "q_y = 1",
                         "q_theta = 1",    "r = 10",        "ld0_m = 2.5",  "k_lat = 2",
                         "ld_min_m = 2.5", "ld_max_m = 6",  "essp_n2 = 30", "essp_nu = 30",
                         "essp_r = 10"};
    for (size_t i = 0; i < sizeof old / sizeof old[0]; i++) {
        char extra[64], key[32];
        snprintf(extra, sizeof extra, "[control]\n%s\n", old[i]);
        snprintf(key, sizeof key, "[control] %.*s", (int)strcspn(old[i], " "), old[i]);
        expect_error(extra, DBW_E_PARSE, "10", key);
        expect_error(extra, DBW_E_PARSE, "10", "unknown");
    }
}

/* Every controller of the shared keys builds the daemon; only the LGPC has a
 * law for J2. */
static void each_controller_builds_the_daemon(void **state)
{
    (void)state;
    const char *names[] = {"lgpc", "essp", "pure_pursuit", "stanley"};
    const int ids[] = {CTL_LOOP_LGPC, CTL_LOOP_ESSP, CTL_LOOP_PURE_PURSUIT, CTL_LOOP_STANLEY};
    for (int i = 0; i < 4; i++) {
        char extra[128];
        snprintf(extra, sizeof extra,
                 "[control]\ncontroller = %s\n[pure_pursuit]\nk_v = 0.2\n[stanley]\nk = 0.7\n",
                 names[i]);
        struct dbw_gw_config c;
        struct dbw_error e;
        assert_status_err(dbw_gw_config_load(write_cfg("ctl.ini", extra), &c, &e), DBW_OK, &e);
        assert_int_equal(c.ctl.controller, ids[i]);
        assert_true(c.ctl.pp_k_v_s == 0.2);
        assert_true(c.ctl.st_k == 0.7);
        struct dbw_gw *g = NULL;
        if (dbw_gw_create(&g, &c, &e) != DBW_OK)
            fail_msg("%s: %s", names[i], e.msg);
        char buf[65536];
        FILE *f = fmemopen(buf, sizeof buf, "w");
        dbw_gw_describe(g, f);
        fclose(f);
        char want[64];
        snprintf(want, sizeof want, "# control: %s", names[i]);
        if (!strstr(buf, want))
            fail_msg("describe lacks '%s'", want);
        if (ids[i] == CTL_LOOP_LGPC ? !strstr(buf, "law designed for 1 m/s")
                                    : !strstr(buf, "no LGPC law"))
            fail_msg("%s: law line wrong", names[i]);
        dbw_gw_destroy(g);
    }
}

static void missing_required_key_and_file(void **state)
{
    (void)state;
    struct dbw_gw_config c;
    struct dbw_error e;
    char p[256];
    snprintf(p, sizeof p, "%s/novehicle.ini", dir);
    FILE *f = fopen(p, "w");
    fputs("[estimation]\ndatum_lat_deg = 1\ndatum_lon_deg = 2\n", f);
    fclose(f);
    assert_status_err(dbw_gw_config_load(p, &c, &e), DBW_E_PARSE, &e);
    assert_non_null(strstr(e.msg, "[vehicle] file"));
    assert_non_null(strstr(e.msg, "missing"));
    assert_status_err(dbw_gw_config_load("/nonexistent/x.ini", &c, &e), DBW_E_IO, &e);
}

static void set_overrides_and_rejects(void **state)
{
    (void)state;
    struct dbw_gw_config c;
    struct dbw_error e;
    assert_status_err(dbw_gw_config_load(write_cfg("set.ini", ""), &c, &e), DBW_OK, &e);
    assert_status_err(dbw_gw_config_set(&c, "control.traction=speed", &e), DBW_OK, &e);
    assert_int_equal(c.traction, DBW_GW_TRACTION_SPEED);
    assert_status_err(dbw_gw_config_set(&c, "run.speed_m_s=99", &e), DBW_E_RANGE, &e);
    assert_non_null(strstr(e.msg, "--set run.speed_m_s"));
    assert_status_err(dbw_gw_config_set(&c, "run.nope=1", &e), DBW_E_PARSE, &e);
}

static void create_refuses_bad_vehicle_path_and_period(void **state)
{
    (void)state;
    struct dbw_gw_config c;
    struct dbw_error e;
    struct dbw_gw *g;
    assert_int_equal(dbw_gw_config_load(write_cfg("c.ini", "[path]\nfile = nothere.csv\n"), &c, &e),
                     DBW_OK);
    assert_int_not_equal(dbw_gw_create(&g, &c, &e), DBW_OK);
    assert_non_null(strstr(e.msg, "[path] file"));
    assert_non_null(strstr(e.msg, "nothere.csv"));
    assert_status_err(dbw_gw_config_load(write_cfg("c.ini", "[control]\n"), &c, &e), DBW_OK, &e);
    c.est.period_s = 0.01;
    assert_status_err(dbw_gw_create(&g, &c, &e), DBW_E_RANGE, &e);
    assert_non_null(strstr(e.msg, "tau4 period"));
    /* a bad CSV line is named with its line */
    char p[256];
    snprintf(p, sizeof p, "%s/bad.csv", dir);
    FILE *f = fopen(p, "w");
    fputs("x,y\n0,0\n1,zz\n", f);
    fclose(f);
    assert_status_err(dbw_gw_config_load(write_cfg("c.ini", "[path]\nfile = bad.csv\n"), &c, &e),
                      DBW_OK, &e);
    assert_int_not_equal(dbw_gw_create(&g, &c, &e), DBW_OK);
    assert_non_null(strstr(e.msg, "bad.csv:3"));
}

static void shipped_configs_load(void **state)
{
    (void)state;
    struct dbw_gw_config c;
    struct dbw_error e;
    assert_status_err(dbw_gw_config_load("hil/gateway-vcan.ini", &c, &e), DBW_OK, &e);
    assert_true(c.autostart);
    assert_string_equal(c.can_interface, "vcan0");
    struct dbw_gw *g = NULL;
    assert_status_err(dbw_gw_create(&g, &c, &e), DBW_OK, &e);
    dbw_gw_destroy(g);
    assert_status_err(dbw_gw_config_load("src/gateway/dbw-gatewayd.ini", &c, &e), DBW_OK, &e);
    assert_false(c.autostart);
    assert_int_equal(c.ctl.controller, CTL_LOOP_MPC); /* the tracking suite's winner drives */
    assert_true(c.dds_enabled); /* the shipped vehicle config: console over DDS, secure */
    assert_true(c.dds_security);
    /* systemd credentials (the unit's LoadCredential=vehicle-key.pem:...) */
    assert_string_equal(c.dds_private_key, "cred:vehicle-key.pem");
    /* the installed vehicle file path is substituted by make install; here the tree's */
    snprintf(c.vehicle_file, sizeof c.vehicle_file, "%s/src/control/params/minibaja.ini", cwd);
    /* outside systemd: refused, naming the key, the credential and the variable */
    unsetenv("CREDENTIALS_DIRECTORY");
    assert_int_not_equal(dbw_gw_create(&g, &c, &e), DBW_OK);
    assert_non_null(
        strstr(e.msg, "[dds] identity_ca = cred:ca.pem: $CREDENTIALS_DIRECTORY is not set"));
    assert_null(strstr(e.msg, "security = false"));
    /* an empty credentials directory: the missing file is named */
    setenv("CREDENTIALS_DIRECTORY", dir, 1);
    assert_int_not_equal(dbw_gw_create(&g, &c, &e), DBW_OK);
    char want[256];
    snprintf(want, sizeof want,
             "[dds] identity_ca = cred:ca.pem -> %s/ca.pem: No such file or directory", dir);
    assert_non_null(strstr(e.msg, want));
    unsetenv("CREDENTIALS_DIRECTORY");
    /* security off: the credential names are not needed */
    c.dds_security = false;
    assert_status_err(dbw_gw_create(&g, &c, &e), DBW_OK, &e);
    dbw_gw_destroy(g);
    c.dds_security = true;
    c.dds_enabled = false;
    assert_status_err(dbw_gw_create(&g, &c, &e), DBW_OK, &e);
    dbw_gw_destroy(g);
}

static void credential_names_resolve_in_the_credentials_directory(void **state)
{
    (void)state;
    struct dbw_gw_config c;
    struct dbw_error e;
    char out[64];
    memset(&c, 0, sizeof c);
    snprintf(c.dir, sizeof c.dir, "/etc/dbw");
    /* cred:NAME -> $CREDENTIALS_DIRECTORY/NAME */
    assert_int_equal(dbw_gw_config_resolve_cred(&c, "identity_ca", "cred:ca.pem",
                                                "/run/credentials/x.service", out, sizeof out, &e),
                     DBW_OK);
    assert_string_equal(out, "/run/credentials/x.service/ca.pem");
    /* other values: relative to the config's directory, absolute as they are */
    assert_int_equal(
        dbw_gw_config_resolve_cred(&c, "identity_ca", "dds/ca.pem", "/run/c", out, sizeof out, &e),
        DBW_OK);
    assert_string_equal(out, "/etc/dbw/dds/ca.pem");
    assert_status_err(
        dbw_gw_config_resolve_cred(&c, "identity_ca", "/k/ca.pem", NULL, out, sizeof out, &e),
        DBW_OK, &e);
    assert_string_equal(out, "/k/ca.pem");
    /* refused, naming the key and the value */
    assert_int_equal(
        dbw_gw_config_resolve_cred(&c, "governance", "cred:g.p7s", NULL, out, sizeof out, &e),
        DBW_E_RANGE);
    assert_non_null(
        strstr(e.msg, "[dds] governance = cred:g.p7s: $CREDENTIALS_DIRECTORY is not set"));
    assert_string_equal(out, "");
    assert_int_equal(
        dbw_gw_config_resolve_cred(&c, "governance", "cred:g.p7s", "", out, sizeof out, &e),
        DBW_E_RANGE);
    assert_int_equal(
        dbw_gw_config_resolve_cred(&c, "governance", "cred:g.p7s", "run/c", out, sizeof out, &e),
        DBW_E_RANGE);
    assert_non_null(strstr(e.msg, "not an absolute path"));
    assert_int_equal(
        dbw_gw_config_resolve_cred(&c, "permissions", "cred:", "/run/c", out, sizeof out, &e),
        DBW_E_RANGE);
    assert_non_null(strstr(e.msg, "[dds] permissions = cred:: a credential name is one file name"));
    assert_int_equal(dbw_gw_config_resolve_cred(&c, "permissions", "cred:a/b.p7s", "/run/c", out,
                                                sizeof out, &e),
                     DBW_E_RANGE);
    /* too long for the buffer: refused, not cut */
    assert_int_equal(dbw_gw_config_resolve_cred(&c, "private_key", "cred:key.pem",
                                                "/run/credentials/a-long-unit-name", out, 40, &e),
                     DBW_E_RANGE);
    assert_non_null(strstr(e.msg, "longer than 39 bytes"));
    assert_string_equal(out, "");
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(minimal_config_loads_with_defaults),
        cmocka_unit_test(bad_files_are_refused_with_file_line_reason),
        cmocka_unit_test(old_flattened_control_keys_are_refused),
        cmocka_unit_test(each_controller_builds_the_daemon),
        cmocka_unit_test(missing_required_key_and_file),
        cmocka_unit_test(set_overrides_and_rejects),
        cmocka_unit_test(create_refuses_bad_vehicle_path_and_period),
        cmocka_unit_test(shipped_configs_load),
        cmocka_unit_test(credential_names_resolve_in_the_credentials_directory),
    };
    return cmocka_run_group_tests(tests, setup, teardown);
}
