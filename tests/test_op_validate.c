/* test_op_validate.c: validation of the operator's requests (paths, tuning,
 * commands). The path CSV parser is tests/test_cfg_path.c's. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>
#include <math.h>
#include <stdio.h>

#include <cmocka.h>

#include "dbw_test_assert.h"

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

/* n points 0.2 m apart along x (4096 of them: 819 m, within the length limit) */
static void dense_line_path(struct dbw_op_waypoint *p, size_t n)
{
    for (size_t i = 0; i < n; i++)
        p[i] = (struct dbw_op_waypoint){.x_m = 0.2 * (double)i, .y_m = 0.0};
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
    assert_status_err(dbw_op_validate_path(p, 10, &l, &e), DBW_OK, &e);
    assert_status_err(dbw_op_validate_path(p, 2, &l, &e), DBW_OK, &e);
}

static void path_nan_and_inf_rejected_naming_index(void **state)
{
    (void)state;
    struct dbw_op_waypoint p[6];
    struct dbw_op_limits l = lim();
    struct dbw_error e;
    line_path(p, 6);
    p[4].y_m = NAN;
    assert_status_err(dbw_op_validate_path(p, 6, &l, &e), DBW_E_NUMERIC, &e);
    assert_non_null(strstr(e.msg, "point 4"));
    line_path(p, 6);
    p[2].x_m = INFINITY;
    assert_status_err(dbw_op_validate_path(p, 6, &l, &e), DBW_E_NUMERIC, &e);
    assert_non_null(strstr(e.msg, "point 2"));
    line_path(p, 6);
    p[5].has_speed = true;
    p[5].speed_m_s = -INFINITY;
    assert_status_err(dbw_op_validate_path(p, 6, &l, &e), DBW_E_NUMERIC, &e);
    assert_non_null(strstr(e.msg, "point 5"));
}

static void path_count_bounds(void **state)
{
    (void)state;
    static struct dbw_op_waypoint p[DBW_OP_PATH_MAX_POINTS + 1];
    struct dbw_op_limits l = lim();
    struct dbw_error e;
    dense_line_path(p, DBW_OP_PATH_MAX_POINTS + 1);
    assert_status_err(dbw_op_validate_path(p, 1, &l, &e), DBW_E_RANGE, &e);
    assert_non_null(strstr(e.msg, "at least 2"));
    assert_status_err(dbw_op_validate_path(p, 0, &l, &e), DBW_E_RANGE, &e);
    assert_status_err(dbw_op_validate_path(p, DBW_OP_PATH_MAX_POINTS, &l, &e), DBW_OK, &e);
    assert_status_err(dbw_op_validate_path(p, DBW_OP_PATH_MAX_POINTS + 1, &l, &e), DBW_E_RANGE, &e);
    assert_non_null(strstr(e.msg, "at most 4096"));
    l.path_max_points = 100; /* a smaller configured limit is honoured */
    assert_status_err(dbw_op_validate_path(p, 101, &l, &e), DBW_E_RANGE, &e);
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
    assert_status_err(dbw_op_validate_path(p, 5, &l, &e), DBW_E_RANGE, &e);
    assert_non_null(strstr(e.msg, "path point 3: (2, 1) repeats the previous point"));
    line_path(p, 5);
    p[1].x_m = p[0].x_m + 0.5e-3; /* closer than 1 mm, the rule of every path file too */
    p[1].y_m = p[0].y_m;
    assert_status_err(dbw_op_validate_path(p, 5, &l, &e), DBW_E_RANGE, &e);
    assert_non_null(strstr(e.msg, "path point 1: "));
    assert_non_null(strstr(e.msg, "the minimum is 0.001 m"));
    /* the same point again, but not consecutive, is a loop: allowed */
    line_path(p, 5);
    p[4] = p[0];
    assert_status_err(dbw_op_validate_path(p, 5, &l, &e), DBW_OK, &e);
}

/* The probe: a 2-point path 99,999 m long (the vehicle accepted it and
 * J3 then ran 9.37 s building 2 million samples). Refused here, before J3,
 * naming the limit; the limit itself is accepted. */
