/* test_plant_plc.c: the emulated STEERING_PLC and TRACTION_PLC logic
 * (hil/plant/dbw_plant_{plc,steer,trac}): enable edge, refusals, watchdog,
 * rejections, override latch, position loop, stop on disengage. Pure: time is
 * injected, no CAN. */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>

#include <cmocka.h>

#include "plant/dbw_plant_steer.h"
#include "plant/dbw_plant_trac.h"

#define MS(x) ((dbw_time_ns)(x)*DBW_NS_PER_MS)

static const struct dbw_plant_plc_timing TM = {.sys_timeout_ns = MS(100), .hb_timeout_ns = MS(300)};

static void steer_new(struct dbw_plant_steer *s)
{
    struct dbw_plant_steer_cfg c = {
        .tm = TM, .cmd_timeout_ns = MS(100), .angle_max_rad = 0.5, .rate_max_rad_s = 0.4};
    dbw_plant_steer_init(s, &c, 0.0);
}

/* run the PLC from t0 to t1 (ms, exclusive) with the measured angle = setpoint */
static double steer_run(struct dbw_plant_steer *s, int t0, int t1)
{
    double sp = s->setpoint_rad;
    for (int t = t0; t < t1; t++)
        sp = dbw_plant_steer_step(s, MS(t), 1e-3, sp);
    return sp;
}

/* the gateway's usual start: heartbeat, command, DISABLE then ENABLE */
static int steer_engage(struct dbw_plant_steer *s, int t, double angle)
{
    dbw_plant_steer_on_heartbeat(s, MS(t));
    dbw_plant_steer_on_cmd(s, MS(t), angle, 0.0);
    dbw_plant_steer_on_system(s, MS(t), DBW_PLANT_REQ_DISABLE, 0);
    dbw_plant_steer_on_cmd(s, MS(t + 20), angle, 0.0);
    return dbw_plant_steer_on_system(s, MS(t + 20), DBW_PLANT_REQ_ENABLE, 0);
}

static void enables_on_disable_to_enable_edge(void **state)
{
    (void)state;
    struct dbw_plant_steer s;
    steer_new(&s);
    assert_int_equal(steer_engage(&s, 0, 0.1), 1);
    assert_true(s.plc.enabled);
    struct dbw_plant_steer_report r;
    dbw_plant_steer_report(&s, MS(20), &r);
    assert_true(r.enabled);
    assert_int_equal(r.disengage_reason, DBW_PLANT_DIS_NONE);
}

static void refuses_enable_without_edge(void **state)
{
    (void)state;
    struct dbw_plant_steer s;
    steer_new(&s);
    dbw_plant_steer_on_heartbeat(&s, MS(0));
    dbw_plant_steer_on_cmd(&s, MS(0), 0.1, 0.0);
    /* ENABLE from the start (previous request NONE) */
    assert_int_equal(dbw_plant_steer_on_system(&s, MS(0), DBW_PLANT_REQ_ENABLE, 0), 0);
    assert_int_equal(dbw_plant_steer_on_system(&s, MS(20), DBW_PLANT_REQ_ENABLE, 0), 0);
    assert_false(s.plc.enabled);
    assert_int_equal(s.plc.last_refuse, DBW_PLANT_REFUSE_NO_EDGE);
    assert_int_equal(s.plc.refused[DBW_PLANT_REFUSE_NO_EDGE], 1); /* one attempt, not per frame */
    /* NONE then ENABLE is no edge either */
    dbw_plant_steer_on_system(&s, MS(40), DBW_PLANT_REQ_NONE, 0);
    assert_int_equal(dbw_plant_steer_on_system(&s, MS(60), DBW_PLANT_REQ_ENABLE, 0), 0);
    /* a DISABLE older than the system command timeout no longer makes an edge */
    dbw_plant_steer_on_system(&s, MS(80), DBW_PLANT_REQ_DISABLE, 0);
    steer_run(&s, 80, 200);
    dbw_plant_steer_on_cmd(&s, MS(200), 0.1, 0.0);
    dbw_plant_steer_on_heartbeat(&s, MS(200));
    assert_int_equal(dbw_plant_steer_on_system(&s, MS(200), DBW_PLANT_REQ_ENABLE, 0), 0);
    assert_false(s.plc.enabled);
}

static void refuses_enable_with_fault(void **state)
{
    (void)state;
    struct dbw_plant_steer s;
    steer_new(&s);
    dbw_plant_steer_set_faults(&s, DBW_PLANT_STEER_FAULT_DRIVE);
    assert_int_equal(steer_engage(&s, 0, 0.1), 0);
    assert_int_equal(s.plc.last_refuse, DBW_PLANT_REFUSE_FAULT);
    dbw_plant_steer_set_faults(&s, 0);
    assert_int_equal(steer_engage(&s, 40, 0.1), 1);
}

