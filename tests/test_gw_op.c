/* test_gw_op.c: the daemon's operator hand-over (pure parts): commands
 * validated against the state snapshot into the supervisor's FIFO, paths only
 * while stopped into J3's mailbox, tunings merged into J2's FIFO, the
 * lost-console policy; every rejection names its reason and changes nothing. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <cmocka.h>

#include "dbw_test_assert.h"

#include "gateway/dbw_gw_op.h"

struct fx {
    struct dbw_gw_op o;
};

static int setup(void **state)
{
    struct fx *f = calloc(1, sizeof *f);
    assert_non_null(f);
    struct dbw_op_limits lim;
    dbw_op_limits_default(&lim);
    struct dbw_op_tuning t0;
    dbw_op_tuning_defaults(&t0);
    struct dbw_error e;
    assert_status_err(dbw_gw_op_init(&f->o, &lim, &t0, &e), DBW_OK, &e);
    *state = f;
    return 0;
}

static int teardown(void **state)
{
    struct fx *f = *state;
    dbw_gw_op_destroy(&f->o);
    free(f);
    return 0;
}

static void set_state(struct dbw_gw_op *o, int mode, bool quiet, bool have_path)
{
    struct dbw_gw_op_state s = {.mode = mode, .quiet = quiet, .have_path = have_path};
    assert_status(dbw_gw_op_publish_state(o, &s, 1), DBW_OK);
}

static struct dbw_op_command cmd(uint64_t id, uint8_t kind, double v)
{
    struct dbw_op_command c = {.command_id = id, .kind = kind, .value = v};
    snprintf(c.issuer, sizeof c.issuer, "test");
    return c;
}

static void commands_checked_against_the_snapshot(void **state)
{
    struct fx *f = *state;
    struct dbw_error r;
    struct dbw_gw_op_cmd out;
    struct dbw_op_command c = cmd(1, DBW_OP_CMD_START, 0);
    /* no snapshot yet */
    assert_status_err(dbw_gw_op_on_command(&f->o, &c, &r), DBW_E_AGAIN, &r);
    set_state(&f->o, DBW_GW_IDLE, true, false);
    assert_status_err(dbw_gw_op_on_command(&f->o, &c, &r), DBW_E_STATE, &r);
    assert_non_null(strstr(r.msg, "no path"));
    c = cmd(2, DBW_OP_CMD_STOP, 0);
    assert_status_err(dbw_gw_op_on_command(&f->o, &c, &r), DBW_E_STATE, &r);
    assert_non_null(strstr(r.msg, "IDLE"));
    c = cmd(3, DBW_OP_CMD_ESTOP, 0);
    assert_status_err(dbw_gw_op_on_command(&f->o, &c, &r), DBW_E_STATE, &r);
    c = cmd(4, DBW_OP_CMD_SET_SPEED, 9.0);
    assert_status_err(dbw_gw_op_on_command(&f->o, &c, &r), DBW_E_RANGE, &r);
    assert_non_null(strstr(r.msg, "9"));
    /* nothing queued by any rejection */
    assert_status(dbw_gw_op_take_command(&f->o, &out), DBW_E_AGAIN);
    assert_int_equal(f->o.rejected, 5);

    set_state(&f->o, DBW_GW_IDLE, true, true);
    c = cmd(5, DBW_OP_CMD_START, 0);
    assert_status_err(dbw_gw_op_on_command(&f->o, &c, &r), DBW_OK, &r);
    c = cmd(6, DBW_OP_CMD_SET_SPEED, 1.5);
    assert_status_err(dbw_gw_op_on_command(&f->o, &c, &r), DBW_OK, &r);
    assert_status(dbw_gw_op_take_command(&f->o, &out), DBW_OK);
    assert_int_equal(out.command_id, 5);
    assert_int_equal(out.kind, DBW_OP_CMD_START);
    assert_false(out.lost_console);
    assert_status(dbw_gw_op_take_command(&f->o, &out), DBW_OK);
    assert_int_equal(out.kind, DBW_OP_CMD_SET_SPEED);
    assert_true(out.value == 1.5);

    set_state(&f->o, DBW_GW_RUNNING, false, true);
    c = cmd(7, DBW_OP_CMD_START, 0);
    assert_status_err(dbw_gw_op_on_command(&f->o, &c, &r), DBW_E_STATE, &r);
    assert_non_null(strstr(r.msg, "already running"));
    c = cmd(8, DBW_OP_CMD_STOP, 0);
    assert_status_err(dbw_gw_op_on_command(&f->o, &c, &r), DBW_OK, &r);
    c = cmd(9, DBW_OP_CMD_ESTOP, 0);
    assert_status_err(dbw_gw_op_on_command(&f->o, &c, &r), DBW_OK, &r);
    assert_status(dbw_gw_op_take_command(&f->o, &out), DBW_OK);
    assert_int_equal(out.kind, DBW_OP_CMD_STOP);
    assert_status(dbw_gw_op_take_command(&f->o, &out), DBW_OK);
    assert_int_equal(out.kind, DBW_OP_CMD_ESTOP);
}