static void path_longer_than_the_limit_rejected_naming_it(void **state)
{
    (void)state;
    struct dbw_op_limits l = lim();
    struct dbw_error e;
    struct dbw_op_waypoint p[2] = {{.x_m = 0.0, .y_m = 0.0}, {.x_m = 99999.0, .y_m = 0.0}};
    assert_status_err(dbw_op_validate_path(p, 2, &l, &e), DBW_E_RANGE, &e);
    assert_string_equal(e.msg, "path: path is 99999 m long: the limit is 1000 m");
    p[1].x_m = 1000.0;
    assert_status_err(dbw_op_validate_path(p, 2, &l, &e), DBW_OK, &e);
    p[1].x_m = 1000.5;
    assert_status_err(dbw_op_validate_path(p, 2, &l, &e), DBW_E_RANGE, &e);
    /* the length is along the points: a zig-zag inside a 10 m box of 4096
     * points 1 m apart is 4095 m long */
    static struct dbw_op_waypoint z[DBW_OP_PATH_MAX_POINTS];
    for (size_t i = 0; i < DBW_OP_PATH_MAX_POINTS; i++)
        z[i] = (struct dbw_op_waypoint){.x_m = (double)(i % 2), .y_m = 0.0};
    assert_status_err(dbw_op_validate_path(z, DBW_OP_PATH_MAX_POINTS, &l, &e), DBW_E_RANGE, &e);
    assert_non_null(strstr(e.msg, "path is 4095 m long: the limit is 1000 m"));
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
    assert_status_err(dbw_op_validate_path(p, 4, &l, &e), DBW_E_RANGE, &e);
    assert_non_null(strstr(e.msg, "point 1"));
    p[1].speed_m_s = -0.1;
    assert_status_err(dbw_op_validate_path(p, 4, &l, &e), DBW_E_RANGE, &e);
    p[1].speed_m_s = l.speed_max_m_s; /* the bound itself is allowed */
    assert_status_err(dbw_op_validate_path(p, 4, &l, &e), DBW_OK, &e);
    p[2].x_m = 2e5;
    assert_status_err(dbw_op_validate_path(p, 4, &l, &e), DBW_E_RANGE, &e);
    assert_non_null(strstr(e.msg, "point 2"));
}

static void tuning_defaults_valid_and_every_key_bounded(void **state)
{
    (void)state;
    struct dbw_op_tuning t;
    struct dbw_error e;
    dbw_op_tuning_defaults(&t);
    assert_status_err(dbw_op_validate_tuning(&t, &e), DBW_OK, &e);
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
            assert_status_err(dbw_op_tuning_set_kv(&u, kv, &e), DBW_E_RANGE, &e);
            assert_non_null(strstr(e.msg, k[i].key));
            assert_int_equal(u.set_mask, 0); /* nothing set on failure */
        }
        /* the bounds themselves are accepted */
        struct dbw_op_tuning u = {0};
        char kv[96];
        snprintf(kv, sizeof kv, k[i].is_int ? "%s=%.0f" : "%s=%.17g", k[i].key, k[i].max);
        assert_status_err(dbw_op_tuning_set_kv(&u, kv, &e), DBW_OK, &e);
        assert_int_equal(u.set_mask, 1u << i);
        assert_true(dbw_op_tuning_get(&u, (unsigned)i) == k[i].max);
        assert_status_err(dbw_op_validate_tuning(&u, &e), DBW_OK, &e);
    }
}

static void tuning_message_field_out_of_bounds_rejected_whole(void **state)
{
    (void)state;
    struct dbw_op_tuning t;
    struct dbw_error e;
    dbw_op_tuning_defaults(&t);
    t.r = 2e7;
    assert_status_err(dbw_op_validate_tuning(&t, &e), DBW_E_RANGE, &e);
    assert_non_null(strstr(e.msg, "key r "));
    dbw_op_tuning_defaults(&t);
    t.q_theta = NAN;
    assert_status_err(dbw_op_validate_tuning(&t, &e), DBW_E_NUMERIC, &e);
    assert_non_null(strstr(e.msg, "q_theta"));
    /* an out-of-bound field whose bit is not set is not meant: ignored */
    struct dbw_op_tuning u = {0};
    u.set_mask = 1u << DBW_OP_TUNE_R;
    u.r = 40;
    u.nu = 1000;
    assert_status_err(dbw_op_validate_tuning(&u, &e), DBW_OK, &e);
    u.set_mask = 0;
    assert_status_err(dbw_op_validate_tuning(&u, &e), DBW_E_INVALID_ARG, &e);
    u.set_mask = 1u << 31;
    assert_status_err(dbw_op_validate_tuning(&u, &e), DBW_E_INVALID_ARG, &e);
}