static void refuses_enable_with_stale_command(void **state)
{
    (void)state;
    struct dbw_plant_steer s;
    steer_new(&s);
    dbw_plant_steer_on_heartbeat(&s, MS(0));
    dbw_plant_steer_on_cmd(&s, MS(0), 0.1, 0.0);
    dbw_plant_steer_on_heartbeat(&s, MS(120));
    dbw_plant_steer_on_system(&s, MS(100), DBW_PLANT_REQ_DISABLE, 0);
    /* the command is 120 ms old (timeout 100 ms) */
    assert_int_equal(dbw_plant_steer_on_system(&s, MS(120), DBW_PLANT_REQ_ENABLE, 0), 0);
    assert_int_equal(s.plc.last_refuse, DBW_PLANT_REFUSE_STALE_CMD);
    /* no command at all */
    struct dbw_plant_steer t;
    steer_new(&t);
    dbw_plant_steer_on_heartbeat(&t, MS(0));
    dbw_plant_steer_on_system(&t, MS(0), DBW_PLANT_REQ_DISABLE, 0);
    assert_int_equal(dbw_plant_steer_on_system(&t, MS(20), DBW_PLANT_REQ_ENABLE, 0), 0);
    assert_int_equal(t.plc.last_refuse, DBW_PLANT_REFUSE_STALE_CMD);
    /* no heartbeat */
    struct dbw_plant_steer u;
    steer_new(&u);
    dbw_plant_steer_on_cmd(&u, MS(0), 0.0, 0.0);
    dbw_plant_steer_on_system(&u, MS(0), DBW_PLANT_REQ_DISABLE, 0);
    assert_int_equal(dbw_plant_steer_on_system(&u, MS(20), DBW_PLANT_REQ_ENABLE, 0), 0);
    assert_int_equal(u.plc.last_refuse, DBW_PLANT_REFUSE_HEARTBEAT);
}

static void watchdog_disengages_at_100_ms_and_holds(void **state)
{
    (void)state;
    struct dbw_plant_steer s;
    steer_new(&s);
    assert_int_equal(steer_engage(&s, 0, 0.2), 1);
    /* last command at 20 ms; heartbeat keeps coming */
    for (int t = 20; t < 119; t++) {
        if (t % 100 == 0)
            dbw_plant_steer_on_heartbeat(&s, MS(t));
        dbw_plant_steer_step(&s, MS(t), 1e-3, s.setpoint_rad);
    }
    assert_true(s.plc.enabled); /* 98 ms after the last command */
    double before = s.setpoint_rad;
    dbw_plant_steer_step(&s, MS(119), 1e-3, before);
    assert_true(s.plc.enabled); /* 99 ms */
    double held = s.setpoint_rad;
    dbw_plant_steer_step(&s, MS(120), 1e-3, held); /* 100 ms: timeout */
    assert_false(s.plc.enabled);
    assert_int_equal(s.plc.reason, DBW_PLANT_DIS_CMD_TIMEOUT);
    struct dbw_plant_steer_report r;
    dbw_plant_steer_report(&s, MS(120), &r);
    assert_true(r.fault_cmd_timeout);
    assert_int_equal(r.disengage_reason, DBW_PLANT_DIS_CMD_TIMEOUT);
    /* held: a late command does not move the setpoint */
    dbw_plant_steer_on_cmd(&s, MS(130), -0.4, 0.0);
    double after = steer_run(&s, 121, 400);
    assert_float_equal(after, held, 1e-12);
    /* the gateway re-engages only through a new edge; that clears the bit */
    assert_int_equal(steer_engage(&s, 400, 0.0), 1);
    dbw_plant_steer_report(&s, MS(420), &r);
    assert_false(r.fault_cmd_timeout);
}

/* The bad-frame policy: a rejected command (any reason) is counted and
 * latches FAULT_CMD_E2E, but never disengages and never reaches the setpoint. */
