/* dbw_gw_mode.h: the mode machine of dbw-gatewayd (pure: no I/O, no clock).
 *
 *   IDLE --start (path set)--> STARTING --both PLCs enabled--> RUNNING
 *   RUNNING --stop / path end--> STOPPING --standstill--> IDLE (DISABLE sent)
 *   STARTING/RUNNING/STOPPING --fault--> SAFE_STOP(reason) --standstill or
 *   stop_timeout--> SAFE_STOP, disabled (latched until dbw_gw_mode_reset)
 *
 * STARTING is the enable handshake: first safe default commands (steering
 * held at its actual angle, traction braking) with REQUEST DISABLE for
 * safe_default_ns (so the PLCs see the DISABLE half of the edge and fresh node
 * commands), then one ENABLE edge (enable_seq advances: the transmitter sends
 * exactly one ENABLE frame per value), then waiting until both PLC reports say
 * ENABLED; not within enable_timeout_ns the handshake restarts (safe
 * defaults, DISABLE, a new edge), and after DBW_GW_ENABLE_TRIES edges ->
 * SAFE_STOP(ENABLE_TIMEOUT).
 * While RUNNING, a PLC that reports disabled, override or a fault, and any
 * fault the daemon raises (dbw_gw_mode_fault), give SAFE_STOP with that
 * reason; a PLC disengaged with DISENGAGE_REASON E2E_ERROR gives the fault
 * e2e_error, with SENDER_CONFLICT sender_conflict, with AUTH auth (a burst of
 * command frames that failed authentication), any other plc_disengaged,
 * and the text names the PLC's reason ("the steering PLC disengaged:
 * CMD_TIMEOUT"). An obstacle is not a fault (the speed stage stops for it).
 * Single writer (the supervisor); the output is a plain value to publish. */
#ifndef DBW_GW_MODE_H
#define DBW_GW_MODE_H

#include <stdbool.h>
#include <stdint.h>

#include "common/dbw_status.h"
#include "common/dbw_time.h"

enum dbw_gw_mode {
    DBW_GW_IDLE = 0,
    DBW_GW_STARTING,
    DBW_GW_RUNNING,
    DBW_GW_STOPPING,
    DBW_GW_SAFE_STOP,
    DBW_GW_MODE_COUNT
};

enum dbw_gw_fault {
    DBW_GW_FAULT_NONE = 0,
    DBW_GW_FAULT_SENSOR_TIMEOUT, /* a sensor message older than its timeout */
    DBW_GW_FAULT_GPS_LOST,       /* dead reckoning beyond its bound */
    DBW_GW_FAULT_ESTIMATE,       /* estimate invalid (no fix, NaN) */
    DBW_GW_FAULT_PLC_DISENGAGED, /* a PLC reports disabled while we drive */
    DBW_GW_FAULT_PLC_OVERRIDE,   /* the driver took over */
    DBW_GW_FAULT_PLC_FAULT,      /* a PLC reports a fault bit */
    DBW_GW_FAULT_PLC_REPORT,     /* a PLC report older than its timeout */
    DBW_GW_FAULT_DEADLINE,       /* the hard-miss policy tripped */
    DBW_GW_FAULT_BUS_OFF,        /* CAN controller bus-off */
    DBW_GW_FAULT_ENABLE_TIMEOUT, /* the PLCs did not engage in time */
    DBW_GW_FAULT_CONTROL,        /* the controller failed repeatedly */
    DBW_GW_FAULT_INTERNAL,       /* lock failure, a broken invariant */
    DBW_GW_FAULT_E2E, /* a burst of invalid frames: a PLC's E2E_ERROR or our receiver's */
    DBW_GW_FAULT_SENDER_CONFLICT, /* a second sender on an ID: a PLC's SENDER_CONFLICT or ours */
    DBW_GW_FAULT_AUTH,            /* a PLC's AUTH: a burst of commands that failed authentication */
    DBW_GW_FAULT_COUNT
};

/* Stop reasons = GW_SYSTEM_CMD REASON values of the DBC. */
enum dbw_gw_sys_reason {
    DBW_GW_REASON_NONE = 0,
    DBW_GW_REASON_OPERATOR = 1,
    DBW_GW_REASON_ESTOP = 2,
    DBW_GW_REASON_FAULT = 3,
    DBW_GW_REASON_TIMEOUT = 4,
    DBW_GW_REASON_OBSTACLE = 5,
    DBW_GW_REASON_PATH_COMPLETE = 6,
    DBW_GW_REASON_STARTUP = 7,
    DBW_GW_REASON_SHUTDOWN = 8,
};

/* GW_SYSTEM_CMD REQUEST values. */
enum dbw_gw_request {
    DBW_GW_REQ_NONE = 0,
    DBW_GW_REQ_ENABLE = 1,
    DBW_GW_REQ_DISABLE = 2,
};

/* ENABLE edges tried before STARTING gives up. */
#define DBW_GW_ENABLE_TRIES 3

struct dbw_gw_mode_config {
    int64_t safe_default_ns;   /* STARTING: safe commands + DISABLE before the edge (> 0) */
    int64_t enable_timeout_ns; /* STARTING: edge -> both enabled (> 0) */
    int64_t stop_timeout_ns;   /* STOPPING / SAFE_STOP: longest stop before DISABLE (> 0) */
    double standstill_m_s;     /* |speed| below: stopped (> 0) */
};

