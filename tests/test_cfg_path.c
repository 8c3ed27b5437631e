/* test_cfg_path.c: the one path parser and path builder (src/config/dbw_cfg_path.h):
 * the CSV syntax, the decimal number rule, the rules of every path and the
 * bounds (length, points, samples) checked before anything is allocated, and
 * J3's allocation-free reload (a file into the caller's buffer, rebuilt into
 * a path of fixed capacity). */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <math.h>
#include <unistd.h>

#include <cmocka.h>
#include "dbw_test_tmpdir.h"

#include "dbw_test_assert.h"

#include "config/dbw_cfg_path.h"
#include "ctl_alloc_count.h"

static char tmpdir[64];
static int file_no;

static int setup(void **state)
{
    (void)state;
    return dbw_test_tmpdir_make(tmpdir, sizeof tmpdir, "test_cfg_path");
}

static int teardown(void **state)
{
    (void)state;
    return dbw_test_tmpdir_remove(tmpdir);
}

/* Write len bytes of text to a fresh file; returns its path (8 rotating buffers). */
static const char *write_bytes(const char *text, size_t len)
{
    static char path[8][128];
    char *p = path[file_no % 8];
    snprintf(p, 128, "%s/p%d.csv", tmpdir, file_no++);
    FILE *f = fopen(p, "wb");
    assert_non_null(f);
    assert_int_equal(fwrite(text, 1, len, f), len);
    assert_int_equal(fclose(f), 0);
    return p;
}

static const char *write_text(const char *text)
{
    return write_bytes(text, strlen(text));
}

static struct ctl_waypoint wp[DBW_CFG_PATH_POINTS_MAX + 8];

static void header_comments_blanks_and_speed_parse(void **state)
{
    (void)state;
    size_t n = 99;
    int hs = -1;
    struct dbw_error e;
    const char *t = "x,y,speed\n# comment\n0,0,1\n\n1.5, 2 ,0.8\r\n  3,4,0\n";
    assert_status_err(dbw_cfg_path_parse(t, "a.csv", wp, 8, &n, &hs, &e), DBW_OK, &e);
    assert_int_equal(n, 3);
    assert_int_equal(hs, 1);
    assert_true(wp[1].x_m == 1.5 && wp[1].y_m == 2.0 && wp[1].speed_m_s == 0.8);
    assert_status_err(dbw_cfg_path_parse("1,2\n3,4", "b.csv", wp, 8, &n, &hs, &e), DBW_OK, &e);
    assert_int_equal(n, 2);
    assert_int_equal(hs, 0);
    assert_true(wp[1].y_m == 4.0);
}

/* The probe: 2 points 99,999 m apart. Every way in refuses it naming
 * the limit: the parser (text and file), the check of waypoints and the
 * builder, which allocates nothing for it. */
static void the_99999_m_path_is_refused_naming_the_limit(void **state)
{
    (void)state;
    size_t n = 7;
    int hs;
    struct dbw_error e;
    assert_int_equal(dbw_cfg_path_parse("0,0\n99999,0\n", "p.csv", wp, 8, &n, &hs, &e),
                     DBW_E_RANGE);
    assert_string_equal(e.msg, "p.csv: path is 99999 m long: the limit is 1000 m");
    assert_int_equal(n, 0);
    const char *f = write_text("x,y\n0,0\n99999,0\n");
    assert_status_err(dbw_cfg_path_load(f, wp, 8, &n, &hs, &e), DBW_E_RANGE, &e);
    assert_non_null(strstr(e.msg, ": path is 99999 m long: the limit is 1000 m"));
    struct ctl_waypoint two[2] = {{0, 0, 0}, {99999, 0, 0}};
    assert_status_err(dbw_cfg_path_check(two, 2, 0, &e), DBW_E_RANGE, &e);
    assert_string_equal(e.msg, "path: path is 99999 m long: the limit is 1000 m");
    struct ctl_path *p = (struct ctl_path *)&e; /* set to NULL on failure */
    size_t a0 = ctl_alloc_count();
    assert_status_err(dbw_cfg_path_build(two, 2, 0, &p, &e), DBW_E_RANGE, &e);
    assert_int_equal(ctl_alloc_count() - a0, 0);
    assert_null(p);
    assert_string_equal(e.msg, "path: path is 99999 m long: the limit is 1000 m");
}

