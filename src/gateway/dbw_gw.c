/* dbw_gw.c: dbw-gatewayd's task bodies, CAN threads and start-up (see dbw_gw.h). */
#include "gateway/dbw_gw.h"

#include <errno.h>
#include <fcntl.h>
#include <math.h>
#include <pthread.h>
#include <stdarg.h>
#include <stdatomic.h>
#include <stdlib.h>
#include <string.h>
#include <sys/epoll.h>
#include <sys/eventfd.h>
#include <systemd/sd-daemon.h>
#include <time.h>
#include <unistd.h>

#include "can/dbw_can_codec.h"
#include "can/dbw_can_port.h"
#include "common/dbw_mbox.h"
#include "config/dbw_cfg_path.h"
#include "config/dbw_cfg_vehicle.h"
#include "control/ctl.h"
#include "dbw_task_table.h"
#include "estimation/dbw_est.h"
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
#define LOG_FIFO_LEN 256
#define TX_PERIOD_NS (20 * DBW_NS_PER_MS)
#define STEER_CMD_MAX_AGE_NS (50 * DBW_NS_PER_MS)
#define TRAC_CMD_MAX_AGE_NS (60 * DBW_NS_PER_MS)
#define MODE_MAX_AGE_NS (300 * DBW_NS_PER_MS)
#define OP_POLL_NS (50 * DBW_NS_PER_MS)          /* operator thread period */
#define OP_RUNLOG_MAX (64 * DBW_OP_RUNLOG_CHUNK) /* what the bridge keeps for late consoles */
#define OP_APPLICABLE                                                                              \
    (DBW_OP_TUNE_BIT(DBW_OP_TUNE_Q_Y) | DBW_OP_TUNE_BIT(DBW_OP_TUNE_Q_THETA) |                     \
     DBW_OP_TUNE_BIT(DBW_OP_TUNE_R) | DBW_OP_TUNE_BIT(DBW_OP_TUNE_LOOKAHEAD_BASE_M) |              \
     DBW_OP_TUNE_BIT(DBW_OP_TUNE_LOOKAHEAD_GAIN) | DBW_OP_TUNE_BIT(DBW_OP_TUNE_LOOKAHEAD_MIN_M) |  \
     DBW_OP_TUNE_BIT(DBW_OP_TUNE_LOOKAHEAD_MAX_M))
#define DBW_OP_TUNE_BIT(b) (UINT32_C(1) << (b))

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
struct logline {
    int prio;
    char text[236];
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
static double f64_load(_Atomic uint64_t *a)
{
    uint64_t b = atomic_load(a);
    double v;
    memcpy(&v, &b, sizeof v);
    return v;
}

static void f64_store(_Atomic uint64_t *a, double v)
{
    uint64_t b;
    memcpy(&b, &v, sizeof b);
    atomic_store(a, b);
}

/* ---- small helpers ----------------------------------------------------------- */
static double ts(const struct dbw_gw *g, dbw_time_ns t)
{
    return (double)(t - g->t_base) * 1e-9;
}

/* read a mailbox; true when a value exists and is no older than max_age_ns at now */
static bool fresh(const struct dbw_mbox_latest *mb, void *out, dbw_time_ns now, int64_t max_age_ns,
                  dbw_time_ns *stamp)
{
    dbw_time_ns t = 0;
    if (dbw_mbox_latest_read(mb, out, &t, NULL) != DBW_OK)
        return false;
    if (stamp)
        *stamp = t;
    return now - t <= max_age_ns;
}

static int64_t grace(const struct dbw_gw *g)
{
    return (int64_t)llround(g->cfg.input_grace_s * 1e9);
}
#define timeout_of(d) ((int64_t)(d)->timeout_ms * DBW_NS_PER_MS + grace(g))

static void logq(struct dbw_mbox_fifo *q, int prio, const char *fmt, ...)
    __attribute__((format(printf, 3, 4)));
static void logq(struct dbw_mbox_fifo *q, int prio, const char *fmt, ...)
{
    struct logline l;
    l.prio = prio;
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(l.text, sizeof l.text, fmt, ap);
    va_end(ap);
    (void)dbw_mbox_fifo_push(q, &l); /* a full FIFO drops the line (counted by the FIFO) */
}

static dbw_status_t lk(struct dbw_gw *g, unsigned res, bool lock, struct dbw_error *err)
{
    if (!g->started)
        return DBW_OK;
    return lock ? dbw_sched_lock(g->sched, res, err) : dbw_sched_unlock(g->sched, res, err);
}

static dbw_status_t law_lock(void *ctx, bool lock, struct dbw_error *err)
{
    return lk(ctx, DBW_RES_MODEL, lock, err);
}

static struct dbw_gw_mode_output mode_out(struct dbw_gw *g, dbw_time_ns now, bool *ok)
{
    struct mode_pub mp;
    *ok = fresh(&g->mb_mode, &mp, now, MODE_MAX_AGE_NS + grace(g), NULL);
    if (!*ok)
        memset(&mp, 0, sizeof mp);
    return mp.out;
}

/* ---- create / describe ----------------------------------------------------------- */
/* Read the path file into J3's buffers and rebuild p from it (start-up and
 * J3: no allocation). A refusal leaves p as it was. */
static dbw_status_t load_path(struct dbw_gw *g, const char *file, struct ctl_path *p, size_t *npts,
                              struct dbw_error *err)
{
    size_t n = 0;
    int has_speed = 0;
    dbw_status_t st = dbw_cfg_path_load_into(file, g->j3_file, DBW_CFG_PATH_LOAD_BUF, g->j3_wp,
                                             WAYPOINTS_MAX, &n, &has_speed, err);
    if (st == DBW_OK) {
        struct dbw_error e;
        st = dbw_cfg_path_rebuild(p, g->j3_wp, n, has_speed, &e);
        if (st != DBW_OK)
            dbw_error_set(err, st, "%s: %s", file, e.msg);
    }
    if (st == DBW_OK && npts)
        *npts = n;
    return st;
}

static dbw_status_t mb_init(struct dbw_gw *g, struct dbw_error *err)
{
    struct {
        struct dbw_mbox_latest *mb;
        size_t size;
    } m[] = {
        {&g->mb_steer, sizeof(struct rep_steer)},     {&g->mb_trac, sizeof(struct rep_trac)},
        {&g->mb_wheel, sizeof(struct rep_wheel)},     {&g->mb_compass, sizeof(struct rep_compass)},
        {&g->mb_crash, sizeof(struct rep_crash)},     {&g->mb_gps, sizeof(struct dbw_est_gps_fix)},
        {&g->mb_est, sizeof(struct est_pub)},         {&g->mb_kin, sizeof(struct kin_pub)},
        {&g->mb_cmd_steer, sizeof(struct cmd_steer)}, {&g->mb_cmd_trac, sizeof(struct cmd_trac)},
        {&g->mb_mode, sizeof(struct mode_pub)},
    };
    for (size_t i = 0; i < sizeof m / sizeof m[0]; i++) {
        dbw_status_t st = dbw_mbox_latest_init(m[i].mb, m[i].size, err);
        if (st != DBW_OK)
            return st;
    }
    dbw_status_t st = dbw_mbox_fifo_init(&g->log_sup, sizeof(struct logline), LOG_FIFO_LEN, err);
    if (st == DBW_OK)
        st = dbw_mbox_fifo_init(&g->log_srv, sizeof(struct logline), LOG_FIFO_LEN, err);
    if (st == DBW_OK)
        st = dbw_mbox_fifo_init(&g->ev, sizeof(int), 16, err);
    return st;
}

static double period_s(unsigned task)
{
    return (double)dbw_task_table.tasks[task].period_ns * 1e-9;
}

dbw_status_t dbw_gw_create(struct dbw_gw **out, const struct dbw_gw_config *cfg,
                           struct dbw_error *err)
{
    *out = NULL;
    struct dbw_gw *g = calloc(1, sizeof *g);
    if (!g)
        return dbw_error_set(err, DBW_E_NOMEM, "out of memory");
    g->cfg = *cfg;
    g->port.fd = -1;
    g->efd = -1;
    struct dbw_error e;
    dbw_status_t st;
#define FAIL(...)                                                                                  \
    do {                                                                                           \
        st = dbw_error_set(err, st, __VA_ARGS__);                                                  \
        goto fail;                                                                                 \
    } while (0)