static void a_rejected_command_is_counted_and_the_plc_keeps_driving(void **state)
{
    (void)state;
    static const enum dbw_plant_reject why[] = {DBW_PLANT_REJ_CRC, DBW_PLANT_REJ_COUNTER,
                                                DBW_PLANT_REJ_DLC, DBW_PLANT_REJ_RANGE};
    for (size_t k = 0; k < 4; k++) {
        struct dbw_plant_steer s;
        steer_new(&s);
        assert_int_equal(steer_engage(&s, 0, 0.05), 1);
        for (int t = 20; t < 400; t += 20) {
            dbw_plant_steer_on_cmd(&s, MS(t), 0.05, 0.0);
            dbw_plant_steer_on_heartbeat(&s, MS(t));
        }
        double sp = steer_run(&s, 20, 400);
        assert_float_equal(sp, 0.05, 1e-9);
        dbw_plant_steer_on_reject(&s, why[k]);
        assert_true(s.plc.enabled);
        assert_int_equal(s.plc.reason, DBW_PLANT_DIS_NONE);
        assert_int_equal(s.plc.rejected[why[k]], 1);
        struct dbw_plant_steer_report r;
        dbw_plant_steer_report(&s, MS(400), &r);
        assert_true(r.fault_cmd_e2e);
        assert_true(r.enabled);
        for (int t = 400; t < 600; t += 20)
            dbw_plant_steer_on_cmd(&s, MS(t), 0.05, 0.0);
        assert_float_equal(steer_run(&s, 400, 600), 0.05, 1e-12);
        assert_true(s.plc.enabled);
        /* the E2E bit clears at the next enable */
        dbw_plant_steer_on_system(&s, MS(600), DBW_PLANT_REQ_DISABLE, 0);
        dbw_plant_steer_on_heartbeat(&s, MS(610));
        dbw_plant_steer_on_cmd(&s, MS(610), 0.05, 0.0);
        assert_int_equal(dbw_plant_steer_on_system(&s, MS(620), DBW_PLANT_REQ_ENABLE, 0), 1);
        dbw_plant_steer_report(&s, MS(620), &r);
        assert_false(r.fault_cmd_e2e);
    }
}

/* Invalid frames are not commands: the watchdog disengages 100 ms after the
 * last VALID command however many rejected ones arrived since. */
static void the_watchdog_counts_from_the_last_valid_command(void **state)
{
    (void)state;
    struct dbw_plant_steer s;
    steer_new(&s);
    assert_int_equal(steer_engage(&s, 0, 0.05), 1);
    for (int t = 40; t <= 200; t += 20) {
        dbw_plant_steer_on_cmd(&s, MS(t), 0.05, 0.0);
        dbw_plant_steer_on_heartbeat(&s, MS(t));
    }
    steer_run(&s, 20, 201);
    for (int t = 210; t < 400; t += 20)
        dbw_plant_steer_on_reject(&s, DBW_PLANT_REJ_CRC); /* the stream goes bad */
    int off = -1;
    for (int t = 201; t < 400 && off < 0; t++) {
        dbw_plant_steer_step(&s, MS(t), 1e-3, 0.05);
        if (!s.plc.enabled)
            off = t;
    }
    assert_int_equal(off, 300); /* last valid command at 200 ms */
    assert_int_equal(s.plc.reason, DBW_PLANT_DIS_CMD_TIMEOUT);
}

/* The receiver's alarms disengage at once: BURST with E2E_ERROR (FAULT_CMD_E2E
 * set), CONFLICT with SENDER_CONFLICT; the setpoint is held; both PLCs. */
static void burst_and_conflict_alarms_disengage_with_their_reason(void **state)
{
    (void)state;
    for (int k = 0; k < 2; k++) {
        struct dbw_plant_steer s;
        steer_new(&s);
        assert_int_equal(steer_engage(&s, 0, 0.05), 1);
        steer_run(&s, 20, 100);
        if (k == 0)
            dbw_plant_plc_burst(&s.plc);
        else
            dbw_plant_plc_conflict(&s.plc);
        assert_false(s.plc.enabled);
        int want = k == 0 ? DBW_PLANT_DIS_E2E_ERROR : DBW_PLANT_DIS_SENDER_CONFLICT;
        assert_int_equal(s.plc.reason, want);
        assert_int_equal(k == 0 ? s.plc.bursts : s.plc.conflicts, 1);
        struct dbw_plant_steer_report r;
        dbw_plant_steer_report(&s, MS(100), &r);
        assert_int_equal(r.disengage_reason, want);
        assert_int_equal(r.fault_cmd_e2e, k == 0);
        dbw_plant_steer_on_cmd(&s, MS(100), 0.3, 0.0); /* a later command moves nothing */
        assert_float_equal(steer_run(&s, 100, 300), 0.05, 1e-9);
    }
    struct dbw_plant_trac t;
    struct dbw_plant_trac_cfg c = {.tm = TM,
                                   .cmd_timeout_ns = MS(100),
                                   .mass_kg = 200,
                                   .drive_force_max_n = 500,
                                   .brake_force_max_n = 1500,
                                   .accel_max_m_s2 = 1,
                                   .decel_max_m_s2 = 2,
                                   .stop_decel_m_s2 = 1,
                                   .kp_1_s = 1,
                                   .ki_1_s2 = 0.1,
                                   .integ_max_m_s2 = 1,
                                   .hold_brake = 0.3,
                                   .standstill_m_s = 0.05};
    dbw_plant_trac_init(&t, &c, 0.0);
    t.plc.enabled = true; /* engaged (the handshake is tested above) */
    dbw_plant_plc_conflict(&t.plc);
    assert_false(t.plc.enabled);
    assert_int_equal(t.plc.reason, DBW_PLANT_DIS_SENDER_CONFLICT);
}