/* The limit itself builds; the length is along the waypoints, so a path
 * that folds back on itself counts every metre. */
static void the_length_limit_is_inclusive_and_along_the_points(void **state)
{
    (void)state;
    struct dbw_error e;
    struct ctl_waypoint two[2] = {{0, 0, 0}, {DBW_CFG_PATH_LENGTH_MAX_M, 0, 0}};
    struct ctl_path *p = NULL;
    assert_status_err(dbw_cfg_path_build(two, 2, 0, &p, &e), DBW_OK, &e);
    assert_near_lt(ctl_path_length_m(p), DBW_CFG_PATH_LENGTH_MAX_M, 1e-6);
    ctl_path_destroy(p);
    struct ctl_waypoint over[2] = {{0, 0, 0}, {1000.25, 0, 0}};
    assert_status_err(dbw_cfg_path_check(over, 2, 0, &e), DBW_E_RANGE, &e);
    assert_string_equal(e.msg, "path: path is 1000.25 m long: the limit is 1000 m");
    /* 0 -> 300 -> 0 -> 300 -> 0: 1200 m inside a 300 m box */
    struct ctl_waypoint fold[5] = {{0, 0, 0}, {300, 0, 0}, {0, 1, 0}, {300, 2, 0}, {0, 3, 0}};
    assert_status_err(dbw_cfg_path_check(fold, 5, 0, &e), DBW_E_RANGE, &e);
    assert_non_null(strstr(e.msg, "path is 1200 m long: the limit is 1000 m"));
}

static void more_points_than_the_limit_are_refused(void **state)
{
    (void)state;
    struct dbw_error e;
    size_t n = DBW_CFG_PATH_POINTS_MAX + 1;
    for (size_t i = 0; i < n; i++)
        wp[i] = (struct ctl_waypoint){0.1 * (double)i, 0, 0};
    assert_status_err(dbw_cfg_path_check(wp, n - 1, 0, &e), DBW_OK, &e);
    assert_status_err(dbw_cfg_path_check(wp, n, 0, &e), DBW_E_RANGE, &e);
    assert_string_equal(e.msg, "path point 4096: more than 4096 points (the limit)");
    /* the same through the parser with room for more */
    size_t len = 0, cap = 20 * n;
    char *text = malloc(cap);
    assert_non_null(text);
    for (size_t i = 0; i < n; i++)
        len += (size_t)snprintf(text + len, cap - len, "%.1f,0\n", 0.1 * (double)i);
    size_t got;
    int hs;
    assert_status_err(dbw_cfg_path_parse(text, "big.csv", wp, n + 4, &got, &hs, &e), DBW_E_RANGE,
                      &e);
    assert_string_equal(e.msg, "big.csv:4097: more than 4096 points (the limit)");
    free(text);
}

/* The sample count is ctl_path_create's: 1 + ceil(chord / 0.05 m) per
 * segment. The builder's own limit is checked before ctl allocates. */
