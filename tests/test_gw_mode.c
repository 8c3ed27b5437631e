/* test_gw_mode.c: the mode machine of dbw-gatewayd (pure). */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <string.h>

#include <cmocka.h>

#include "dbw_test_assert.h"

#include "can/dbw_can_codec.h"
#include "gateway/dbw_gw_mode.h"

#define MS DBW_NS_PER_MS

static struct dbw_gw_mode_input plc(dbw_time_ns now, bool enabled, double speed)
{
    struct dbw_gw_mode_input in;
    memset(&in, 0, sizeof in);
    in.now = now;
    in.reports_fresh = true;
    in.steer_enabled = in.trac_enabled = enabled;
    in.speed_known = true;
    in.speed_m_s = speed;
    return in;
}

/* IDLE -> STARTING -> RUNNING with the handshake; returns the time */
static dbw_time_ns to_running(struct dbw_gw_modem *m)
{
    struct dbw_gw_mode_output o;
    struct dbw_error e;
    dbw_gw_mode_init(m, NULL, 0);
    assert_status_err(dbw_gw_mode_start(m, 0, true, &e), DBW_OK, &e);
    dbw_gw_mode_step(m, &(struct dbw_gw_mode_input){.now = 0}, &o);
    /* safe default phase: DISABLE with safe commands, no following */
    assert_int_equal(o.mode, DBW_GW_STARTING);
    assert_int_equal(o.request, DBW_GW_REQ_DISABLE);
    assert_true(o.actuate);
    assert_false(o.follow);
    assert_true(o.stop);
    uint32_t seq0 = o.enable_seq;
    struct dbw_gw_mode_input in = plc(100 * MS, false, 0);
    dbw_gw_mode_step(m, &in, &o);
    assert_int_equal(o.request, DBW_GW_REQ_ENABLE);
    assert_int_equal(o.enable_seq, seq0 + 1); /* exactly one edge */
    in = plc(200 * MS, true, 0);
    assert_true(dbw_gw_mode_step(m, &in, &o));
    assert_int_equal(o.mode, DBW_GW_RUNNING);
    assert_true(o.follow);
    assert_false(o.stop);
    assert_int_equal(o.request, DBW_GW_REQ_NONE);
    return 200 * MS;
}

static void start_refused_without_path_or_when_not_idle(void **state)
{
    (void)state;
    struct dbw_gw_modem m;
    struct dbw_error e;
    dbw_gw_mode_init(&m, NULL, 0);
    assert_status_err(dbw_gw_mode_start(&m, 0, false, &e), DBW_E_STATE, &e);
    assert_non_null(strstr(e.msg, "no path"));
    assert_int_equal(m.mode, DBW_GW_IDLE);
    to_running(&m);
    assert_status_err(dbw_gw_mode_start(&m, 0, true, &e), DBW_E_STATE, &e);
    assert_non_null(strstr(e.msg, "RUNNING"));
}

static void handshake_then_stop_to_idle_with_disable(void **state)
{
    (void)state;
    struct dbw_gw_modem m;
    struct dbw_gw_mode_output o;
    struct dbw_error e;
    dbw_time_ns t = to_running(&m);
    assert_status_err(dbw_gw_mode_stop(&m, t, DBW_GW_REASON_OPERATOR, "operator", &e), DBW_OK, &e);
    assert_non_null(strstr(m.why, "stop requested by operator (reason 1)"));
    struct dbw_gw_mode_input in = plc(t + 100 * MS, true, 0.8);
    dbw_gw_mode_step(&m, &in, &o);
    assert_int_equal(o.mode, DBW_GW_STOPPING);
    assert_true(o.stop);
    assert_true(o.actuate);
    in = plc(t + 2000 * MS, true, 0.01);
    assert_true(dbw_gw_mode_step(&m, &in, &o));
    assert_int_equal(o.mode, DBW_GW_IDLE);
    assert_int_equal(o.request, DBW_GW_REQ_DISABLE);
    assert_int_equal(o.reason, DBW_GW_REASON_OPERATOR);
    assert_false(o.actuate);
    /* idle again: nothing to stop */
    assert_status_err(dbw_gw_mode_stop(&m, t, DBW_GW_REASON_OPERATOR, NULL, &e), DBW_E_STATE, &e);
}