static void position_loop_follows_command_and_rate_limit(void **state)
{
    (void)state;
    struct dbw_plant_steer s;
    steer_new(&s);
    assert_int_equal(steer_engage(&s, 0, 0.3), 1);
    double sp = 0.0;
    for (int t = 20; t < 520; t++) {
        if (t % 20 == 0) {
            dbw_plant_steer_on_cmd(&s, MS(t), 0.3, 0.0);
            dbw_plant_steer_on_heartbeat(&s, MS(t));
        }
        sp = dbw_plant_steer_step(&s, MS(t), 1e-3, sp);
    }
    assert_float_equal(sp, 0.3, 1e-12); /* RATE_LIMIT 0: the drive's own limit acts */
    /* a command RATE_LIMIT below the drive's is honoured; angle clamped to 0.5 */
    struct dbw_plant_steer u;
    steer_new(&u);
    assert_int_equal(steer_engage(&u, 0, 0.9), 1);
    sp = 0.0;
    for (int t = 20; t < 5520; t++) {
        if (t % 20 == 0)
            dbw_plant_steer_on_cmd(&u, MS(t), 0.9, 0.1);
        if (t % 100 == 0)
            dbw_plant_steer_on_heartbeat(&u, MS(t));
        sp = dbw_plant_steer_step(&u, MS(t), 1e-3, sp);
        if (t == 1019)
            assert_float_equal(sp, 0.1, 1e-9);
    }
    assert_float_equal(sp, 0.5, 1e-9);
}

static void override_latches_until_cleared(void **state)
{
    (void)state;
    struct dbw_plant_steer s;
    steer_new(&s);
    assert_int_equal(steer_engage(&s, 0, 0.0), 1);
    dbw_plant_steer_override(&s, true);
    assert_false(s.plc.enabled);
    assert_int_equal(s.plc.reason, DBW_PLANT_DIS_OVERRIDE);
    dbw_plant_steer_override(&s, false);
    assert_int_equal(steer_engage(&s, 40, 0.0), 0);
    assert_int_equal(s.plc.last_refuse, DBW_PLANT_REFUSE_OVERRIDE);
    dbw_plant_steer_on_system(&s, MS(80), DBW_PLANT_REQ_CLEAR_OVERRIDE, 0);
    assert_false(s.plc.override_latched);
    assert_int_equal(steer_engage(&s, 100, 0.0), 1);
}

static void disable_and_estop_reasons(void **state)
{
    (void)state;
    struct dbw_plant_steer s;
    steer_new(&s);
    assert_int_equal(steer_engage(&s, 0, 0.0), 1);
    dbw_plant_steer_on_system(&s, MS(40), DBW_PLANT_REQ_DISABLE, 1);
    assert_int_equal(s.plc.reason, DBW_PLANT_DIS_COMMANDED);
    assert_int_equal(steer_engage(&s, 60, 0.0), 1);
    dbw_plant_steer_on_system(&s, MS(100), DBW_PLANT_REQ_DISABLE, DBW_PLANT_SYS_REASON_ESTOP);
    assert_int_equal(s.plc.reason, DBW_PLANT_DIS_ESTOP);
    /* heartbeat timeout */
    assert_int_equal(steer_engage(&s, 120, 0.0), 1);
    for (int t = 140; t < 600; t++) {
        if (t % 20 == 0)
            dbw_plant_steer_on_cmd(&s, MS(t), 0.0, 0.0);
        dbw_plant_steer_step(&s, MS(t), 1e-3, 0.0);
    }
    assert_false(s.plc.enabled);
    assert_int_equal(s.plc.reason, DBW_PLANT_DIS_HEARTBEAT_TIMEOUT);
}

/* ---- traction -------------------------------------------------------------- */

static void trac_new(struct dbw_plant_trac *t, double v)
{
    struct dbw_plant_trac_cfg c = {.tm = TM,
                                   .cmd_timeout_ns = MS(100),
                                   .mass_kg = 250,
                                   .drive_force_max_n = 800,
                                   .brake_force_max_n = 1800,
                                   .rolling_resist_n = 100,
                                   .accel_max_m_s2 = 1.0,
                                   .decel_max_m_s2 = 2.5,
                                   .stop_decel_m_s2 = 1.5,
                                   .kp_1_s = 1.5,
                                   .ki_1_s2 = 0.5,
                                   .integ_max_m_s2 = 1.0,
                                   .hold_brake = 0.3,
                                   .standstill_m_s = 0.05};
    dbw_plant_trac_init(t, &c, v);
}

/* a point mass with the same forces (no lag): enough to check the loop */
static double mass_step(double v, double th, double br, double dt)
{
    double f = th * 800 - (v > 0 ? br * 1800 + 100 : 0);
    v += f / 250 * dt;
    return v < 0 ? 0 : v;
}

