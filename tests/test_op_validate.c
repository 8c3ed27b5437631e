/* test_op_validate.c: validation of the operator's requests (paths, tuning,
 * commands) and the path CSV parser. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>
#include <math.h>
#include <stdio.h>

#include <cmocka.h>

#include "operator/dbw_op_validate.h"

static struct dbw_op_limits lim(void)
{
    struct dbw_op_limits l;
    dbw_op_limits_default(&l);
    return l;
}

static void line_path(struct dbw_op_waypoint *p, size_t n)
{
    for (size_t i = 0; i < n; i++)
        p[i] = (struct dbw_op_waypoint){.x_m = (double)i, .y_m = 0.5 * (double)i};
}

static void path_valid_accepted(void **state)
{
    (void)state;
    struct dbw_op_waypoint p[10];
    line_path(p, 10);
    p[3].has_speed = true;
    p[3].speed_m_s = 1.0;
    struct dbw_op_limits l = lim();
    struct dbw_error e = {0};
    assert_int_equal(dbw_op_validate_path(p, 10, &l, &e), DBW_OK);
    assert_int_equal(dbw_op_validate_path(p, 2, &l, &e), DBW_OK);
}

static void path_nan_and_inf_rejected_naming_index(void **state)
{
    (void)state;
    struct dbw_op_waypoint p[6];
    struct dbw_op_limits l = lim();
    struct dbw_error e;
    line_path(p, 6);
    p[4].y_m = NAN;
    assert_int_equal(dbw_op_validate_path(p, 6, &l, &e), DBW_E_NUMERIC);
    assert_non_null(strstr(e.msg, "point 4"));
    line_path(p, 6);
    p[2].x_m = INFINITY;
    assert_int_equal(dbw_op_validate_path(p, 6, &l, &e), DBW_E_NUMERIC);
    assert_non_null(strstr(e.msg, "point 2"));
    line_path(p, 6);
    p[5].has_speed = true;
    p[5].speed_m_s = -INFINITY;
    assert_int_equal(dbw_op_validate_path(p, 6, &l, &e), DBW_E_NUMERIC);
    assert_non_null(strstr(e.msg, "point 5"));
}

static void path_count_bounds(void **state)
{
    (void)state;
    static struct dbw_op_waypoint p[DBW_OP_PATH_MAX_POINTS + 1];
    struct dbw_op_limits l = lim();
    struct dbw_error e;
    line_path(p, DBW_OP_PATH_MAX_POINTS + 1);
    assert_int_equal(dbw_op_validate_path(p, 1, &l, &e), DBW_E_RANGE);
    assert_non_null(strstr(e.msg, "at least 2"));
    assert_int_equal(dbw_op_validate_path(p, 0, &l, &e), DBW_E_RANGE);
    assert_int_equal(dbw_op_validate_path(p, DBW_OP_PATH_MAX_POINTS, &l, &e), DBW_OK);
    assert_int_equal(dbw_op_validate_path(p, DBW_OP_PATH_MAX_POINTS + 1, &l, &e), DBW_E_RANGE);
    assert_non_null(strstr(e.msg, "at most 4096"));
    l.path_max_points = 100; /* a smaller configured limit is honoured */
    assert_int_equal(dbw_op_validate_path(p, 101, &l, &e), DBW_E_RANGE);
    assert_non_null(strstr(e.msg, "at most 100"));
}

static void path_repeated_point_rejected(void **state)
{
    (void)state;
    struct dbw_op_waypoint p[5];
    struct dbw_op_limits l = lim();
    struct dbw_error e;
    line_path(p, 5);
    p[3] = p[2];
    assert_int_equal(dbw_op_validate_path(p, 5, &l, &e), DBW_E_INVALID_ARG);
    assert_non_null(strstr(e.msg, "point 3 repeats point 2"));
    line_path(p, 5);
    p[1].x_m = p[0].x_m + 0.5e-3; /* closer than 1 mm */
    p[1].y_m = p[0].y_m;
    assert_int_equal(dbw_op_validate_path(p, 5, &l, &e), DBW_E_INVALID_ARG);
    assert_non_null(strstr(e.msg, "point 1 repeats point 0"));
    /* the same point again, but not consecutive, is a loop: allowed */
    line_path(p, 5);
    p[4] = p[0];
    assert_int_equal(dbw_op_validate_path(p, 5, &l, &e), DBW_OK);
}

