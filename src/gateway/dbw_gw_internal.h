/* dbw_gw_internal.h: dbw-gatewayd's private state (struct dbw_gw), the
 * mailbox payloads and the helpers its per-thread files share. Included only by
 * src/gateway/dbw_gw*.c and by tests/bench_rx_main.c (the receive benchmark,
 * which calls dbw_gw_canrx_frame); everything else uses dbw_gw.h.
 *
 * Files (one per thread of dbw_gw.h):
 *   dbw_gw.c            create, destroy, describe, start, stop, the J3/J6/J7
 *                       requests, the log FIFOs and their drain (main thread)
 *   dbw_gw_canrx.c      canrx: the receive thread and its per-frame decode
 *   dbw_gw_cantx.c      cantx: the transmit thread and its 20 ms cycle
 *   dbw_gw_tasks.c      tau4, tau1, tau8, tau9 (periodic task bodies)
 *   dbw_gw_supervisor.c the supervisor and the systemd notification it marks
 *   dbw_gw_server.c     the aperiodic server's jobs: J2, J3, J5, J6, J7
 *   dbw_gw_opthread.c   the operator thread (DDS bridge; [dds] enabled);
 *                       dbw_gw_op.c is its hand-over to the RT side */
#ifndef DBW_GW_INTERNAL_H
#define DBW_GW_INTERNAL_H

#include <math.h>
#include <pthread.h>
#include <stdatomic.h>
#include <stdbool.h>
#include <stdint.h>
#include <string.h>
#include <time.h>

#include "can/dbw_can_auth.h"
#include "can/dbw_can_codec.h"
#include "can/dbw_can_port.h"
#include "common/dbw_mbox.h"
#include "config/dbw_cfg_path.h"
#include "control/ctl.h"
#include "dbw_task_table.h"
#include "estimation/dbw_est.h"
#include "gateway/dbw_gw.h"
#include "gateway/dbw_gw_law.h"
#include "gateway/dbw_gw_mode.h"
#include "gateway/dbw_gw_op.h"
#include "operator/dbw_op_bridge.h"
#include "sched/dbw_sched.h"

#define WAYPOINTS_MAX DBW_CFG_PATH_POINTS_MAX
/* installed + pending + retired (tau1 installs only once J3 took the retired
 * one back, so J3 always finds a spare after taking it) */
#define PATH_POOL_N 3
_Static_assert(DBW_OP_PATH_MAX_POINTS <= WAYPOINTS_MAX, "J3's waypoints hold an operator path");
#define MODE_MAX_AGE_NS (300 * DBW_NS_PER_MS)
#define OP_RUNLOG_MAX (64 * DBW_OP_RUNLOG_CHUNK) /* what the bridge keeps for late consoles */

/* ---- mailbox payloads ---------------------------------------------------- */
struct rep_steer {
    double actual_rad, cmd_rad;
    int enabled, override, fault, reason;
};
struct rep_trac {
    double speed_m_s;
    int mode, enabled, override, fault, reason;
};
struct rep_wheel {
    double rl_m_s, rr_m_s;
};
struct rep_compass {
    double heading_deg;
    int status;
};
struct rep_crash {
    int obstacle, status;
    double dist_m;
};
struct est_pub {
    struct dbw_est_out out;
    int status;
    char msg[160];
};
struct kin_pub {
    int valid; /* tau1 ran the controller this period */
    double s_m, lateral_m, heading_err_rad, steer_cmd_rad;
    int at_end, obstacle;
    double obstacle_dist_m;
    uint32_t fails_consec;
    char fail_msg[160];
};
struct cmd_steer {
    int valid;
    double angle_rad;
};
struct cmd_trac {
    int valid;
    double throttle, brake, speed_sp_m_s;
    uint32_t fails_consec; /* consecutive failed tau9 steps while actuating */
    char fail_msg[160];
};
struct mode_pub {
    struct dbw_gw_mode_output out;
    int fault;
};
enum { EV_START = 1, EV_STOP = 2 };
struct sample {
    double t_s, x_m, y_m, theta_rad, speed_m_s, steer_cmd_rad, steer_rad, lateral_m,
        heading_err_rad;
    int mode;
};