static void trac_throttle_brake_mode_and_stop_on_timeout(void **state)
{
    (void)state;
    struct dbw_plant_trac t;
    trac_new(&t, 0.0);
    dbw_plant_trac_on_heartbeat(&t, MS(0));
    dbw_plant_trac_on_tb_cmd(&t, MS(0), 0.3, 0.0);
    dbw_plant_trac_on_system(&t, MS(0), DBW_PLANT_REQ_DISABLE, 0);
    assert_int_equal(dbw_plant_trac_on_system(&t, MS(20), DBW_PLANT_REQ_ENABLE, 0), 1);
    assert_int_equal(t.mode, DBW_PLANT_TRAC_THROTTLE_BRAKE);
    double v = 0, th, br;
    for (int k = 20; k < 3000; k++) {
        if (k % 20 == 0)
            dbw_plant_trac_on_tb_cmd(&t, MS(k), 0.3, 0.0);
        if (k % 100 == 0)
            dbw_plant_trac_on_heartbeat(&t, MS(k));
        dbw_plant_trac_step(&t, MS(k), 1e-3, v, &th, &br);
        assert_float_equal(th, 0.3, 1e-12);
        v = mass_step(v, th, br, 1e-3);
    }
    double v_stop = v;
    assert_true(v_stop > 1.5);
    /* commands stop at 2980 ms: timeout, then a controlled stop */
    double vmin_rate = 0.0;
    int stopped_at = -1;
    for (int k = 3000; k < 8000; k++) {
        if (k % 100 == 0)
            dbw_plant_trac_on_heartbeat(&t, MS(k));
        dbw_plant_trac_step(&t, MS(k), 1e-3, v, &th, &br);
        double nv = mass_step(v, th, br, 1e-3);
        double a = (nv - v) / 1e-3;
        if (a < vmin_rate)
            vmin_rate = a;
        v = nv;
        if (v == 0.0 && stopped_at < 0)
            stopped_at = k;
    }
    assert_false(t.plc.enabled);
    assert_int_equal(t.plc.reason, DBW_PLANT_DIS_CMD_TIMEOUT);
    assert_true(stopped_at > 0);
    /* deceleration bounded near the stop ramp (1.5 m/s^2; PI overshoot < 0.8) */
    assert_true(vmin_rate > -2.3);
    /* stop time about v / 1.5 (+ the 100 ms timeout), generously bounded */
    double ts = (stopped_at - 3000) * 1e-3;
    assert_true(ts > 0.5 * v_stop / 1.5 && ts < 2.0 * v_stop / 1.5 + 0.5);
    assert_true(br >= 0.3 - 1e-12 && th == 0.0); /* hold brake at standstill */
}

static void trac_speed_mode_tracks_setpoint(void **state)
{
    (void)state;
    struct dbw_plant_trac t;
    trac_new(&t, 0.0);
    dbw_plant_trac_on_heartbeat(&t, MS(0));
    dbw_plant_trac_on_speed_cmd(&t, MS(0), 2.0, 0.0, 0.0);
    dbw_plant_trac_on_system(&t, MS(0), DBW_PLANT_REQ_DISABLE, 0);
    assert_int_equal(dbw_plant_trac_on_system(&t, MS(20), DBW_PLANT_REQ_ENABLE, 0), 1);
    assert_int_equal(t.mode, DBW_PLANT_TRAC_SPEED);
    double v = 0, th, br;
    for (int k = 20; k < 10000; k++) {
        if (k % 20 == 0)
            dbw_plant_trac_on_speed_cmd(&t, MS(k), 2.0, 0.0, 0.0);
        if (k % 100 == 0)
            dbw_plant_trac_on_heartbeat(&t, MS(k));
        dbw_plant_trac_step(&t, MS(k), 1e-3, v, &th, &br);
        assert_false(th > 0.0 && br > 0.0);
        v = mass_step(v, th, br, 1e-3);
    }
    assert_float_equal(v, 2.0, 0.02);
}

static void trac_conflict_refuses_enable(void **state)
{
    (void)state;
    struct dbw_plant_trac t;
    trac_new(&t, 0.0);
    dbw_plant_trac_on_heartbeat(&t, MS(0));
    dbw_plant_trac_on_speed_cmd(&t, MS(0), 1.0, 0.0, 0.0);
    dbw_plant_trac_on_tb_cmd(&t, MS(0), 0.1, 0.0);
    dbw_plant_trac_on_system(&t, MS(0), DBW_PLANT_REQ_DISABLE, 0);
    assert_int_equal(dbw_plant_trac_on_system(&t, MS(20), DBW_PLANT_REQ_ENABLE, 0), 0);
    assert_int_equal(t.plc.last_refuse, DBW_PLANT_REFUSE_CONFLICT);
    dbw_plant_trac_set_faults(&t, DBW_PLANT_TRAC_FAULT_BRAKE);
    dbw_plant_trac_on_system(&t, MS(40), DBW_PLANT_REQ_DISABLE, 0);
    assert_int_equal(dbw_plant_trac_on_system(&t, MS(60), DBW_PLANT_REQ_ENABLE, 0), 0);
    assert_int_equal(t.plc.last_refuse, DBW_PLANT_REFUSE_FAULT);
}