static void path_end_brings_a_controlled_stop(void **state)
{
    (void)state;
    struct dbw_gw_modem m;
    struct dbw_gw_mode_output o;
    dbw_time_ns t = to_running(&m);
    struct dbw_gw_mode_input in = plc(t + 100 * MS, true, 1.0);
    in.at_end = true;
    assert_true(dbw_gw_mode_step(&m, &in, &o));
    assert_int_equal(o.mode, DBW_GW_STOPPING);
    assert_int_equal(m.stop_reason, DBW_GW_REASON_PATH_COMPLETE);
    in = plc(t + 3000 * MS, true, 0.0);
    dbw_gw_mode_step(&m, &in, &o);
    assert_int_equal(o.mode, DBW_GW_IDLE);
    assert_int_equal(o.reason, DBW_GW_REASON_PATH_COMPLETE);
}

static void enable_timeout_is_a_fault(void **state)
{
    (void)state;
    struct dbw_gw_modem m;
    struct dbw_gw_mode_output o;
    struct dbw_error e;
    dbw_gw_mode_init(&m, NULL, 0);
    dbw_gw_mode_start(&m, 0, true, &e);
    struct dbw_gw_mode_input in = plc(100 * MS, false, 0);
    dbw_gw_mode_step(&m, &in, &o);
    in.steer_enabled = true; /* traction never engages */
    uint32_t seq = o.enable_seq;
    dbw_time_ns t = 100 * MS;
    for (int edge = 1; edge < DBW_GW_ENABLE_TRIES; edge++) {
        /* timeout: back to safe defaults + DISABLE, then a new edge */
        in.now = t + 500 * MS;
        dbw_gw_mode_step(&m, &in, &o);
        assert_int_equal(o.mode, DBW_GW_STARTING);
        assert_int_equal(o.request, DBW_GW_REQ_DISABLE);
        in.now = t + 600 * MS;
        dbw_gw_mode_step(&m, &in, &o);
        assert_int_equal(o.request, DBW_GW_REQ_ENABLE);
        assert_int_equal(o.enable_seq, seq + (uint32_t)edge);
        t += 600 * MS;
    }
    in.now = t + 400 * MS;
    dbw_gw_mode_step(&m, &in, &o);
    assert_int_equal(o.mode, DBW_GW_STARTING);
    in.now = t + 500 * MS;
    assert_true(dbw_gw_mode_step(&m, &in, &o));
    assert_int_equal(o.mode, DBW_GW_SAFE_STOP);
    assert_int_equal(m.fault, DBW_GW_FAULT_ENABLE_TIMEOUT);
    assert_non_null(strstr(m.why, "traction disabled"));
    assert_non_null(strstr(m.why, "3 edges"));
    assert_non_null(strstr(m.why, "not enabled within 500 ms"));
}

static void plc_events_give_safe_stop_with_reason(void **state)
{
    (void)state;
    struct {
        int what;
        enum dbw_gw_fault want;
        const char *text;
    } cases[] = {
        {0, DBW_GW_FAULT_PLC_OVERRIDE, "override on the steering"},
        {1, DBW_GW_FAULT_PLC_FAULT, "traction PLC reports a fault"},
        {2, DBW_GW_FAULT_PLC_DISENGAGED, "steering PLC disengaged"},
        {3, DBW_GW_FAULT_PLC_REPORT, "older than its timeout"},
    };
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        struct dbw_gw_modem m;
        struct dbw_gw_mode_output o;
        dbw_time_ns t = to_running(&m);
        struct dbw_gw_mode_input in = plc(t + 100 * MS, true, 1.0);
        if (cases[i].what == 0)
            in.steer_override = true;
        else if (cases[i].what == 1)
            in.trac_fault = true;
        else if (cases[i].what == 2)
            in.steer_enabled = false;
        else
            in.reports_fresh = false;
        assert_true(dbw_gw_mode_step(&m, &in, &o));
        assert_int_equal(o.mode, DBW_GW_SAFE_STOP);
        assert_int_equal(m.fault, cases[i].want);
        assert_non_null(strstr(m.why, cases[i].text));
        assert_true(o.actuate); /* brake to a stop while the data allows */
        assert_true(o.stop);
        assert_false(o.follow);
        assert_int_equal(o.hb_state, 3);
    }
}

