/* dbw_op_bridge.h: the daemon side of the operator interface over DDS.
 *
 * What the daemon (dbw-gatewayd) includes; it never uses a DDS type (it
 * takes the interface's constants from the IDL's generated header). The
 * bridge is driven by ONE normal-priority (non-RT) thread of the daemon, which
 * calls every function below (the bridge is not thread-safe by itself):
 *
 *   dbw_op_bridge_config_default(&cfg); fill cfg (domain, config, security
 *   files, lost-console policy, limits, callbacks);
 *   dbw_op_bridge_create(&cfg, &b, &err);                  start-up
 *   loop every 20..100 ms (at least 4 times per liveliness lease: the poll
 *   asserts the vehicle's liveliness; a bridge thread stalled longer than the
 *   lease makes every console report the vehicle lost, on purpose):
 *       dbw_op_bridge_poll(b, 16, &res);                   requests -> callbacks
 *       dbw_op_bridge_publish_telemetry(b, &t);            from a snapshot mailbox
 *       dbw_op_bridge_publish_task_stats(b, st, n, now);   e.g. once a second
 *       dbw_op_bridge_publish_event(b, &ev);               for each new event
 *   after a run has stopped (J5):
 *       dbw_op_bridge_publish_run_log(b, run_id, samples, n);
 *   when J2 has put a tuning into the law in use:
 *       dbw_op_bridge_publish_tuning_applied(b, &tuning);
 *   dbw_op_bridge_destroy(b);                              shutdown
 *
 * Never on a real-time path: the bridge allocates (at create and inside
 * Cyclone while taking samples), does socket I/O through Cyclone, and a
 * reliable write may wait up to 10 ms (200 ms per run-log chunk, called only
 * while stopped). It takes no daemon lock: the callbacks are the daemon's and
 * must only validate against a snapshot of the state and push into a bounded
 * mailbox (src/common/dbw_mbox.h), never block. Cyclone's own threads are
 * configured into the timeshare (normal) scheduling class whatever the
 * daemon's policy; Cyclone's listener threads touch only atomics of the
 * bridge. */
#ifndef DBW_OP_BRIDGE_H
#define DBW_OP_BRIDGE_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "common/dbw_status.h"
#include "common/dbw_time.h"
#include "operator/dbw_op_validate.h"

/* The interface's constants come from the IDL (src/operator/dbw_msgs.idl,
 * compiled by idlc into build/gen/dbw_msgs.h): a client in any language reads
 * them from the interface. This header uses only those constants, no DDS type. */
#include "dbw_msgs.h"

/* Vehicle modes (Telemetry_.mode, IDL MODE_*). */
enum dbw_op_mode {
    DBW_OP_MODE_IDLE = dbw_msgs_msg_dds__MODE_IDLE,
    DBW_OP_MODE_RUNNING = dbw_msgs_msg_dds__MODE_RUNNING,
    DBW_OP_MODE_STOPPING = dbw_msgs_msg_dds__MODE_STOPPING,
    DBW_OP_MODE_ESTOP = dbw_msgs_msg_dds__MODE_ESTOP,
    DBW_OP_MODE_FAULT = dbw_msgs_msg_dds__MODE_FAULT,
};

/* Sensor health bits of dbw_op_telemetry.sensor_health (1 = healthy; IDL HEALTH_*). */
#define DBW_OP_HEALTH_GPS ((uint32_t)dbw_msgs_msg_dds__HEALTH_GPS)
#define DBW_OP_HEALTH_COMPASS ((uint32_t)dbw_msgs_msg_dds__HEALTH_COMPASS)
#define DBW_OP_HEALTH_WHEEL_SPEED ((uint32_t)dbw_msgs_msg_dds__HEALTH_WHEEL_SPEED)
#define DBW_OP_HEALTH_CRASH_SENSOR ((uint32_t)dbw_msgs_msg_dds__HEALTH_CRASH_SENSOR)
#define DBW_OP_HEALTH_STEER_DRIVE ((uint32_t)dbw_msgs_msg_dds__HEALTH_STEER_DRIVE)
#define DBW_OP_HEALTH_THROTTLE ((uint32_t)dbw_msgs_msg_dds__HEALTH_THROTTLE)
#define DBW_OP_HEALTH_BRAKE ((uint32_t)dbw_msgs_msg_dds__HEALTH_BRAKE)

