/* dbw_gw_mode.c: the mode machine of dbw-gatewayd (see dbw_gw_mode.h). */
#include "gateway/dbw_gw_mode.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

void dbw_gw_mode_config_default(struct dbw_gw_mode_config *c)
{
    c->safe_default_ns = 100 * DBW_NS_PER_MS;
    c->enable_timeout_ns = 500 * DBW_NS_PER_MS;
    c->stop_timeout_ns = 20 * DBW_NS_PER_S;
    c->standstill_m_s = 0.05;
}

dbw_status_t dbw_gw_mode_config_check(const struct dbw_gw_mode_config *c, struct dbw_error *err)
{
    if (!c)
        return dbw_error_set(err, DBW_E_INVALID_ARG, "mode config NULL");
    if (c->safe_default_ns <= 0)
        return dbw_error_set(err, DBW_E_RANGE, "safe_default must be > 0");
    if (c->enable_timeout_ns <= 0)
        return dbw_error_set(err, DBW_E_RANGE, "enable_timeout must be > 0");
    if (c->stop_timeout_ns <= 0)
        return dbw_error_set(err, DBW_E_RANGE, "stop_timeout must be > 0");
    if (!isfinite(c->standstill_m_s) || !(c->standstill_m_s > 0))
        return dbw_error_set(err, DBW_E_RANGE, "standstill_m_s = %g must be > 0",
                             c->standstill_m_s);
    return DBW_OK;
}

static void enter(struct dbw_gw_modem *m, enum dbw_gw_mode to, dbw_time_ns now, const char *why)
{
    m->mode = to;
    m->phase = 0;
    m->t_enter = now;
    m->t_phase = now;
    m->changes++;
    snprintf(m->why, sizeof m->why, "%s", why ? why : "");
}

void dbw_gw_mode_init(struct dbw_gw_modem *m, const struct dbw_gw_mode_config *c, dbw_time_ns now)
{
    memset(m, 0, sizeof *m);
    if (c)
        m->cfg = *c;
    else
        dbw_gw_mode_config_default(&m->cfg);
    m->mode = DBW_GW_IDLE;
    m->t_enter = m->t_phase = now;
    snprintf(m->why, sizeof m->why, "init");
}

dbw_status_t dbw_gw_mode_start(struct dbw_gw_modem *m, dbw_time_ns now, bool have_path,
                               struct dbw_error *err)
{
    if (m->mode != DBW_GW_IDLE)
        return dbw_error_set(err, DBW_E_STATE, "start refused: mode is %s, not IDLE",
                             dbw_gw_mode_name(m->mode));
    if (!have_path)
        return dbw_error_set(err, DBW_E_STATE, "start refused: no path defined (J3 first)");
    m->fault = DBW_GW_FAULT_NONE;
    m->stop_reason = DBW_GW_REASON_NONE;
    m->enable_tries = 0;
    enter(m, DBW_GW_STARTING, now, "start: enable handshake, safe default commands first");
    return DBW_OK;
}

dbw_status_t dbw_gw_mode_stop(struct dbw_gw_modem *m, dbw_time_ns now, int reason, const char *by,
                              struct dbw_error *err)
{
    if (m->mode != DBW_GW_STARTING && m->mode != DBW_GW_RUNNING)
        return dbw_error_set(err, DBW_E_STATE, "stop: mode is %s, nothing to stop",
                             dbw_gw_mode_name(m->mode));
    m->stop_reason = reason;
    char why[96];
    snprintf(why, sizeof why, "stop requested by %.40s (reason %d): controlled stop to 0 m/s",
             by ? by : "(unnamed)", reason);
    enter(m, DBW_GW_STOPPING, now, why);
    return DBW_OK;
}

bool dbw_gw_mode_fault(struct dbw_gw_modem *m, dbw_time_ns now, enum dbw_gw_fault f,
                       const char *text)
{
    if (m->mode == DBW_GW_IDLE || m->mode == DBW_GW_SAFE_STOP || f == DBW_GW_FAULT_NONE)
        return false;
    m->fault = f;
    m->stop_reason = DBW_GW_REASON_FAULT;
    char why[200];
    snprintf(why, sizeof why, "fault %s: %s", dbw_gw_fault_name(f), text ? text : "");
    enter(m, DBW_GW_SAFE_STOP, now, why);
    return true;
}