/* The PLC's DISENGAGE_REASON names the fault: E2E_ERROR -> e2e_error,
 * SENDER_CONFLICT -> sender_conflict, any other -> plc_disengaged; the text
 * names the PLC and its reason (the log, the event and the telemetry's mode). */
static void plc_disengage_reason_names_the_fault_and_the_text(void **state)
{
    (void)state;
    struct {
        bool steer;
        int reason;
        enum dbw_gw_fault want;
        const char *text;
    } cases[] = {
        {true, DBW_GW_PLC_E2E_ERROR, DBW_GW_FAULT_E2E, "steering PLC disengaged: E2E_ERROR"},
        {false, DBW_GW_PLC_E2E_ERROR, DBW_GW_FAULT_E2E, "traction PLC disengaged: E2E_ERROR"},
        {true, DBW_GW_PLC_SENDER_CONFLICT, DBW_GW_FAULT_SENDER_CONFLICT,
         "steering PLC disengaged: SENDER_CONFLICT (two counter sequences"},
        {true, DBW_GW_PLC_AUTH, DBW_GW_FAULT_AUTH,
         "steering PLC disengaged: AUTH (a burst of command frames that failed authentication"},
        {true, DBW_GW_PLC_CMD_TIMEOUT, DBW_GW_FAULT_PLC_DISENGAGED,
         "steering PLC disengaged: CMD_TIMEOUT"},
        {false, DBW_GW_PLC_HEARTBEAT_TIMEOUT, DBW_GW_FAULT_PLC_DISENGAGED,
         "traction PLC disengaged: HEARTBEAT_TIMEOUT"},
        {true, 15, DBW_GW_FAULT_PLC_DISENGAGED, "steering PLC disengaged: ?"},
    };
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        struct dbw_gw_modem m;
        struct dbw_gw_mode_output o;
        dbw_time_ns t = to_running(&m);
        struct dbw_gw_mode_input in = plc(t + 100 * MS, true, 1.0);
        if (cases[i].steer) {
            in.steer_enabled = false;
            in.steer_reason = cases[i].reason;
            in.trac_reason = DBW_GW_PLC_CMD_TIMEOUT; /* the other's reason is not used */
        } else {
            in.trac_enabled = false;
            in.trac_reason = cases[i].reason;
        }
        assert_true(dbw_gw_mode_step(&m, &in, &o));
        assert_int_equal(o.mode, DBW_GW_SAFE_STOP);
        assert_int_equal(m.fault, cases[i].want);
        assert_non_null(strstr(m.why, cases[i].text));
        char want[64];
        snprintf(want, sizeof want, "fault %s: ", dbw_gw_fault_name(cases[i].want));
        assert_non_null(strstr(m.why, want));
    }
}

/* The reason names are the DBC's value table of DISENGAGE_REASON (the
 * generated descriptor table is the independent reference). */
