/* dbw_plant.h: the emulated Mini-Baja: the vehicle (ctl_plant, the same model
 * code dbw-sim integrates), STEERING_PLC, TRACTION_PLC, GPS, COMPASS,
 * WHEEL_SPEED and CRASH_SENSOR, and the scenario's events, as one pure state
 * machine advanced in fixed 1 ms steps.
 *
 * No I/O and no clock here: plant_main.c owns the epoll loop, the timerfd and
 * the SocketCAN ports; it feeds received frames with dbw_plant_on_frame()
 * (applied at the current plant time), advances with dbw_plant_tick() (always
 * exactly DBW_PLANT_STEP_NS), and drains the frames to send and the truth rows
 * to log. Given the seed and the same frames at the same steps, every output
 * is identical (own PRNG streams, no wall time inside).
 *
 * Step order inside one tick at time t -> t + 1 ms: scenario events at t,
 * PLC steps (watchdogs, setpoints) at t, ctl_plant_step over 1 ms, then the
 * reports due at t + 1 ms (DBC cycle times, fixed phases), then the truth row
 * if due. Everything is allocated by dbw_plant_create. */
#ifndef DBW_PLANT_H
#define DBW_PLANT_H

#include <linux/can.h>
#include <stddef.h>
#include <stdint.h>

#include "common/dbw_status.h"
#include "common/dbw_time.h"
#include "control/ctl.h"
#include "plant/dbw_plant_scn.h"

#define DBW_PLANT_STEP_NS DBW_NS_PER_MS
#define DBW_PLANT_TX_RING 512
#define DBW_PLANT_TRUTH_RING 1024

struct dbw_plant;

/* A frame to send: port 0 is the nodes' port, port 1 the flood sender. */
struct dbw_plant_tx {
    struct can_frame frame;
    int port;
};

/* One ground-truth row: the state after the step ending at t_s and the
 * inputs the drive and pedals got during that step. */
struct dbw_plant_truth {
    double t_s;
    double x_m, y_m, theta_rad; /* guiding point, body heading */
    double speed_m_s;           /* longitudinal body speed u */
    double steer_rad;           /* actual steering angle */
    double steer_setpoint_rad;  /* STEERING_PLC -> drive (ctl_plant input) */
    double steer_cmd_rad;       /* last accepted GW_STEERING_CMD ANGLE */
    double beta_rad, yaw_rate_rad_s;
    double throttle, brake; /* TRACTION_PLC -> pedals (ctl_plant inputs) */
    double drive_force_n, brake_force_n;
    int steer_enabled, trac_enabled, trac_mode;
    int steer_reason, trac_reason;      /* DISENGAGE_REASON values */
    unsigned steer_faults, trac_faults; /* hardware fault bits (DBW_PLANT_*_FAULT_*) */
    int steer_refuse, trac_refuse;      /* last enable refusal (enum dbw_plant_refuse) */
    uint32_t rejected;                  /* commands rejected so far (both PLCs, all reasons) */
    double obstacle_dist_m;             /* CRASH_SENSOR distance (range when clear) */
};

/* Counters for the exit summary. */
struct dbw_plant_stats {
    uint64_t ticks;
    uint64_t frames_rx, frames_unknown;
    uint32_t rej_steer[5], rej_trac[5]; /* indexed by enum dbw_plant_reject */
    uint32_t refused_steer[8], refused_trac[8];
    uint32_t engaged_steer, engaged_trac;
    uint32_t bursts_steer, bursts_trac;       /* E2E BURST alarms (disengage E2E_ERROR) */
    uint32_t conflicts_steer, conflicts_trac; /* E2E CONFLICT alarms (SENDER_CONFLICT) */
    uint32_t auths_steer, auths_trac;         /* AUTH alarms (disengage AUTH), keyed PLCs */
    bool keyed;                               /* dbw_plant_set_auth done */
    uint32_t auth_syncs_ok, auth_syncs_rejected, auth_unsynced; /* dbw_can_auth's counts */
    uint32_t auth_syncs_early; /* authentic syncs at or below the stored epoch (power cycle) */
    uint64_t tx_queued, tx_ring_full, tx_dropped_event, tx_corrupted_event, flood_queued;
    uint64_t truth_ring_full;
};

/* Build the emulator for a valid vehicle and scenario with seed. Allocates
 * (ctl_plant included). DBW_E_RANGE / DBW_E_INVALID_ARG with the reason. */
dbw_status_t dbw_plant_create(const struct ctl_vehicle_params *veh,
                              const struct dbw_plant_scenario *scn, uint64_t seed,
                              struct dbw_plant **out, struct dbw_error *err);
void dbw_plant_destroy(struct dbw_plant *p);

/* Key the PLCs (issue 16, README "Message authentication"): from now on they
 * obey only the authenticated commands (GW_*_AUTH after a GW_AUTH_SYNC,
 * dbw_can_auth.h) and refuse the unauthenticated ones (a strike each: a
 * burst disengages with AUTH). key_path: the per-vehicle key file;
 * state_path (NULL or "" for none): where the last accepted epoch survives
 * a restart of dbw-plant (a PLC power cycle). Errors name the file; the
 * plant is then unkeyed. Start-up only. */
dbw_status_t dbw_plant_set_auth(struct dbw_plant *p, const char *key_path, const char *state_path,
                                struct dbw_error *err);

/* The frame IDs the nodes receive (for the port's kernel filter). Writes up
 * to max IDs, returns their number. */
size_t dbw_plant_rx_ids(uint32_t *ids, size_t max);

/* Plant time of the next step's start (ns since the start of the run). */
dbw_time_ns dbw_plant_now(const struct dbw_plant *p);

/* A received data frame, applied at the current plant time: decoded and
 * checked by the codec (DLC, CRC, counter, ranges); accepted commands go to
 * their PLC, rejected ones are counted (FAULT_CMD_E2E) and dropped; the
 * receiver's BURST / CONFLICT alarm disengages the PLCs of that message
 * (E2E_ERROR / SENDER_CONFLICT, dbw_plant_plc.h). Hot. */
void dbw_plant_on_frame(struct dbw_plant *p, const struct can_frame *f);

/* Advance by exactly one 1 ms step. DBW_E_NUMERIC if the plant state went
 * non-finite (the run must stop). Hot: no allocation. */
dbw_status_t dbw_plant_tick(struct dbw_plant *p);

/* Next frame to send (FIFO); 0 when none. */
int dbw_plant_tx_pop(struct dbw_plant *p, struct dbw_plant_tx *out);

/* Next truth row (FIFO); 0 when none. */
int dbw_plant_truth_pop(struct dbw_plant *p, struct dbw_plant_truth *out);

/* The CSV header line matching dbw_plant_truth_format (no newline). */
const char *dbw_plant_truth_header(void);
/* Format one row into buf (CSV, newline included); returns its length. */
int dbw_plant_truth_format(const struct dbw_plant_truth *r, char *buf, size_t n);

void dbw_plant_stats(const struct dbw_plant *p, struct dbw_plant_stats *out);

/* Access for tests and the summary: the vehicle state now. */
void dbw_plant_vehicle_state(const struct dbw_plant *p, struct ctl_plant_state *out);

#endif