    st = dbw_sched_table_validate(&dbw_task_table, &e);
    if (st != DBW_OK)
        FAIL("schedule table: %s", e.msg);
    if (fabs(cfg->est.period_s - period_s(DBW_TASK_TAU4)) > 1e-9) {
        st = DBW_E_RANGE;
        FAIL("[estimation] period_s = %g must equal the tau4 period of the task table (%g s)",
             cfg->est.period_s, period_s(DBW_TASK_TAU4));
    }
    dbw_gw_config_resolve(cfg, cfg->vehicle_file, g->vehicle_path, sizeof g->vehicle_path);
    st = dbw_cfg_vehicle_load(g->vehicle_path, &g->vp, &e);
    if (st != DBW_OK)
        FAIL("[vehicle] file: %s", e.msg);
    if (cfg->speed_m_s > g->vp.speed_max_m_s) {
        st = DBW_E_RANGE;
        FAIL("[run] speed_m_s = %g exceeds the vehicle's speed_max_m_s = %g", cfg->speed_m_s,
             g->vp.speed_max_m_s);
    }
    for (int i = 0; i < PATH_POOL_N; i++) {
        st = ctl_path_create_capacity(WAYPOINTS_MAX, CTL_PATH_SAMPLES_MAX, &g->path_pool[i], &e);
        if (st != DBW_OK)
            FAIL("path objects: %s", e.msg);
    }
    g->path = g->path_pool[0];
    for (int i = 1; i < PATH_POOL_N; i++)
        g->j3_spare[g->j3_nspare++] = g->path_pool[i];
    g->j3_wp = malloc(sizeof *g->j3_wp * WAYPOINTS_MAX);
    g->j3_file = malloc(DBW_CFG_PATH_LOAD_BUF);
    if (!g->j3_wp || !g->j3_file) {
        st = DBW_E_NOMEM;
        FAIL("path buffers: out of memory");
    }
    if (cfg->path_file[0]) {
        dbw_gw_config_resolve(cfg, cfg->path_file, g->path_path, sizeof g->path_path);
        st = load_path(g, g->path_path, g->path, &g->path_points, &e);
        if (st != DBW_OK)
            FAIL("[path] file: %s", e.msg);
    } else {
        /* the stage needs a path to exist: a 2-point placeholder, never driven
         * (start is refused without a defined path) */
        struct ctl_waypoint wp[2] = {{0, 0, 0}, {1, 0, 0}};
        st = dbw_cfg_path_rebuild(g->path, wp, 2, 0, &e);
        if (st != DBW_OK)
            FAIL("placeholder path: %s", e.msg);
    }
    dbw_gw_config_loop(cfg, &g->vp, period_s(DBW_TASK_TAU1), period_s(DBW_TASK_TAU8),
                       period_s(DBW_TASK_TAU9), &g->lc);
    double vdesign = fmax(cfg->speed_m_s, cfg->ctl.speed_min_m_s);
    f64_store(&g->j2_speed_bits,
              vdesign); /* J2 posted before tau1 flagged one (an operator tuning) */
    st = ctl_kin_stage_create(&g->lc, &g->vp, g->path, vdesign, &g->kin, &e);
    if (st != DBW_OK)
        FAIL("[control]: %s", e.msg);
    st = ctl_dyn_stage_create(&g->lc, &g->vp, &g->dyn, &e);
    if (st != DBW_OK)
        FAIL("[control] dynamic stage: %s", e.msg);
    st = ctl_spd_stage_init(&g->spd, &g->vp, NULL, period_s(DBW_TASK_TAU9), 0.0, &e);
    if (st != DBW_OK)
        FAIL("speed stage: %s", e.msg);
    if (cfg->ctl.controller == CTL_LOOP_LGPC) {
        struct ctl_lgpc_config lcfg;
        st = ctl_kin_stage_lgpc_config(g->kin, &lcfg, &e);
        if (st == DBW_OK)
            st = dbw_gw_law_init(&g->law, &lcfg, vdesign, law_lock, g, &e);
        if (st != DBW_OK)
            FAIL("control law: %s", e.msg);
        g->has_law = true;
    }
    st = dbw_est_init(&g->est, &cfg->est, g->vp.cg_to_front_m + g->vp.cg_to_rear_m, &e);
    if (st != DBW_OK)
        FAIL("[estimation]: %s", e.msg);
    struct dbw_gw_mode_config mc = {
        (int64_t)llround(cfg->safe_default_s * 1e9), (int64_t)llround(cfg->enable_timeout_s * 1e9),
        (int64_t)llround(cfg->stop_timeout_s * 1e9), cfg->standstill_m_s};
    st = dbw_gw_mode_config_check(&mc, &e);
    if (st != DBW_OK)
        FAIL("[supervisor] %s", e.msg);
    g->t_base = dbw_sched_now();
    dbw_gw_mode_init(&g->modem, &mc, g->t_base);
    st = mb_init(g, &e);
    if (st != DBW_OK)
        FAIL("mailboxes: %s", e.msg);
    g->ring_cap = (size_t)cfg->run_log_samples;
    g->ring = calloc(g->ring_cap, sizeof *g->ring);
    if (!g->ring) {
        st = DBW_E_NOMEM;
        FAIL("run log: out of memory");
    }
    atomic_store(&g->have_path, cfg->path_file[0] != 0);
    f64_store(&g->speed_set_bits, cfg->speed_m_s);
    if (cfg->dds_enabled) {
        struct dbw_op_limits lim;
        dbw_op_limits_default(&lim);
        lim.speed_max_m_s = g->vp.speed_max_m_s;
        struct dbw_op_tuning t0;
        dbw_gw_op_tuning_from_config(cfg, g->vp.steer_max_rad, g->vp.steer_rate_max_rad_s, &t0);
        if (t0.speed_max_m_s > lim.speed_max_m_s)
            t0.speed_max_m_s = lim.speed_max_m_s;
        st = dbw_gw_op_init(&g->op, &lim, &t0, &e);
        if (st != DBW_OK)
            FAIL("[dds] %s", e.msg);
        g->op_on = true;
        g->op.applicable_mask = OP_APPLICABLE;
        st = dbw_mbox_latest_init(&g->mb_tele, sizeof(struct dbw_op_telemetry), &e);
        if (st == DBW_OK)
            st = dbw_mbox_latest_init(&g->mb_applied, sizeof(struct dbw_op_tuning), &e);
        if (st == DBW_OK)
            st = dbw_mbox_fifo_init(&g->op_ev, sizeof(struct dbw_op_event), 64, &e);
        if (st == DBW_OK)
            st = dbw_mbox_fifo_init(&g->log_op, sizeof(struct logline), LOG_FIFO_LEN, &e);
        if (st != DBW_OK)
            FAIL("[dds] mailboxes: %s", e.msg);
        g->j3_path = malloc(sizeof *g->j3_path);
        g->op_samples = malloc(sizeof *g->op_samples * OP_RUNLOG_MAX);
        if (!g->j3_path || !g->op_samples) {
            st = DBW_E_NOMEM;
            FAIL("[dds]: out of memory");
        }
        const char *f[6] = {cfg->dds_identity_ca,    cfg->dds_identity_cert, cfg->dds_private_key,
                            cfg->dds_permissions_ca, cfg->dds_governance,    cfg->dds_permissions};
        static const char *const fk[6] = {"identity_ca",    "identity_cert", "private_key",
                                          "permissions_ca", "governance",    "permissions"};
        for (int i = 0; i < 6; i++)
            if (f[i][0]) {
                /* "cred:NAME": the unit's LoadCredential= copy in $CREDENTIALS_DIRECTORY */
                st = dbw_gw_config_resolve_cred(cfg, fk[i], f[i], getenv("CREDENTIALS_DIRECTORY"),
                                                g->dds_file[i], sizeof g->dds_file[i], &e);
                if (st != DBW_OK) {
                    if (cfg->dds_security)
                        FAIL("%s", e.msg);
                    st = DBW_OK; /* security off: the files are not used */
                    continue;
                }
                /* a missing credential is a configuration error, named here, not
                 * a DDS failure at start */
                if (cfg->dds_security && access(g->dds_file[i], R_OK) != 0) {
                    st = DBW_E_IO;
                    FAIL("[dds] %s = %s%s%s: %s (the DDS identity: README \"DDS credentials\"; a "
                         "test PKI: "
                         "sudo hil/security/make-pki.sh /etc/dbw/dds, which the unit loads with "
                         "LoadCredential=)",
                         fk[i], f[i], strcmp(f[i], g->dds_file[i]) ? " -> " : "",
                         strcmp(f[i], g->dds_file[i]) ? g->dds_file[i] : "", strerror(errno));
                }
            }
        snprintf(g->dds_cfg, sizeof g->dds_cfg, "%s", cfg->dds_config);
    }
    dbw_can_rx_init(&g->rx);
    dbw_can_tx_init(&g->tx);
    g->d_sys = dbw_can_msg_at(MINIBAJA_IDX_GW_SYSTEM_CMD);
    g->d_hb = dbw_can_msg_at(MINIBAJA_IDX_GW_HEARTBEAT);
    g->d_steer_cmd = dbw_can_msg_at(MINIBAJA_IDX_GW_STEERING_CMD);
    g->d_speed_cmd = dbw_can_msg_at(MINIBAJA_IDX_GW_SPEED_CMD);
    g->d_tb_cmd = dbw_can_msg_at(MINIBAJA_IDX_GW_THROTTLE_BRAKE_CMD);
    g->d_fault = dbw_can_msg_at(MINIBAJA_IDX_GW_FAULT);
    g->d_steer = dbw_can_msg_at(MINIBAJA_IDX_STEERING_REPORT);
    g->d_trac = dbw_can_msg_at(MINIBAJA_IDX_TRACTION_REPORT);
    g->d_wheel = dbw_can_msg_at(MINIBAJA_IDX_WHEEL_SPEED_REPORT);
    g->d_crash = dbw_can_msg_at(MINIBAJA_IDX_CRASH_SENSOR_REPORT);
    g->d_compass = dbw_can_msg_at(MINIBAJA_IDX_COMPASS_HEADING);
    g->d_lat = dbw_can_msg_at(MINIBAJA_IDX_GPS_LATITUDE);
    g->d_lon = dbw_can_msg_at(MINIBAJA_IDX_GPS_LONGITUDE);
    g->tau1_prev_mode = DBW_GW_IDLE;
    atomic_store(&g->quiet, 1);
    *out = g;
    return DBW_OK;
fail:
#undef FAIL
    dbw_gw_destroy(g);
    return st;
}

void dbw_gw_destroy(struct dbw_gw *g)
{
    if (!g)
        return;
    dbw_gw_stop(g, NULL);
    dbw_sched_destroy(g->sched);
    ctl_kin_stage_destroy(g->kin);
    ctl_dyn_stage_destroy(g->dyn);
    if (g->has_law)
        dbw_gw_law_destroy(&g->law);
    for (int i = 0; i < PATH_POOL_N; i++) /* installed, pending, retired and spares */
        ctl_path_destroy(g->path_pool[i]);
    struct dbw_mbox_latest *m[] = {&g->mb_steer,     &g->mb_trac,     &g->mb_wheel, &g->mb_compass,
                                   &g->mb_crash,     &g->mb_gps,      &g->mb_est,   &g->mb_kin,
                                   &g->mb_cmd_steer, &g->mb_cmd_trac, &g->mb_mode};
    for (size_t i = 0; i < sizeof m / sizeof m[0]; i++)
        if (m[i]->words)
            dbw_mbox_latest_destroy(m[i]);
    if (g->log_sup.slots)
        dbw_mbox_fifo_destroy(&g->log_sup);
    if (g->log_srv.slots)
        dbw_mbox_fifo_destroy(&g->log_srv);
    if (g->ev.slots)
        dbw_mbox_fifo_destroy(&g->ev);
    free(g->ring);
    if (g->op_on) {
        dbw_gw_op_destroy(&g->op);
        if (g->mb_tele.words)
            dbw_mbox_latest_destroy(&g->mb_tele);
        if (g->mb_applied.words)
            dbw_mbox_latest_destroy(&g->mb_applied);
        if (g->op_ev.slots)
            dbw_mbox_fifo_destroy(&g->op_ev);
        if (g->log_op.slots)
            dbw_mbox_fifo_destroy(&g->log_op);
    }
    free(g->j3_path);
    free(g->j3_wp);
    free(g->j3_file);
    free(g->op_samples);
    dbw_can_port_close(&g->port);
    if (g->efd >= 0)
        close(g->efd);
    free(g);
}

void dbw_gw_describe(const struct dbw_gw *g, FILE *f)
{
    fprintf(f, "# dbw-gatewayd configuration (effective values)\n");
    dbw_cfg_dump(f, dbw_gw_config_schema(), &g->cfg);
    fprintf(f,
            "\n# vehicle file %s: ok (mass %g kg, wheelbase %g m, steer_max %g rad, "
            "speed_max %g m/s)\n",
            g->vehicle_path, g->vp.mass_kg, g->vp.cg_to_front_m + g->vp.cg_to_rear_m,
            g->vp.steer_max_rad, g->vp.speed_max_m_s);
    if (g->cfg.path_file[0])
        fprintf(f, "# path %s: ok (%zu points, %.2f m, %s speeds)\n", g->path_path, g->path_points,
                ctl_path_length_m(g->path), ctl_path_has_speed(g->path) ? "with" : "without");
    else
        fprintf(f, "# path: none (start refused until a path is defined)\n");
    char lawd[64];
    if (g->has_law)
        snprintf(lawd, sizeof lawd, "law designed for %.3g m/s",
                 ctl_kin_stage_design_speed(g->kin));
    else
        snprintf(lawd, sizeof lawd, "no LGPC law (J2 idle)");
    fprintf(f, "# control: %s%s%s%s, %s, traction %s\n", dbw_cfg_ctl_name(g->cfg.ctl.controller),
            g->cfg.ctl.cascade ? " + cascade" : "", g->cfg.ctl.constrained ? ", constrained" : "",
            g->cfg.ctl.delay_comp ? ", delay compensation" : "", lawd,
            g->cfg.traction == DBW_GW_TRACTION_SPEED ? "speed (GW_SPEED_CMD)"
                                                     : "throttle_brake (GW_THROTTLE_BRAKE_CMD)");
    if (g->op_on && g->cfg.dds_security) {
        static const char *const fk[6] = {"identity_ca",    "identity_cert", "private_key",
                                          "permissions_ca", "governance",    "permissions"};
        for (int i = 0; i < 6; i++)
            fprintf(f, "# [dds] %s: %s readable\n", fk[i], g->dds_file[i]);
    }
    fprintf(f, "\n# schedule table (checked):\n");
    dbw_sched_table_print(&dbw_task_table, f);
    fprintf(f, "\n%s", dbw_task_table_report);
}

/* ---- canrx ------------------------------------------------------------------ */
static uint32_t rx_rej(struct dbw_gw *g, enum dbw_can_reject r)
{
    return atomic_load_explicit(&g->rx_rej[r], memory_order_relaxed);
}

static void rx_frame(struct dbw_gw *g, const struct can_frame *fr, dbw_time_ns t)
{
    dbw_can_any_msg m;
    struct dbw_can_rx_info info;
    dbw_status_t dst = dbw_can_decode(&g->rx, fr, t, &m, sizeof m, &info, NULL);
    if (info.alarm != DBW_CAN_E2E_ALARM_NONE && info.desc) {
        /* a burst of invalid frames or a second sender on an input: the
         * supervisor stops the car with the reason (a single bad frame is
         * only counted) */
        atomic_fetch_add_explicit(info.alarm == DBW_CAN_E2E_ALARM_BURST ? &g->rx_bursts
                                                                        : &g->rx_conflicts,
                                  1, memory_order_relaxed);
        uint32_t none = 0;
        atomic_compare_exchange_strong(
            &g->rx_alarm, &none, ((uint32_t)info.alarm << 8) | (uint32_t)(info.desc->index & 0xFF));
    }
    if (dst != DBW_OK) {
        /* counted per message and reason by the codec; totals for telemetry and the log */
        if (info.reject > DBW_CAN_REJ_NONE && info.reject < DBW_CAN_REJ_COUNT)
            atomic_fetch_add_explicit(&g->rx_rej[info.reject], 1, memory_order_relaxed);
        return;
    }
    /* the generated typed struct and decode functions (compile-time names: a
     * signal renamed in the DBC fails the build, no string lookup per frame) */
#define DEC(msg, field) minibaja_##msg##_##field##_decode(m.msg.field)
    const struct dbw_can_msg_desc *d = info.desc;
    if (d == g->d_steer) {
        struct rep_steer r = {DEC(steering_report, angle_actual),
                              DEC(steering_report, angle_cmd),
                              DEC(steering_report, enabled) > 0.5,
                              DEC(steering_report, override) > 0.5,
                              DEC(steering_report, fault_sensor) > 0.5 ||
                                  DEC(steering_report, fault_drive) > 0.5 ||
                                  DEC(steering_report, fault_power) > 0.5,
                              (int)DEC(steering_report, disengage_reason)};
        dbw_mbox_latest_write(&g->mb_steer, &r, t);
    } else if (d == g->d_trac) {
        struct rep_trac r = {DEC(traction_report, speed),
                             (int)DEC(traction_report, mode),
                             DEC(traction_report, enabled) > 0.5,
                             DEC(traction_report, override) > 0.5,
                             DEC(traction_report, fault_throttle) > 0.5 ||
                                 DEC(traction_report, fault_brake) > 0.5 ||
                                 DEC(traction_report, fault_speed_sensor) > 0.5,
                             (int)DEC(traction_report, disengage_reason)};
        dbw_mbox_latest_write(&g->mb_trac, &r, t);
    } else if (d == g->d_wheel) {
        struct rep_wheel r = {DEC(wheel_speed_report, rear_left),
                              DEC(wheel_speed_report, rear_right)};
        dbw_mbox_latest_write(&g->mb_wheel, &r, t);
    } else if (d == g->d_compass) {
        struct rep_compass r = {DEC(compass_heading, heading), (int)DEC(compass_heading, status)};
        if (r.status != 2) /* FAULT: no reading */
            dbw_mbox_latest_write(&g->mb_compass, &r, t);
    } else if (d == g->d_crash) {
        struct rep_crash r = {DEC(crash_sensor_report, obstacle) > 0.5,
                              (int)DEC(crash_sensor_report, status),
                              DEC(crash_sensor_report, distance)};
        dbw_mbox_latest_write(&g->mb_crash, &r, t);
    } else if (d == g->d_lat) {
        g->lat_have = true;
        g->lat_counter = (int)DEC(gps_latitude, counter);
        g->lat_deg = DEC(gps_latitude, latitude);
        g->lat_hdop = DEC(gps_latitude, hdop);
        g->lat_quality = (int)DEC(gps_latitude, fix_quality);
    } else if (d == g->d_lon) {
        if (g->lat_have && g->lat_counter == (int)DEC(gps_longitude, counter)) {
            struct dbw_est_gps_fix fx = {g->lat_deg, DEC(gps_longitude, longitude), g->lat_hdop,
                                         g->lat_quality, t};
            dbw_mbox_latest_write(&g->mb_gps, &fx, t);
        }
        g->lat_have = false;
    }
#undef DEC
}

static int64_t thread_cpu_ns(void)
{
    struct timespec t;
    clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
    return (int64_t)t.tv_sec * DBW_NS_PER_S + t.tv_nsec;
}

static void *canrx_main(void *arg)
{
    struct dbw_gw *g = arg;
    struct dbw_error e;
    if (dbw_sched_adopt_thread(g->sched, DBW_TASK_CANRX, &e) != DBW_OK) {
        snprintf(g->adopt_msg[0], sizeof g->adopt_msg[0], "canrx: %s (runs at normal priority)",
                 e.msg);
        atomic_store(&g->adopt_fail[0], 1);
    }
    int ep = epoll_create1(EPOLL_CLOEXEC);
    struct epoll_event ev = {.events = EPOLLIN, .data.fd = dbw_can_port_fd(&g->port)};
    epoll_ctl(ep, EPOLL_CTL_ADD, ev.data.fd, &ev);
    struct epoll_event ev2 = {.events = EPOLLIN, .data.fd = g->efd};
    epoll_ctl(ep, EPOLL_CTL_ADD, g->efd, &ev2);
    while (atomic_load(&g->run)) {
        struct epoll_event got[2];
        int n = epoll_wait(ep, got, 2, 200);
        if (n <= 0)
            continue;
        dbw_time_ns rel = dbw_sched_now();
        int64_t c0 = thread_cpu_ns();
        for (int k = 0; k < 64; k++) {
            struct can_frame fr;
            dbw_time_ns t;
            enum dbw_can_rx_kind kind;
            dbw_status_t st = dbw_can_port_recv(&g->port, &fr, &t, &kind, NULL);
            if (st != DBW_OK)
                break;
            if (kind == DBW_CAN_RX_DATA)
                rx_frame(g, &fr, t);
            else if (g->port.bus_state == DBW_CAN_BUS_OFF)
                atomic_store(&g->bus_off, 1);
        }
        dbw_sched_record_job(g->sched, DBW_TASK_CANRX, rel, rel, dbw_sched_now(),
                             thread_cpu_ns() - c0);
    }
    close(ep);
    dbw_sched_release_thread();
    return NULL;
}

/* ---- cantx ------------------------------------------------------------------ */
static void tx(struct dbw_gw *g, const struct dbw_can_msg_desc *d, const void *m)
{
    struct can_frame fr;
    if (dbw_can_encode(d, m, &g->tx, &fr, NULL) == DBW_OK)
        (void)dbw_can_port_send(&g->port, &fr, NULL); /* ENOBUFS counted, frame dropped */
    else /* a value outside its DBC range: not sent (the PLC's watchdog then acts), counted */
        atomic_fetch_add_explicit(&g->tx_refused, 1, memory_order_relaxed);
}

static int fault_code(int f)
{
    switch (f) {
    case DBW_GW_FAULT_SENSOR_TIMEOUT:
    case DBW_GW_FAULT_GPS_LOST:
    case DBW_GW_FAULT_PLC_REPORT:
    case DBW_GW_FAULT_ENABLE_TIMEOUT: return 1;
    case DBW_GW_FAULT_ESTIMATE: return 7;
    case DBW_GW_FAULT_PLC_OVERRIDE: return 8;
    case DBW_GW_FAULT_PLC_FAULT:
    case DBW_GW_FAULT_PLC_DISENGAGED: return 6;
    case DBW_GW_FAULT_BUS_OFF: return 9;
    case DBW_GW_FAULT_DEADLINE: return 11;
    case DBW_GW_FAULT_E2E: return 2; /* E2E_CRC: invalid frames (CRC, counter, DLC, range) */
    case DBW_GW_FAULT_SENDER_CONFLICT: return 3; /* E2E_COUNTER: two counter sequences */
    default: return f ? 12 : 0;
    }
}

static int fault_source(int f)
{
    switch (f) {
    case DBW_GW_FAULT_GPS_LOST: return 3;
    case DBW_GW_FAULT_PLC_OVERRIDE:
    case DBW_GW_FAULT_PLC_FAULT:
    case DBW_GW_FAULT_PLC_DISENGAGED:
    case DBW_GW_FAULT_PLC_REPORT: return 1;
    case DBW_GW_FAULT_BUS_OFF: return 7;
    default: return 0;
    }
}

/* a command older than this is not sent: its producer's period bound plus the
 * grace, never beyond the command's own DBC timeout */
static int64_t cmd_age(const struct dbw_gw *g, int64_t base, const struct dbw_can_msg_desc *d)
{
    int64_t a = base + grace(g), lim = (int64_t)d->timeout_ms * DBW_NS_PER_MS;
    return a < lim ? a : lim;
}

/* Set a signal of the message being built through the generated typed struct
 * and encode function (every value is clamped to its DBC range by the caller
 * or is a small enum; dbw_can_encode range-checks the raw values again and
 * refuses the frame, counted, on a violation). */
#define ENC(msg, field, v) (m.msg.field = minibaja_##msg##_##field##_encode(v))

static void cantx_cycle(struct dbw_gw *g, dbw_time_ns now, uint64_t k, uint32_t *sent_seq)
{
    struct mode_pub mp;
    if (!fresh(&g->mb_mode, &mp, now, MODE_MAX_AGE_NS + grace(g), NULL))
        return; /* supervisor silent: no heartbeat, no commands: the PLCs disengage */
    const struct dbw_gw_mode_output *o = &mp.out;
    dbw_can_any_msg m;
    memset(&m, 0, sizeof m);
    int req = o->request;
    if (req == DBW_GW_REQ_ENABLE) {
        if (*sent_seq != o->enable_seq)
            *sent_seq = o->enable_seq; /* exactly one ENABLE frame per edge */
        else
            req = DBW_GW_REQ_NONE;
    }
    ENC(gw_system_cmd, request, req);
    ENC(gw_system_cmd, reason, req == DBW_GW_REQ_NONE ? 0 : o->reason);
    tx(g, g->d_sys, &m);
    if (o->actuate) {
        struct cmd_steer cs;
        dbw_time_ns t;
        if (fresh(&g->mb_cmd_steer, &cs, now, cmd_age(g, STEER_CMD_MAX_AGE_NS, g->d_steer_cmd),
                  &t) &&
            cs.valid) {
            memset(&m, 0, sizeof m);
            double a = fmax(-0.6, fmin(0.6, cs.angle_rad));
            ENC(gw_steering_cmd, angle, a);
            ENC(gw_steering_cmd, rate_limit, fmin(2.0, g->vp.steer_rate_max_rad_s));
            tx(g, g->d_steer_cmd, &m);
        }
        struct cmd_trac ct;
        if (fresh(&g->mb_cmd_trac, &ct, now, cmd_age(g, TRAC_CMD_MAX_AGE_NS, g->d_tb_cmd), &t) &&
            ct.valid) {
            memset(&m, 0, sizeof m);
            if (g->cfg.traction == DBW_GW_TRACTION_SPEED) {
                ENC(gw_speed_cmd, speed, fmax(0.0, fmin(5.0, ct.speed_sp_m_s)));
                ENC(gw_speed_cmd, accel_limit, fmin(5.0, g->vp.accel_max_m_s2));
                ENC(gw_speed_cmd, decel_limit, fmin(5.0, g->vp.decel_max_m_s2));
                tx(g, g->d_speed_cmd, &m);
            } else {
                ENC(gw_throttle_brake_cmd, throttle, fmax(0.0, fmin(1.0, ct.throttle)));
                ENC(gw_throttle_brake_cmd, brake, fmax(0.0, fmin(1.0, ct.brake)));
                tx(g, g->d_tb_cmd, &m);
            }
        }
    }
    if (k % 5 == 0) {
        memset(&m, 0, sizeof m);
        ENC(gw_heartbeat, state, o->hb_state);
        ENC(gw_heartbeat, control_mode, g->cfg.traction == DBW_GW_TRACTION_SPEED ? 1 : 2);
        tx(g, g->d_hb, &m);
        memset(&m, 0, sizeof m);
        int active = o->mode == DBW_GW_SAFE_STOP && mp.fault != 0;
        ENC(gw_fault, source, active ? fault_source(mp.fault) : 0);
        ENC(gw_fault, severity, active ? 2 : 0);
        ENC(gw_fault, code, active ? fault_code(mp.fault) : 0);
        ENC(gw_fault, active_count, active ? 1 : 0);
        tx(g, g->d_fault, &m);
    }
}
#undef ENC

static void *cantx_main(void *arg)
{
    struct dbw_gw *g = arg;
    struct dbw_error e;
    if (dbw_sched_adopt_thread(g->sched, DBW_TASK_CANTX, &e) != DBW_OK) {
        snprintf(g->adopt_msg[1], sizeof g->adopt_msg[1], "cantx: %s (runs at normal priority)",
                 e.msg);
        atomic_store(&g->adopt_fail[1], 1);
    }
    uint32_t sent_seq = 0;
    struct timespec next;
    clock_gettime(CLOCK_MONOTONIC, &next);
    for (uint64_t k = 0; atomic_load(&g->run); k++) {
        next.tv_nsec += TX_PERIOD_NS;
        while (next.tv_nsec >= DBW_NS_PER_S) {
            next.tv_nsec -= DBW_NS_PER_S;
            next.tv_sec++;
        }
        while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &next, NULL) == EINTR) {
        }
        dbw_time_ns rel = (dbw_time_ns)next.tv_sec * DBW_NS_PER_S + next.tv_nsec;
        dbw_time_ns st = dbw_sched_now();
        int64_t c0 = thread_cpu_ns();
        cantx_cycle(g, st, k, &sent_seq);
        dbw_sched_record_job(g->sched, DBW_TASK_CANTX, rel, st, dbw_sched_now(),
                             thread_cpu_ns() - c0);
    }
    dbw_sched_release_thread();
    return NULL;
}