static void plc_reason_names_are_the_dbc_value_table(void **state)
{
    (void)state;
    const struct dbw_can_msg_desc *d = &minibaja_table[MINIBAJA_IDX_STEERING_REPORT];
    int k = dbw_can_signal_index(d, "DISENGAGE_REASON");
    assert_true(k >= 0);
    const struct dbw_can_signal_desc *sg = &d->signals[k];
    assert_int_equal(sg->n_choices, DBW_GW_PLC_REASON_COUNT);
    for (size_t i = 0; i < sg->n_choices; i++) {
        assert_int_equal(sg->choices[i], (int64_t)i);
        assert_string_equal(dbw_gw_plc_reason_name((int)i), sg->choice_names[i]);
    }
    assert_string_equal(dbw_gw_plc_reason_name(-1), "?");
    assert_string_equal(dbw_gw_plc_reason_name(DBW_GW_PLC_REASON_COUNT), "?");
}

static void daemon_fault_then_stop_then_disable_latched(void **state)
{
    (void)state;
    struct dbw_gw_modem m;
    struct dbw_gw_mode_output o;
    struct dbw_error e;
    dbw_time_ns t = to_running(&m);
    assert_true(dbw_gw_mode_fault(&m, t, DBW_GW_FAULT_GPS_LOST, "gps lost for 2.1 s"));
    assert_string_equal(dbw_gw_fault_name(m.fault), "gps_lost");
    assert_non_null(strstr(m.why, "gps lost for 2.1 s"));
    /* a second fault keeps the first reason */
    assert_false(dbw_gw_mode_fault(&m, t, DBW_GW_FAULT_BUS_OFF, "x"));
    assert_int_equal(m.fault, DBW_GW_FAULT_GPS_LOST);
    assert_status_err(dbw_gw_mode_reset(&m, t, &e), DBW_E_STATE, &e); /* still moving */
    struct dbw_gw_mode_input in = plc(t + 100 * MS, false, 0.5);
    dbw_gw_mode_step(&m, &in, &o);
    assert_int_equal(o.mode, DBW_GW_SAFE_STOP);
    assert_true(o.actuate);
    in = plc(t + 1500 * MS, false, 0.0);
    assert_true(dbw_gw_mode_step(&m, &in, &o));
    assert_false(o.actuate);
    assert_int_equal(o.request, DBW_GW_REQ_DISABLE);
    assert_int_equal(o.reason, DBW_GW_REASON_FAULT);
    /* latched until reset; start refused meanwhile */
    assert_status_err(dbw_gw_mode_start(&m, t, true, &e), DBW_E_STATE, &e);
    assert_status_err(dbw_gw_mode_reset(&m, t, &e), DBW_OK, &e);
    assert_int_equal(m.mode, DBW_GW_IDLE);
    assert_status_err(dbw_gw_mode_start(&m, t, true, &e), DBW_OK, &e);
}

static void safe_stop_with_unknown_speed_disables_at_once(void **state)
{
    (void)state;
    struct dbw_gw_modem m;
    struct dbw_gw_mode_output o;
    dbw_time_ns t = to_running(&m);
    dbw_gw_mode_fault(&m, t, DBW_GW_FAULT_BUS_OFF, "bus-off");
    struct dbw_gw_mode_input in = plc(t + 100 * MS, false, NAN);
    in.speed_known = false;
    in.reports_fresh = false;
    dbw_gw_mode_step(&m, &in, &o);
    assert_false(o.actuate);
    assert_int_equal(o.request, DBW_GW_REQ_DISABLE);
    assert_non_null(strstr(m.why, "speed unknown"));
}

static void faults_in_idle_change_nothing(void **state)
{
    (void)state;
    struct dbw_gw_modem m;
    dbw_gw_mode_init(&m, NULL, 0);
    assert_false(dbw_gw_mode_fault(&m, 0, DBW_GW_FAULT_SENSOR_TIMEOUT, "compass"));
    assert_int_equal(m.mode, DBW_GW_IDLE);
    struct dbw_gw_mode_config c;
    struct dbw_error e;
    dbw_gw_mode_config_default(&c);
    assert_status_err(dbw_gw_mode_config_check(&c, &e), DBW_OK, &e);
    c.enable_timeout_ns = 0;
    assert_status_err(dbw_gw_mode_config_check(&c, &e), DBW_E_RANGE, &e);
    assert_non_null(strstr(e.msg, "enable_timeout"));
    for (int i = 0; i < DBW_GW_MODE_COUNT; i++)
        assert_string_not_equal(dbw_gw_mode_name((enum dbw_gw_mode)i), "?");
    for (int i = 0; i < DBW_GW_FAULT_COUNT; i++)
        assert_string_not_equal(dbw_gw_fault_name((enum dbw_gw_fault)i), "?");
}

