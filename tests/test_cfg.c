/* test_cfg.c: the INI key tables (dbw_cfg) and the vehicle file (dbw_cfg_vehicle). */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include <cmocka.h>
#include "dbw_test_tmpdir.h"

#include "dbw_test_assert.h"

#include "config/dbw_cfg.h"
#include "config/dbw_cfg_vehicle.h"
#include "control/ctl.h"

#define VEHICLE_FILE "src/control/params/minibaja.ini"

/* ---- a test schema with every type ------------------------------------------ */

struct tcfg {
    double gain;
    int count;
    bool enabled;
    char iface[16];
    int mode;
    double period_s;
    double lo_m;
    double hi_m;
};

static const struct dbw_cfg_enum_name mode_names[] = {{"lgpc", 1}, {"esspc", 2}, {NULL, 0}};

static const struct dbw_cfg_key tkeys[] = {
    DBW_CFG_KEY_DOUBLE(struct tcfg, gain, "ctl", "gain", 0.0, 10.0, "1.5", "gain, -"),
    DBW_CFG_KEY_INT(struct tcfg, count, "ctl", "count", 1, 100, "10", "count"),
    DBW_CFG_KEY_BOOL(struct tcfg, enabled, "ctl", "enabled", "false", "on/off"),
    DBW_CFG_KEY_STRING(struct tcfg, iface, "can", "iface", 1, "vcan0", "CAN interface"),
    DBW_CFG_KEY_ENUM(struct tcfg, mode, "ctl", "mode", mode_names, "lgpc", "controller"),
    DBW_CFG_KEY_DOUBLE(struct tcfg, period_s, "sched", "period_s", 0.001, 1.0, NULL, "period, s"),
    DBW_CFG_KEY_DOUBLE(struct tcfg, lo_m, "sched", "lo_m", -100, 100, "0", "lower, m"),
    DBW_CFG_KEY_DOUBLE(struct tcfg, hi_m, "sched", "hi_m", -100, 100, "1", "upper, m"),
};

static dbw_status_t tcheck(const void *p, struct dbw_error *err)
{
    const struct tcfg *c = p;
    if (!(c->lo_m < c->hi_m))
        return dbw_error_set(err, DBW_E_RANGE, "lo_m = %g must be < hi_m = %g", c->lo_m, c->hi_m);
    return DBW_OK;
}

static const struct dbw_cfg_schema tschema = {
    "test file", tkeys, sizeof tkeys / sizeof tkeys[0], sizeof(struct tcfg), tcheck,
};

static char tmpdir[64];
static int file_no;

static int setup(void **state)
{
    (void)state;
    return dbw_test_tmpdir_make(tmpdir, sizeof tmpdir, "test_cfg");
}

static int teardown(void **state)
{
    (void)state;
    return dbw_test_tmpdir_remove(tmpdir);
}

/* Write text to a fresh file; returns its path (static buffer per call). */
static const char *write_file(const char *text)
{
    static char path[8][128];
    char *p = path[file_no % 8];
    snprintf(p, 128, "%s/f%d.ini", tmpdir, file_no++);
    FILE *f = fopen(p, "w");
    assert_non_null(f);
    fputs(text, f);
    fclose(f);
    return p;
}

static void fill_pattern(struct tcfg *c)
{
    memset(c, 0xA5, sizeof *c);
}

static const char *good_text = "; a comment\n"
                               "[ctl]\n"
                               "gain = 2.25   ; inline comment\n"
                               "count = 32\n"
                               "enabled = Yes\n"
                               "mode = esspc\n"
                               "\n"
                               "[can]\n"
                               "iface = can1\n"
                               "[sched]\n"
                               "  period_s = 0.05\n"
                               "lo_m = -2\n";

static void valid_file_loads_with_defaults(void **state)
{
    (void)state;
    struct tcfg c;
    fill_pattern(&c);
    struct dbw_error e = {DBW_OK, ""};
    const char *path = write_file(good_text);
    assert_status_err(dbw_cfg_load(path, &tschema, &c, &e), DBW_OK, &e);
    assert_true(c.gain == 2.25);
    assert_int_equal(c.count, 32);
    assert_true(c.enabled);
    assert_int_equal(c.mode, 2);
    assert_string_equal(c.iface, "can1");
    assert_true(c.period_s == 0.05);
    assert_true(c.lo_m == -2.0);
    assert_true(c.hi_m == 1.0); /* default */
}

