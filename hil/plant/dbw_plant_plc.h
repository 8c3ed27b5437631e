/* dbw_plant_plc.h: the engage/disengage handshake shared by the emulated
 * STEERING_PLC and TRACTION_PLC (Dataspeed / PACMod style).
 *
 * Rules (every time is the emulator's plant time, ns, passed in):
 * - Enable only on a DISABLE-to-ENABLE edge of GW_SYSTEM_CMD REQUEST: the
 *   previous accepted system command said DISABLE (and is not older than the
 *   system command timeout) and this one says ENABLE. An ENABLE without that
 *   edge is refused (DBW_PLANT_REFUSE_NO_EDGE), as is one while the override
 *   is latched, while a hardware fault is present, without a fresh heartbeat,
 *   or without a fresh node command (< its DBC timeout); the node decides the
 *   last two through its own check (see dbw_plant_plc_request).
 * - Disengage with a reason (the DBC's DISENGAGE_REASON values) on DISABLE
 *   (COMMANDED, or ESTOP when the REASON is ESTOP), on a command or heartbeat
 *   timeout, on a burst of rejected commands (E2E_ERROR), on two senders on
 *   one command ID (SENDER_CONFLICT), on an override, on a fault.
 * - Bad-frame policy: a rejected command frame (CRC, counter, DLC, range) is
 *   dropped, counted and latches FAULT_CMD_E2E, nothing more: the command
 *   watchdog still counts from the last accepted command. The receiver's E2E
 *   alarms (src/can/dbw_can_e2e.h: BURST = strike score 4, CONFLICT = 3
 *   sequence conflicts within 1 s) disengage at once
 *   (dbw_plant_plc_burst / dbw_plant_plc_conflict).
 * - The override is latched until a CLEAR_OVERRIDE request while the driver is
 *   no longer acting. The E2E and timeout fault bits latch until the next
 *   successful enable. */
#ifndef DBW_PLANT_PLC_H
#define DBW_PLANT_PLC_H

#include <stdbool.h>
#include <stdint.h>

#include "common/dbw_time.h"

/* GW_SYSTEM_CMD REQUEST / REASON values (can_dbc/minibaja.dbc). */
enum dbw_plant_request {
    DBW_PLANT_REQ_NONE = 0,
    DBW_PLANT_REQ_ENABLE = 1,
    DBW_PLANT_REQ_DISABLE = 2,
    DBW_PLANT_REQ_CLEAR_OVERRIDE = 3,
};
#define DBW_PLANT_SYS_REASON_ESTOP 2

/* DISENGAGE_REASON of STEERING_REPORT / TRACTION_REPORT. */
enum dbw_plant_disengage {
    DBW_PLANT_DIS_NONE = 0,
    DBW_PLANT_DIS_COMMANDED = 1,
    DBW_PLANT_DIS_OVERRIDE = 2,
    DBW_PLANT_DIS_CMD_TIMEOUT = 3,
    DBW_PLANT_DIS_HEARTBEAT_TIMEOUT = 4,
    DBW_PLANT_DIS_E2E_ERROR = 5,
    DBW_PLANT_DIS_ACTUATOR_FAULT = 6,
    DBW_PLANT_DIS_SENSOR_FAULT = 7,
    DBW_PLANT_DIS_ESTOP = 8,
    DBW_PLANT_DIS_POWER = 9,
    DBW_PLANT_DIS_SENDER_CONFLICT = 10,
    DBW_PLANT_DIS_AUTH = 11, /* a burst of commands that failed authentication */
};

/* Why an enable request was refused (emulator diagnostics: truth log, exit
 * summary; the DBC has no field for it, the gateway sees ENABLED = 0). */
enum dbw_plant_refuse {
    DBW_PLANT_REFUSE_NONE = 0,
    DBW_PLANT_REFUSE_NO_EDGE,   /* ENABLE not preceded by DISABLE */
    DBW_PLANT_REFUSE_OVERRIDE,  /* override latched */
    DBW_PLANT_REFUSE_FAULT,     /* a hardware fault bit is set */
    DBW_PLANT_REFUSE_HEARTBEAT, /* GW_HEARTBEAT missing or stale */
    DBW_PLANT_REFUSE_STALE_CMD, /* node command missing or stale */
    DBW_PLANT_REFUSE_CONFLICT,  /* traction: both traction commands fresh */
    DBW_PLANT_REFUSE_COUNT
};