/* the shared resources (behind their PP mutexes) */
struct res_integ {
    struct dbw_est_out est;
    int status;
};
struct res_horizon {
    int valid;
    dbw_time_ns t_ns;
    double kin_cmd_rad;
    struct ctl_kin_horizon hz;
};

struct dbw_gw {
    struct dbw_gw_config cfg;
    struct ctl_vehicle_params vp;
    struct ctl_loop_config lc;
    char vehicle_path[2 * DBW_GW_FILE_MAX];
    char path_path[2 * DBW_GW_FILE_MAX];
    size_t path_points;
    /* The path objects, all of them, made at create (ctl_path_create_capacity,
     * room for every path the limits allow): one installed (tau1's), one
     * pending and one retired at most; J3 rebuilds a spare in place. */
    struct ctl_path *path_pool[PATH_POOL_N];
    struct ctl_path *path;                   /* installed (tau1) */
    _Atomic(struct ctl_path *) path_pending; /* J3 -> tau1 */
    _Atomic(struct ctl_path *) path_retired; /* tau1 -> J3 (a spare again) */
    struct ctl_path *j3_spare[PATH_POOL_N]; /* J3 private: neither installed, pending nor retired */
    size_t j3_nspare;
    char *j3_file; /* J3 private: the [path] file's text (DBW_CFG_PATH_LOAD_BUF) */
    struct ctl_kin_stage *kin;
    struct ctl_dyn_stage *dyn;
    struct ctl_spd_stage spd;
    struct dbw_gw_law law;
    bool has_law;
    struct dbw_est est;
    struct dbw_sched *sched;
    bool started;
    dbw_time_ns t_base;
    /* CAN */
    struct dbw_can_port port;
    struct dbw_can_rx rx;
    struct dbw_can_tx tx;
    const struct dbw_can_msg_desc *d_sys, *d_hb, *d_steer_cmd, *d_speed_cmd, *d_tb_cmd, *d_fault;
    const struct dbw_can_msg_desc *d_steer, *d_trac, *d_wheel, *d_crash, *d_compass, *d_lat, *d_lon;
    /* authenticated commands (issue 16, [secoc] key): cantx sends each command
     * as its twin (auth_twin[plain index], same signals in the same order)
     * after a GW_AUTH_SYNC every AUTH_SYNC_CYCLES cycles; cantx alone uses auth */
    bool auth_on;
    struct dbw_can_auth auth;
    const struct dbw_can_msg_desc *auth_twin[DBW_CAN_N_MESSAGES];
    const struct dbw_can_msg_desc *d_auth_sync;
    _Atomic uint32_t auth_syncs, auth_fail; /* syncs sent; frames not authenticated (not sent) */
    pthread_t th_rx, th_tx;
    bool th_rx_up, th_tx_up;
    int efd;
    _Atomic int run;
    _Atomic int bus_off;
    /* frames canrx rejected, per reason (written by canrx only, read by anyone) */
    _Atomic uint32_t rx_rej[DBW_CAN_REJ_COUNT];
    /* the receiver's E2E alarms (dbw_can_e2e.h): canrx stores the first one not
     * yet taken, (alarm << 8) | message index, the supervisor takes it */
    _Atomic uint32_t rx_alarm;
    _Atomic uint32_t rx_bursts, rx_conflicts;
    _Atomic uint32_t tx_refused; /* frames cantx built that dbw_can_encode refused (range) */
    int sup_steer_reason, sup_trac_reason; /* supervisor: DISENGAGE_REASON of the fresh reports */
    _Atomic int adopt_fail[2]; /* canrx/cantx could not adopt their priority: main logs it */
    char adopt_msg[2][300];
    /* mailboxes */
    struct dbw_mbox_latest mb_steer, mb_trac, mb_wheel, mb_compass, mb_crash, mb_gps;
    struct dbw_mbox_latest mb_est, mb_kin, mb_cmd_steer, mb_cmd_trac, mb_mode;
    struct dbw_mbox_fifo log_sup, log_srv, ev;
    /* resources */
    struct res_integ integ;
    struct res_horizon horizon;
    uint32_t gps_seen; /* tau4: version of the last GPS fix offered */
    /* tau1 private */
    uint64_t law_seen;
    uint32_t kin_fails;
    uint32_t tau1_applied_seen; /* mb_applied version whose lookahead tau1 installed */
    uint32_t spd_fails;
    int tau1_prev_mode;
    _Atomic uint64_t j2_speed_bits;
    /* tau8/tau9 private */
    int tau8_prev_follow, tau9_prev_actuate;
    uint64_t tau8_law_version;
    /* supervisor private */
    struct dbw_gw_modem modem;
    uint64_t sup_jobs[DBW_SCHED_MAX_TASKS];
    bool sup_sched_fault_seen, sup_dr, sup_bus_off_seen;
    int sup_prev_quiet;
    /* systemd notification, handed from the supervisor to the main thread
     * (dbw_gw_notify): sd_notify opens a socket and sends on it, sd_notifyf
     * allocates; neither belongs in a SCHED_FIFO task. wd_seq grows at each
     * supervisor period in which every periodic task ran; status_code packs
     * the STATUS= words (status_pack). The main thread's copies of what it
     * last sent are its own. */
    _Atomic uint64_t wd_seq;
    _Atomic uint32_t status_code;
    uint64_t wd_sent;
    uint32_t status_sent;
    _Atomic int mode_now;
    _Atomic int quiet;
    char j5_buf[8192]; /* J5's output buffer (write_run_log) */
    /* run log (tau1 writes, J5 reads while stopped) */
    struct sample *ring;
    size_t ring_cap;
    _Atomic uint64_t ring_n;
    _Atomic int run_log_dirty;
    /* rx pairing of GPS halves */
    bool lat_have;
    int lat_counter;
    double lat_deg, lat_hdop;
    int lat_quality;
    /* operator over DDS (issue 6; [dds] enabled): the operator thread owns the
     * bridge; the supervisor writes mb_tele and op_ev, J2 writes mb_applied */
    bool op_on;
    struct dbw_gw_op op;
    struct dbw_op_bridge *bridge;
    pthread_t th_op;
    bool th_op_up;
    struct dbw_mbox_latest mb_tele, mb_applied;
    struct dbw_mbox_fifo op_ev, log_op;
    _Atomic int have_path;
    _Atomic uint64_t speed_set_bits;
    _Atomic uint64_t path_id, tuning_id;
    _Atomic int op_log_dirty;             /* tau1 recorded samples the consoles have not got yet */
    struct dbw_gw_op_path *j3_path;       /* J3 private */
    struct ctl_waypoint *j3_wp;           /* J3 private (WAYPOINTS_MAX) */
    struct dbw_op_run_sample *op_samples; /* operator thread private */
    uint32_t tele_seq;
    _Atomic uint32_t op_path_points;
    uint64_t op_run_id;
    char dds_file[6][2 * DBW_GW_FILE_MAX];
    char dds_cfg[1024];
};