struct dbw_op_telemetry {
    dbw_time_ns stamp_ns; /* vehicle monotonic time; the bridge adds the wall-clock stamp */
    uint32_t seq;
    uint8_t mode; /* enum dbw_op_mode */
    double x_m, y_m, theta_rad;
    double speed_m_s, speed_set_m_s;
    double steer_act_rad, steer_cmd_rad;
    double lateral_err_m, heading_err_rad;
    uint32_t sensor_health; /* DBW_OP_HEALTH_* */
    uint32_t rej_crc, rej_counter, rej_dlc, rej_unknown_id, rej_stale, rej_other; /* CAN frames */
    uint32_t commands_rejected; /* operator requests rejected (the bridge adds its own) */
    uint64_t path_id;           /* command id of the active path, 0: none */
    uint32_t path_points;
    uint64_t tuning_id;             /* command id of the tuning in the law in use, 0: defaults */
    uint8_t steer_disengage_reason; /* STEERING_REPORT DISENGAGE_REASON (DBC value, 0 = none) */
    uint8_t trac_disengage_reason;  /* TRACTION_REPORT DISENGAGE_REASON */
};

struct dbw_op_task_stat {
    char name[16];
    uint32_t period_us;
    uint32_t exec_p50_us, exec_p99_us, exec_max_us;
    uint32_t resp_p50_us, resp_p99_us, resp_max_us;
    uint32_t overruns, misses;
    uint64_t releases;
    uint32_t rel_p99_us, rel_max_us; /* release latency: start minus release */
};
#define DBW_OP_TASKS_MAX 16
#define DBW_OP_RUNLOG_CHUNK 256 /* samples per RunLog_ chunk (= IDL RUNLOG_CHUNK_MAX) */

/* Event kinds (Event_.kind, IDL EV_*). */
enum dbw_op_event_kind {
    DBW_OP_EV_MODE = dbw_msgs_msg_dds__EV_MODE,   /* mode change */
    DBW_OP_EV_FAULT = dbw_msgs_msg_dds__EV_FAULT, /* a fault with its reason */
    DBW_OP_EV_REJECTED =
        dbw_msgs_msg_dds__EV_REJECTED, /* a request was rejected (the bridge emits these) */
    DBW_OP_EV_CONSOLE_LOST = dbw_msgs_msg_dds__EV_CONSOLE_LOST, /* a console's liveliness expired
                                                                   (the bridge emits these) */
    DBW_OP_EV_SECURITY =
        dbw_msgs_msg_dds__EV_SECURITY, /* security configuration (e.g. turned off) */
    DBW_OP_EV_INFO = dbw_msgs_msg_dds__EV_INFO,
};
/* Event_.severity (IDL SEV_*). */
enum dbw_op_severity {
    DBW_OP_SEV_INFO = dbw_msgs_msg_dds__SEV_INFO,
    DBW_OP_SEV_WARNING = dbw_msgs_msg_dds__SEV_WARNING,
    DBW_OP_SEV_ERROR = dbw_msgs_msg_dds__SEV_ERROR,
};

struct dbw_op_event {
    dbw_time_ns stamp_ns; /* vehicle monotonic time */
    uint8_t severity;     /* enum dbw_op_severity */
    uint8_t kind;         /* enum dbw_op_event_kind */
    dbw_status_t reason_code;
    char reason[DBW_OP_REASON_LEN];
};