static void the_sample_count_is_bounded_before_allocation(void **state)
{
    (void)state;
    struct dbw_error e;
    struct dbw_cfg_path_acc a;
    dbw_cfg_path_begin(&a);
    assert_status_err(dbw_cfg_path_add(&a, 0, 0, 0, 0, &e), DBW_OK, &e);
    assert_status_err(dbw_cfg_path_add(&a, 10, 0, 0, 0, &e), DBW_OK, &e);
    assert_status_err(dbw_cfg_path_add(&a, 10, 0.01, 0, 0, &e), DBW_OK, &e); /* 1 cm: 1 sample */
    assert_true(a.samples == 1.0 + 200.0 + 1.0);
    assert_near_lt(a.t_m, 10.01, 1e-12);
    assert_status_err(dbw_cfg_path_end(&a, &e), DBW_OK, &e);
    /* ctl_path_create at a finer step: 1000 m at 0.01 m is 100001 samples */
    struct ctl_waypoint two[2] = {{0, 0, 0}, {1000, 0, 0}};
    struct ctl_path_config pc;
    ctl_path_config_default(&pc);
    pc.ds_m = 0.01;
    struct ctl_path *p = NULL;
    size_t a0 = ctl_alloc_count();
    assert_status_err(ctl_path_create(two, 2, 0, &pc, &p, &e), DBW_E_RANGE, &e);
    assert_int_equal(ctl_alloc_count() - a0, 0);
    assert_null(p);
    assert_string_equal(e.msg, "path resamples to 100001 samples: the limit is 25000");
    /* at the default step the longest path is within the sample limit */
    assert_true(DBW_CFG_PATH_LENGTH_MAX_M / 0.05 + DBW_CFG_PATH_POINTS_MAX <= CTL_PATH_SAMPLES_MAX);
}

/* Numbers are decimal, as in the INI files: the messages name field and value. */
static void numbers_are_decimal_only(void **state)
{
    (void)state;
    size_t n;
    int hs;
    struct dbw_error e;
    static const struct {
        const char *text, *want;
    } bad[] = {
        {"0,0\n0x10,0\n", "p.csv:2: x '0x10' is not a decimal number"},
        {"0,0\n1,0x1p4\n", "p.csv:2: y '0x1p4' is not a decimal number"},
        {"0,0\n1,nan\n", "p.csv:2: y 'nan' is not a finite number"},
        {"0,0\n1,-inf\n", "p.csv:2: y '-inf' is not a finite number"},
        {"0,0\n1e400,0\n", "p.csv:2: x '1e400' is not a finite number"},
        {"0,0,1\n1,0,inf\n", "p.csv:2: speed 'inf' is not a finite number"},
        {"0,0\n1,2,3,4\n", "p.csv:2: too many fields"},
        {"0,0\n1,\n", "p.csv:2: y '' is not a number (empty)"},
    };
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++) {
        if (dbw_cfg_path_parse(bad[i].text, "p.csv", wp, 16, &n, &hs, &e) == DBW_OK)
            fail_msg("case %zu accepted", i);
        if (!strstr(e.msg, bad[i].want))
            fail_msg("case %zu: '%s' lacks '%s'", i, e.msg, bad[i].want);
    }
    /* underflow rounds (1e-400 is 0), as in the INI files */
    assert_status_err(dbw_cfg_path_parse("1e-400,0\n1,+2.5E0\n", "p.csv", wp, 16, &n, &hs, &e),
                      DBW_OK, &e);
    assert_true(wp[0].x_m == 0.0 && wp[1].y_m == 2.5);
}

/* The rules of every path: 2 or 3 fields throughout, 1 mm spacing,
 * coordinates within +-100 km, non-negative speeds. */