/* A double shared between threads, as the bits of an atomic uint64_t. */
static inline double f64_load(_Atomic uint64_t *a)
{
    uint64_t b = atomic_load(a);
    double v;
    memcpy(&v, &b, sizeof v);
    return v;
}

static inline void f64_store(_Atomic uint64_t *a, double v)
{
    uint64_t b;
    memcpy(&b, &v, sizeof b);
    atomic_store(a, b);
}

/* ---- small helpers ----------------------------------------------------------- */
/* read a mailbox; true when a value exists and is no older than max_age_ns at now */
static inline bool fresh(const struct dbw_mbox_latest *mb, void *out, dbw_time_ns now,
                         int64_t max_age_ns, dbw_time_ns *stamp)
{
    dbw_time_ns t = 0;
    if (dbw_mbox_latest_read(mb, out, &t, NULL) != DBW_OK)
        return false;
    if (stamp)
        *stamp = t;
    return now - t <= max_age_ns;
}

static inline int64_t grace(const struct dbw_gw *g)
{
    return (int64_t)llround(g->cfg.input_grace_s * 1e9);
}
#define timeout_of(d) ((int64_t)(d)->timeout_ms * DBW_NS_PER_MS + grace(g))

/* Queue one log line (printf format) for the main thread, at sd-daemon
 * priority prio (3 error .. 7 debug); a full FIFO drops it. No allocation. */