/* Load text and expect status st and exactly the message want (with the file
 * name substituted for %s); the struct must be unchanged. */
static void expect_error(const char *text, dbw_status_t st, const char *want_fmt)
{
    struct tcfg c, before;
    fill_pattern(&c);
    before = c;
    struct dbw_error e = {DBW_OK, ""};
    const char *path = write_file(text);
    dbw_status_t got = dbw_cfg_load(path, &tschema, &c, &e);
    char want[300];
    snprintf(want, sizeof want, want_fmt, path);
    if (got != st || strcmp(e.msg, want))
        fail_msg("for:\n%s\ngot %s '%s'\nwant %s '%s'", text, dbw_status_name(got), e.msg,
                 dbw_status_name(st), want);
    assert_memory_equal(&c, &before, sizeof c);
}

static void each_error_names_file_line_and_reason(void **state)
{
    (void)state;
    expect_error("[sched]\nperiod_s = 0.1\n[bogus]\nx = 1\n", DBW_E_PARSE,
                 "%s:3: [bogus]: unknown section");
    expect_error("[sched]\nperiod_s = 0.1\n[empty]\n", DBW_E_PARSE,
                 "%s:3: [empty]: unknown section");
    expect_error("[sched]\nperiod_s = 0.1\n[ctl]\ngian = 1\n", DBW_E_PARSE,
                 "%s:4: [ctl] gian: unknown key");
    expect_error("[sched]\nperiod_s = 0.1\n[ctl]\ngain = 1\ngain = 2\n", DBW_E_PARSE,
                 "%s:5: [ctl] gain: duplicate key (first set at line 4)");
    expect_error("[ctl]\ngain = 1\n", DBW_E_PARSE, "%s: [sched] period_s: missing");
    expect_error("[sched]\nperiod_s = 0.1x\n", DBW_E_PARSE,
                 "%s:2: [sched] period_s: '0.1x' is not a number");
    expect_error("[sched]\nperiod_s = nan\n", DBW_E_PARSE,
                 "%s:2: [sched] period_s: 'nan' is not a finite number");
    expect_error("[sched]\nperiod_s = 0.1\nlo_m = -inf\n", DBW_E_PARSE,
                 "%s:3: [sched] lo_m: '-inf' is not a finite number");
    expect_error("[sched]\nperiod_s =\n", DBW_E_PARSE,
                 "%s:2: [sched] period_s: empty value (expected a number)");
    expect_error("[sched]\nperiod_s = 1e999\n", DBW_E_PARSE,
                 "%s:2: [sched] period_s: '1e999' is not a finite number");
    expect_error("[sched]\nperiod_s = 2\n", DBW_E_RANGE,
                 "%s:2: [sched] period_s: 2 out of range [0.001, 1]");
    expect_error("[sched]\nperiod_s = 0.1\n[ctl]\ncount = 101\n", DBW_E_RANGE,
                 "%s:4: [ctl] count: 101 out of range [1, 100]");
    expect_error("[sched]\nperiod_s = 0.1\n[ctl]\ncount = 1.5\n", DBW_E_PARSE,
                 "%s:4: [ctl] count: '1.5' is not an integer");
    expect_error("[sched]\nperiod_s = 0.1\n[ctl]\nenabled = maybe\n", DBW_E_PARSE,
                 "%s:4: [ctl] enabled: 'maybe' is not a bool (true/false, yes/no, on/off, 1/0)");
    expect_error("[sched]\nperiod_s = 0.1\n[ctl]\nmode = pid\n", DBW_E_PARSE,
                 "%s:4: [ctl] mode: 'pid' is not one of: lgpc, esspc");
    expect_error("[sched]\nperiod_s = 0.1\n[can]\niface = abcdefghijklmnopq\n", DBW_E_RANGE,
                 "%s:4: [can] iface: value of 17 characters too long (max 15)");
    /* (+1 more: the key outside the section leaves [sched] period_s missing) */
    expect_error("period_s = 0.1\n", DBW_E_PARSE,
                 "%s:1: period_s: key outside any [section] (+1 more)");
    expect_error("[sched]\nperiod_s = 0.1\njunk line\n", DBW_E_PARSE,
                 "%s:3: syntax error (expected [section] or key = value)");
    expect_error("[sched]\nperiod_s = 0.1\nlo_m = 1\n  2\n", DBW_E_PARSE,
                 "%s:4: [sched] lo_m: continuation lines are not supported");
    /* the whole-struct check runs last and names the file */
    expect_error("[sched]\nperiod_s = 0.1\nlo_m = 5\nhi_m = 4\n", DBW_E_RANGE,
                 "%s: lo_m = 5 must be < hi_m = 4");
    /* the first error is reported, the others counted */
    expect_error("[sched]\nperiod_s = 7\n[ctl]\nfoo = 1\n", DBW_E_RANGE,
                 "%s:2: [sched] period_s: 7 out of range [0.001, 1] (+1 more)");
    /* a line longer than the parser's buffer */
    char longline[600];
    snprintf(longline, sizeof longline, "[sched]\nperiod_s = 0.1\n[can]\niface = %0500d\n", 7);
    struct tcfg c;
    fill_pattern(&c);
    struct dbw_error e;
    assert_status_err(dbw_cfg_load(write_file(longline), &tschema, &c, &e), DBW_E_PARSE, &e);
    assert_non_null(strstr(e.msg, ":4: line longer than"));
    /* a long comment line is fine, and the line count stays right */
    char longcomment[700];
    snprintf(longcomment, sizeof longcomment, "; %0500d\n[sched]\nperiod_s = 0.1\nlo_m = x\n", 7);
    assert_status_err(dbw_cfg_load(write_file(longcomment), &tschema, &c, &e), DBW_E_PARSE, &e);
    assert_non_null(strstr(e.msg, ":4: [sched] lo_m: 'x' is not a number"));
}

