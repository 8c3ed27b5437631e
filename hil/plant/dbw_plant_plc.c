/* dbw_plant_plc.c: engage/disengage handshake. See dbw_plant_plc.h. */
#include "plant/dbw_plant_plc.h"

#include <string.h>

void dbw_plant_plc_init(struct dbw_plant_plc *c, const struct dbw_plant_plc_timing *tm)
{
    memset(c, 0, sizeof *c);
    c->tm = *tm;
    c->reason = DBW_PLANT_DIS_NONE;
    c->last_request = DBW_PLANT_REQ_NONE;
}

int dbw_plant_plc_fresh(bool have, dbw_time_ns t, dbw_time_ns now, dbw_time_ns timeout_ns)
{
    return have && now - t < timeout_ns;
}

void dbw_plant_plc_disengage(struct dbw_plant_plc *c, enum dbw_plant_disengage r)
{
    if (c->enabled) {
        c->enabled = false;
        c->reason = (uint8_t)r;
        c->hold_pending = true;
        c->disengagements++;
    } else if (c->reason == DBW_PLANT_DIS_NONE && r != DBW_PLANT_DIS_COMMANDED) {
        /* a fault while never engaged is still worth reporting */
        c->reason = (uint8_t)r;
    }
}

int dbw_plant_plc_request(struct dbw_plant_plc *c, dbw_time_ns now, int request, int reason,
                          enum dbw_plant_refuse node_ready)
{
    int prev = c->last_request;
    int engaged = 0;
    switch (request) {
    case DBW_PLANT_REQ_ENABLE:
        if (c->enabled)
            break;
        {
            enum dbw_plant_refuse why = DBW_PLANT_REFUSE_NONE;
            if (prev != DBW_PLANT_REQ_DISABLE)
                why = DBW_PLANT_REFUSE_NO_EDGE;
            else if (c->override_latched)
                why = DBW_PLANT_REFUSE_OVERRIDE;
            else if (!dbw_plant_plc_fresh(c->have_hb, c->hb_ns, now, c->tm.hb_timeout_ns))
                why = DBW_PLANT_REFUSE_HEARTBEAT;
            else
                why = node_ready;
            if (why != DBW_PLANT_REFUSE_NONE) {
                /* count each attempt once, not every repeated ENABLE frame */
                if (prev != DBW_PLANT_REQ_ENABLE)
                    c->refused[why]++;
                c->last_refuse = why;
            } else {
                c->enabled = true;
                c->reason = DBW_PLANT_DIS_NONE;
                c->fault_e2e = false;
                c->fault_timeout = false;
                c->last_refuse = DBW_PLANT_REFUSE_NONE;
                c->engagements++;
                engaged = 1;
            }
        }
        break;
    case DBW_PLANT_REQ_DISABLE:
        dbw_plant_plc_disengage(c, reason == DBW_PLANT_SYS_REASON_ESTOP ? DBW_PLANT_DIS_ESTOP
                                                                        : DBW_PLANT_DIS_COMMANDED);
        break;
    case DBW_PLANT_REQ_CLEAR_OVERRIDE:
        if (c->override_latched && !c->override_active)
            c->override_latched = false;
        break;
    default: break;
    }
    c->last_request = (uint8_t)request;
    c->have_sys = true;
    c->sys_ns = now;
    return engaged;
}

void dbw_plant_plc_heartbeat(struct dbw_plant_plc *c, dbw_time_ns now)
{
    c->have_hb = true;
    c->hb_ns = now;
    c->fault_heartbeat = false;
}

void dbw_plant_plc_reject(struct dbw_plant_plc *c, enum dbw_plant_reject why)
{
    if ((int)why >= 0 && why < DBW_PLANT_REJ_COUNT)
        c->rejected[why]++;
    c->fault_e2e = true;
}

void dbw_plant_plc_burst(struct dbw_plant_plc *c)
{
    c->bursts++;
    c->fault_e2e = true;
    dbw_plant_plc_disengage(c, DBW_PLANT_DIS_E2E_ERROR);
}

void dbw_plant_plc_conflict(struct dbw_plant_plc *c)
{
    c->conflicts++;
    dbw_plant_plc_disengage(c, DBW_PLANT_DIS_SENDER_CONFLICT);
}

void dbw_plant_plc_auth(struct dbw_plant_plc *c)
{
    c->auths++;
    c->fault_e2e = true;
    dbw_plant_plc_disengage(c, DBW_PLANT_DIS_AUTH);
}

void dbw_plant_plc_override(struct dbw_plant_plc *c, bool active)
{
    if (active && !c->override_active) {
        c->override_latched = true;
        dbw_plant_plc_disengage(c, DBW_PLANT_DIS_OVERRIDE);
    }
    c->override_active = active;
}

void dbw_plant_plc_check(struct dbw_plant_plc *c, dbw_time_ns now)
{
    if (!dbw_plant_plc_fresh(c->have_hb, c->hb_ns, now, c->tm.hb_timeout_ns)) {
        c->fault_heartbeat = c->have_hb; /* never received: no fault until the gateway starts */
        if (c->enabled) {
            c->fault_heartbeat = true;
            dbw_plant_plc_disengage(c, DBW_PLANT_DIS_HEARTBEAT_TIMEOUT);
        }
    }
    if (!dbw_plant_plc_fresh(c->have_sys, c->sys_ns, now, c->tm.sys_timeout_ns))
        c->last_request = DBW_PLANT_REQ_NONE;
}

const char *dbw_plant_disengage_name(int r)
{
    static const char *const n[] = {"none",           "commanded",         "override",
                                    "cmd_timeout",    "heartbeat_timeout", "e2e_error",
                                    "actuator_fault", "sensor_fault",      "estop",
                                    "power",          "sender_conflict",   "auth"};
    return (r >= 0 && r < (int)(sizeof n / sizeof n[0])) ? n[r] : "?";
}

const char *dbw_plant_refuse_name(int r)
{
    static const char *const n[] = {"none",      "no_edge",   "override", "fault",
                                    "heartbeat", "stale_cmd", "conflict"};
    return (r >= 0 && r < (int)(sizeof n / sizeof n[0])) ? n[r] : "?";
}

const char *dbw_plant_reject_name(int r)
{
    static const char *const n[] = {"crc", "counter", "dlc", "range", "auth"};
    return (r >= 0 && r < (int)(sizeof n / sizeof n[0])) ? n[r] : "?";
}