dbw_status_t dbw_gw_mode_reset(struct dbw_gw_modem *m, dbw_time_ns now, struct dbw_error *err)
{
    if (m->mode != DBW_GW_SAFE_STOP || m->phase != 1)
        return dbw_error_set(err, DBW_E_STATE,
                             "reset: only a completed SAFE_STOP can be reset (mode %s)",
                             dbw_gw_mode_name(m->mode));
    enter(m, DBW_GW_IDLE, now, "reset after safe stop");
    return DBW_OK;
}

void dbw_gw_mode_output(const struct dbw_gw_modem *m, struct dbw_gw_mode_output *o)
{
    memset(o, 0, sizeof *o);
    o->mode = m->mode;
    o->enable_seq = m->enable_seq;
    o->hb_state = 1;
    switch (m->mode) {
    case DBW_GW_IDLE: o->request = DBW_GW_REQ_NONE; break;
    case DBW_GW_STARTING:
        o->actuate = true;
        o->stop = true;
        o->request = m->phase == 0 ? DBW_GW_REQ_DISABLE : DBW_GW_REQ_ENABLE;
        o->reason = m->phase == 0 ? DBW_GW_REASON_STARTUP : DBW_GW_REASON_OPERATOR;
        break;
    case DBW_GW_RUNNING:
        o->actuate = o->follow = true;
        o->request = DBW_GW_REQ_NONE;
        o->hb_state = 2;
        break;
    case DBW_GW_STOPPING:
        o->actuate = o->follow = o->stop = true;
        o->hb_state = 2;
        break;
    case DBW_GW_SAFE_STOP:
        o->hb_state = 3;
        o->reason = DBW_GW_REASON_FAULT;
        if (m->phase == 0) {
            o->actuate = o->stop = true;
        } else {
            o->request = DBW_GW_REQ_DISABLE;
        }
        break;
    default: break;
    }
}

static bool standstill(const struct dbw_gw_modem *m, const struct dbw_gw_mode_input *in)
{
    return in->speed_known && fabs(in->speed_m_s) < m->cfg.standstill_m_s;
}