/* Numbers are decimal: hex integers, hex floats, inf and nan are refused
 * naming key and value (strtod/strtol alone read 0x10 as 16); the decimal
 * forms around them still load. */
static void numbers_are_decimal_only(void **state)
{
    (void)state;
    expect_error("[sched]\nperiod_s = 0.1\n[ctl]\ngain = 0x10\n", DBW_E_PARSE,
                 "%s:4: [ctl] gain: '0x10' is not a decimal number");
    expect_error("[sched]\nperiod_s = 0.1\n[ctl]\ngain = 0x1p2\n", DBW_E_PARSE,
                 "%s:4: [ctl] gain: '0x1p2' is not a decimal number");
    expect_error("[sched]\nperiod_s = 0.1\n[ctl]\ngain = -0X1\n", DBW_E_PARSE,
                 "%s:4: [ctl] gain: '-0X1' is not a decimal number");
    expect_error("[sched]\nperiod_s = 0.1\n[ctl]\ngain = infinity\n", DBW_E_PARSE,
                 "%s:4: [ctl] gain: 'infinity' is not a finite number");
    expect_error("[sched]\nperiod_s = 0.1\n[ctl]\ncount = 0x10\n", DBW_E_PARSE,
                 "%s:4: [ctl] count: '0x10' is not a decimal integer");
    expect_error("[sched]\nperiod_s = 0.1\n[ctl]\ncount = 1e1\n", DBW_E_PARSE,
                 "%s:4: [ctl] count: '1e1' is not an integer");
    expect_error("[sched]\nperiod_s = .\n", DBW_E_PARSE,
                 "%s:2: [sched] period_s: '.' is not a number");
    expect_error("[sched]\nperiod_s = 1e\n", DBW_E_PARSE,
                 "%s:2: [sched] period_s: '1e' is not a number");
    const char *ok = "[sched]\nperiod_s = 5e-2\nlo_m = -.5\nhi_m = +2.\n[ctl]\ncount = +07\n"
                     "gain = 1E-400\n";
    struct tcfg c;
    fill_pattern(&c);
    struct dbw_error e = {DBW_OK, ""};
    assert_status_err(dbw_cfg_load(write_file(ok), &tschema, &c, &e), DBW_OK, &e);
    assert_true(c.period_s == 0.05 && c.lo_m == -0.5 && c.hi_m == 2.0);
    assert_int_equal(c.count, 7);
    assert_true(c.gain == 0.0); /* below the smallest double: rounds as strtod does */
    double v = -1;
    assert_true(dbw_cfg_decimal("12.5e1", &v) && v == 125.0);
    assert_false(dbw_cfg_decimal(" 1", &v));
    assert_false(dbw_cfg_decimal("1 ", &v));
    assert_false(dbw_cfg_decimal("", &v));
    assert_false(dbw_cfg_decimal("nan", &v));
    assert_false(dbw_cfg_decimal("1e400", &v));
    assert_false(dbw_cfg_decimal("1.2.3", &v));
    assert_false(dbw_cfg_decimal("+", &v));
}