/* ---- tau4 ------------------------------------------------------------------- */
void dbw_gw_tau4_run(struct dbw_gw *g, dbw_time_ns now)
{
    struct rep_compass c;
    struct rep_wheel w;
    struct dbw_est_gps_fix fx;
    dbw_time_ns t;
    uint32_t ver;
    if (dbw_mbox_latest_read(&g->mb_compass, &c, &t, NULL) == DBW_OK)
        dbw_est_compass(&g->est, c.heading_deg, t);
    if (dbw_mbox_latest_read(&g->mb_wheel, &w, &t, NULL) == DBW_OK)
        dbw_est_wheel_speed(&g->est, 0.5 * (w.rl_m_s + w.rr_m_s), t);
    if (dbw_mbox_latest_read(&g->mb_gps, &fx, &t, &ver) == DBW_OK && ver != g->gps_seen) {
        g->gps_seen = ver;
        struct dbw_error ge;
        (void)dbw_est_gps(&g->est, &fx, now, &ge); /* rejections are counted in the estimate */
    }
    struct est_pub p;
    memset(&p, 0, sizeof p);
    struct dbw_error e;
    e.msg[0] = 0;
    dbw_status_t st = dbw_est_step(&g->est, now, &p.out, &e);
    p.status = st;
    if (st != DBW_OK)
        snprintf(p.msg, sizeof p.msg, "%.159s", e.msg);
    if (lk(g, DBW_RES_INTEG, true, NULL) == DBW_OK) {
        g->integ.est = p.out;
        g->integ.status = st;
        lk(g, DBW_RES_INTEG, false, NULL);
    }
    dbw_mbox_latest_write(&g->mb_est, &p, now);
}