static void path_rules_name_the_line(void **state)
{
    (void)state;
    size_t n;
    int hs;
    struct dbw_error e;
    static const struct {
        const char *text;
        dbw_status_t st;
        const char *want;
    } bad[] = {
        {"0,0\n1,1,1\n", DBW_E_PARSE, "p.csv:2: 3 fields where the first point had 2"},
        {"0,0,1\n1,1\n", DBW_E_PARSE, "p.csv:2: 2 fields where the first point had 3"},
        {"0,0\n0.0005,0\n", DBW_E_RANGE,
         "p.csv:2: (0.0005, 0) repeats the previous point (0.0005 m apart, the minimum is 0.001 "
         "m)"},
        {"0,0\n100001,0\n", DBW_E_RANGE, "p.csv:2: (100001, 0) m beyond +-100000 m"},
        {"0,0,1\n1,0,-0.5\n", DBW_E_RANGE, "p.csv:2: speed -0.5 m/s is negative"},
        {"0,0\n", DBW_E_RANGE, "p.csv: 1 point(s), a path needs at least 2"},
    };
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++) {
        dbw_status_t st = dbw_cfg_path_parse(bad[i].text, "p.csv", wp, 16, &n, &hs, &e);
        if (st != bad[i].st || strcmp(e.msg, bad[i].want))
            fail_msg("case %zu: %s '%s', want %s '%s'", i, dbw_status_name(st), e.msg,
                     dbw_status_name(bad[i].st), bad[i].want);
        assert_int_equal(n, 0);
    }
    /* 1 mm apart is allowed */
    assert_status_err(dbw_cfg_path_parse("0,0\n0.001,0\n", "p.csv", wp, 16, &n, &hs, &e), DBW_OK,
                      &e);
    /* a data line of 129 characters is refused, a comment line of 600 is not */
    char text[800];
    snprintf(text, sizeof text, "0,0\n%*s1,0\n", 126, "");
    assert_status_err(dbw_cfg_path_parse(text, "p.csv", wp, 16, &n, &hs, &e), DBW_E_PARSE, &e);
    assert_string_equal(e.msg, "p.csv:2: line longer than 128 characters");
    snprintf(text, sizeof text, "#%0599d\n0,0\n%*s1,0\n", 0, 125, "");
    assert_status_err(dbw_cfg_path_parse(text, "p.csv", wp, 16, &n, &hs, &e), DBW_OK, &e);
}

/* The file reader: a NUL byte anywhere (the console once sent the points
 * before it), a directory, a missing file. */
static void the_file_reader_refuses_nul_and_directories(void **state)
{
    (void)state;
    size_t n = 5;
    int hs;
    struct dbw_error e;
    static const char nul[] = "0,0\n1,0\n\0002,0\n";
    const char *f = write_bytes(nul, sizeof nul - 1);
    assert_status_err(dbw_cfg_path_load(f, wp, 16, &n, &hs, &e), DBW_E_PARSE, &e);
    assert_non_null(strstr(e.msg, ": contains a NUL byte (not a text file)"));
    assert_int_equal(n, 0);
    assert_status_err(dbw_cfg_path_load(tmpdir, wp, 16, &n, &hs, &e), DBW_E_IO, &e);
    char want[200];
    snprintf(want, sizeof want, "%s: is a directory, not a path file", tmpdir);
    assert_string_equal(e.msg, want);
    assert_status_err(dbw_cfg_path_load("/nonexistent/p.csv", wp, 16, &n, &hs, &e), DBW_E_IO, &e);
    assert_non_null(strstr(e.msg, "/nonexistent/p.csv: cannot open"));
    f = write_text("# a path\nx,y\n0,0\n3,4\n");
    assert_status_err(dbw_cfg_path_load(f, wp, 16, &n, &hs, &e), DBW_OK, &e);
    assert_int_equal(n, 2);
}

/* J3's reload: the file read into a buffer of the caller's (open/read(2), no
 * stdio) and rebuilt into a path of fixed capacity: the points of
 * dbw_cfg_path_load, the path of dbw_cfg_path_build, and after the set-up not
 * one allocation, for the largest file the limits allow as for refused ones. */