static void tuning_parse_errors(void **state)
{
    (void)state;
    struct dbw_op_tuning u = {0};
    struct dbw_error e;
    assert_status_err(dbw_op_tuning_set_kv(&u, "bogus=1", &e), DBW_E_INVALID_ARG, &e);
    assert_non_null(strstr(e.msg, "unknown key 'bogus'"));
    assert_status_err(dbw_op_tuning_set_kv(&u, "r", &e), DBW_E_PARSE, &e);
    assert_status_err(dbw_op_tuning_set_kv(&u, "r=", &e), DBW_E_PARSE, &e);
    assert_status_err(dbw_op_tuning_set_kv(&u, "r=1x", &e), DBW_E_PARSE, &e);
    assert_status_err(dbw_op_tuning_set_kv(&u, "nu=2.5", &e), DBW_E_PARSE, &e);
    assert_non_null(strstr(e.msg, "integer"));
    /* the number rule of the config files: decimal only */
    assert_status_err(dbw_op_tuning_set_kv(&u, "r=nan", &e), DBW_E_PARSE, &e);
    assert_non_null(strstr(e.msg, "'nan' is not a finite number"));
    assert_status_err(dbw_op_tuning_set_kv(&u, "r=0x10", &e), DBW_E_PARSE, &e);
    assert_non_null(strstr(e.msg, "tuning key r: '0x10' is not a decimal number"));
    assert_status_err(dbw_op_tuning_parse_kv(&u, "r=0x1p4", &e), DBW_E_PARSE, &e);
    assert_int_equal(u.set_mask, 0);
    assert_status_err(dbw_op_tuning_set_kv(&u, "r=40", &e), DBW_OK, &e);
    assert_true(u.r == 40.0);
}

static void tuning_cross_rules_and_merge(void **state)
{
    (void)state;
    struct dbw_op_tuning cur, upd = {0}, out;
    struct dbw_error e;
    dbw_op_tuning_defaults(&cur);
    /* lookahead_min above the current max: the update alone is fine, the merge is not */
    assert_status_err(dbw_op_tuning_set_kv(&upd, "lookahead_min_m=9", &e), DBW_OK, &e);
    assert_status_err(dbw_op_validate_tuning(&upd, &e), DBW_OK, &e);
    memset(&out, 0x5a, sizeof out);
    struct dbw_op_tuning before = out;
    assert_status_err(dbw_op_tuning_merge(&cur, &upd, &out, &e), DBW_E_RANGE, &e);
    assert_non_null(strstr(e.msg, "lookahead_min_m"));
    assert_memory_equal(&out, &before, sizeof out); /* untouched */
    /* both in the same update: caught by validate already */
    assert_status_err(dbw_op_tuning_set_kv(&upd, "lookahead_max_m=5", &e), DBW_OK, &e);
    assert_status_err(dbw_op_validate_tuning(&upd, &e), DBW_E_RANGE, &e);
    /* nu beyond the horizons */
    struct dbw_op_tuning h = {0};
    assert_status_err(dbw_op_tuning_set_kv(&h, "n2_yl=10", &e), DBW_OK, &e);
    assert_status_err(dbw_op_tuning_set_kv(&h, "n2_theta=10", &e), DBW_OK, &e);
    assert_status_err(dbw_op_tuning_merge(&cur, &h, &out, &e), DBW_E_RANGE, &e); /* nu = 30 > 10 */
    assert_non_null(strstr(e.msg, "nu = 30"));
    assert_status_err(dbw_op_tuning_set_kv(&h, "nu=10", &e), DBW_OK, &e);
    h.command_id = 77;
    assert_status_err(dbw_op_tuning_merge(&cur, &h, &out, &e), DBW_OK, &e);
    assert_int_equal(out.n2_yl, 10);
    assert_int_equal(out.nu, 10);
    assert_true(out.r == cur.r);
    assert_int_equal(out.set_mask, DBW_OP_TUNE_ALL);
    assert_int_equal(out.command_id, 77);
    /* merge in place */
    struct dbw_op_tuning r = {0};
    assert_status_err(dbw_op_tuning_set_kv(&r, "r=40", &e), DBW_OK, &e);
    assert_status_err(dbw_op_tuning_merge(&cur, &r, &cur, &e), DBW_OK, &e);
    assert_true(cur.r == 40.0);
}