/* ---- tau1 ------------------------------------------------------------------- */
static void take_pending_path(struct dbw_gw *g)
{
    if (atomic_load(&g->path_retired))
        return; /* J3 has not freed the previous one yet: install at a later period */
    struct ctl_path *np = atomic_exchange(&g->path_pending, NULL);
    if (!np)
        return;
    ctl_kin_stage_set_path(g->kin, np);
    atomic_store(&g->path_retired, g->path);
    g->path = np;
}

void dbw_gw_tau1_run(struct dbw_gw *g, dbw_time_ns now)
{
    bool mok;
    struct dbw_gw_mode_output mo = mode_out(g, now, &mok);
    struct kin_pub kp;
    memset(&kp, 0, sizeof kp);
    struct res_integ in;
    struct dbw_error e;
    e.msg[0] = 0;
    if (lk(g, DBW_RES_INTEG, true, &e) != DBW_OK)
        return;
    in = g->integ;
    lk(g, DBW_RES_INTEG, false, NULL);
    if (g->has_law) {
        bool copied;
        if (dbw_gw_law_fetch(&g->law, g->kin, &g->law_seen, &copied, NULL, &e) != DBW_OK)
            kp.fails_consec = ++g->kin_fails;
    }
    if (g->op_on) { /* an applied operator tuning's lookahead law (J2 checked it) */
        struct dbw_op_tuning at;
        uint32_t v = 0;
        if (dbw_mbox_latest_read(&g->mb_applied, &at, NULL, &v) == DBW_OK &&
            v != g->tau1_applied_seen) {
            g->tau1_applied_seen = v;
            struct ctl_lookahead la = {at.lookahead_base_m, at.lookahead_gain, at.lookahead_min_m,
                                       at.lookahead_max_m};
            /* J2 ran the same check before publishing: a refusal here is a broken
             * invariant, reported through tau1's failure channel with its reason */
            if (ctl_kin_stage_set_lookahead(g->kin, &la, &e) != DBW_OK) {
                kp.fails_consec = ++g->kin_fails;
                snprintf(kp.fail_msg, sizeof kp.fail_msg, "%.159s", e.msg);
            }
        }
    }
    int mode = mok ? (int)mo.mode : DBW_GW_IDLE;
    if (mode == DBW_GW_STARTING && g->tau1_prev_mode != DBW_GW_STARTING) {
        take_pending_path(g);
        struct rep_steer rs;
        double a =
            fresh(&g->mb_steer, &rs, now, timeout_of(g->d_steer), NULL) ? rs.actual_rad : 0.0;
        ctl_kin_stage_reset(g->kin, a);
        g->kin_fails = 0;
    } else if (mode == DBW_GW_IDLE) {
        take_pending_path(g);
    }
    g->tau1_prev_mode = mode;

    struct rep_crash cr;
    bool crash_ok = fresh(&g->mb_crash, &cr, now, timeout_of(g->d_crash), NULL);
    kp.obstacle = !crash_ok || cr.obstacle; /* a silent crash sensor counts as an obstacle */
    kp.obstacle_dist_m = crash_ok ? cr.dist_m : 0.0;
    struct rep_steer rs;
    bool steer_ok = fresh(&g->mb_steer, &rs, now, timeout_of(g->d_steer), NULL);
    bool est_ok = in.status == DBW_OK &&
                  now - in.est.t_ns <= (int64_t)(g->cfg.estimate_timeout_s * 1e9) + grace(g);
    if (mo.follow && est_ok) {
        double delta = steer_ok ? rs.actual_rad : 0.0;
        double vf = fmax(0.0, in.est.speed_m_s / cos(delta));
        struct ctl_kin_input ki = {
            ts(g, now), {in.est.x_m, in.est.y_m, in.est.theta_rad}, vf, steer_ok, delta};
        static struct ctl_kin_output ko; /* only tau1 runs this body (single thread) */
        dbw_status_t ks = ctl_kin_stage_step(g->kin, &ki, &ko, &e);
        kp.s_m = ko.s_m;
        kp.at_end = ko.at_end;
        kp.lateral_m = ko.lateral_err_m;
        kp.heading_err_rad = ko.heading_err_rad;
        kp.steer_cmd_rad = ko.steer_cmd_rad;
        if (ks == DBW_OK) {
            g->kin_fails = 0;
            kp.valid = 1;
            if (lk(g, DBW_RES_HORIZON, true, NULL) == DBW_OK) {
                g->horizon.valid = 1;
                g->horizon.t_ns = now;
                g->horizon.kin_cmd_rad = ko.steer_cmd_rad;
                g->horizon.hz = ko.horizon;
                lk(g, DBW_RES_HORIZON, false, NULL);
            }
            if (ko.needs_redesign && g->has_law && g->started) {
                f64_store(&g->j2_speed_bits, fmax(vf, g->cfg.ctl.speed_min_m_s));
                (void)dbw_sched_post(g->sched, DBW_TASK_J2, NULL); /* AGAIN: already pending */
            }
        } else {
            kp.fails_consec = ++g->kin_fails;
            snprintf(kp.fail_msg, sizeof kp.fail_msg, "%.159s", e.msg);
        }
        uint64_t n = atomic_load(&g->ring_n);
        struct sample *s = &g->ring[n % g->ring_cap];
        /* past the path's end the projection is clamped to the last point: its
         * distance is no lateral error, logged as NaN (a gap in the plots) */
        *s = (struct sample){ts(g, now),
                             in.est.x_m,
                             in.est.y_m,
                             in.est.theta_rad,
                             in.est.speed_m_s,
                             ko.steer_cmd_rad,
                             steer_ok ? rs.actual_rad : NAN,
                             ko.at_end ? NAN : ko.lateral_err_m,
                             ko.heading_err_rad,
                             mode};
        atomic_store(&g->ring_n, n + 1);
        atomic_store(&g->run_log_dirty, 1);
        atomic_store(&g->op_log_dirty, 1);
    } else if (!est_ok && mo.follow) {
        kp.fails_consec = g->kin_fails; /* the supervisor faults on the estimate itself */
    }
    dbw_mbox_latest_write(&g->mb_kin, &kp, now);
}

/* ---- tau8 ------------------------------------------------------------------- */
void dbw_gw_tau8_run(struct dbw_gw *g, dbw_time_ns now)
{
    bool mok;
    struct dbw_gw_mode_output mo = mode_out(g, now, &mok);
    static struct res_horizon h; /* tau8's own copy (single thread) */
    if (lk(g, DBW_RES_HORIZON, true, NULL) != DBW_OK)
        return;
    h = g->horizon;
    lk(g, DBW_RES_HORIZON, false, NULL);
    if (g->has_law && lk(g, DBW_RES_MODEL, true, NULL) == DBW_OK) {
        g->tau8_law_version = g->law.version; /* which law the horizon came from (telemetry) */
        lk(g, DBW_RES_MODEL, false, NULL);
    }
    struct rep_steer rs;
    bool steer_ok = fresh(&g->mb_steer, &rs, now, timeout_of(g->d_steer), NULL);
    struct est_pub ep;
    bool est_ok =
        fresh(&g->mb_est, &ep, now, (int64_t)(g->cfg.estimate_timeout_s * 1e9) + grace(g), NULL) &&
        ep.status == DBW_OK;
    struct cmd_steer c = {0, 0.0};
    bool hz_ok = h.valid && now - h.t_ns <= (int64_t)(g->cfg.horizon_timeout_s * 1e9) + grace(g);
    if (mok && mo.follow && hz_ok && est_ok) {
        if (!g->tau8_prev_follow)
            ctl_dyn_stage_reset(g->dyn, steer_ok ? rs.actual_rad : h.kin_cmd_rad);
        struct ctl_dyn_stage_input di = {ts(g, now), ep.out.speed_m_s, 0.0, ep.out.yaw_rate_rad_s,
                                         &h.hz,      h.kin_cmd_rad};
        struct ctl_dyn_stage_output dout;
        (void)ctl_dyn_stage_step(g->dyn, &di, &dout,
                                 NULL); /* a failure passes the kinematic command */
        c.valid = 1;
        c.angle_rad = dout.steer_cmd_rad;
        g->tau8_prev_follow = 1;
    } else {
        g->tau8_prev_follow = 0;
        if (mok && mo.actuate && steer_ok) { /* hold the wheels where they are */
            c.valid = 1;
            c.angle_rad = rs.actual_rad;
        }
    }
    dbw_mbox_latest_write(&g->mb_cmd_steer, &c, now);
}

/* ---- tau9 ------------------------------------------------------------------- */
void dbw_gw_tau9_run(struct dbw_gw *g, dbw_time_ns now)
{
    bool mok;
    struct dbw_gw_mode_output mo = mode_out(g, now, &mok);
    if (g->has_law && lk(g, DBW_RES_MODEL, true, NULL) == DBW_OK) {
        lk(g, DBW_RES_MODEL, false, NULL); /* declared use: the speed law shares the model memory */
    }
    struct rep_trac rt;
    bool trac_ok = fresh(&g->mb_trac, &rt, now, timeout_of(g->d_trac), NULL);
    struct kin_pub kp;
    bool kin_ok = fresh(&g->mb_kin, &kp, now,
                        2 * dbw_task_table.tasks[DBW_TASK_TAU1].period_ns + grace(g), NULL);
    struct rep_crash cr;
    bool crash_ok = fresh(&g->mb_crash, &cr, now, timeout_of(g->d_crash), NULL);
    struct cmd_trac c;
    memset(&c, 0, sizeof c);
    if (mok && mo.actuate && trac_ok) {
        if (!g->tau9_prev_actuate)
            ctl_spd_stage_reset(&g->spd, rt.speed_m_s); /* a new run: not the last one's clock */
        bool obstacle = !crash_ok || cr.obstacle;
        struct ctl_spd_stage_input si = {ts(g, now),
                                         mo.stop ? 0.0 : f64_load(&g->speed_set_bits),
                                         rt.speed_m_s,
                                         mo.follow ? g->path : NULL,
                                         kin_ok ? kp.s_m : 0.0,
                                         mo.follow && kin_ok && kp.at_end,
                                         obstacle,
                                         crash_ok && cr.obstacle ? cr.dist_m : 0.0};
        struct ctl_speed_output so;
        struct dbw_error e;
        if (ctl_spd_stage_step(&g->spd, &si, &so, &e) == DBW_OK) {
            c.valid = 1;
            c.throttle = so.throttle;
            c.brake = so.brake;
            c.speed_sp_m_s = so.v_ref_m_s;
            g->spd_fails = 0;
        } else {
            /* no traction command (the PLC times out to its safe state) and
             * the supervisor faults with this reason at control_fail_limit */
            c.fails_consec = ++g->spd_fails;
            snprintf(c.fail_msg, sizeof c.fail_msg, "%.159s", e.msg);
        }
        g->tau9_prev_actuate = 1;
    } else {
        g->tau9_prev_actuate = 0;
        g->spd_fails = 0;
    }
    dbw_mbox_latest_write(&g->mb_cmd_trac, &c, now);
}