static void file_reload_into_preallocated_memory_allocates_nothing(void **state)
{
    (void)state;
    /* the worst case of the limits: 4096 points, 1000 m, with a speed */
    const size_t n = DBW_CFG_PATH_POINTS_MAX;
    size_t cap = 48 * n;
    char *text = malloc(cap);
    assert_non_null(text);
    size_t len = (size_t)snprintf(text, cap, "x,y,speed\n");
    double step = 0.99 * DBW_CFG_PATH_LENGTH_MAX_M / (double)n; /* with the zigzag: 991 m */
    for (size_t i = 0; i < n; i++)
        len += (size_t)snprintf(text + len, cap - len, "%.6f,%.6f,%.6f\n", step * (double)i,
                                (i % 2) ? 0.01 : 0.0, 1.0 + 0.001 * (double)(i % 7));
    const char *big = write_bytes(text, len);
    free(text);
    const char *bad = write_text("x,y\n0,0\n1,0\n1,0\n");
    char *buf = malloc(DBW_CFG_PATH_LOAD_BUF);
    static struct ctl_waypoint got[DBW_CFG_PATH_POINTS_MAX];
    struct ctl_path *p = NULL, *ref = NULL;
    struct dbw_error e;
    assert_non_null(buf);
    assert_status_err(
        ctl_path_create_capacity(DBW_CFG_PATH_POINTS_MAX, CTL_PATH_SAMPLES_MAX, &p, &e), DBW_OK,
        &e);
    size_t nref = 0, ngot = 0;
    int hsref = 0, hsgot = 0;
    assert_status_err(dbw_cfg_path_load(big, wp, DBW_CFG_PATH_POINTS_MAX, &nref, &hsref, &e),
                      DBW_OK, &e);
    assert_status_err(dbw_cfg_path_build(wp, nref, hsref, &ref, &e), DBW_OK, &e);

    size_t a0 = ctl_alloc_count();
    for (int k = 0; k < 2; k++) {
        assert_status_err(dbw_cfg_path_load_into(big, buf, DBW_CFG_PATH_LOAD_BUF, got,
                                                 DBW_CFG_PATH_POINTS_MAX, &ngot, &hsgot, &e),
                          DBW_OK, &e);
        assert_status_err(dbw_cfg_path_rebuild(p, got, ngot, hsgot, &e), DBW_OK, &e);
        assert_int_equal(dbw_cfg_path_load_into(bad, buf, DBW_CFG_PATH_LOAD_BUF, got,
                                                DBW_CFG_PATH_POINTS_MAX, &ngot, &hsgot, &e),
                         DBW_E_RANGE);
        assert_non_null(strstr(e.msg, ":4: (1, 0) repeats the previous point"));
    }
    size_t a1 = ctl_alloc_count();
    printf("# allocations in 2 reloads of a %zu-point file and 2 refused ones: %zu\n", nref,
           a1 - a0);
    assert_int_equal(a1 - a0, 0);

    /* the last good load is what dbw_cfg_path_load and dbw_cfg_path_build give */
    assert_status_err(dbw_cfg_path_load_into(big, buf, DBW_CFG_PATH_LOAD_BUF, got,
                                             DBW_CFG_PATH_POINTS_MAX, &ngot, &hsgot, &e),
                      DBW_OK, &e);
    assert_int_equal(ngot, nref);
    assert_int_equal(hsgot, 1);
    assert_int_equal(hsgot, hsref);
    assert_memory_equal(got, wp, nref * sizeof wp[0]);
    assert_int_equal(ctl_path_sample_count(p), ctl_path_sample_count(ref));
    assert_true(ctl_path_length_m(p) == ctl_path_length_m(ref));
    /* a refused rebuild leaves the path it holds */
    struct ctl_waypoint far[2] = {{0, 0, 0}, {99999, 0, 0}};
    assert_int_equal(dbw_cfg_path_rebuild(p, far, 2, 0, &e), DBW_E_RANGE);
    assert_string_equal(e.msg, "path: path is 99999 m long: the limit is 1000 m");
    assert_true(ctl_path_length_m(p) == ctl_path_length_m(ref));
    ctl_path_destroy(ref);
    ctl_path_destroy(p);
    free(buf);
}

/* A file longer than the caller's buffer is refused naming the file and the
 * limit: a regular file by its size, a pipe when the read passes the limit. */