void dbw_gw_logq(struct dbw_mbox_fifo *q, int prio, const char *fmt, ...)
    __attribute__((format(printf, 3, 4)));

/* Take (lock) or give back resource res (DBW_RES_*: the scheduler's PP
 * mutexes); a gateway created without start (tests) takes none. */
static inline dbw_status_t lk(struct dbw_gw *g, unsigned res, bool lock, struct dbw_error *err)
{
    if (!g->started)
        return DBW_OK;
    return lock ? dbw_sched_lock(g->sched, res, err) : dbw_sched_unlock(g->sched, res, err);
}

/* Frames canrx rejected for reason r so far (any thread). */
static inline uint32_t rx_rej(struct dbw_gw *g, enum dbw_can_reject r)
{
    return atomic_load_explicit(&g->rx_rej[r], memory_order_relaxed);
}

/* CPU time of the calling thread (the CAN threads' job statistics). */
static inline int64_t thread_cpu_ns(void)
{
    struct timespec t;
    clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
    return (int64_t)t.tv_sec * DBW_NS_PER_S + t.tv_nsec;
}

/* ---- between the files (dbw_gw.c starts the threads and binds the jobs) ---- */
/* canrx (dbw_gw_canrx.c): decode one received data frame fr, kernel receive
 * time t: E2E and range checks (dbw_can_decode; a rejection is counted per
 * reason, an E2E alarm stored for the supervisor), then the sensor mailbox of
 * its message written with t (GPS halves paired by COUNTER). canrx's thread
 * only (it owns g->rx and the GPS pairing); no allocation. */
void dbw_gw_canrx_frame(struct dbw_gw *g, const struct can_frame *fr, dbw_time_ns t);
/* The canrx and cantx threads (arg: the gateway); they run while g->run. */
void *dbw_gw_canrx_main(void *arg);
void *dbw_gw_cantx_main(void *arg);
/* The server's job bodies (dbw_gw_server.c), bound by dbw_gw_start (ctx: the gateway). */
void dbw_gw_j2_body(void *ctx, const struct dbw_sched_activation *a);
void dbw_gw_j3_body(void *ctx, const struct dbw_sched_activation *a);
void dbw_gw_j5_body(void *ctx, const struct dbw_sched_activation *a);
void dbw_gw_j6_body(void *ctx, const struct dbw_sched_activation *a);
void dbw_gw_j7_body(void *ctx, const struct dbw_sched_activation *a);
/* Read the path file into J3's buffers and rebuild p from it (start-up and
 * J3, dbw_gw_server.c: no allocation). A refusal leaves p as it was. */
dbw_status_t dbw_gw_load_path(struct dbw_gw *g, const char *file, struct ctl_path *p, size_t *npts,
                              struct dbw_error *err);
/* J5's run log (the [run] run_log file) from the ring, logged to q; by J5 and
 * by dbw_gw_stop (dbw_gw_server.c). */
void dbw_gw_write_run_log(struct dbw_gw *g, struct dbw_mbox_fifo *q);
/* Create the DDS bridge and start the operator thread (dbw_gw_opthread.c;
 * [dds] enabled, from dbw_gw_start). */
dbw_status_t dbw_gw_opthread_start(struct dbw_gw *g, struct dbw_error *err);

#endif