/* Why a received command was rejected (the rx check's verdict). */
enum dbw_plant_reject {
    DBW_PLANT_REJ_CRC = 0,
    DBW_PLANT_REJ_COUNTER,
    DBW_PLANT_REJ_DLC,
    DBW_PLANT_REJ_RANGE,
    DBW_PLANT_REJ_AUTH, /* failed authentication, or unauthenticated at a keyed PLC */
    DBW_PLANT_REJ_COUNT
};

struct dbw_plant_plc_timing {
    dbw_time_ns sys_timeout_ns; /* GW_SYSTEM_CMD DbwTimeoutMs (100 ms) */
    dbw_time_ns hb_timeout_ns;  /* GW_HEARTBEAT DbwTimeoutMs (300 ms) */
};

struct dbw_plant_plc {
    struct dbw_plant_plc_timing tm;
    bool enabled;
    bool override_latched;
    bool override_active; /* the driver is acting now (scenario) */
    bool fault_e2e;       /* latched: a command failed its rx check */
    bool fault_timeout;   /* latched: command watchdog fired */
    bool fault_heartbeat; /* live: heartbeat missing or stale */
    uint8_t reason;       /* enum dbw_plant_disengage: last disengage */
    uint8_t last_request; /* REQUEST of the last accepted system command */
    bool have_sys;
    dbw_time_ns sys_ns; /* time of the last accepted system command */
    bool have_hb;
    dbw_time_ns hb_ns; /* time of the last accepted heartbeat */
    bool hold_pending; /* disengaged since the last step: latch the hold */
    enum dbw_plant_refuse last_refuse;
    uint32_t refused[DBW_PLANT_REFUSE_COUNT];
    uint32_t rejected[DBW_PLANT_REJ_COUNT];
    uint32_t engagements;
    uint32_t disengagements;
    uint32_t bursts;    /* BURST alarms of its commands */
    uint32_t conflicts; /* CONFLICT alarms of its commands */
    uint32_t auths;     /* AUTH alarms of its commands (keyed PLC) */
};

/* Start disabled, no override, reason NONE. */
void dbw_plant_plc_init(struct dbw_plant_plc *c, const struct dbw_plant_plc_timing *tm);

/* Disengage with reason r if enabled (reason recorded, hold requested);
 * when already disabled only a more informative reason replaces NONE. */
void dbw_plant_plc_disengage(struct dbw_plant_plc *c, enum dbw_plant_disengage r);

/* An accepted GW_SYSTEM_CMD at now. node_ready is the node's own verdict for
 * an enable (DBW_PLANT_REFUSE_NONE when its command is fresh and it has no
 * hardware fault, else the refusal). Returns 1 when this request engaged the
 * node, 0 otherwise. */
int dbw_plant_plc_request(struct dbw_plant_plc *c, dbw_time_ns now, int request, int reason,
                          enum dbw_plant_refuse node_ready);

/* An accepted GW_HEARTBEAT at now. */
void dbw_plant_plc_heartbeat(struct dbw_plant_plc *c, dbw_time_ns now);

/* A rejected command frame (CRC, counter, DLC, range): counted, E2E bit
 * latched; never a disengage by itself (the policy above). */
void dbw_plant_plc_reject(struct dbw_plant_plc *c, enum dbw_plant_reject why);

/* The receiver raised BURST on one of this PLC's commands: counted,
 * disengage with E2E_ERROR (when disabled, reported if the reason is NONE). */
void dbw_plant_plc_burst(struct dbw_plant_plc *c);

/* The receiver raised CONFLICT (a second sender) on one of this PLC's
 * commands: counted, disengage with SENDER_CONFLICT. */
void dbw_plant_plc_conflict(struct dbw_plant_plc *c);

/* An AUTH alarm of its commands (a burst of frames that failed
 * authentication, dbw_can_auth.h): counted, the command fault bit set, and
 * disengage with AUTH. */
void dbw_plant_plc_auth(struct dbw_plant_plc *c);

/* Driver override (scenario): active = the driver acts now. Rising: latch and
 * disengage with OVERRIDE. */
void dbw_plant_plc_override(struct dbw_plant_plc *c, bool active);

/* Periodic check at now: heartbeat freshness (disengage on timeout), system
 * command freshness (a stale DISABLE no longer makes an edge). */
void dbw_plant_plc_check(struct dbw_plant_plc *c, dbw_time_ns now);

/* 1 when a message received at t is fresh at now (now - t < timeout). */
int dbw_plant_plc_fresh(bool have, dbw_time_ns t, dbw_time_ns now, dbw_time_ns timeout_ns);

/* Stable names for logs. */
const char *dbw_plant_disengage_name(int r);
const char *dbw_plant_refuse_name(int r);
const char *dbw_plant_reject_name(int r);

#endif