/* ---- supervisor ------------------------------------------------------------------ */
/* STATUS= words in one word for the main thread: mode (bits 0-7), fault
 * (8-15), estimator state (16-17: none, ok, dead-reckoning, invalid) and bit
 * 31 set, so that 0 means "nothing published yet" */
static uint32_t status_pack(enum dbw_gw_mode mode, enum dbw_gw_fault fault, int est)
{
    return (1u << 31) | ((uint32_t)mode & 0xff) | (((uint32_t)fault & 0xff) << 8) |
           (((uint32_t)est & 3) << 16);
}

static void log_change(struct dbw_gw *g)
{
    int prio = g->modem.mode == DBW_GW_SAFE_STOP ? 3 : 5;
    logq(&g->log_sup, prio, "mode %s: %s", dbw_gw_mode_name(g->modem.mode), g->modem.why);
    if (g->op_on) {
        struct dbw_op_event ev = {
            g->modem.t_enter,
            g->modem.mode == DBW_GW_SAFE_STOP ? DBW_OP_SEV_ERROR : DBW_OP_SEV_INFO,
            g->modem.mode == DBW_GW_SAFE_STOP ? DBW_OP_EV_FAULT : DBW_OP_EV_MODE, DBW_OK, ""};
        if (g->modem.mode == DBW_GW_SAFE_STOP)
            ev.reason_code = DBW_E_STATE;
        snprintf(ev.reason, sizeof ev.reason, "mode %s: %s", dbw_gw_mode_name(g->modem.mode),
                 g->modem.why);
        (void)dbw_mbox_fifo_push(&g->op_ev, &ev); /* full: the console misses it, the log has it */
    }
}

/* Supervisor: the commands the operator thread queued, answered by the mode logic. */
static void sup_operator(struct dbw_gw *g, dbw_time_ns now)
{
    struct dbw_gw_op_cmd oc;
    struct dbw_error e;
    while (dbw_gw_op_take_command(&g->op, &oc) == DBW_OK) {
        dbw_status_t st = DBW_OK;
        const char *who = oc.lost_console ? "console lost" : "operator";
        switch (oc.kind) {
        case DBW_OP_CMD_START:
            st = dbw_gw_mode_start(&g->modem, now, atomic_load(&g->have_path), &e);
            break;
        case DBW_OP_CMD_STOP:
            st = dbw_gw_mode_stop(&g->modem, now,
                                  oc.lost_console ? DBW_GW_REASON_TIMEOUT : DBW_GW_REASON_OPERATOR,
                                  oc.lost_console ? "console lost (policy stop)" : "operator", &e);
            break;
        case DBW_OP_CMD_ESTOP:
            st = dbw_gw_mode_stop(
                &g->modem, now, DBW_GW_REASON_ESTOP,
                oc.lost_console ? "console lost (policy estop)" : "operator e-stop", &e);
            break;
        case DBW_OP_CMD_SET_SPEED:
            f64_store(&g->speed_set_bits, oc.value);
            logq(&g->log_sup, 5, "%s: speed setpoint %.2f m/s (command %llu)", who, oc.value,
                 (unsigned long long)oc.command_id);
            continue;
        default: continue;
        }
        if (st == DBW_OK)
            log_change(g);
        else
            logq(&g->log_sup, 4, "%s %s (command %llu): %s", who, dbw_op_cmd_name(oc.kind),
                 (unsigned long long)oc.command_id, e.msg);
    }
}

/* Supervisor: the snapshots the operator thread validates against and publishes. */
static void sup_publish_op(struct dbw_gw *g, dbw_time_ns now, int quiet, bool ep_ok,
                           const struct est_pub *ep, bool s_ok, const struct rep_steer *rs,
                           bool t_ok, bool kp_ok, const struct kin_pub *kp, bool c_ok)
{
    struct dbw_gw_op_state os = {(int)g->modem.mode, quiet != 0, atomic_load(&g->have_path) != 0,
                                 atomic_load(&g->path_id)};
    (void)dbw_gw_op_publish_state(&g->op, &os, now);
    struct dbw_op_telemetry t;
    memset(&t, 0, sizeof t);
    t.stamp_ns = now;
    t.seq = ++g->tele_seq;
    t.mode = (uint8_t)dbw_gw_op_mode((int)g->modem.mode, g->modem.stop_reason);
    if (ep_ok) {
        t.x_m = ep->out.x_m;
        t.y_m = ep->out.y_m;
        t.theta_rad = ep->out.theta_rad;
        t.speed_m_s = ep->out.speed_m_s;
        if (ep->out.initialised && !ep->out.gps_lost)
            t.sensor_health |= DBW_OP_HEALTH_GPS;
        if (!ep->out.compass_stale)
            t.sensor_health |= DBW_OP_HEALTH_COMPASS;
        if (!ep->out.speed_stale)
            t.sensor_health |= DBW_OP_HEALTH_WHEEL_SPEED;
    }
    t.speed_set_m_s = f64_load(&g->speed_set_bits);
    if (s_ok) {
        t.steer_act_rad = rs->actual_rad;
        t.sensor_health |= DBW_OP_HEALTH_STEER_DRIVE;
    }
    if (t_ok)
        t.sensor_health |= DBW_OP_HEALTH_THROTTLE | DBW_OP_HEALTH_BRAKE;
    if (c_ok)
        t.sensor_health |= DBW_OP_HEALTH_CRASH_SENSOR;
    if (kp_ok && kp->valid) {
        t.steer_cmd_rad = kp->steer_cmd_rad;
        t.lateral_err_m = kp->lateral_m;
        t.heading_err_rad = kp->heading_err_rad;
    }
    t.path_id = atomic_load(&g->path_id);
    t.path_points = atomic_load(&g->op_path_points);
    t.tuning_id = atomic_load(&g->tuning_id);
    t.steer_disengage_reason = (uint8_t)g->sup_steer_reason;
    t.trac_disengage_reason = (uint8_t)g->sup_trac_reason;
    (void)dbw_mbox_latest_write(&g->mb_tele, &t, now);
}

static void sup_fault(struct dbw_gw *g, dbw_time_ns now, enum dbw_gw_fault f, const char *text)
{
    if (dbw_gw_mode_fault(&g->modem, now, f, text))
        log_change(g);
}

void dbw_gw_supervisor_run(struct dbw_gw *g, dbw_time_ns now)
{
    struct dbw_error e;
    int ev;
    while (dbw_mbox_fifo_pop(&g->ev, &ev) == DBW_OK) {
        dbw_status_t st;
        if (ev == EV_START) {
            bool have_path = atomic_load(&g->have_path) != 0;
            st = dbw_gw_mode_start(&g->modem, now, have_path, &e);
        } else {
            st = dbw_gw_mode_stop(&g->modem, now, DBW_GW_REASON_SHUTDOWN, "SIGTERM/SIGINT", &e);
        }
        if (st == DBW_OK)
            log_change(g);
        else
            logq(&g->log_sup, 4, "%s", e.msg);
    }
    if (g->op_on)
        sup_operator(g, now);
    struct rep_steer rs;
    struct rep_trac rt;
    bool s_ok = fresh(&g->mb_steer, &rs, now, timeout_of(g->d_steer), NULL);
    bool t_ok = fresh(&g->mb_trac, &rt, now, timeout_of(g->d_trac), NULL);
    struct est_pub ep;
    bool ep_ok = fresh(&g->mb_est, &ep, now,
                       5 * dbw_task_table.tasks[DBW_TASK_TAU4].period_ns + grace(g), NULL);
    struct kin_pub kp;
    bool kp_ok = fresh(&g->mb_kin, &kp, now,
                       3 * dbw_task_table.tasks[DBW_TASK_TAU1].period_ns + grace(g), NULL);
    struct rep_crash cr;
    bool c_ok = fresh(&g->mb_crash, &cr, now, timeout_of(g->d_crash), NULL);

    int m = g->modem.mode;
    bool active = m == DBW_GW_STARTING || m == DBW_GW_RUNNING || m == DBW_GW_STOPPING;
    char why[200];
    if (ep_ok && ep.out.dead_reckoning != g->sup_dr && ep.out.initialised) {
        g->sup_dr = ep.out.dead_reckoning;
        logq(&g->log_sup, g->sup_dr ? 4 : 5,
             g->sup_dr ? "GPS fixes missing for %.2f s: dead reckoning (bound %.2f s)"
                       : "GPS fixes back (age %.2f s): position corrected",
             ep.out.gps_age_s, g->cfg.est.gps_timeout_s);
    }
    if (active) {
        if (!ep_ok) {
            sup_fault(g, now, DBW_GW_FAULT_ESTIMATE, "tau4 has not published an estimate recently");
        } else if (ep.status != DBW_OK) {
            enum dbw_gw_fault f = DBW_GW_FAULT_ESTIMATE;
            if (ep.status == DBW_E_TIMEOUT)
                f = ep.out.gps_lost ? DBW_GW_FAULT_GPS_LOST : DBW_GW_FAULT_SENSOR_TIMEOUT;
            sup_fault(g, now, f, ep.msg);
        }
        if (!c_ok)
            sup_fault(g, now, DBW_GW_FAULT_SENSOR_TIMEOUT,
                      "CRASH_SENSOR_REPORT older than its timeout");
        if (kp_ok && kp.fails_consec >= (uint32_t)g->cfg.control_fail_limit) {
            snprintf(why, sizeof why, "%u consecutive tau1 failures: %s", kp.fails_consec,
                     kp.fail_msg);
            sup_fault(g, now, DBW_GW_FAULT_CONTROL, why);
        }
        struct cmd_trac ct;
        if (fresh(&g->mb_cmd_trac, &ct, now,
                  3 * dbw_task_table.tasks[DBW_TASK_TAU9].period_ns + grace(g), NULL) &&
            ct.fails_consec >= (uint32_t)g->cfg.control_fail_limit) {
            snprintf(why, sizeof why, "%u consecutive tau9 failures: %.150s", ct.fails_consec,
                     ct.fail_msg);
            sup_fault(g, now, DBW_GW_FAULT_CONTROL, why);
        }
        if (atomic_load(&g->bus_off) && !g->sup_bus_off_seen) {
            g->sup_bus_off_seen = true;
            sup_fault(g, now, DBW_GW_FAULT_BUS_OFF, "CAN controller bus-off");
        }
    }
    struct dbw_sched_fault sf;
    if (g->started && !g->sup_sched_fault_seen && dbw_sched_fault(g->sched, &sf)) {
        /* sticky in the scheduler: logged once; acted on when it happens while driving */
        g->sup_sched_fault_seen = true;
        logq(&g->log_sup, 3, "scheduler fault: %s", sf.msg);
        if (active)
            sup_fault(g, now,
                      sf.kind == DBW_SCHED_FAULT_HARD_MISS ? DBW_GW_FAULT_DEADLINE
                                                           : DBW_GW_FAULT_INTERNAL,
                      sf.msg);
    }
    /* the hard-miss policy while driving, from the live counters (the sticky
     * fault above is only the first one since start) */
    if (g->started && active && g->cfg.hard_miss_limit > 0) {
        for (unsigned i = 0; i < dbw_task_table.n_tasks; i++) {
            const struct dbw_task_desc *d = &dbw_task_table.tasks[i];
            struct dbw_task_stats_summary su;
            if (d->kind != DBW_TASK_PERIODIC || !d->hard ||
                dbw_sched_stats_read(g->sched, i, &su, NULL) != DBW_OK)
                continue;
            if (su.consecutive_misses >= (uint32_t)g->cfg.hard_miss_limit) {
                snprintf(why, sizeof why, "%s missed %u consecutive deadlines (%lld us)", d->name,
                         su.consecutive_misses, (long long)(d->deadline_ns / 1000));
                sup_fault(g, now, DBW_GW_FAULT_DEADLINE, why);
                break;
            }
        }
    }
    uint32_t al = atomic_exchange(&g->rx_alarm, 0);
    /* a burst on a sensor is counted and logged: its timeout and the estimator
     * (dead reckoning, compass bounds) decide, as for a loss; a burst on a PLC
     * report, and a second sender on any input, stop the car */
    const struct dbw_can_msg_desc *al_d = al ? dbw_can_msg_at(al & 0xFF) : NULL;
    bool al_stop = al_d && ((al >> 8) == DBW_CAN_E2E_ALARM_CONFLICT || al_d == g->d_steer ||
                            al_d == g->d_trac);
    if (al && active && !al_stop) {
        logq(&g->log_sup, 4,
             "CAN: a burst of invalid frames on %s (0x%03x): counted; its timeout decides",
             al_d ? al_d->name : "?", al_d ? (unsigned)al_d->id : 0u);
    } else if (al && active) {
        const struct dbw_can_msg_desc *ad = dbw_can_msg_at(al & 0xFF);
        /* (canrx owns g->rx: only the descriptor is read here) */
        if (ad && (al >> 8) == DBW_CAN_E2E_ALARM_BURST)
            snprintf(
                why, sizeof why,
                "a burst of invalid frames on %s (0x%03x): strike score %d (+1 per rejected frame, "
                "-1 per valid one)",
                ad->name, (unsigned)ad->id, DBW_CAN_E2E_STRIKE_LIMIT);
        else if (ad)
            snprintf(why, sizeof why,
                     "a second sender on %s (0x%03x): %d counter-sequence conflicts within %d ms",
                     ad->name, (unsigned)ad->id, DBW_CAN_E2E_CONFLICT_EVENTS,
                     DBW_CAN_E2E_CONFLICT_WINDOW_MS);
        if (ad)
            sup_fault(g, now,
                      (al >> 8) == DBW_CAN_E2E_ALARM_BURST ? DBW_GW_FAULT_E2E
                                                           : DBW_GW_FAULT_SENDER_CONFLICT,
                      why);
    } else if (al) {
        logq(&g->log_sup, 4, "CAN: %s alarm on %s while not driving (counted)",
             dbw_can_e2e_alarm_name((enum dbw_can_e2e_alarm)(al >> 8)),
             dbw_can_msg_at(al & 0xFF) ? dbw_can_msg_at(al & 0xFF)->name : "?");
    }
    g->sup_steer_reason = s_ok ? rs.reason : 0;
    g->sup_trac_reason = t_ok ? rt.reason : 0;
    struct dbw_gw_mode_input mi = {now,
                                   s_ok && t_ok,
                                   s_ok && rs.enabled,
                                   t_ok && rt.enabled,
                                   s_ok && rs.override,
                                   t_ok && rt.override,
                                   s_ok && rs.fault,
                                   t_ok && rt.fault,
                                   t_ok,
                                   t_ok ? rt.speed_m_s : NAN,
                                   kp_ok && kp.valid && kp.at_end,
                                   g->sup_steer_reason,
                                   g->sup_trac_reason};
    struct mode_pub mp;
    if (dbw_gw_mode_step(&g->modem, &mi, &mp.out))
        log_change(g);
    mp.fault = g->modem.mode == DBW_GW_SAFE_STOP ? (int)g->modem.fault : 0;
    dbw_mbox_latest_write(&g->mb_mode, &mp, now);
    atomic_store(&g->mode_now, (int)g->modem.mode);
    int quiet =
        g->modem.mode == DBW_GW_IDLE || (g->modem.mode == DBW_GW_SAFE_STOP && g->modem.phase == 1);
    atomic_store(&g->quiet, quiet);
    if (g->op_on)
        sup_publish_op(g, now, quiet, ep_ok, &ep, s_ok, &rs, t_ok, kp_ok, &kp, c_ok);
    if (g->started) {
        dbw_sched_set_stopped(g->sched, quiet);
        if (quiet && !g->sup_prev_quiet && g->cfg.run_log[0] && atomic_load(&g->run_log_dirty))
            (void)dbw_sched_post(g->sched, DBW_TASK_J5, NULL);
    }
    g->sup_prev_quiet = quiet;

    /* watchdog: every periodic task ran since the last ping */
    bool progress = true;
    if (g->started) {
        for (unsigned i = 0; i < dbw_task_table.n_tasks; i++) {
            if (dbw_task_table.tasks[i].kind != DBW_TASK_PERIODIC || i == DBW_TASK_SUPERVISOR)
                continue;
            struct dbw_task_stats_summary su;
            if (dbw_sched_stats_read(g->sched, i, &su, NULL) != DBW_OK || su.jobs == g->sup_jobs[i])
                progress = false;
            else
                g->sup_jobs[i] = su.jobs;
        }
    }
    if (progress)
        atomic_fetch_add(&g->wd_seq, 1);
    int est = ep_ok ? (ep.status == DBW_OK ? (ep.out.dead_reckoning ? 2 : 1) : 3) : 0;
    atomic_store(&g->status_code, status_pack(g->modem.mode, g->modem.fault, est));
}