/* The override latch can only be cleared once the driver let go: a
 * CLEAR_OVERRIDE while the override is still active leaves it latched (and
 * the enable refused); after the release the same request clears it. */
static void override_clear_is_ignored_while_the_override_is_active(void **state)
{
    (void)state;
    struct dbw_plant_steer s;
    steer_new(&s);
    assert_int_equal(steer_engage(&s, 0, 0.0), 1);
    dbw_plant_steer_override(&s, true);
    dbw_plant_steer_on_system(&s, MS(40), DBW_PLANT_REQ_CLEAR_OVERRIDE, 0);
    assert_true(s.plc.override_latched);
    assert_int_equal(steer_engage(&s, 60, 0.0), 0);
    assert_int_equal(s.plc.last_refuse, DBW_PLANT_REFUSE_OVERRIDE);
    dbw_plant_steer_override(&s, false);
    assert_true(s.plc.override_latched); /* releasing alone does not clear it */
    dbw_plant_steer_on_system(&s, MS(100), DBW_PLANT_REQ_CLEAR_OVERRIDE, 0);
    assert_false(s.plc.override_latched);
    assert_int_equal(steer_engage(&s, 120, 0.0), 1);
}

/* A fault seen while never engaged is reported (E2E_ERROR after a burst of
 * rejected frames; a single rejected frame is only counted), and a later
 * DISABLE does not overwrite it with COMMANDED. */
static void a_fault_before_the_first_engagement_is_reported(void **state)
{
    (void)state;
    struct dbw_plant_steer s;
    steer_new(&s);
    dbw_plant_steer_on_reject(&s, DBW_PLANT_REJ_CRC);
    assert_int_equal(s.plc.reason, DBW_PLANT_DIS_NONE);
    assert_int_equal(s.plc.rejected[DBW_PLANT_REJ_CRC], 1);
    dbw_plant_plc_burst(&s.plc);
    assert_false(s.plc.enabled);
    assert_int_equal(s.plc.reason, DBW_PLANT_DIS_E2E_ERROR);
    assert_int_equal(s.plc.disengagements, 0);
    struct dbw_plant_steer_report r;
    dbw_plant_steer_report(&s, MS(0), &r);
    assert_int_equal(r.disengage_reason, DBW_PLANT_DIS_E2E_ERROR);
    dbw_plant_steer_on_system(&s, MS(20), DBW_PLANT_REQ_DISABLE, 0);
    assert_int_equal(s.plc.reason, DBW_PLANT_DIS_E2E_ERROR);
    /* a fresh PLC that only sees a DISABLE keeps NONE */
    steer_new(&s);
    dbw_plant_steer_on_system(&s, MS(0), DBW_PLANT_REQ_DISABLE, 0);
    assert_int_equal(s.plc.reason, DBW_PLANT_DIS_NONE);
}

/* The traction PLC engages only on a fresh command of exactly one kind:
 * none at all, or one older than its 100 ms timeout, is refused as stale. */
static void trac_refuses_enable_without_a_fresh_command(void **state)
{
    (void)state;
    struct dbw_plant_trac t;
    trac_new(&t, 0.0);
    dbw_plant_trac_on_heartbeat(&t, MS(0));
    dbw_plant_trac_on_system(&t, MS(0), DBW_PLANT_REQ_DISABLE, 0);
    assert_int_equal(dbw_plant_trac_ready(&t, MS(20)), DBW_PLANT_REFUSE_STALE_CMD);
    assert_int_equal(dbw_plant_trac_on_system(&t, MS(20), DBW_PLANT_REQ_ENABLE, 0), 0);
    assert_false(t.plc.enabled);
    assert_int_equal(t.plc.last_refuse, DBW_PLANT_REFUSE_STALE_CMD);
    /* a throttle/brake command, then 100 ms without one: stale again */
    dbw_plant_trac_on_tb_cmd(&t, MS(40), 0.0, 0.2);
    assert_int_equal(dbw_plant_trac_ready(&t, MS(139)), DBW_PLANT_REFUSE_NONE);
    assert_int_equal(dbw_plant_trac_ready(&t, MS(140)), DBW_PLANT_REFUSE_STALE_CMD);
    dbw_plant_trac_on_heartbeat(&t, MS(140));
    dbw_plant_trac_on_system(&t, MS(140), DBW_PLANT_REQ_DISABLE, 0);
    assert_int_equal(dbw_plant_trac_on_system(&t, MS(160), DBW_PLANT_REQ_ENABLE, 0), 0);
    assert_int_equal(t.plc.last_refuse, DBW_PLANT_REFUSE_STALE_CMD);
}