static void a_file_bigger_than_the_buffer_is_refused_naming_it_and_the_limit(void **state)
{
    (void)state;
    char buf[32], want[256];
    size_t n = 9;
    int hs;
    struct dbw_error e;
    static const char text[] = "x,y\n0,0\n1,0\n2,0\n3,0\n4,0\n5,0\n6,0\n7,0\n8,0\n9,0\n10,0\n";
    assert_true(sizeof text - 1 > sizeof buf - 1);
    const char *f = write_text(text);
    assert_int_equal(dbw_cfg_path_load_into(f, buf, sizeof buf, wp, 16, &n, &hs, &e), DBW_E_RANGE);
    snprintf(want, sizeof want, "%s: %zu bytes: the limit is %zu", f, sizeof text - 1,
             sizeof buf - 1);
    assert_string_equal(e.msg, want);
    assert_int_equal(n, 0);
    /* the same text through a pipe (no size to look at) */
    int fds[2];
    assert_int_equal(pipe(fds), 0);
    assert_int_equal(write(fds[1], text, sizeof text - 1), (ssize_t)(sizeof text - 1));
    close(fds[1]);
    char fname[64];
    snprintf(fname, sizeof fname, "/proc/self/fd/%d", fds[0]);
    assert_int_equal(dbw_cfg_path_load_into(fname, buf, sizeof buf, wp, 16, &n, &hs, &e),
                     DBW_E_RANGE);
    snprintf(want, sizeof want, "%s: longer than %zu bytes (the limit)", fname, sizeof buf - 1);
    assert_string_equal(e.msg, want);
    close(fds[0]);
    /* a file that fits is read and parsed whole (the buffer's last byte is the NUL) */
    f = write_bytes(text, sizeof buf - 1);
    assert_int_equal(dbw_cfg_path_load_into(f, buf, sizeof buf, wp, 16, &n, &hs, &e), DBW_OK);
    assert_true(n >= 2);
    assert_true(wp[n - 1].x_m == (double)(n - 1));
}

/* Every shipped path passes the rules (the limits fit what the tracks need). */
static void shipped_paths_are_within_the_limits(void **state)
{
    (void)state;
    static const char *const files[] = {
        "hil/paths/exp2-s-path.csv",
        "hil/track/paths/mixed_a.csv",
        "hil/track/paths/figure_eight.csv",
        "hil/track/paths/hairpin_r3p5.csv",
    };
    for (size_t i = 0; i < sizeof files / sizeof files[0]; i++) {
        size_t n;
        int hs;
        struct dbw_error e;
        if (dbw_cfg_path_load(files[i], wp, DBW_CFG_PATH_POINTS_MAX, &n, &hs, &e) != DBW_OK)
            fail_msg("%s: %s", files[i], e.msg);
        struct ctl_path *p = NULL;
        if (dbw_cfg_path_build(wp, n, hs, &p, &e) != DBW_OK)
            fail_msg("%s: %s", files[i], e.msg);
        ctl_path_destroy(p);
    }
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(header_comments_blanks_and_speed_parse),
        cmocka_unit_test(the_99999_m_path_is_refused_naming_the_limit),
        cmocka_unit_test(the_length_limit_is_inclusive_and_along_the_points),
        cmocka_unit_test(more_points_than_the_limit_are_refused),
        cmocka_unit_test(the_sample_count_is_bounded_before_allocation),
        cmocka_unit_test(numbers_are_decimal_only),
        cmocka_unit_test(path_rules_name_the_line),
        cmocka_unit_test(the_file_reader_refuses_nul_and_directories),
        cmocka_unit_test(shipped_paths_are_within_the_limits),
        cmocka_unit_test(file_reload_into_preallocated_memory_allocates_nothing),
        cmocka_unit_test(a_file_bigger_than_the_buffer_is_refused_naming_it_and_the_limit),
    };
    return cmocka_run_group_tests(tests, setup, teardown);
}