bool dbw_gw_mode_step(struct dbw_gw_modem *m, const struct dbw_gw_mode_input *in,
                      struct dbw_gw_mode_output *out)
{
    uint32_t before = m->changes;
    const dbw_time_ns now = in->now;
    char why[200];
    switch (m->mode) {
    case DBW_GW_STARTING:
        if (m->phase == 0) {
            if (now - m->t_phase >= m->cfg.safe_default_ns) {
                m->phase = 1;
                m->t_phase = now;
                m->enable_seq++;
            }
        } else if (in->reports_fresh && in->steer_enabled && in->trac_enabled) {
            enter(m, DBW_GW_RUNNING, now, "both PLCs enabled: running");
        } else if (now - m->t_phase >= m->cfg.enable_timeout_ns &&
                   m->enable_tries + 1 < DBW_GW_ENABLE_TRIES) {
            /* a refused edge (e.g. a node command seen stale): safe defaults
             * and DISABLE again, then a new edge */
            m->enable_tries++;
            m->phase = 0;
            m->t_phase = now;
        } else if (now - m->t_phase >= m->cfg.enable_timeout_ns) {
            snprintf(why, sizeof why,
                     "PLCs not enabled within %lld ms, %d edges (steering %s, traction %s%s)",
                     (long long)(m->cfg.enable_timeout_ns / DBW_NS_PER_MS), DBW_GW_ENABLE_TRIES,
                     in->steer_enabled ? "enabled" : "disabled",
                     in->trac_enabled ? "enabled" : "disabled",
                     in->reports_fresh ? "" : ", reports stale");
            dbw_gw_mode_fault(m, now, DBW_GW_FAULT_ENABLE_TIMEOUT, why);
        }
        break;
    case DBW_GW_RUNNING:
    case DBW_GW_STOPPING:
        if (!in->reports_fresh) {
            dbw_gw_mode_fault(m, now, DBW_GW_FAULT_PLC_REPORT,
                              "a PLC report is older than its timeout");
        } else if (in->steer_override || in->trac_override) {
            snprintf(why, sizeof why, "driver override on the %s PLC",
                     in->steer_override ? "steering" : "traction");
            dbw_gw_mode_fault(m, now, DBW_GW_FAULT_PLC_OVERRIDE, why);
        } else if (in->steer_fault || in->trac_fault) {
            snprintf(why, sizeof why, "the %s PLC reports a fault",
                     in->steer_fault ? "steering" : "traction");
            dbw_gw_mode_fault(m, now, DBW_GW_FAULT_PLC_FAULT, why);
        } else if (!in->steer_enabled || !in->trac_enabled) {
            int r = !in->steer_enabled ? in->steer_reason : in->trac_reason;
            enum dbw_gw_fault f = r == DBW_GW_PLC_E2E_ERROR         ? DBW_GW_FAULT_E2E
                                  : r == DBW_GW_PLC_SENDER_CONFLICT ? DBW_GW_FAULT_SENDER_CONFLICT
                                  : r == DBW_GW_PLC_AUTH            ? DBW_GW_FAULT_AUTH
                                                                    : DBW_GW_FAULT_PLC_DISENGAGED;
            snprintf(why, sizeof why, "the %s PLC disengaged: %s%s",
                     !in->steer_enabled ? "steering" : "traction", dbw_gw_plc_reason_name(r),
                     r == DBW_GW_PLC_E2E_ERROR ? " (a burst of invalid command frames)"
                     : r == DBW_GW_PLC_SENDER_CONFLICT
                         ? " (two counter sequences on one command ID: a second sender)"
                     : r == DBW_GW_PLC_AUTH
                         ? " (a burst of command frames that failed authentication: forged, "
                           "replayed or unauthenticated)"
                         : "");
            dbw_gw_mode_fault(m, now, f, why);
        } else if (m->mode == DBW_GW_RUNNING && in->at_end) {
            m->stop_reason = DBW_GW_REASON_PATH_COMPLETE;
            enter(m, DBW_GW_STOPPING, now, "end of the path: controlled stop");
        } else if (m->mode == DBW_GW_STOPPING &&
                   (standstill(m, in) || now - m->t_enter >= m->cfg.stop_timeout_ns)) {
            enter(m, DBW_GW_IDLE, now,
                  standstill(m, in) ? "stopped: PLCs disabled, idle"
                                    : "stop timeout: PLCs disabled, idle");
        }
        break;
    case DBW_GW_SAFE_STOP:
        if (m->phase == 0 &&
            (standstill(m, in) || !in->speed_known || now - m->t_enter >= m->cfg.stop_timeout_ns)) {
            m->phase = 1;
            m->t_phase = now;
            m->changes++;
            snprintf(m->why, sizeof m->why, "safe stop (%s) complete%s: PLCs disabled",
                     dbw_gw_fault_name(m->fault),
                     standstill(m, in) ? ""
                                       : (in->speed_known ? " (timeout)" : " (speed unknown)"));
        }
        break;
    default: break;
    }
    dbw_gw_mode_output(m, out);
    /* the DISABLE of a completed stop goes out with the stop's reason */
    if (m->mode == DBW_GW_IDLE && m->changes != before) {
        out->request = DBW_GW_REQ_DISABLE;
        out->reason = m->stop_reason;
    }
    return m->changes != before;
}

const char *dbw_gw_mode_name(enum dbw_gw_mode m)
{
    static const char *const n[] = {"IDLE", "STARTING", "RUNNING", "STOPPING", "SAFE_STOP"};
    return (unsigned)m < DBW_GW_MODE_COUNT ? n[m] : "?";
}

const char *dbw_gw_fault_name(enum dbw_gw_fault f)
{
    static const char *const n[] = {
        "none",           "sensor_timeout", "gps_lost",        "estimate",
        "plc_disengaged", "plc_override",   "plc_fault",       "plc_report",
        "deadline_miss",  "bus_off",        "enable_timeout",  "control",
        "internal",       "e2e_error",      "sender_conflict", "auth"};
    return (unsigned)f < DBW_GW_FAULT_COUNT ? n[f] : "?";
}

const char *dbw_gw_plc_reason_name(int r)
{
    static const char *const n[DBW_GW_PLC_REASON_COUNT] = {
        "NONE",           "COMMANDED",         "OVERRIDE",
        "CMD_TIMEOUT",    "HEARTBEAT_TIMEOUT", "E2E_ERROR",
        "ACTUATOR_FAULT", "SENSOR_FAULT",      "ESTOP",
        "POWER",          "SENDER_CONFLICT",   "AUTH"};
    return r >= 0 && r < DBW_GW_PLC_REASON_COUNT ? n[r] : "?";
}