/* IDLE -> STARTING -> RUNNING starting at t0 (not at 0: a time base that
 * does not start at zero, as the daemon's monotonic clock); returns the time. */
static dbw_time_ns to_running_at(struct dbw_gw_modem *m, dbw_time_ns t0)
{
    struct dbw_gw_mode_output o;
    struct dbw_error e;
    dbw_gw_mode_init(m, NULL, t0);
    assert_status_err(dbw_gw_mode_start(m, t0, true, &e), DBW_OK, &e);
    struct dbw_gw_mode_input in = plc(t0, false, 0);
    dbw_gw_mode_step(m, &in, &o);
    in.now = t0 + 100 * MS;
    dbw_gw_mode_step(m, &in, &o);
    in = plc(t0 + 200 * MS, true, 0);
    dbw_gw_mode_step(m, &in, &o);
    assert_int_equal(o.mode, DBW_GW_RUNNING);
    return t0 + 200 * MS;
}

/* The documented defaults, and the check names each field that is not > 0
 * (and finite). */
static void defaults_and_config_check_name_each_field(void **state)
{
    (void)state;
    struct dbw_gw_mode_config c;
    struct dbw_error e;
    dbw_gw_mode_config_default(&c);
    assert_int_equal(c.safe_default_ns, 100 * MS);
    assert_int_equal(c.enable_timeout_ns, 500 * MS);
    assert_int_equal(c.stop_timeout_ns, 20 * DBW_NS_PER_S);
    assert_true(c.standstill_m_s == 0.05);
    assert_status_err(dbw_gw_mode_config_check(NULL, &e), DBW_E_INVALID_ARG, &e);
    static const char *const field[] = {"safe_default", "enable_timeout", "stop_timeout",
                                        "standstill_m_s"};
    for (int f = 0; f < 4; f++) {
        for (int v = 0; v < 2; v++) { /* 0 and a negative value (NaN for the speed) */
            dbw_gw_mode_config_default(&c);
            int64_t bad = v == 0 ? 0 : -1;
            switch (f) {
            case 0: c.safe_default_ns = bad; break;
            case 1: c.enable_timeout_ns = bad; break;
            case 2: c.stop_timeout_ns = bad; break;
            case 3: c.standstill_m_s = v == 0 ? 0.0 : NAN; break;
            }
            e.msg[0] = 0;
            assert_status_err(dbw_gw_mode_config_check(&c, &e), DBW_E_RANGE, &e);
            assert_non_null(strstr(e.msg, field[f]));
        }
    }
}

/* init gives a clean IDLE whatever the memory held before. */
static void init_is_idle_with_nothing_pending(void **state)
{
    (void)state;
    struct dbw_gw_modem m;
    memset(&m, 0xFF, sizeof m);
    dbw_gw_mode_init(&m, NULL, 7 * DBW_NS_PER_S);
    assert_int_equal(m.mode, DBW_GW_IDLE);
    assert_int_equal(m.phase, 0);
    assert_int_equal(m.fault, DBW_GW_FAULT_NONE);
    assert_int_equal(m.stop_reason, DBW_GW_REASON_NONE);
    assert_int_equal(m.enable_seq, 0);
    assert_int_equal(m.enable_tries, 0);
    assert_int_equal(m.changes, 0);
    assert_int_equal(m.t_enter, 7 * DBW_NS_PER_S);
    assert_string_equal(m.why, "init");
    assert_int_equal(m.cfg.enable_timeout_ns, 500 * MS);
    struct dbw_gw_mode_output o;
    memset(&o, 0xFF, sizeof o);
    struct dbw_gw_mode_input in = plc(8 * DBW_NS_PER_S, false, 0);
    assert_false(dbw_gw_mode_step(&m, &in, &o));
    assert_int_equal(o.mode, DBW_GW_IDLE);
    assert_int_equal(o.request, DBW_GW_REQ_NONE);
    assert_int_equal(o.reason, DBW_GW_REASON_NONE);
    assert_int_equal(o.hb_state, 1);
    assert_false(o.actuate || o.follow || o.stop);
}