void dbw_gw_notify(struct dbw_gw *g)
{
    uint64_t w = atomic_load(&g->wd_seq);
    if (w != g->wd_sent) {
        g->wd_sent = w;
        sd_notify(0, "WATCHDOG=1");
    }
    uint32_t c = atomic_load(&g->status_code);
    if (c != 0 && c != g->status_sent) {
        static const char *const est_name[] = {"none", "ok", "dead-reckoning", "invalid"};
        g->status_sent = c;
        enum dbw_gw_mode mode = (enum dbw_gw_mode)(c & 0xff);
        sd_notifyf(
            0, "STATUS=%s%s%s, est %s", dbw_gw_mode_name(mode), mode == DBW_GW_SAFE_STOP ? " " : "",
            mode == DBW_GW_SAFE_STOP ? dbw_gw_fault_name((enum dbw_gw_fault)((c >> 8) & 0xff)) : "",
            est_name[(c >> 16) & 3]);
    }
}

/* ---- aperiodic jobs ------------------------------------------------------------------ */
static void j2_body(void *ctx, const struct dbw_sched_activation *a)
{
    (void)a;
    struct dbw_gw *g = ctx;
    if (!g->has_law) /* essp, pure_pursuit, stanley: nothing to design */
        return;
    double v = f64_load(&g->j2_speed_bits);
    struct dbw_error e;
    struct dbw_op_tuning t;
    if (g->op_on && dbw_gw_op_take_tuning(&g->op, &t) == DBW_OK) {
        /* an operator tuning: the weights of the next law (J2 is the only writer of law.cfg) */
        struct ctl_lookahead la = {t.lookahead_base_m, t.lookahead_gain, t.lookahead_min_m,
                                   t.lookahead_max_m};
        if (ctl_lookahead_check(&la, &e) != DBW_OK) {
            logq(&g->log_srv, 3, "J2: tuning %llu not applied, the law stays: %s",
                 (unsigned long long)t.command_id, e.msg);
            return;
        }
        struct ctl_lgpc_config keep = g->law.cfg;
        g->law.cfg.q_y = t.q_y;
        g->law.cfg.q_theta = t.q_theta;
        g->law.cfg.r = t.r;
        if (dbw_gw_law_redesign(&g->law, v, &e) != DBW_OK) {
            g->law.cfg = keep;
            logq(&g->log_srv, 3, "J2: tuning %llu not applied, the law stays: %s",
                 (unsigned long long)t.command_id, e.msg);
            return;
        }
        atomic_store(&g->tuning_id, t.command_id);
        (void)dbw_mbox_latest_write(&g->mb_applied, &t, dbw_sched_now());
        logq(&g->log_srv, 5,
             "J2: tuning %llu applied in law %llu (q_y %g, q_theta %g, r %g) for %.3f m/s; "
             "lookahead "
             "clamp(%g + %g |e|, %g, %g) m from tau1's next period",
             (unsigned long long)t.command_id, (unsigned long long)g->law.version, t.q_y, t.q_theta,
             t.r, v, la.ld0_m, la.k_lat, la.ld_min_m, la.ld_max_m);
        return;
    }
    if (dbw_gw_law_redesign(&g->law, v, &e) != DBW_OK)
        logq(&g->log_srv, 4, "J2: redesign for %.3f m/s failed: %s", v, e.msg);
    else if (g->law.designs <= 3 || g->law.designs % 50 == 0)
        logq(&g->log_srv, 7, "J2: law %llu designed for %.3f m/s",
             (unsigned long long)g->law.version, v);
}

/* J3's spare path objects: taken to be rebuilt, given back when refused,
 * replaced (a pending path J3 overwrote) or retired by tau1. */
static void j3_give_back(struct dbw_gw *g, struct ctl_path *p)
{
    if (p)
        g->j3_spare[g->j3_nspare++] = p;
}

/* Hand the rebuilt spare p to tau1 (installed while stopped); a path still
 * pending from an earlier J3 becomes a spare again. */
static void j3_hand_over(struct dbw_gw *g, struct ctl_path *p)
{
    g->j3_nspare--; /* p is the last spare (j3_run took it from there) */
    j3_give_back(g, atomic_exchange(&g->path_pending, p));
}

void dbw_gw_j3_run(struct dbw_gw *g)
{
    j3_give_back(g, atomic_exchange(&g->path_retired, NULL));
    /* out now: the installed path and at most one pending: a spare is left */
    if (g->j3_nspare == 0) {
        logq(&g->log_srv, 3, "J3: no spare path object (a broken invariant), nothing changed");
        return;
    }
    struct ctl_path *p = g->j3_spare[g->j3_nspare - 1];
    struct dbw_error e0;
    if (g->op_on && dbw_gw_op_take_path(&g->op, g->j3_path) == DBW_OK) {
        const struct dbw_gw_op_path *op = g->j3_path;
        int has_speed = 1;
        for (uint32_t i = 0; i < op->n; i++) {
            g->j3_wp[i] = (struct ctl_waypoint){op->points[i].x_m, op->points[i].y_m,
                                                op->points[i].speed_m_s};
            has_speed &= op->points[i].has_speed;
        }
        if (dbw_cfg_path_rebuild(p, g->j3_wp, op->n, has_speed, &e0) != DBW_OK) {
            logq(&g->log_srv, 3, "J3: operator path %llu refused, the old one stays: %s",
                 (unsigned long long)op->command_id, e0.msg);
            return;
        }
        j3_hand_over(g, p);
        atomic_store(&g->op_path_points, op->n);
        atomic_store(&g->path_id, op->command_id);
        atomic_store(&g->have_path, 1);
        logq(&g->log_srv, 5,
             "J3: operator path %llu: %u points, %.2f m (installed by tau1 while stopped)",
             (unsigned long long)op->command_id, op->n, ctl_path_length_m(p));
        return;
    }
    if (!g->cfg.path_file[0]) {
        logq(&g->log_srv, 4, "J3: no [path] file configured, nothing to reload");
        return;
    }
    size_t n = 0;
    struct dbw_error e;
    if (load_path(g, g->path_path, p, &n, &e) != DBW_OK) {
        logq(&g->log_srv, 3, "J3: path refused, the old one stays: %s", e.msg);
        return;
    }
    j3_hand_over(g, p);
    logq(&g->log_srv, 5, "J3: path %s: %zu points, %.2f m (installed by tau1 while stopped)",
         g->path_path, n, ctl_path_length_m(p));
}

static void j3_body(void *ctx, const struct dbw_sched_activation *a)
{
    (void)a;
    dbw_gw_j3_run(ctx);
}

/* J5's output: whole lines into a fixed buffer, written out with write(2)
 * when full and at the end (no stdio: fopen and its buffer are heap
 * allocations, and J5 runs on the real-time server). false on a write error. */
struct run_log_out {
    int fd;
    size_t len, cap;
    bool bad;
    char *buf; /* the gateway's j5_buf */
};

static void run_log_flush(struct run_log_out *o)
{
    size_t off = 0;
    while (off < o->len && !o->bad) {
        ssize_t w = write(o->fd, o->buf + off, o->len - off);
        if (w < 0 && errno == EINTR)
            continue;
        if (w <= 0)
            o->bad = true;
        else
            off += (size_t)w;
    }
    o->len = 0;
}

static void run_log_line(struct run_log_out *o, const char *fmt, ...)
    __attribute__((format(printf, 2, 3)));
static void run_log_line(struct run_log_out *o, const char *fmt, ...)
{
    for (int pass = 0; pass < 2; pass++) {
        va_list ap;
        va_start(ap, fmt);
        int n = vsnprintf(o->buf + o->len, o->cap - o->len, fmt, ap);
        va_end(ap);
        if (n >= 0 && (size_t)n < o->cap - o->len) {
            o->len += (size_t)n;
            return;
        }
        run_log_flush(o); /* did not fit: out with what is there, then once more */
    }
    o->bad = true; /* a line longer than the buffer: never made by the formats below */
}