static void path_speed_out_of_range_rejected(void **state)
{
    (void)state;
    struct dbw_op_waypoint p[4];
    struct dbw_op_limits l = lim();
    struct dbw_error e;
    line_path(p, 4);
    p[1].has_speed = true;
    p[1].speed_m_s = l.speed_max_m_s + 0.01;
    assert_int_equal(dbw_op_validate_path(p, 4, &l, &e), DBW_E_RANGE);
    assert_non_null(strstr(e.msg, "point 1"));
    p[1].speed_m_s = -0.1;
    assert_int_equal(dbw_op_validate_path(p, 4, &l, &e), DBW_E_RANGE);
    p[1].speed_m_s = l.speed_max_m_s; /* the bound itself is allowed */
    assert_int_equal(dbw_op_validate_path(p, 4, &l, &e), DBW_OK);
    p[2].x_m = 2e5;
    assert_int_equal(dbw_op_validate_path(p, 4, &l, &e), DBW_E_RANGE);
    assert_non_null(strstr(e.msg, "point 2"));
}

static void tuning_defaults_valid_and_every_key_bounded(void **state)
{
    (void)state;
    struct dbw_op_tuning t;
    struct dbw_error e;
    dbw_op_tuning_defaults(&t);
    assert_int_equal(dbw_op_validate_tuning(&t, &e), DBW_OK);
    size_t n;
    const struct dbw_op_tune_key *k = dbw_op_tune_keys(&n);
    assert_int_equal(n, DBW_OP_TUNE_COUNT);
    for (size_t i = 0; i < n; i++) {
        assert_int_equal(k[i].bit, i);
        assert_true(k[i].min <= k[i].max);
        /* each key just outside each bound, alone in the mask: rejected naming it */
        for (int side = 0; side < 2; side++) {
            struct dbw_op_tuning u = {0};
            char kv[96];
            double v = side ? k[i].max + (k[i].is_int ? 1 : fabs(k[i].max) * 0.01 + 1e-3)
                            : k[i].min - (k[i].is_int ? 1 : fabs(k[i].min) * 0.01 + 1e-3);
            snprintf(kv, sizeof kv, k[i].is_int ? "%s=%.0f" : "%s=%.17g", k[i].key, v);
            assert_int_equal(dbw_op_tuning_set_kv(&u, kv, &e), DBW_E_RANGE);
            assert_non_null(strstr(e.msg, k[i].key));
            assert_int_equal(u.set_mask, 0); /* nothing set on failure */
        }
        /* the bounds themselves are accepted */
        struct dbw_op_tuning u = {0};
        char kv[96];
        snprintf(kv, sizeof kv, k[i].is_int ? "%s=%.0f" : "%s=%.17g", k[i].key, k[i].max);
        assert_int_equal(dbw_op_tuning_set_kv(&u, kv, &e), DBW_OK);
        assert_int_equal(u.set_mask, 1u << i);
        assert_true(dbw_op_tuning_get(&u, (unsigned)i) == k[i].max);
        assert_int_equal(dbw_op_validate_tuning(&u, &e), DBW_OK);
    }
}

static void tuning_message_field_out_of_bounds_rejected_whole(void **state)
{
    (void)state;
    struct dbw_op_tuning t;
    struct dbw_error e;
    dbw_op_tuning_defaults(&t);
    t.r = 2e7;
    assert_int_equal(dbw_op_validate_tuning(&t, &e), DBW_E_RANGE);
    assert_non_null(strstr(e.msg, "key r "));
    dbw_op_tuning_defaults(&t);
    t.q_theta = NAN;
    assert_int_equal(dbw_op_validate_tuning(&t, &e), DBW_E_NUMERIC);
    assert_non_null(strstr(e.msg, "q_theta"));
    /* an out-of-bound field whose bit is not set is not meant: ignored */
    struct dbw_op_tuning u = {0};
    u.set_mask = 1u << DBW_OP_TUNE_R;
    u.r = 40;
    u.nu = 1000;
    assert_int_equal(dbw_op_validate_tuning(&u, &e), DBW_OK);
    u.set_mask = 0;
    assert_int_equal(dbw_op_validate_tuning(&u, &e), DBW_E_INVALID_ARG);
    u.set_mask = 1u << 31;
    assert_int_equal(dbw_op_validate_tuning(&u, &e), DBW_E_INVALID_ARG);
}