/* What the PLC reports and the sensors say, each period. */
struct dbw_gw_mode_input {
    dbw_time_ns now;
    bool reports_fresh; /* both PLC reports within their timeout */
    bool steer_enabled, trac_enabled;
    bool steer_override, trac_override;
    bool steer_fault, trac_fault;
    bool speed_known; /* speed_m_s is from a fresh report */
    double speed_m_s;
    bool at_end;                   /* the kinematic stage reached the path end */
    int steer_reason, trac_reason; /* DISENGAGE_REASON of the fresh reports (0 otherwise) */
};

/* STEERING_REPORT / TRACTION_REPORT DISENGAGE_REASON values (can_dbc/minibaja.dbc). */
enum dbw_gw_plc_reason {
    DBW_GW_PLC_NONE = 0,
    DBW_GW_PLC_COMMANDED = 1,
    DBW_GW_PLC_OVERRIDE = 2,
    DBW_GW_PLC_CMD_TIMEOUT = 3,
    DBW_GW_PLC_HEARTBEAT_TIMEOUT = 4,
    DBW_GW_PLC_E2E_ERROR = 5,
    DBW_GW_PLC_ACTUATOR_FAULT = 6,
    DBW_GW_PLC_SENSOR_FAULT = 7,
    DBW_GW_PLC_ESTOP = 8,
    DBW_GW_PLC_POWER = 9,
    DBW_GW_PLC_SENDER_CONFLICT = 10,
    DBW_GW_PLC_AUTH = 11, /* a burst of command frames that failed authentication */
    DBW_GW_PLC_REASON_COUNT
};

/* The DBC's name of a DISENGAGE_REASON value ("E2E_ERROR"), "?" outside it. */
const char *dbw_gw_plc_reason_name(int r);

/* What the daemon does in this mode. */
struct dbw_gw_mode_output {
    enum dbw_gw_mode mode;
    int request;         /* enum dbw_gw_request for GW_SYSTEM_CMD (ENABLE: see enable_seq) */
    int reason;          /* enum dbw_gw_sys_reason with it */
    uint32_t enable_seq; /* advances once per ENABLE edge */
    bool actuate;        /* send steering and traction commands at all */
    bool follow;         /* steering from the controller (else hold the actual angle) */
    bool stop;           /* speed setpoint 0 (controlled stop) */
    int hb_state;        /* GW_HEARTBEAT STATE: 1 STANDBY 2 ENGAGED 3 FAULT */
};

struct dbw_gw_modem {
    struct dbw_gw_mode_config cfg;
    enum dbw_gw_mode mode;
    int phase; /* STARTING: 0 safe default, 1 waiting; SAFE_STOP: 1 disabled */
    dbw_time_ns t_enter;
    dbw_time_ns t_phase;
    enum dbw_gw_fault fault; /* the reason of the current / last SAFE_STOP */
    int stop_reason;         /* enum dbw_gw_sys_reason of the current stop */
    uint32_t enable_seq;
    int enable_tries; /* STARTING: edges tried so far - 1 */
    uint32_t changes; /* mode changes so far */
    char why[200];    /* the reason text of the last change */
};

/* Defaults: 100 ms safe default, 500 ms enable timeout, 20 s stop timeout,
 * standstill 0.05 m/s. */
void dbw_gw_mode_config_default(struct dbw_gw_mode_config *c);
/* Check c (every field > 0 and finite). DBW_E_RANGE naming the field. */
dbw_status_t dbw_gw_mode_config_check(const struct dbw_gw_mode_config *c, struct dbw_error *err);

/* IDLE, no fault, at time now. */
void dbw_gw_mode_init(struct dbw_gw_modem *m, const struct dbw_gw_mode_config *c, dbw_time_ns now);

/* J6: start the enable handshake. DBW_E_STATE (with the reason) unless IDLE
 * and have_path. */
dbw_status_t dbw_gw_mode_start(struct dbw_gw_modem *m, dbw_time_ns now, bool have_path,
                               struct dbw_error *err);
/* J7: controlled stop with reason (enum dbw_gw_sys_reason, sent to the PLCs)
 * requested by `by` (words for the mode's why, e.g. "operator", "console lost
 * (policy stop)"). From STARTING or RUNNING ->
 * STOPPING; DBW_E_STATE otherwise (nothing to stop). */
dbw_status_t dbw_gw_mode_stop(struct dbw_gw_modem *m, dbw_time_ns now, int reason, const char *by,
                              struct dbw_error *err);
/* A fault with its text: STARTING/RUNNING/STOPPING -> SAFE_STOP. Returns true
 * when the mode changed (IDLE and SAFE_STOP keep their mode: the first
 * fault's reason stays). */
bool dbw_gw_mode_fault(struct dbw_gw_modem *m, dbw_time_ns now, enum dbw_gw_fault f,
                       const char *text);
/* SAFE_STOP (disabled, i.e. stopped) -> IDLE; DBW_E_STATE otherwise. */
dbw_status_t dbw_gw_mode_reset(struct dbw_gw_modem *m, dbw_time_ns now, struct dbw_error *err);

/* One supervisor period: advance the handshake / stops from in, then fill
 * out. Returns true when the mode changed (m->why says why). */
bool dbw_gw_mode_step(struct dbw_gw_modem *m, const struct dbw_gw_mode_input *in,
                      struct dbw_gw_mode_output *out);
/* The output of the current mode without advancing (same as step's). */
void dbw_gw_mode_output(const struct dbw_gw_modem *m, struct dbw_gw_mode_output *out);

const char *dbw_gw_mode_name(enum dbw_gw_mode m);
const char *dbw_gw_fault_name(enum dbw_gw_fault f);

#endif