static void full_command_fifo_is_a_rejection(void **state)
{
    struct fx *f = *state;
    struct dbw_error r;
    set_state(&f->o, DBW_GW_RUNNING, false, true);
    struct dbw_op_command c = cmd(1, DBW_OP_CMD_SET_SPEED, 1.0);
    for (int i = 0; i < DBW_GW_OP_CMD_FIFO; i++)
        assert_status_err(dbw_gw_op_on_command(&f->o, &c, &r), DBW_OK, &r);
    assert_status_err(dbw_gw_op_on_command(&f->o, &c, &r), DBW_E_NOBUFS, &r);
    assert_non_null(strstr(r.msg, "full"));
    struct dbw_gw_op_cmd out;
    int n = 0;
    while (dbw_gw_op_take_command(&f->o, &out) == DBW_OK)
        n++;
    assert_int_equal(n, DBW_GW_OP_CMD_FIFO);
}

static void path_only_while_stopped_and_valid(void **state)
{
    struct fx *f = *state;
    struct dbw_error r;
    static struct dbw_gw_op_path got;
    struct dbw_op_waypoint pts[3] = {{0, 0, 0, false}, {10, 0, 1.0, true}, {20, 1, 0, false}};
    struct dbw_op_path p = {.command_id = 11, .n = 3, .points = pts};
    set_state(&f->o, DBW_GW_RUNNING, false, true);
    assert_status_err(dbw_gw_op_on_path(&f->o, &p, &r), DBW_E_STATE, &r);
    assert_non_null(strstr(r.msg, "only accepted while stopped"));
    assert_status(dbw_gw_op_take_path(&f->o, &got), DBW_E_AGAIN);

    set_state(&f->o, DBW_GW_IDLE, true, false);
    pts[1].x_m = 0; /* repeated point */
    assert_int_not_equal(dbw_gw_op_on_path(&f->o, &p, &r), DBW_OK);
    assert_non_null(strstr(r.msg, "point"));
    assert_status(dbw_gw_op_take_path(&f->o, &got), DBW_E_AGAIN);

    pts[1].x_m = 10;
    assert_status_err(dbw_gw_op_on_path(&f->o, &p, &r), DBW_OK, &r);
    assert_status(dbw_gw_op_take_path(&f->o, &got), DBW_OK);
    assert_int_equal(got.command_id, 11);
    assert_int_equal(got.n, 3);
    assert_true(got.points[2].x_m == 20 && got.points[2].y_m == 1);
    assert_true(got.points[1].has_speed && got.points[1].speed_m_s == 1.0);
    /* taken once */
    assert_status(dbw_gw_op_take_path(&f->o, &got), DBW_E_AGAIN);
}