static void command_kinds_and_speed(void **state)
{
    (void)state;
    struct dbw_op_limits l = lim();
    struct dbw_error e;
    struct dbw_op_command c = {.command_id = 1, .kind = DBW_OP_CMD_START};
    assert_status_err(dbw_op_validate_command(&c, &l, &e), DBW_OK, &e);
    c.kind = DBW_OP_CMD_STOP;
    assert_status_err(dbw_op_validate_command(&c, &l, &e), DBW_OK, &e);
    c.kind = DBW_OP_CMD_ESTOP;
    assert_status_err(dbw_op_validate_command(&c, &l, &e), DBW_OK, &e);
    c.kind = 0;
    assert_status_err(dbw_op_validate_command(&c, &l, &e), DBW_E_INVALID_ARG, &e);
    assert_non_null(strstr(e.msg, "unknown kind 0"));
    c.kind = 99;
    assert_status_err(dbw_op_validate_command(&c, &l, &e), DBW_E_INVALID_ARG, &e);
    c.kind = DBW_OP_CMD_SET_SPEED;
    c.value = 1.0;
    assert_status_err(dbw_op_validate_command(&c, &l, &e), DBW_OK, &e);
    c.value = 0.0;
    assert_status_err(dbw_op_validate_command(&c, &l, &e), DBW_OK, &e);
    c.value = l.speed_max_m_s;
    assert_status_err(dbw_op_validate_command(&c, &l, &e), DBW_OK, &e);
    c.value = l.speed_max_m_s + 1e-6;
    assert_status_err(dbw_op_validate_command(&c, &l, &e), DBW_E_RANGE, &e);
    assert_non_null(strstr(e.msg, "speed"));
    c.value = -0.5;
    assert_status_err(dbw_op_validate_command(&c, &l, &e), DBW_E_RANGE, &e);
    c.value = NAN;
    assert_status_err(dbw_op_validate_command(&c, &l, &e), DBW_E_NUMERIC, &e);
    assert_string_equal(dbw_op_cmd_name(DBW_OP_CMD_ESTOP), "estop");
    assert_string_equal(dbw_op_cmd_name(42), "unknown");
}

static void vehicle_names_follow_the_ros2_token_rules(void **state)
{
    (void)state;
    struct dbw_error e = {0};
    assert_status_err(dbw_op_validate_vehicle_name("baja1", &e), DBW_OK, &e);
    assert_status_err(dbw_op_validate_vehicle_name("Shuttle_07", &e), DBW_OK, &e);
    assert_status_err(dbw_op_validate_vehicle_name("", &e), DBW_OK, &e); /* one vehicle, rt/dbw */
    assert_status_err(dbw_op_validate_vehicle_name("1baja", &e), DBW_E_INVALID_ARG, &e);
    assert_non_null(strstr(e.msg, "must start with a letter"));
    assert_status_err(dbw_op_validate_vehicle_name("baja-1", &e), DBW_E_INVALID_ARG, &e);
    assert_non_null(strstr(e.msg, "character 5 ('-')"));
    assert_status_err(dbw_op_validate_vehicle_name("baja/1", &e), DBW_E_INVALID_ARG, &e);
    assert_status_err(dbw_op_validate_vehicle_name("a__b", &e), DBW_E_INVALID_ARG, &e);
    assert_non_null(strstr(e.msg, "two underscores"));
    assert_status_err(dbw_op_validate_vehicle_name("abcdefghijabcdefghijabcdefghij1", &e), DBW_OK,
                      &e); /* 31 */
    assert_status_err(dbw_op_validate_vehicle_name("abcdefghijabcdefghijabcdefghij12", &e),
                      DBW_E_INVALID_ARG, &e);
    assert_non_null(strstr(e.msg, "longer than 31"));
    assert_status_err(dbw_op_validate_vehicle_name(NULL, &e), DBW_E_INVALID_ARG, &e);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(path_valid_accepted),
        cmocka_unit_test(path_nan_and_inf_rejected_naming_index),
        cmocka_unit_test(path_count_bounds),
        cmocka_unit_test(path_repeated_point_rejected),
        cmocka_unit_test(path_longer_than_the_limit_rejected_naming_it),
        cmocka_unit_test(path_speed_out_of_range_rejected),
        cmocka_unit_test(tuning_defaults_valid_and_every_key_bounded),
        cmocka_unit_test(tuning_message_field_out_of_bounds_rejected_whole),
        cmocka_unit_test(tuning_parse_errors),
        cmocka_unit_test(tuning_cross_rules_and_merge),
        cmocka_unit_test(command_kinds_and_speed),
        cmocka_unit_test(vehicle_names_follow_the_ros2_token_rules),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