/* A CAN identifier is hex (the DBC's notation); decimal is refused. */
struct idcfg {
    int id;
};
static const struct dbw_cfg_key idkeys[] = {
    DBW_CFG_KEY_CAN_ID(struct idcfg, id, "flood", "id", 0, 0x7FF, "0x7FF", "frame ID"),
};
static const struct dbw_cfg_schema idschema = {"id file", idkeys, 1, sizeof(struct idcfg), NULL};

static void can_ids_are_hex(void **state)
{
    (void)state;
    struct idcfg c = {0};
    struct dbw_error e = {DBW_OK, ""};
    assert_status_err(dbw_cfg_load(write_file("[flood]\nid = 0x050\n"), &idschema, &c, &e), DBW_OK,
                      &e);
    assert_int_equal(c.id, 0x50);
    assert_status_err(dbw_cfg_load(write_file("[flood]\nid = 80\n"), &idschema, &c, &e),
                      DBW_E_PARSE, &e);
    assert_non_null(strstr(e.msg, "[flood] id: '80' is not a CAN ID in hex (0x050)"));
    assert_status_err(dbw_cfg_load(write_file("[flood]\nid = 0x800\n"), &idschema, &c, &e),
                      DBW_E_RANGE, &e);
    assert_non_null(strstr(e.msg, "0x800 out of range [0x000, 0x7FF]"));
    assert_status_err(dbw_cfg_load(write_file("[flood]\nid = 0x\n"), &idschema, &c, &e),
                      DBW_E_PARSE, &e);
    assert_int_equal(c.id, 0x50);
}

/* fopen opens a directory and its reads fail: named as a directory, not as
 * "FILE:0: read error". */
static void directory_is_reported_as_such(void **state)
{
    (void)state;
    struct tcfg c, before;
    fill_pattern(&c);
    before = c;
    struct dbw_error e = {DBW_OK, ""};
    assert_status_err(dbw_cfg_load(tmpdir, &tschema, &c, &e), DBW_E_IO, &e);
    char want[200];
    snprintf(want, sizeof want, "%s: is a directory, not a test file", tmpdir);
    assert_string_equal(e.msg, want);
    assert_memory_equal(&c, &before, sizeof c);
}

static void missing_file_is_io_error(void **state)
{
    (void)state;
    struct tcfg c;
    struct dbw_error e;
    assert_status_err(dbw_cfg_load("/nonexistent/x.ini", &tschema, &c, &e), DBW_E_IO, &e);
    assert_non_null(strstr(e.msg, "/nonexistent/x.ini: cannot open test file"));
}

static void set_override_and_rejections(void **state)
{
    (void)state;
    struct tcfg c;
    fill_pattern(&c);
    struct dbw_error e = {DBW_OK, ""};
    assert_status_err(dbw_cfg_load(write_file(good_text), &tschema, &c, &e), DBW_OK, &e);
    assert_status_err(dbw_cfg_apply_set("ctl.gain=7.5", &tschema, &c, &e), DBW_OK, &e);
    assert_true(c.gain == 7.5);
    assert_status_err(dbw_cfg_apply_set(" can.iface = vcan3 ", &tschema, &c, &e), DBW_OK, &e);
    assert_string_equal(c.iface, "vcan3");
    assert_status_err(dbw_cfg_apply_set("ctl.mode=lgpc", &tschema, &c, &e), DBW_OK, &e);
    assert_int_equal(c.mode, 1);

    struct tcfg before = c;
    static const struct {
        const char *arg;
        dbw_status_t st;
        const char *msg;
    } bad[] = {
        {"ctl.gain=11", DBW_E_RANGE, "--set ctl.gain: 11 out of range [0, 10]"},
        {"ctl.gain=abc", DBW_E_PARSE, "--set ctl.gain: 'abc' is not a number"},
        {"ctl.gian=1", DBW_E_PARSE, "--set ctl.gian: unknown key"},
        {"foo.gain=1", DBW_E_PARSE, "--set foo.gain: unknown section"},
        {"ctl.gain", DBW_E_PARSE, "--set ctl.gain: expected section.key=value"},
        {"gain=1", DBW_E_PARSE, "--set gain: expected section.key=value"},
        {"sched.lo_m=3", DBW_E_RANGE, "--set sched.lo_m: lo_m = 3 must be < hi_m = 1"},
    };
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++) {
        dbw_status_t st = dbw_cfg_apply_set(bad[i].arg, &tschema, &c, &e);
        if (st != bad[i].st || strcmp(e.msg, bad[i].msg))
            fail_msg("--set %s: got %s '%s', want '%s'", bad[i].arg, dbw_status_name(st), e.msg,
                     bad[i].msg);
        assert_memory_equal(&c, &before, sizeof c);
    }
}