/* STARTING keeps the safe defaults and DISABLE (reason STARTUP) for exactly
 * safe_default_ns, then one ENABLE edge with reason OPERATOR; the heartbeat
 * says STANDBY (1) until RUNNING, ENGAGED (2) while RUNNING and STOPPING. */
static void starting_holds_the_safe_default_for_exactly_its_time(void **state)
{
    (void)state;
    const dbw_time_ns t0 = 5 * DBW_NS_PER_S;
    struct dbw_gw_modem m;
    struct dbw_gw_mode_output o;
    struct dbw_error e;
    dbw_gw_mode_init(&m, NULL, t0);
    assert_status_err(dbw_gw_mode_start(&m, t0, true, &e), DBW_OK, &e);
    struct dbw_gw_mode_input in = plc(t0, false, 0);
    dbw_gw_mode_step(&m, &in, &o);
    uint32_t seq = o.enable_seq;
    in.now = t0 + 100 * MS - 1;
    assert_false(dbw_gw_mode_step(&m, &in, &o));
    assert_int_equal(o.mode, DBW_GW_STARTING);
    assert_int_equal(o.request, DBW_GW_REQ_DISABLE);
    assert_int_equal(o.reason, DBW_GW_REASON_STARTUP);
    assert_int_equal(o.hb_state, 1);
    assert_int_equal(o.enable_seq, seq);
    in.now = t0 + 100 * MS;
    dbw_gw_mode_step(&m, &in, &o);
    assert_int_equal(o.request, DBW_GW_REQ_ENABLE);
    assert_int_equal(o.reason, DBW_GW_REASON_OPERATOR);
    assert_int_equal(o.hb_state, 1);
    assert_int_equal(o.enable_seq, seq + 1);
    in = plc(t0 + 150 * MS, true, 0);
    assert_true(dbw_gw_mode_step(&m, &in, &o));
    assert_int_equal(o.mode, DBW_GW_RUNNING);
    assert_int_equal(o.hb_state, 2);
    assert_status_err(dbw_gw_mode_stop(&m, t0 + 200 * MS, DBW_GW_REASON_OPERATOR, "test", &e),
                      DBW_OK, &e);
    in = plc(t0 + 300 * MS, true, 1.0);
    dbw_gw_mode_step(&m, &in, &o);
    assert_int_equal(o.mode, DBW_GW_STOPPING);
    assert_int_equal(o.hb_state, 2);
}

/* A controlled stop that never reaches standstill (1 m/s, the path end
 * still seen every period) ends after stop_timeout_ns (20 s) counted from
 * entering STOPPING, not before, with DISABLE and the stop's reason; the
 * steps in between change nothing. */