static void write_run_log(struct dbw_gw *g, struct dbw_mbox_fifo *q)
{
    if (!g->cfg.run_log[0])
        return;
    char path[2 * DBW_GW_FILE_MAX];
    snprintf(path, sizeof path, "%s", g->cfg.run_log);
    struct run_log_out o = {.fd = open(path, O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644),
                            .cap = sizeof g->j5_buf,
                            .buf = g->j5_buf};
    if (o.fd < 0) {
        logq(q, 3, "J5: run log %s: %s", path, strerror(errno));
        return;
    }
    uint64_t n = atomic_load(&g->ring_n);
    uint64_t first = n > g->ring_cap ? n - g->ring_cap : 0;
    run_log_line(&o, "t_s,x_m,y_m,theta_rad,speed_m_s,steer_cmd_rad,steer_rad,lateral_err_m,"
                     "heading_err_rad,mode\n");
    for (uint64_t i = first; i < n; i++) {
        const struct sample *s = &g->ring[i % g->ring_cap];
        run_log_line(&o, "%.3f,%.4f,%.4f,%.5f,%.4f,%.5f,%.5f,%.4f,%.5f,%s\n", s->t_s, s->x_m,
                     s->y_m, s->theta_rad, s->speed_m_s, s->steer_cmd_rad, s->steer_rad,
                     s->lateral_m, s->heading_err_rad, dbw_gw_mode_name((enum dbw_gw_mode)s->mode));
    }
    run_log_flush(&o);
    bool bad = o.bad;
    bad |= close(o.fd) != 0;
    atomic_store(&g->run_log_dirty, 0);
    logq(q, bad ? 3 : 6, "J5: run log %s: %llu samples%s", path, (unsigned long long)(n - first),
         bad ? " (write error)" : "");
}

static void j5_body(void *ctx, const struct dbw_sched_activation *a)
{
    (void)a;
    struct dbw_gw *g = ctx;
    write_run_log(g, &g->log_srv);
}

static void j6_body(void *ctx, const struct dbw_sched_activation *a)
{
    (void)a;
    struct dbw_gw *g = ctx;
    int ev = EV_START;
    if (dbw_mbox_fifo_push(&g->ev, &ev) != DBW_OK)
        logq(&g->log_srv, 4, "J6: start dropped (event queue full)");
}

static void j7_body(void *ctx, const struct dbw_sched_activation *a)
{
    (void)a;
    struct dbw_gw *g = ctx;
    int ev = EV_STOP;
    if (dbw_mbox_fifo_push(&g->ev, &ev) != DBW_OK)
        logq(&g->log_srv, 4, "J7: stop dropped (event queue full)");
}

#define BODY(name, fn)                                                                             \
    static void name(void *ctx, const struct dbw_sched_activation *a)                              \
    {                                                                                              \
        fn(ctx, a->start_ns);                                                                      \
    }
BODY(b_tau4, dbw_gw_tau4_run)
BODY(b_tau1, dbw_gw_tau1_run)
BODY(b_tau8, dbw_gw_tau8_run)
BODY(b_tau9, dbw_gw_tau9_run)
BODY(b_sup, dbw_gw_supervisor_run)

static void on_sched_fault(void *ctx, const struct dbw_sched_fault *f)
{
    (void)ctx;
    (void)f; /* sticky in the scheduler; the supervisor reads it with dbw_sched_fault */
}

/* ---- operator thread (SCHED_OTHER; owns the DDS bridge; takes no PP mutex) ------------ */
static void op_log(void *user, int severity, const char *msg)
{
    struct dbw_gw *g = user;
    logq(&g->log_op,
         severity == DBW_OP_SEV_ERROR     ? 3
         : severity == DBW_OP_SEV_WARNING ? 4
                                          : 6,
         "dds: %s", msg);
}

dbw_status_t dbw_gw_operator_path(struct dbw_gw *g, const struct dbw_op_path *p,
                                  struct dbw_error *reason)
{
    if (!g->op_on)
        return dbw_error_set(reason, DBW_E_STATE, "path refused: [dds] is not enabled");
    dbw_status_t st = dbw_gw_op_on_path(&g->op, p, reason);
    if (st == DBW_OK && dbw_sched_post(g->sched, DBW_TASK_J3, NULL) != DBW_OK)
        logq(&g->log_op, 4, "operator path %llu: J3 already pending, taken at its next run",
             (unsigned long long)p->command_id);
    return st;
}

static dbw_status_t op_on_path(void *user, const struct dbw_op_path *p, struct dbw_error *reason)
{
    return dbw_gw_operator_path(user, p, reason);
}

static dbw_status_t op_on_tuning(void *user, const struct dbw_op_tuning *t,
                                 struct dbw_error *reason)
{
    struct dbw_gw *g = user;
    if (!g->has_law) /* essp, pure_pursuit, stanley, mpc: no LGPC law for J2 to design */
        return dbw_error_set(reason, DBW_E_STATE,
                             "tuning refused: controller %s has no LGPC law (the tuning's weights "
                             "and lookahead are the LGPC's)",
                             dbw_cfg_ctl_name(g->cfg.ctl.controller));
    dbw_status_t st = dbw_gw_op_on_tuning(&g->op, t, reason);
    if (st == DBW_OK)
        (void)dbw_sched_post(g->sched, DBW_TASK_J2,
                             NULL); /* AGAIN: a redesign is pending and takes it */
    return st;
}

static dbw_status_t op_on_command(void *user, const struct dbw_op_command *c,
                                  struct dbw_error *reason)
{
    struct dbw_gw *g = user;
    return dbw_gw_op_on_command(&g->op, c, reason);
}

static void op_on_lost(void *user, enum dbw_op_lost_policy policy, unsigned lost, int alive)
{
    struct dbw_gw *g = user;
    int k = lost ? dbw_gw_op_lost_action(&g->op, policy) : 0;
    logq(&g->log_op, 4, "%u console(s) lost (%d alive), policy %s%s", lost, alive,
         dbw_op_lost_policy_name(policy),
         k ? (k == DBW_OP_CMD_ESTOP ? ": emergency stop" : ": controlled stop") : "");
}

/* The recorded run (J5's ring) to the consoles; only while quiet (tau1 does not write then). */
static void op_publish_run_log(struct dbw_gw *g)
{
    uint64_t n = atomic_load(&g->ring_n);
    uint64_t first = n > g->ring_cap ? n - g->ring_cap : 0;
    if (n - first > OP_RUNLOG_MAX)
        first = n - OP_RUNLOG_MAX;
    size_t k = 0;
    for (uint64_t i = first; i < n; i++, k++) {
        const struct sample *s = &g->ring[i % g->ring_cap];
        g->op_samples[k] = (struct dbw_op_run_sample){(dbw_time_ns)llround(s->t_s * 1e9),
                                                      s->x_m,
                                                      s->y_m,
                                                      s->theta_rad,
                                                      s->speed_m_s,
                                                      s->steer_cmd_rad,
                                                      s->steer_rad,
                                                      s->lateral_m};
    }
    dbw_status_t st = dbw_op_bridge_publish_run_log(g->bridge, ++g->op_run_id, g->op_samples, k);
    logq(&g->log_op, st == DBW_OK ? 6 : 4,
         "run log %llu: %zu samples published to the consoles (%s)",
         (unsigned long long)g->op_run_id, k, dbw_status_name(st));
}

static void *op_main(void *arg)
{
    struct dbw_gw *g = arg;
    pthread_setname_np(pthread_self(), "dbw-op");
    uint32_t applied_seen = 0;
    uint64_t ticks = 0;
    struct timespec next;
    clock_gettime(CLOCK_MONOTONIC, &next);
    while (atomic_load(&g->run)) {
        struct dbw_op_poll_result r;
        (void)dbw_op_bridge_poll(g->bridge, 16, &r);
        struct dbw_op_event ev;
        while (dbw_mbox_fifo_pop(&g->op_ev, &ev) == DBW_OK)
            (void)dbw_op_bridge_publish_event(g->bridge, &ev);
        struct dbw_op_telemetry t;
        if (dbw_mbox_latest_read(&g->mb_tele, &t, NULL, NULL) == DBW_OK) {
            t.commands_rejected = g->op.rejected;
            t.rej_crc = rx_rej(g, DBW_CAN_REJ_CRC);
            t.rej_counter =
                rx_rej(g, DBW_CAN_REJ_COUNTER_REPEATED) + rx_rej(g, DBW_CAN_REJ_COUNTER_SKIPPED);
            t.rej_dlc = rx_rej(g, DBW_CAN_REJ_DLC);
            t.rej_unknown_id = rx_rej(g, DBW_CAN_REJ_UNKNOWN_ID);
            t.rej_other =
                rx_rej(g, DBW_CAN_REJ_RANGE); /* rej_stale: not counted (stale inputs are faults) */
            (void)dbw_op_bridge_publish_telemetry(g->bridge, &t);
        }
        struct dbw_op_tuning at;
        uint32_t v = 0;
        if (dbw_mbox_latest_read(&g->mb_applied, &at, NULL, &v) == DBW_OK && v != applied_seen) {
            applied_seen = v;
            (void)dbw_op_bridge_publish_tuning_applied(g->bridge, &at);
        }
        if (ticks++ % 20 == 0) { /* task statistics once a second */
            struct dbw_op_task_stat st[DBW_OP_TASKS_MAX];
            size_t n = 0;
            for (unsigned i = 0; i < dbw_task_table.n_tasks && n < DBW_OP_TASKS_MAX; i++) {
                struct dbw_task_stats_summary su;
                if (dbw_sched_stats_read(g->sched, i, &su, NULL) != DBW_OK)
                    continue;
                struct dbw_op_task_stat *o = &st[n++];
                memset(o, 0, sizeof *o);
                snprintf(o->name, sizeof o->name, "%s", dbw_task_table.tasks[i].name);
                o->period_us = (uint32_t)(dbw_task_table.tasks[i].period_ns / 1000);
                o->exec_p50_us = (uint32_t)(su.exec_p50_ns / 1000);
                o->exec_p99_us = (uint32_t)(su.exec_p99_ns / 1000);
                o->exec_max_us = (uint32_t)(su.exec_max_ns / 1000);
                o->resp_p50_us = (uint32_t)(su.resp_p50_ns / 1000);
                o->resp_p99_us = (uint32_t)(su.resp_p99_ns / 1000);
                o->resp_max_us = (uint32_t)(su.resp_max_ns / 1000);
                o->overruns = (uint32_t)su.overruns;
                o->misses = (uint32_t)su.misses;
                o->releases = su.jobs;
                o->rel_p99_us = (uint32_t)(su.rel_p99_ns / 1000);
                o->rel_max_us = (uint32_t)(su.rel_max_ns / 1000);
            }
            (void)dbw_op_bridge_publish_task_stats(g->bridge, st, n, dbw_sched_now());
        }
        if (atomic_load(&g->quiet) && atomic_load(&g->mode_now) != DBW_GW_STARTING &&
            atomic_exchange(&g->op_log_dirty, 0))
            op_publish_run_log(g);
        next.tv_nsec += OP_POLL_NS;
        while (next.tv_nsec >= 1000000000L) {
            next.tv_nsec -= 1000000000L;
            next.tv_sec++;
        }
        while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &next, NULL) == EINTR) {
        }
    }
    return NULL;
}