struct dbw_op_run_sample {
    dbw_time_ns t_ns;
    double x_m, y_m, theta_rad, speed_m_s;
    double steer_cmd_rad, steer_act_rad, lateral_err_m;
};

/* What the daemon does when a console is lost (its liveliness lease
 * expired: killed, hung or cut off; a console that exits cleanly is not
 * lost). The bridge reports; the daemon's on_console_lost applies it. */
enum dbw_op_lost_policy {
    DBW_OP_LOST_IGNORE = 0, /* event only */
    DBW_OP_LOST_STOP = 1,   /* controlled stop if running */
    DBW_OP_LOST_ESTOP = 2,  /* emergency stop if running */
};
const char *dbw_op_lost_policy_name(enum dbw_op_lost_policy p);
/* Parse "ignore" / "stop" / "estop" (DBW_E_INVALID_ARG naming the word). */
dbw_status_t dbw_op_lost_policy_parse(const char *s, enum dbw_op_lost_policy *p,
                                      struct dbw_error *err);

/* Daemon callbacks, all called from inside dbw_op_bridge_poll() on the
 * caller's thread, after the bridge's own validation passed. Return DBW_OK to
 * accept (the request is then the daemon's: hand it to the RT side through a
 * mailbox), or a status with reason->msg set to reject it; the bridge sends
 * the CommandAck either way. A full mailbox is a rejection (DBW_E_NOBUFS).
 * The data pointed to is valid only during the call. */
typedef dbw_status_t (*dbw_op_command_cb)(void *user, const struct dbw_op_command *c,
                                          struct dbw_error *reason);
typedef dbw_status_t (*dbw_op_path_cb)(void *user, const struct dbw_op_path *p,
                                       struct dbw_error *reason);
/* t is a partial update (t->set_mask): merge with dbw_op_tuning_merge(). */
typedef dbw_status_t (*dbw_op_tuning_cb)(void *user, const struct dbw_op_tuning *t,
                                         struct dbw_error *reason);
/* lost: consoles lost since the last call; alive: consoles alive now. */
typedef void (*dbw_op_console_lost_cb)(void *user, enum dbw_op_lost_policy policy, unsigned lost,
                                       int alive);
/* Diagnostics of the bridge (severity enum dbw_op_severity). NULL: stderr. */
typedef void (*dbw_op_log_cb)(void *user, int severity, const char *msg);

/* The strings (paths, source) are referenced, not copied: they must outlive
 * the bridge. */
struct dbw_op_bridge_config {
    uint32_t domain_id;     /* default 0 */
    const char *vehicle;    /* this vehicle's name (dbw_op_validate_vehicle_name): its topics
                               are rt/VEHICLE/dbw/...; NULL or "" (default): rt/dbw/..., the
                               one vehicle of its domain. Requests naming another vehicle are
                               ignored, counted and logged as an event. */
    const char *dds_config; /* Cyclone config URI(s) or inline XML; NULL: $CYCLONEDDS_URI */
    bool security;          /* default true; false is logged and published as a warning event */
    const char *identity_ca, *identity_cert, *private_key; /* PEM files */
    const char *permissions_ca, *governance, *permissions; /* PEM, S/MIME-signed XML */
    double liveliness_lease_s;   /* default 1.0: a lost console/daemon is noticed within it */
    double telemetry_deadline_s; /* default 1.0 (telemetry must come more often) */
    enum dbw_op_lost_policy lost_console; /* default DBW_OP_LOST_STOP */
    struct dbw_op_limits limits;          /* validation limits (vehicle speed_max, path size) */
    const char *source;                   /* Telemetry_.source, e.g. "dbw-gatewayd" */
    void *user;
    dbw_op_command_cb on_command;           /* required */
    dbw_op_path_cb on_path;                 /* required */
    dbw_op_tuning_cb on_tuning;             /* required */
    dbw_op_console_lost_cb on_console_lost; /* optional (the poll result also says it) */
    dbw_op_log_cb log;                      /* optional */
};