static void tuning_parse_errors(void **state)
{
    (void)state;
    struct dbw_op_tuning u = {0};
    struct dbw_error e;
    assert_int_equal(dbw_op_tuning_set_kv(&u, "bogus=1", &e), DBW_E_INVALID_ARG);
    assert_non_null(strstr(e.msg, "unknown key 'bogus'"));
    assert_int_equal(dbw_op_tuning_set_kv(&u, "r", &e), DBW_E_PARSE);
    assert_int_equal(dbw_op_tuning_set_kv(&u, "r=", &e), DBW_E_PARSE);
    assert_int_equal(dbw_op_tuning_set_kv(&u, "r=1x", &e), DBW_E_PARSE);
    assert_int_equal(dbw_op_tuning_set_kv(&u, "nu=2.5", &e), DBW_E_PARSE);
    assert_non_null(strstr(e.msg, "integer"));
    assert_int_equal(dbw_op_tuning_set_kv(&u, "r=nan", &e), DBW_E_NUMERIC);
    assert_int_equal(u.set_mask, 0);
    assert_int_equal(dbw_op_tuning_set_kv(&u, "r=40", &e), DBW_OK);
    assert_true(u.r == 40.0);
}

static void tuning_cross_rules_and_merge(void **state)
{
    (void)state;
    struct dbw_op_tuning cur, upd = {0}, out;
    struct dbw_error e;
    dbw_op_tuning_defaults(&cur);
    /* lookahead_min above the current max: the update alone is fine, the merge is not */
    assert_int_equal(dbw_op_tuning_set_kv(&upd, "lookahead_min_m=9", &e), DBW_OK);
    assert_int_equal(dbw_op_validate_tuning(&upd, &e), DBW_OK);
    memset(&out, 0x5a, sizeof out);
    struct dbw_op_tuning before = out;
    assert_int_equal(dbw_op_tuning_merge(&cur, &upd, &out, &e), DBW_E_RANGE);
    assert_non_null(strstr(e.msg, "lookahead_min_m"));
    assert_memory_equal(&out, &before, sizeof out); /* untouched */
    /* both in the same update: caught by validate already */
    assert_int_equal(dbw_op_tuning_set_kv(&upd, "lookahead_max_m=5", &e), DBW_OK);
    assert_int_equal(dbw_op_validate_tuning(&upd, &e), DBW_E_RANGE);
    /* nu beyond the horizons */
    struct dbw_op_tuning h = {0};
    assert_int_equal(dbw_op_tuning_set_kv(&h, "n2_yl=10", &e), DBW_OK);
    assert_int_equal(dbw_op_tuning_set_kv(&h, "n2_theta=10", &e), DBW_OK);
    assert_int_equal(dbw_op_tuning_merge(&cur, &h, &out, &e), DBW_E_RANGE); /* nu = 30 > 10 */
    assert_non_null(strstr(e.msg, "nu = 30"));
    assert_int_equal(dbw_op_tuning_set_kv(&h, "nu=10", &e), DBW_OK);
    h.command_id = 77;
    assert_int_equal(dbw_op_tuning_merge(&cur, &h, &out, &e), DBW_OK);
    assert_int_equal(out.n2_yl, 10);
    assert_int_equal(out.nu, 10);
    assert_true(out.r == cur.r);
    assert_int_equal(out.set_mask, DBW_OP_TUNE_ALL);
    assert_int_equal(out.command_id, 77);
    /* merge in place */
    struct dbw_op_tuning r = {0};
    assert_int_equal(dbw_op_tuning_set_kv(&r, "r=40", &e), DBW_OK);
    assert_int_equal(dbw_op_tuning_merge(&cur, &r, &cur, &e), DBW_OK);
    assert_true(cur.r == 40.0);
}

static void command_kinds_and_speed(void **state)
{
    (void)state;
    struct dbw_op_limits l = lim();
    struct dbw_error e;
    struct dbw_op_command c = {.command_id = 1, .kind = DBW_OP_CMD_START};
    assert_int_equal(dbw_op_validate_command(&c, &l, &e), DBW_OK);
    c.kind = DBW_OP_CMD_STOP;
    assert_int_equal(dbw_op_validate_command(&c, &l, &e), DBW_OK);
    c.kind = DBW_OP_CMD_ESTOP;
    assert_int_equal(dbw_op_validate_command(&c, &l, &e), DBW_OK);
    c.kind = 0;
    assert_int_equal(dbw_op_validate_command(&c, &l, &e), DBW_E_INVALID_ARG);
    assert_non_null(strstr(e.msg, "unknown kind 0"));
    c.kind = 99;
    assert_int_equal(dbw_op_validate_command(&c, &l, &e), DBW_E_INVALID_ARG);
    c.kind = DBW_OP_CMD_SET_SPEED;
    c.value = 1.0;
    assert_int_equal(dbw_op_validate_command(&c, &l, &e), DBW_OK);
    c.value = 0.0;
    assert_int_equal(dbw_op_validate_command(&c, &l, &e), DBW_OK);
    c.value = l.speed_max_m_s;
    assert_int_equal(dbw_op_validate_command(&c, &l, &e), DBW_OK);
    c.value = l.speed_max_m_s + 1e-6;
    assert_int_equal(dbw_op_validate_command(&c, &l, &e), DBW_E_RANGE);
    assert_non_null(strstr(e.msg, "speed"));
    c.value = -0.5;
    assert_int_equal(dbw_op_validate_command(&c, &l, &e), DBW_E_RANGE);
    c.value = NAN;
    assert_int_equal(dbw_op_validate_command(&c, &l, &e), DBW_E_NUMERIC);
    assert_string_equal(dbw_op_cmd_name(DBW_OP_CMD_ESTOP), "estop");
    assert_string_equal(dbw_op_cmd_name(42), "unknown");
}