static dbw_status_t op_start(struct dbw_gw *g, struct dbw_error *err)
{
    struct dbw_op_bridge_config bc;
    dbw_op_bridge_config_default(&bc);
    bc.domain_id = (uint32_t)g->cfg.dds_domain;
    bc.dds_config = g->dds_cfg[0] ? g->dds_cfg : NULL;
    bc.security = g->cfg.dds_security;
    bc.identity_ca = g->dds_file[0];
    bc.identity_cert = g->dds_file[1];
    bc.private_key = g->dds_file[2];
    bc.permissions_ca = g->dds_file[3];
    bc.governance = g->dds_file[4];
    bc.permissions = g->dds_file[5];
    bc.liveliness_lease_s = g->cfg.dds_lease_s;
    bc.lost_console = (enum dbw_op_lost_policy)g->cfg.lost_console;
    bc.limits = g->op.limits;
    bc.source = "dbw-gatewayd";
    bc.user = g;
    bc.on_command = op_on_command;
    bc.on_path = op_on_path;
    bc.on_tuning = op_on_tuning;
    bc.on_console_lost = op_on_lost;
    bc.log = op_log;
    if (!g->cfg.dds_security)
        logq(&g->log_op, 4, "[dds] security = false: the operator interface is NOT authenticated");
    struct dbw_error e;
    dbw_status_t st = dbw_op_bridge_create(&bc, &g->bridge, &e);
    if (st != DBW_OK)
        return dbw_error_set(err, st, "[dds] %s", e.msg);
    pthread_attr_t a;
    pthread_attr_init(&a);
    pthread_attr_setinheritsched(&a, PTHREAD_EXPLICIT_SCHED);
    pthread_attr_setschedpolicy(&a, SCHED_OTHER);
    struct sched_param sp = {0};
    pthread_attr_setschedparam(&a, &sp);
    int rc = pthread_create(&g->th_op, &a, op_main, g);
    pthread_attr_destroy(&a);
    if (rc != 0)
        return dbw_error_set(err, DBW_E_IO, "operator thread: %s", strerror(rc));
    g->th_op_up = true;
    logq(&g->log_op, 6,
         "operator bridge up: domain %d, security %s, lost console: %s, lease %.2f s",
         g->cfg.dds_domain, g->cfg.dds_security ? "on" : "OFF",
         dbw_op_lost_policy_name(bc.lost_console), g->cfg.dds_lease_s);
    return DBW_OK;
}

/* ---- start / stop ------------------------------------------------------------------ */
dbw_status_t dbw_gw_start(struct dbw_gw *g, struct dbw_error *err)
{
    uint32_t ids[] = {g->d_steer->id,   g->d_trac->id, g->d_wheel->id, g->d_crash->id,
                      g->d_compass->id, g->d_lat->id,  g->d_lon->id};
    struct dbw_error e;
    dbw_status_t st =
        dbw_can_port_open(&g->port, g->cfg.can_interface, ids, sizeof ids / sizeof ids[0], &e);
    if (st != DBW_OK)
        return dbw_error_set(err, st, "[can] interface: %s", e.msg);
    g->efd = eventfd(0, EFD_NONBLOCK | EFD_CLOEXEC);
    if (g->efd < 0)
        return dbw_error_set(err, DBW_E_IO, "eventfd: %s", strerror(errno));
    struct dbw_sched_config sc;
    dbw_sched_config_default(&sc);
    sc.rt = (enum dbw_sched_rt)g->cfg.rt;
    sc.cpu = g->cfg.cpu;
    sc.hard_miss_limit = (unsigned)g->cfg.hard_miss_limit;
    sc.on_fault = on_sched_fault;
    sc.fault_ctx = g;
    st = dbw_sched_create(&g->sched, &sc, &e);
    if (st != DBW_OK)
        return dbw_error_set(err, st, "scheduler: %s", e.msg);
    struct {
        unsigned t;
        dbw_sched_body_fn fn;
    } b[] = {{DBW_TASK_TAU4, b_tau4}, {DBW_TASK_TAU1, b_tau1},      {DBW_TASK_TAU8, b_tau8},
             {DBW_TASK_TAU9, b_tau9}, {DBW_TASK_SUPERVISOR, b_sup}, {DBW_TASK_J2, j2_body},
             {DBW_TASK_J3, j3_body},  {DBW_TASK_J5, j5_body},       {DBW_TASK_J6, j6_body},
             {DBW_TASK_J7, j7_body}};
    for (size_t i = 0; i < sizeof b / sizeof b[0]; i++) {
        st = dbw_sched_bind(g->sched, b[i].t, b[i].fn, g, &e);
        if (st != DBW_OK)
            return dbw_error_set(err, st, "scheduler bind: %s", e.msg);
    }
    g->started = true; /* the bodies take their locks from here on */
    atomic_store(&g->run, 1);
    st = dbw_sched_start(g->sched, &e);
    if (st != DBW_OK) {
        g->started = false;
        return dbw_error_set(err, st, "scheduler start: %s", e.msg);
    }
    /* the server's FIFO: no job can be posted before this function returns */
    if (!dbw_sched_is_rt(g->sched))
        logq(&g->log_srv, 4, "degraded (no real-time guarantee): %s",
             dbw_sched_degraded_reason(g->sched));
    else
        logq(&g->log_srv, 6, "real-time: SCHED_FIFO, memory locked, CPU %d",
             dbw_sched_cpu(g->sched));
    /* canrx and cantx get the schedule's stack size, not glibc's 8 MiB default:
     * with memory locked (MCL_FUTURE) every byte of a new stack is faulted in
     * and locked at creation, while the periodic tasks already run */
    pthread_attr_t ta;
    int rc = pthread_attr_init(&ta);
    if (rc == 0)
        rc = pthread_attr_setstacksize(&ta, DBW_SCHED_STACK_DEFAULT);
    if (rc == 0) {
        rc = pthread_create(&g->th_rx, &ta, canrx_main, g);
        if (rc != 0)
            (void)pthread_attr_destroy(&ta);
    }
    if (rc != 0)
        return dbw_error_set(err, DBW_E_IO, "canrx thread: %s", strerror(rc));
    g->th_rx_up = true;
    (void)pthread_setname_np(g->th_rx, "dbw-canrx"); /* a name only: ps -L, top -H */
    rc = pthread_create(&g->th_tx, &ta, cantx_main, g);
    (void)pthread_attr_destroy(&ta);
    if (rc != 0)
        return dbw_error_set(err, DBW_E_IO, "cantx thread: %s", strerror(rc));
    g->th_tx_up = true;
    (void)pthread_setname_np(g->th_tx, "dbw-cantx");
    if (g->op_on)
        return op_start(g, err);
    return DBW_OK;
}

dbw_status_t dbw_gw_request_start(struct dbw_gw *g, struct dbw_error *err)
{
    return dbw_sched_post(g->sched, DBW_TASK_J6, err);
}

dbw_status_t dbw_gw_request_stop(struct dbw_gw *g, struct dbw_error *err)
{
    return dbw_sched_post(g->sched, DBW_TASK_J7, err);
}

dbw_status_t dbw_gw_request_path_reload(struct dbw_gw *g, struct dbw_error *err)
{
    return dbw_sched_post(g->sched, DBW_TASK_J3, err);
}

static const char *prio_prefix(int p)
{
    static const char *const s[] = {"<0>", "<1>", "<2>", "<3>", "<4>", "<5>", "<6>", "<7>"};
    return s[p < 0 ? 0 : p > 7 ? 7 : p];
}

int dbw_gw_drain_logs(struct dbw_gw *g, FILE *f)
{
    struct logline l;
    int n = 0;
    for (int i = 0; i < 2; i++)
        if (atomic_exchange(&g->adopt_fail[i], 0) == 1) {
            fprintf(f, "<4>dbw-gatewayd: %s\n", g->adopt_msg[i]);
            n++;
        }
    struct dbw_mbox_fifo *q[] = {&g->log_srv, &g->log_sup, &g->log_op};
    for (int i = 0; i < (g->op_on ? 3 : 2); i++)
        while (dbw_mbox_fifo_pop(q[i], &l) == DBW_OK) {
            fprintf(f, "%sdbw-gatewayd: %s\n", prio_prefix(l.prio), l.text);
            n++;
        }
    if (n)
        fflush(f);
    return n;
}

int dbw_gw_mode_now(struct dbw_gw *g)
{
    return atomic_load(&g->mode_now);
}
bool dbw_gw_is_quiet(struct dbw_gw *g)
{
    return atomic_load(&g->quiet);
}

static void us(FILE *f, int64_t ns)
{
    fprintf(f, " %8.1f", (double)ns / 1e3);
}

void dbw_gw_stop(struct dbw_gw *g, FILE *f)
{
    if (!g->started)
        return;
    atomic_store(&g->run, 0);
    if (g->efd >= 0) {
        uint64_t one = 1;
        ssize_t w = write(g->efd, &one, sizeof one);
        (void)w;
    }
    if (g->th_rx_up)
        pthread_join(g->th_rx, NULL);
    if (g->th_tx_up)
        pthread_join(g->th_tx, NULL);
    if (g->th_op_up)
        pthread_join(g->th_op, NULL);
    g->th_rx_up = g->th_tx_up = g->th_op_up = false;
    dbw_op_bridge_destroy(g->bridge); /* leaves the domain: consoles see the vehicle go */
    g->bridge = NULL;
    dbw_sched_stop(g->sched);
    g->started = false;
    if (atomic_load(&g->run_log_dirty))
        write_run_log(g, &g->log_srv);
    if (!f)
        return;
    dbw_gw_drain_logs(g, f);
    fprintf(f, "<6>dbw-gatewayd: task statistics (%s), times in us:\n",
            dbw_sched_is_rt(g->sched) ? "SCHED_FIFO" : "degraded, SCHED_OTHER");
    fprintf(f, "<6>dbw-gatewayd:   task           jobs exec_p50 exec_p99 exec_max resp_p50 "
               "resp_p99 resp_max  budget deadline misses overruns  rel_p99  rel_max worst_at_s\n");
    for (unsigned i = 0; i < dbw_task_table.n_tasks; i++) {
        struct dbw_task_stats_summary s;
        if (dbw_sched_stats_read(g->sched, i, &s, NULL) != DBW_OK)
            continue;
        fprintf(f, "<6>dbw-gatewayd:   %-10s %8llu", dbw_task_table.tasks[i].name,
                (unsigned long long)s.jobs);
        us(f, s.exec_p50_ns);
        us(f, s.exec_p99_ns);
        us(f, s.exec_max_ns);
        us(f, s.resp_p50_ns);
        us(f, s.resp_p99_ns);
        us(f, s.resp_max_ns);
        us(f, s.budget_ns);
        us(f, s.deadline_ns);
        fprintf(f, " %6llu %8llu", (unsigned long long)s.misses, (unsigned long long)s.overruns);
        us(f, s.rel_p99_ns);
        us(f, s.rel_max_ns);
        /* when the worst response was released, in s from the schedule's t0 */
        fprintf(f, " %10.3f\n",
                s.jobs ? (double)(s.resp_max_release_ns - dbw_sched_t0(g->sched)) / 1e9 : 0.0);
    }
    /* the response-time histograms (upper bin edge in ns: jobs), for plots */
    for (unsigned i = 0; i < dbw_task_table.n_tasks; i++) {
        struct dbw_hist h; /* 2 KiB on the main thread's stack, at exit */
        if (dbw_sched_resp_hist(g->sched, i, &h, NULL) != DBW_OK || !h.count)
            continue;
        fprintf(f, "<7>dbw-gatewayd: response histogram %s (bin upper edge ns:jobs):",
                dbw_task_table.tasks[i].name);
        for (unsigned b = 0; b < DBW_HIST_BINS; b++)
            if (h.bins[b])
                fprintf(f, " %lld:%u", (long long)dbw_hist_bin_upper(b), h.bins[b]);
        fputc('\n', f);
    }
    struct dbw_can_port_stats ps = g->port.stats;
    fprintf(f,
            "<6>dbw-gatewayd: CAN rx rejected: crc %u counter-repeated %u counter-skipped %u dlc "
            "%u range %u "
            "unknown-id %u\n",
            rx_rej(g, DBW_CAN_REJ_CRC), rx_rej(g, DBW_CAN_REJ_COUNTER_REPEATED),
            rx_rej(g, DBW_CAN_REJ_COUNTER_SKIPPED), rx_rej(g, DBW_CAN_REJ_DLC),
            rx_rej(g, DBW_CAN_REJ_RANGE), rx_rej(g, DBW_CAN_REJ_UNKNOWN_ID));
    fprintf(f, "<6>dbw-gatewayd: CAN rx E2E alarms: burst %u sender-conflict %u\n",
            atomic_load(&g->rx_bursts), atomic_load(&g->rx_conflicts));
    fprintf(f,
            "<6>dbw-gatewayd: CAN: rx %llu frames, tx %llu frames, tx dropped %llu, tx refused "
            "(range) %u, bus-off %llu; law redesigns %llu (failures %llu); estimate: %u fixes "
            "accepted\n",
            (unsigned long long)ps.rx_frames, (unsigned long long)ps.tx_frames,
            (unsigned long long)ps.tx_nobufs, atomic_load(&g->tx_refused),
            (unsigned long long)ps.bus_off, (unsigned long long)g->law.designs,
            (unsigned long long)g->law.failures, g->est.fixes_accepted);
    fflush(f);
}