/* FAULT_CMD_CONFLICT is set exactly while both command kinds are fresh, and
 * each hardware fault bit reports only its own fault. */
static void trac_report_bits_follow_their_own_cause(void **state)
{
    (void)state;
    struct dbw_plant_trac t;
    struct dbw_plant_trac_report r;
    double th, br;
    trac_new(&t, 0.0);
    dbw_plant_trac_on_tb_cmd(&t, MS(0), 0.0, 0.2);
    dbw_plant_trac_step(&t, MS(10), 1e-3, 0.0, &th, &br);
    dbw_plant_trac_report(&t, MS(10), th, br, &r);
    assert_false(r.fault_cmd_conflict);
    dbw_plant_trac_on_speed_cmd(&t, MS(20), 1.0, 0.0, 0.0);
    dbw_plant_trac_step(&t, MS(30), 1e-3, 0.0, &th, &br);
    dbw_plant_trac_report(&t, MS(30), th, br, &r);
    assert_true(r.fault_cmd_conflict);
    dbw_plant_trac_step(&t, MS(110), 1e-3, 0.0, &th, &br); /* tb stale, speed fresh */
    dbw_plant_trac_report(&t, MS(110), th, br, &r);
    assert_false(r.fault_cmd_conflict);
    static const struct {
        unsigned f;
        bool thr, brk, sensor;
    } c[] = {{DBW_PLANT_TRAC_FAULT_THROTTLE, true, false, false},
             {DBW_PLANT_TRAC_FAULT_BRAKE, false, true, false},
             {DBW_PLANT_TRAC_FAULT_SPEED_SENSOR, false, false, true},
             {0, false, false, false}};
    for (size_t i = 0; i < sizeof c / sizeof c[0]; i++) {
        dbw_plant_trac_set_faults(&t, c[i].f);
        dbw_plant_trac_report(&t, MS(120), 0.0, 0.0, &r);
        assert_int_equal(r.fault_throttle, c[i].thr);
        assert_int_equal(r.fault_brake, c[i].brk);
        assert_int_equal(r.fault_speed_sensor, c[i].sensor);
    }
}

/* Engaging in speed mode while rolling is bumpless: the ramp starts at the
 * measured speed (2 m/s), so a 2 m/s command neither brakes nor leaves the
 * rolling-resistance throttle (100 N / 800 N = 0.125), even after the
 * disabled PLC's own stop ramp had brought its reference down. */
static void trac_engages_in_speed_mode_from_the_measured_speed(void **state)
{
    (void)state;
    struct dbw_plant_trac t;
    double th, br;
    trac_new(&t, 2.0);
    for (int k = 0; k < 1000; k++) /* disabled, the car coasting at 2 m/s: ref ramps down */
        dbw_plant_trac_step(&t, MS(k), 1e-3, 2.0, &th, &br);
    assert_true(t.v_ref_m_s < 1.0);
    dbw_plant_trac_on_heartbeat(&t, MS(1000));
    dbw_plant_trac_on_speed_cmd(&t, MS(1000), 2.0, 0.0, 0.0);
    dbw_plant_trac_on_system(&t, MS(1000), DBW_PLANT_REQ_DISABLE, 0);
    dbw_plant_trac_step(&t, MS(1010), 1e-3, 2.0, &th, &br);
    dbw_plant_trac_on_speed_cmd(&t, MS(1020), 2.0, 0.0, 0.0);
    assert_int_equal(dbw_plant_trac_on_system(&t, MS(1020), DBW_PLANT_REQ_ENABLE, 0), 1);
    dbw_plant_trac_step(&t, MS(1021), 1e-3, 2.0, &th, &br);
    assert_float_equal(br, 0.0, 1e-12);
    assert_float_equal(th, 100.0 / 800.0, 1e-9);
    assert_float_equal(t.v_ref_m_s, 2.0, 1e-12);
}

/* Speed mode ramps its reference at the configured limits: up at
 * accel_max 1.0 m/s^2, down at decel_max 2.5 m/s^2 (by hand: 0 -> 0.5 m/s
 * in 0.5 s, then 0.5 -> 0.25 m/s in 0.1 s). */