static void csv_parses_header_comments_and_speed(void **state)
{
    (void)state;
    struct dbw_op_waypoint p[8];
    size_t n = 99;
    struct dbw_error e;
    const char *t = "x,y,speed\n# comment\n0,0\n\n1.5, 2 ,0.8\r\n3,4\n";
    assert_int_equal(dbw_op_path_parse_csv(t, "a.csv", p, 8, &n, &e), DBW_OK);
    assert_int_equal(n, 3);
    assert_true(p[1].x_m == 1.5 && p[1].y_m == 2.0 && p[1].has_speed && p[1].speed_m_s == 0.8);
    assert_false(p[0].has_speed);
    /* without header */
    assert_int_equal(dbw_op_path_parse_csv("1,2\n3,4", "b.csv", p, 8, &n, &e), DBW_OK);
    assert_int_equal(n, 2);
    assert_true(p[1].y_m == 4.0);
}

static void csv_errors_name_file_and_line(void **state)
{
    (void)state;
    struct dbw_op_waypoint p[3];
    size_t n;
    struct dbw_error e;
    assert_int_equal(dbw_op_path_parse_csv("x,y\n0,0\n1,abc\n", "p.csv", p, 3, &n, &e), DBW_E_PARSE);
    assert_non_null(strstr(e.msg, "p.csv:3:"));
    assert_non_null(strstr(e.msg, "field y"));
    assert_int_equal(dbw_op_path_parse_csv("0,0\n1\n", "p.csv", p, 3, &n, &e), DBW_E_PARSE);
    assert_non_null(strstr(e.msg, "p.csv:2:"));
    assert_int_equal(dbw_op_path_parse_csv("0,0\n1,1,1,1\n", "p.csv", p, 3, &n, &e), DBW_E_PARSE);
    assert_non_null(strstr(e.msg, "p.csv:2: more than 3"));
    assert_int_equal(dbw_op_path_parse_csv("0,0\n1,1\n2,2\n3,3\n", "p.csv", p, 3, &n, &e), DBW_E_RANGE);
    assert_non_null(strstr(e.msg, "p.csv:4:"));
    /* non-finite numbers are syntax-valid; the path validation rejects them */
    assert_int_equal(dbw_op_path_parse_csv("0,0\n1,inf\n", "p.csv", p, 3, &n, &e), DBW_OK);
    struct dbw_op_limits l = lim();
    assert_int_equal(dbw_op_validate_path(p, n, &l, &e), DBW_E_NUMERIC);
    assert_non_null(strstr(e.msg, "point 1"));
    /* a header that is not the first content line is an error */
    assert_int_equal(dbw_op_path_parse_csv("0,0\nx,y\n", "p.csv", p, 3, &n, &e), DBW_E_PARSE);
    assert_non_null(strstr(e.msg, "p.csv:2:"));
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(path_valid_accepted),
        cmocka_unit_test(path_nan_and_inf_rejected_naming_index),
        cmocka_unit_test(path_count_bounds),
        cmocka_unit_test(path_repeated_point_rejected),
        cmocka_unit_test(path_speed_out_of_range_rejected),
        cmocka_unit_test(tuning_defaults_valid_and_every_key_bounded),
        cmocka_unit_test(tuning_message_field_out_of_bounds_rejected_whole),
        cmocka_unit_test(tuning_parse_errors),
        cmocka_unit_test(tuning_cross_rules_and_merge),
        cmocka_unit_test(command_kinds_and_speed),
        cmocka_unit_test(csv_parses_header_comments_and_speed),
        cmocka_unit_test(csv_errors_name_file_and_line),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