static void stopping_ends_after_the_stop_timeout_even_at_the_path_end(void **state)
{
    (void)state;
    struct dbw_gw_modem m;
    struct dbw_gw_mode_output o;
    dbw_time_ns t = to_running_at(&m, 30 * DBW_NS_PER_S);
    struct dbw_gw_mode_input in = plc(t + 100 * MS, true, 1.0);
    in.at_end = true;
    assert_true(dbw_gw_mode_step(&m, &in, &o));
    assert_int_equal(o.mode, DBW_GW_STOPPING);
    const dbw_time_ns t_stop = in.now;
    uint32_t changes = m.changes;
    for (dbw_time_ns now = t_stop + 100 * MS; now < t_stop + 20 * DBW_NS_PER_S; now += 100 * MS) {
        in.now = now;
        assert_false(dbw_gw_mode_step(&m, &in, &o));
        assert_int_equal(o.mode, DBW_GW_STOPPING);
    }
    assert_int_equal(m.changes, changes);
    in.now = t_stop + 20 * DBW_NS_PER_S - 1;
    assert_false(dbw_gw_mode_step(&m, &in, &o));
    in.now = t_stop + 20 * DBW_NS_PER_S;
    assert_true(dbw_gw_mode_step(&m, &in, &o));
    assert_int_equal(o.mode, DBW_GW_IDLE);
    assert_int_equal(o.request, DBW_GW_REQ_DISABLE);
    assert_int_equal(o.reason, DBW_GW_REASON_PATH_COMPLETE);
    assert_non_null(strstr(m.why, "stop timeout"));
}

/* SAFE_STOP: phase 0 brakes (actuate, stop, no follow, no request, reason
 * FAULT, heartbeat FAULT); once complete, DISABLE and no actuation, and the
 * later steps change nothing. A SAFE_STOP still braking cannot be reset,
 * nor can any other mode. */
static void completed_safe_stop_is_latched_and_only_it_can_be_reset(void **state)
{
    (void)state;
    struct dbw_gw_modem m;
    struct dbw_gw_mode_output o;
    struct dbw_error e;
    dbw_time_ns t = to_running_at(&m, 3 * DBW_NS_PER_S);
    assert_status_err(dbw_gw_mode_reset(&m, t, &e), DBW_E_STATE, &e); /* RUNNING */
    assert_true(dbw_gw_mode_fault(&m, t, DBW_GW_FAULT_DEADLINE, "tau1 missed 3"));
    struct dbw_gw_mode_input in = plc(t + 100 * MS, true, 2.0);
    assert_false(dbw_gw_mode_step(&m, &in, &o));
    assert_int_equal(o.mode, DBW_GW_SAFE_STOP);
    assert_true(o.actuate && o.stop && !o.follow);
    assert_int_equal(o.request, DBW_GW_REQ_NONE);
    assert_int_equal(o.reason, DBW_GW_REASON_FAULT);
    assert_int_equal(o.hb_state, 3);
    assert_status_err(dbw_gw_mode_reset(&m, t, &e), DBW_E_STATE, &e); /* still braking */
    in = plc(t + 2000 * MS, false, 0.0);
    assert_true(dbw_gw_mode_step(&m, &in, &o));
    assert_int_equal(m.phase, 1);
    assert_false(o.actuate || o.stop || o.follow);
    assert_int_equal(o.request, DBW_GW_REQ_DISABLE);
    assert_int_equal(o.hb_state, 3);
    uint32_t changes = m.changes;
    for (int i = 1; i <= 10; i++) {
        in.now = t + 2000 * MS + i * 100 * MS;
        assert_false(dbw_gw_mode_step(&m, &in, &o));
        assert_int_equal(o.request, DBW_GW_REQ_DISABLE);
    }
    assert_int_equal(m.changes, changes);
    assert_status_err(dbw_gw_mode_reset(&m, in.now, &e), DBW_OK, &e);
    assert_int_equal(m.mode, DBW_GW_IDLE);
    /* STARTING's waiting phase is phase 1 too: not a SAFE_STOP, no reset */
    assert_status_err(dbw_gw_mode_start(&m, in.now, true, &e), DBW_OK, &e);
    in.now += 100 * MS;
    dbw_gw_mode_step(&m, &in, &o);
    assert_int_equal(m.phase, 1);
    assert_status_err(dbw_gw_mode_reset(&m, in.now, &e), DBW_E_STATE, &e);
    assert_non_null(strstr(e.msg, "STARTING"));
}

/* A safe stop that never reaches standstill (2 m/s, speed known) completes
 * after stop_timeout_ns (20 s) counted from the fault, from a non-zero time
 * base: braking until then, DISABLE at the timeout with "(timeout)". */