static void dump_reads_back_identically(void **state)
{
    (void)state;
    struct tcfg c, d;
    fill_pattern(&c);
    struct dbw_error e = {DBW_OK, ""};
    assert_status_err(dbw_cfg_load(write_file(good_text), &tschema, &c, &e), DBW_OK, &e);
    assert_status_err(dbw_cfg_apply_set("ctl.gain=0.1", &tschema, &c, &e), DBW_OK, &e);
    char path[128];
    snprintf(path, sizeof path, "%s/dump.ini", tmpdir);
    FILE *f = fopen(path, "w");
    assert_non_null(f);
    assert_status(dbw_cfg_dump(f, &tschema, &c), DBW_OK);
    fclose(f);
    memset(&d, 0, sizeof d);
    if (dbw_cfg_load(path, &tschema, &d, &e) != DBW_OK)
        fail_msg("%s", e.msg);
    assert_true(d.gain == c.gain && d.count == c.count && d.enabled == c.enabled &&
                d.mode == c.mode && d.period_s == c.period_s && d.lo_m == c.lo_m &&
                d.hi_m == c.hi_m);
    assert_string_equal(d.iface, c.iface);
    /* shortest exact text for doubles */
    f = fopen(path, "r");
    char buf[2048];
    size_t n = fread(buf, 1, sizeof buf - 1, f);
    fclose(f);
    buf[n] = 0;
    assert_non_null(strstr(buf, "gain = 0.1 ; gain, -\n"));
    assert_non_null(strstr(buf, "[can]\niface = can1"));
}

static void bad_schema_is_internal_error(void **state)
{
    (void)state;
    static const struct dbw_cfg_key k[] = {
        DBW_CFG_KEY_DOUBLE(struct tcfg, gain, "ctl", "gain", 0.0, 1.0, "2", "default out of range"),
    };
    const struct dbw_cfg_schema s = {"x", k, 1, sizeof(struct tcfg), NULL};
    struct dbw_error e;
    assert_status_err(dbw_cfg_schema_check(&s, &e), DBW_E_INTERNAL, &e);
    assert_non_null(strstr(e.msg, "[ctl] gain: default"));
    static const struct dbw_cfg_key k2[] = {
        {"ctl", "gain", DBW_CFG_INT, 0, 1, NULL, offsetof(struct tcfg, gain), sizeof(double), NULL,
         "int into a double field"},
    };
    const struct dbw_cfg_schema s2 = {"x", k2, 1, sizeof(struct tcfg), NULL};
    assert_status_err(dbw_cfg_schema_check(&s2, &e), DBW_E_INTERNAL, &e);
    assert_status_err(dbw_cfg_schema_check(&tschema, &e), DBW_OK, &e);
}

/* ---- the vehicle file ----------------------------------------------------------- */

static void shipped_vehicle_file_loads(void **state)
{
    (void)state;
    struct ctl_vehicle_params v;
    memset(&v, 0, sizeof v);
    struct dbw_error e = {DBW_OK, ""};
    if (dbw_cfg_vehicle_load(VEHICLE_FILE, &v, &e) != DBW_OK)
        fail_msg("%s", e.msg);
    assert_true(v.mass_kg > 0 && v.cg_to_front_m > 0 && v.cornering_rear_n_rad > 0);
    assert_status_err(ctl_vehicle_validate(&v, &e), DBW_OK, &e);
    /* the table covers every field of the struct (all doubles) */
    const struct dbw_cfg_schema *s = dbw_cfg_vehicle_schema();
    assert_int_equal(s->n_keys * sizeof(double), sizeof(struct ctl_vehicle_params));
    assert_status_err(dbw_cfg_schema_check(s, &e), DBW_OK, &e);
    for (size_t i = 0; i < s->n_keys; i++)
        assert_null(s->keys[i].def); /* every vehicle key is required */
}