static void tuning_merged_and_checked(void **state)
{
    struct fx *f = *state;
    struct dbw_error r;
    struct dbw_op_tuning t, out;
    memset(&t, 0, sizeof t);
    t.command_id = 21;
    assert_status_err(dbw_op_tuning_set_kv(&t, "r=50", &r), DBW_OK, &r);
    assert_status_err(dbw_gw_op_on_tuning(&f->o, &t, &r), DBW_OK, &r);
    assert_status(dbw_gw_op_take_tuning(&f->o, &out), DBW_OK);
    assert_int_equal(out.command_id, 21);
    assert_int_equal(out.set_mask, DBW_OP_TUNE_ALL);
    assert_true(out.r == 50);
    assert_int_equal(out.n2_yl, 30);

    /* a cross-field rule broken by the merge: nu > max(n2) */
    memset(&t, 0, sizeof t);
    t.command_id = 22;
    assert_status_err(dbw_op_tuning_set_kv(&t, "n2_yl=10", &r), DBW_OK, &r);
    assert_status_err(dbw_op_tuning_set_kv(&t, "n2_theta=10", &r), DBW_OK, &r);
    assert_int_not_equal(dbw_gw_op_on_tuning(&f->o, &t, &r), DBW_OK);
    assert_non_null(strstr(r.msg, "nu"));
    assert_status(dbw_gw_op_take_tuning(&f->o, &out), DBW_E_AGAIN);
    /* the base of the next merge is still r = 50 with n2 = 30 */
    memset(&t, 0, sizeof t);
    t.command_id = 23;
    assert_status_err(dbw_op_tuning_set_kv(&t, "q_y=2", &r), DBW_OK, &r);
    assert_status_err(dbw_gw_op_on_tuning(&f->o, &t, &r), DBW_OK, &r);
    assert_status(dbw_gw_op_take_tuning(&f->o, &out), DBW_OK);
    assert_true(out.r == 50 && out.q_y == 2 && out.n2_yl == 30);

    /* speed above the vehicle's limit */
    f->o.limits.speed_max_m_s = 2.0;
    memset(&t, 0, sizeof t);
    assert_status_err(dbw_op_tuning_set_kv(&t, "speed_max_m_s=2.5", &r), DBW_OK, &r);
    assert_status_err(dbw_gw_op_on_tuning(&f->o, &t, &r), DBW_E_RANGE, &r);
    assert_non_null(strstr(r.msg, "speed_max_m_s"));
    f->o.limits.speed_max_m_s = 2.77;

    /* a key the vehicle does not apply: refused by name, nothing queued */
    f->o.applicable_mask = UINT32_C(1) << DBW_OP_TUNE_R;
    memset(&t, 0, sizeof t);
    assert_status_err(dbw_op_tuning_set_kv(&t, "r=5", &r), DBW_OK, &r);
    assert_status_err(dbw_op_tuning_set_kv(&t, "lookahead_gain=0.5", &r), DBW_OK, &r);
    assert_status_err(dbw_gw_op_on_tuning(&f->o, &t, &r), DBW_E_INVALID_ARG, &r);
    assert_non_null(strstr(r.msg, "lookahead_gain"));
    assert_status(dbw_gw_op_take_tuning(&f->o, &out), DBW_E_AGAIN);

    /* several pending: J2 takes only the newest */
    memset(&t, 0, sizeof t);
    for (int i = 0; i < 3; i++) {
        t.command_id = 30 + (uint64_t)i;
        char kv[32];
        snprintf(kv, sizeof kv, "r=%d", 60 + i);
        assert_status_err(dbw_op_tuning_set_kv(&t, kv, &r), DBW_OK, &r);
        assert_status_err(dbw_gw_op_on_tuning(&f->o, &t, &r), DBW_OK, &r);
    }
    assert_status(dbw_gw_op_take_tuning(&f->o, &out), DBW_OK);
    assert_int_equal(out.command_id, 32);
    assert_true(out.r == 62);
    assert_status(dbw_gw_op_take_tuning(&f->o, &out), DBW_E_AGAIN);
}