static void safe_stop_completes_after_the_stop_timeout(void **state)
{
    (void)state;
    struct dbw_gw_modem m;
    struct dbw_gw_mode_output o;
    dbw_time_ns t = to_running_at(&m, 40 * DBW_NS_PER_S);
    assert_true(dbw_gw_mode_fault(&m, t, DBW_GW_FAULT_ESTIMATE, "no fix"));
    struct dbw_gw_mode_input in = plc(t, true, 2.0);
    for (dbw_time_ns now = t + 100 * MS; now < t + 20 * DBW_NS_PER_S; now += 100 * MS) {
        in.now = now;
        assert_false(dbw_gw_mode_step(&m, &in, &o));
        assert_int_equal(m.phase, 0);
        assert_true(o.actuate && o.stop);
    }
    in.now = t + 20 * DBW_NS_PER_S - 1;
    assert_false(dbw_gw_mode_step(&m, &in, &o));
    in.now = t + 20 * DBW_NS_PER_S;
    assert_true(dbw_gw_mode_step(&m, &in, &o));
    assert_int_equal(m.phase, 1);
    assert_int_equal(o.request, DBW_GW_REQ_DISABLE);
    assert_false(o.actuate);
    assert_non_null(strstr(m.why, "safe stop (estimate) complete (timeout)"));
}

/* The names used in logs and telemetry, one per value, "?" outside. */
static void mode_and_fault_names_are_the_documented_ones(void **state)
{
    (void)state;
    static const char *const modes[] = {"IDLE", "STARTING", "RUNNING", "STOPPING", "SAFE_STOP"};
    for (int i = 0; i < DBW_GW_MODE_COUNT; i++)
        assert_string_equal(dbw_gw_mode_name((enum dbw_gw_mode)i), modes[i]);
    static const char *const faults[] = {
        "none",           "sensor_timeout", "gps_lost",        "estimate",
        "plc_disengaged", "plc_override",   "plc_fault",       "plc_report",
        "deadline_miss",  "bus_off",        "enable_timeout",  "control",
        "internal",       "e2e_error",      "sender_conflict", "auth"};
    assert_int_equal(DBW_GW_FAULT_COUNT, sizeof faults / sizeof faults[0]);
    for (int i = 0; i < DBW_GW_FAULT_COUNT; i++)
        assert_string_equal(dbw_gw_fault_name((enum dbw_gw_fault)i), faults[i]);
    assert_string_equal(dbw_gw_mode_name(DBW_GW_MODE_COUNT), "?");
    assert_string_equal(dbw_gw_fault_name(DBW_GW_FAULT_COUNT), "?");
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(start_refused_without_path_or_when_not_idle),
        cmocka_unit_test(handshake_then_stop_to_idle_with_disable),
        cmocka_unit_test(path_end_brings_a_controlled_stop),
        cmocka_unit_test(enable_timeout_is_a_fault),
        cmocka_unit_test(plc_events_give_safe_stop_with_reason),
        cmocka_unit_test(daemon_fault_then_stop_then_disable_latched),
        cmocka_unit_test(safe_stop_with_unknown_speed_disables_at_once),
        cmocka_unit_test(faults_in_idle_change_nothing),
        cmocka_unit_test(defaults_and_config_check_name_each_field),
        cmocka_unit_test(init_is_idle_with_nothing_pending),
        cmocka_unit_test(starting_holds_the_safe_default_for_exactly_its_time),
        cmocka_unit_test(stopping_ends_after_the_stop_timeout_even_at_the_path_end),
        cmocka_unit_test(completed_safe_stop_is_latched_and_only_it_can_be_reset),
        cmocka_unit_test(safe_stop_completes_after_the_stop_timeout),
        cmocka_unit_test(mode_and_fault_names_are_the_documented_ones),
        cmocka_unit_test(plc_disengage_reason_names_the_fault_and_the_text),
        cmocka_unit_test(plc_reason_names_are_the_dbc_value_table),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