/* Copy the shipped file with one line replaced (or appended) and load it. */
static dbw_status_t load_modified_vehicle(const char *key, const char *newline,
                                          struct ctl_vehicle_params *v, struct dbw_error *e,
                                          char *path, size_t plen)
{
    FILE *in = fopen(VEHICLE_FILE, "r");
    assert_non_null(in);
    snprintf(path, plen, "%s/vehicle%d.ini", tmpdir, file_no++);
    FILE *out = fopen(path, "w");
    assert_non_null(out);
    char line[512];
    while (fgets(line, sizeof line, in)) {
        if (!strncmp(line, key, strlen(key)) && line[strlen(key)] == ' ')
            fputs(newline, out);
        else
            fputs(line, out);
    }
    fclose(in);
    fclose(out);
    return dbw_cfg_vehicle_load(path, v, e);
}

static void bad_vehicle_files_rejected_unchanged(void **state)
{
    (void)state;
    struct ctl_vehicle_params v, before;
    memset(&v, 0x5A, sizeof v);
    before = v;
    struct dbw_error e;
    char path[128], want[300];

    /* a unit slip (grams) is out of the key's range: file:line */
    assert_int_equal(
        load_modified_vehicle("mass_kg", "mass_kg = 250000 ; grams?\n", &v, &e, path, sizeof path),
        DBW_E_RANGE);
    assert_non_null(strstr(e.msg, "[mass] mass_kg: 250000 out of range [1, 100000]"));
    snprintf(want, sizeof want, "%s:", path);
    assert_true(!strncmp(e.msg, want, strlen(want)));
    assert_memory_equal(&v, &before, sizeof v);

    /* a key removed: missing */
    assert_int_equal(load_modified_vehicle("tire_mu", "\n", &v, &e, path, sizeof path),
                     DBW_E_PARSE);
    snprintf(want, sizeof want, "%s: [tires] tire_mu: missing", path);
    assert_string_equal(e.msg, want);
    assert_memory_equal(&v, &before, sizeof v);

    /* physically inconsistent (ctl_vehicle_validate): rolling >= drive force */
    assert_int_equal(load_modified_vehicle("rolling_resist_n", "rolling_resist_n = 900\n", &v, &e,
                                           path, sizeof path),
                     DBW_E_RANGE);
    assert_non_null(strstr(e.msg, "rolling_resist_n = 900 must be < drive_force_max_n"));
    assert_memory_equal(&v, &before, sizeof v);

    /* --set on the vehicle schema runs the validator too */
    struct ctl_vehicle_params ok;
    assert_status_err(dbw_cfg_vehicle_load(VEHICLE_FILE, &ok, &e), DBW_OK, &e);
    struct ctl_vehicle_params ok_before = ok;
    assert_int_equal(
        dbw_cfg_apply_set("geometry.kin_length_m=50", dbw_cfg_vehicle_schema(), &ok, &e),
        DBW_E_RANGE);
    assert_non_null(strstr(e.msg, "--set geometry.kin_length_m: kin_length_m = 50"));
    assert_memory_equal(&ok, &ok_before, sizeof ok);
    assert_int_equal(dbw_cfg_apply_set("tires.tire_mu=0.5", dbw_cfg_vehicle_schema(), &ok, &e),
                     DBW_OK);
    assert_true(ok.tire_mu == 0.5);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(valid_file_loads_with_defaults),
        cmocka_unit_test(each_error_names_file_line_and_reason),
        cmocka_unit_test(missing_file_is_io_error),
        cmocka_unit_test(numbers_are_decimal_only),
        cmocka_unit_test(can_ids_are_hex),
        cmocka_unit_test(directory_is_reported_as_such),
        cmocka_unit_test(set_override_and_rejections),
        cmocka_unit_test(dump_reads_back_identically),
        cmocka_unit_test(bad_schema_is_internal_error),
        cmocka_unit_test(shipped_vehicle_file_loads),
        cmocka_unit_test(bad_vehicle_files_rejected_unchanged),
    };
    return cmocka_run_group_tests(tests, setup, teardown);
}