static void lost_console_policy(void **state)
{
    struct fx *f = *state;
    struct dbw_gw_op_cmd out;
    set_state(&f->o, DBW_GW_IDLE, true, true);
    assert_int_equal(dbw_gw_op_lost_action(&f->o, DBW_OP_LOST_STOP), 0);
    set_state(&f->o, DBW_GW_RUNNING, false, true);
    assert_int_equal(dbw_gw_op_lost_action(&f->o, DBW_OP_LOST_IGNORE), 0);
    assert_status(dbw_gw_op_take_command(&f->o, &out), DBW_E_AGAIN);
    assert_int_equal(dbw_gw_op_lost_action(&f->o, DBW_OP_LOST_STOP), DBW_OP_CMD_STOP);
    assert_status(dbw_gw_op_take_command(&f->o, &out), DBW_OK);
    assert_int_equal(out.kind, DBW_OP_CMD_STOP);
    assert_true(out.lost_console);
    dbw_gw_op_on_console_lost(&f->o, DBW_OP_LOST_ESTOP, 1, 0);
    assert_status(dbw_gw_op_take_command(&f->o, &out), DBW_OK);
    assert_int_equal(out.kind, DBW_OP_CMD_ESTOP);
    set_state(&f->o, DBW_GW_STOPPING, false, true);
    assert_int_equal(dbw_gw_op_lost_action(&f->o, DBW_OP_LOST_STOP), 0);
    assert_int_equal(dbw_gw_op_lost_action(&f->o, DBW_OP_LOST_ESTOP), DBW_OP_CMD_ESTOP);
}

static void mode_and_config_mapping(void **state)
{
    (void)state;
    assert_int_equal(dbw_gw_op_mode(DBW_GW_IDLE, 0), DBW_OP_MODE_IDLE);
    assert_int_equal(dbw_gw_op_mode(DBW_GW_STARTING, 0), DBW_OP_MODE_RUNNING);
    assert_int_equal(dbw_gw_op_mode(DBW_GW_RUNNING, 0), DBW_OP_MODE_RUNNING);
    assert_int_equal(dbw_gw_op_mode(DBW_GW_STOPPING, DBW_GW_REASON_OPERATOR), DBW_OP_MODE_STOPPING);
    assert_int_equal(dbw_gw_op_mode(DBW_GW_STOPPING, DBW_GW_REASON_ESTOP), DBW_OP_MODE_ESTOP);
    assert_int_equal(dbw_gw_op_mode(DBW_GW_SAFE_STOP, DBW_GW_REASON_FAULT), DBW_OP_MODE_FAULT);
    struct dbw_gw_config c;
    memset(&c, 0, sizeof c);
    c.ctl.n2_y = 20;
    c.ctl.n2_theta = 10;
    c.ctl.nu = 5;
    c.ctl.q_y = 1;
    c.ctl.q_theta = 0.5;
    c.ctl.r = 10;
    c.ctl.ld0_m = 2.5;
    c.ctl.k_lat = 2;
    c.ctl.ld_min_m = 2.5;
    c.ctl.ld_max_m = 6;
    struct dbw_op_tuning t;
    dbw_gw_op_tuning_from_config(&c, 0.45, 0.5, &t);
    struct dbw_error e;
    assert_status_err(dbw_op_validate_tuning(&t, &e), DBW_OK, &e);
    assert_int_equal(t.set_mask, DBW_OP_TUNE_ALL);
    assert_true(t.steer_max_rad == 0.45 && t.lookahead_gain == 2);
    t.r = 77;
    t.nu = 4;
    struct dbw_gw_config c2 = c;
    dbw_gw_op_tuning_to_config(&t, &c2);
    assert_true(c2.ctl.r == 77);
    assert_int_equal(c2.ctl.nu, 4);
    assert_int_equal(c2.ctl.n2_y, 20);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test_setup_teardown(commands_checked_against_the_snapshot, setup, teardown),
        cmocka_unit_test_setup_teardown(full_command_fifo_is_a_rejection, setup, teardown),
        cmocka_unit_test_setup_teardown(path_only_while_stopped_and_valid, setup, teardown),
        cmocka_unit_test_setup_teardown(tuning_merged_and_checked, setup, teardown),
        cmocka_unit_test_setup_teardown(lost_console_policy, setup, teardown),
        cmocka_unit_test_setup_teardown(mode_and_config_mapping, setup, teardown),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