struct dbw_op_bridge;

/* Defaults as documented in the struct; callbacks NULL, security files NULL. */
void dbw_op_bridge_config_default(struct dbw_op_bridge_config *c);

/* Join the domain and create every reader and writer. Start-up only
 * (allocates; with security the plugins load and check the files here).
 * DBW_E_INVALID_ARG for a missing callback or bad numbers, DBW_E_IO for a
 * missing security file, DBW_E_PERM when DDS Security refuses the identity
 * or its permissions, DBW_E_IO for other DDS failures; err names which. */
dbw_status_t dbw_op_bridge_create(const struct dbw_op_bridge_config *c, struct dbw_op_bridge **out,
                                  struct dbw_error *err);

/* Leave the domain and free everything (NULL is fine). */
void dbw_op_bridge_destroy(struct dbw_op_bridge *b);

struct dbw_op_poll_result {
    unsigned commands, paths, tunings; /* requests taken this poll */
    unsigned rejected;                 /* of which rejected (bridge or daemon) */
    unsigned consoles_lost;            /* consoles whose lease expired since the last poll */
    int consoles_alive;                /* consoles with a live command writer now */
};

/* Take at most max_requests pending requests (commands first, then paths,
 * then tunings; never blocks waiting for one), validate each with
 * dbw_op_validate_*, hand the valid ones to the callbacks, send the ack of
 * each, publish a rejection event for each refused one and, for an accepted
 * path, its copy on path_active. A request whose vehicle is not this one
 * is ignored (counted, an event, no ack, no callback). Then report lost consoles (callback
 * and *res) and assert this participant's liveliness. res may be NULL. */
dbw_status_t dbw_op_bridge_poll(struct dbw_op_bridge *b, unsigned max_requests,
                                struct dbw_op_poll_result *res);

/* Publish one telemetry sample (best effort: never waits). */
dbw_status_t dbw_op_bridge_publish_telemetry(struct dbw_op_bridge *b,
                                             const struct dbw_op_telemetry *t);

/* Publish the statistics of n <= DBW_OP_TASKS_MAX tasks. */
dbw_status_t dbw_op_bridge_publish_task_stats(struct dbw_op_bridge *b,
                                              const struct dbw_op_task_stat *s, size_t n,
                                              dbw_time_ns stamp_ns);

/* Publish an event (reliable, the last 64 are kept for late consoles). */
dbw_status_t dbw_op_bridge_publish_event(struct dbw_op_bridge *b, const struct dbw_op_event *e);

/* Publish a recorded run (J5) in chunks of 256 samples; consoles joining
 * later still get the last 64 chunks (16384 samples). Call only while
 * stopped: may take up to 200 ms per chunk when the network is slow.
 * DBW_E_RANGE if n needs more than 64 chunks. */
dbw_status_t dbw_op_bridge_publish_run_log(struct dbw_op_bridge *b, uint64_t run_id,
                                           const struct dbw_op_run_sample *s, size_t n);

/* Publish the tuning now in the law in use (full set, e.g. the result of
 * dbw_op_tuning_merge once J2 has designed the law with it) on
 * rt/dbw/tuning_active; consoles see their `tune` applied by its command id. */
dbw_status_t dbw_op_bridge_publish_tuning_applied(struct dbw_op_bridge *b,
                                                  const struct dbw_op_tuning *t);

/* Requests rejected by the bridge itself so far (validation, unknown kind). */
uint32_t dbw_op_bridge_rejected_count(const struct dbw_op_bridge *b);

/* Requests ignored so far because they named another vehicle (no ack, no
 * callback; each is an EV_REJECTED event and Telemetry_.requests_not_for_vehicle). */
uint32_t dbw_op_bridge_not_for_vehicle_count(const struct dbw_op_bridge *b);

#endif