static void trac_speed_reference_ramps_at_the_accel_and_decel_limits(void **state)
{
    (void)state;
    struct dbw_plant_trac t;
    double th, br;
    trac_new(&t, 0.0);
    dbw_plant_trac_on_heartbeat(&t, MS(0));
    dbw_plant_trac_on_speed_cmd(&t, MS(0), 2.0, 0.0, 0.0);
    dbw_plant_trac_on_system(&t, MS(0), DBW_PLANT_REQ_DISABLE, 0);
    assert_int_equal(dbw_plant_trac_on_system(&t, MS(20), DBW_PLANT_REQ_ENABLE, 0), 1);
    for (int k = 21; k <= 520; k++) { /* 500 steps of 1 ms */
        if (k % 20 == 0) {
            dbw_plant_trac_on_speed_cmd(&t, MS(k), 2.0, 0.0, 0.0);
            dbw_plant_trac_on_heartbeat(&t, MS(k));
        }
        dbw_plant_trac_step(&t, MS(k), 1e-3, 0.0, &th, &br);
    }
    assert_true(t.plc.enabled);
    assert_float_equal(t.v_ref_m_s, 0.5, 1e-9);
    /* then a 0 m/s command: down at 2.5 m/s^2, 0.5 -> 0.25 m/s in 0.1 s */
    dbw_plant_trac_on_speed_cmd(&t, MS(520), 0.0, 0.0, 0.0);
    for (int k = 521; k <= 620; k++) {
        if (k % 20 == 0) {
            dbw_plant_trac_on_speed_cmd(&t, MS(k), 0.0, 0.0, 0.0);
            dbw_plant_trac_on_heartbeat(&t, MS(k));
        }
        dbw_plant_trac_step(&t, MS(k), 1e-3, 0.5, &th, &br);
    }
    assert_true(t.plc.enabled);
    assert_float_equal(t.v_ref_m_s, 0.5 - 2.5 * 0.1, 1e-9);
}

/* The diagnostic names, one per value, "?" outside. */
static void plant_reason_names_are_distinct_and_bounded(void **state)
{
    (void)state;
    static const char *const dis[] = {"none",           "commanded",         "override",
                                      "cmd_timeout",    "heartbeat_timeout", "e2e_error",
                                      "actuator_fault", "sensor_fault",      "estop",
                                      "power",          "sender_conflict",   "auth"};
    for (int i = 0; i < 12; i++)
        assert_string_equal(dbw_plant_disengage_name(i), dis[i]);
    static const char *const ref[] = {"none",      "no_edge",   "override", "fault",
                                      "heartbeat", "stale_cmd", "conflict"};
    assert_int_equal(DBW_PLANT_REFUSE_COUNT, 7);
    for (int i = 0; i < DBW_PLANT_REFUSE_COUNT; i++)
        assert_string_equal(dbw_plant_refuse_name(i), ref[i]);
    static const char *const rej[] = {"crc", "counter", "dlc", "range", "auth"};
    assert_int_equal(DBW_PLANT_REJ_COUNT, 5);
    for (int i = 0; i < DBW_PLANT_REJ_COUNT; i++)
        assert_string_equal(dbw_plant_reject_name(i), rej[i]);
    assert_string_equal(dbw_plant_disengage_name(12), "?");
    assert_string_equal(dbw_plant_reject_name(DBW_PLANT_REJ_COUNT), "?");
    assert_string_equal(dbw_plant_refuse_name(DBW_PLANT_REFUSE_COUNT), "?");
    assert_string_equal(dbw_plant_reject_name(-1), "?");
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(enables_on_disable_to_enable_edge),
        cmocka_unit_test(refuses_enable_without_edge),
        cmocka_unit_test(refuses_enable_with_fault),
        cmocka_unit_test(refuses_enable_with_stale_command),
        cmocka_unit_test(watchdog_disengages_at_100_ms_and_holds),
        cmocka_unit_test(a_rejected_command_is_counted_and_the_plc_keeps_driving),
        cmocka_unit_test(the_watchdog_counts_from_the_last_valid_command),
        cmocka_unit_test(burst_and_conflict_alarms_disengage_with_their_reason),
        cmocka_unit_test(position_loop_follows_command_and_rate_limit),
        cmocka_unit_test(override_latches_until_cleared),
        cmocka_unit_test(disable_and_estop_reasons),
        cmocka_unit_test(trac_throttle_brake_mode_and_stop_on_timeout),
        cmocka_unit_test(trac_speed_mode_tracks_setpoint),
        cmocka_unit_test(trac_conflict_refuses_enable),
        cmocka_unit_test(override_clear_is_ignored_while_the_override_is_active),
        cmocka_unit_test(a_fault_before_the_first_engagement_is_reported),
        cmocka_unit_test(trac_refuses_enable_without_a_fresh_command),
        cmocka_unit_test(trac_report_bits_follow_their_own_cause),
        cmocka_unit_test(trac_engages_in_speed_mode_from_the_measured_speed),
        cmocka_unit_test(trac_speed_reference_ramps_at_the_accel_and_decel_limits),
        cmocka_unit_test(plant_reason_names_are_distinct_and_bounded),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
