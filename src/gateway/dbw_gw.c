/* dbw_gw.c: dbw-gatewayd's start-up and teardown: create, destroy,
 * describe, start (the threads and the scheduler's bodies), the J3/J6/J7
 * requests, the log FIFOs and their drain, stop and its statistics (see
 * dbw_gw.h; each thread's code is in its own file, dbw_gw_internal.h). */
#include "gateway/dbw_gw_internal.h"

#include <errno.h>
#include <inttypes.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <sys/eventfd.h>
#include <unistd.h>

#include "config/dbw_cfg_vehicle.h"

#define LOG_FIFO_LEN 256
struct logline {
    int prio;
    char text[236];
};
#define OP_APPLICABLE                                                                              \
    (DBW_OP_TUNE_BIT(DBW_OP_TUNE_Q_Y) | DBW_OP_TUNE_BIT(DBW_OP_TUNE_Q_THETA) |                     \
     DBW_OP_TUNE_BIT(DBW_OP_TUNE_R) | DBW_OP_TUNE_BIT(DBW_OP_TUNE_LOOKAHEAD_BASE_M) |              \
     DBW_OP_TUNE_BIT(DBW_OP_TUNE_LOOKAHEAD_GAIN) | DBW_OP_TUNE_BIT(DBW_OP_TUNE_LOOKAHEAD_MIN_M) |  \
     DBW_OP_TUNE_BIT(DBW_OP_TUNE_LOOKAHEAD_MAX_M))
#define DBW_OP_TUNE_BIT(b) (UINT32_C(1) << (b))

static dbw_status_t law_lock(void *ctx, bool lock, struct dbw_error *err)
{
    return lk(ctx, DBW_RES_MODEL, lock, err);
}

/* ---- create / describe ----------------------------------------------------------- */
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
        st = dbw_gw_load_path(g, g->path_path, g->path, &g->path_points, &e);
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
    if (cfg->secoc_key[0]) {
        /* issue 16: the commands go out authenticated (README "Message authentication") */
        char keyf[DBW_GW_FILE_MAX], statef[DBW_GW_FILE_MAX];
        st = dbw_gw_config_resolve_cred(cfg, "[secoc] key", cfg->secoc_key,
                                        getenv("CREDENTIALS_DIRECTORY"), keyf, sizeof keyf, &e);
        if (st != DBW_OK)
            FAIL("%s", e.msg);
        dbw_gw_config_resolve(cfg, cfg->secoc_state, statef, sizeof statef);
        /* --check-config reads the key and the state (a receiver's open) but
         * writes nothing: only a real start takes a freshness block */
        st = cfg->check_only ? dbw_can_auth_open_rx(&g->auth, keyf, statef, &e)
                             : dbw_can_auth_open_tx(&g->auth, keyf, statef, &e);
        if (st != DBW_OK)
            FAIL("[secoc]: %s (README \"Message authentication\")", e.msg);
        const struct dbw_can_msg_desc *plain[] = {g->d_sys, g->d_hb, g->d_steer_cmd, g->d_speed_cmd,
                                                  g->d_tb_cmd};
        for (size_t i = 0; i < sizeof plain / sizeof plain[0]; i++) {
            char name[64];
            snprintf(name, sizeof name, "%s_AUTH", plain[i]->name);
            const struct dbw_can_msg_desc *t = dbw_can_msg_by_name(name);
            /* the twin: the same signals in the same order, FRESHNESS and MAC
             * where COUNTER and CRC are (the last two of both) */
            bool same = t && t->secoc == 1 && t->n_signals == plain[i]->n_signals &&
                        plain[i]->counter_sig == (int)plain[i]->n_signals - 2 &&
                        plain[i]->crc_sig == (int)plain[i]->n_signals - 1 &&
                        t->fresh_sig == (int)t->n_signals - 2 &&
                        t->mac_sig == (int)t->n_signals - 1;
            for (size_t j = 0; same && j + 2 < t->n_signals; j++)
                same = strcmp(t->signals[j].name, plain[i]->signals[j].name) == 0;
            if (!same) {
                st = DBW_E_INTERNAL;
                FAIL("[secoc]: %s has no authenticated twin %s with the same signals in the DBC",
                     plain[i]->name, name);
            }
            g->auth_twin[plain[i]->index] = t;
        }
        g->d_auth_sync = dbw_can_msg_at(MINIBAJA_IDX_GW_AUTH_SYNC);
        dbw_can_tx_set_auth(&g->tx, dbw_can_auth_tag, &g->auth);
        g->auth_on = true;
    }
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
    dbw_can_auth_close(&g->auth);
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

/* ---- start / stop ------------------------------------------------------------------ */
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
    } b[] = {{DBW_TASK_TAU4, b_tau4},       {DBW_TASK_TAU1, b_tau1},
             {DBW_TASK_TAU8, b_tau8},       {DBW_TASK_TAU9, b_tau9},
             {DBW_TASK_SUPERVISOR, b_sup},  {DBW_TASK_J2, dbw_gw_j2_body},
             {DBW_TASK_J3, dbw_gw_j3_body}, {DBW_TASK_J5, dbw_gw_j5_body},
             {DBW_TASK_J6, dbw_gw_j6_body}, {DBW_TASK_J7, dbw_gw_j7_body}};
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
        dbw_gw_logq(&g->log_srv, 4, "degraded (no real-time guarantee): %s",
                    dbw_sched_degraded_reason(g->sched));
    else
        dbw_gw_logq(&g->log_srv, 6, "real-time: SCHED_FIFO, memory locked, CPU %d",
                    dbw_sched_cpu(g->sched));
    /* canrx and cantx get the schedule's stack size, not glibc's 8 MiB default:
     * with memory locked (MCL_FUTURE) every byte of a new stack is faulted in
     * and locked at creation, while the periodic tasks already run */
    pthread_attr_t ta;
    int rc = pthread_attr_init(&ta);
    if (rc == 0)
        rc = pthread_attr_setstacksize(&ta, DBW_SCHED_STACK_DEFAULT);
    if (rc == 0) {
        rc = pthread_create(&g->th_rx, &ta, dbw_gw_canrx_main, g);
        if (rc != 0)
            (void)pthread_attr_destroy(&ta);
    }
    if (rc != 0)
        return dbw_error_set(err, DBW_E_IO, "canrx thread: %s", strerror(rc));
    g->th_rx_up = true;
    (void)pthread_setname_np(g->th_rx, "dbw-canrx"); /* a name only: ps -L, top -H */
    rc = pthread_create(&g->th_tx, &ta, dbw_gw_cantx_main, g);
    (void)pthread_attr_destroy(&ta);
    if (rc != 0)
        return dbw_error_set(err, DBW_E_IO, "cantx thread: %s", strerror(rc));
    g->th_tx_up = true;
    (void)pthread_setname_np(g->th_tx, "dbw-cantx");
    if (g->op_on)
        return dbw_gw_opthread_start(g, err);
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

/* ---- log FIFOs (the RT threads queue, the main thread prints) ------------------------ */
void dbw_gw_logq(struct dbw_mbox_fifo *q, int prio, const char *fmt, ...)
{
    struct logline l;
    l.prio = prio;
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(l.text, sizeof l.text, fmt, ap);
    va_end(ap);
    (void)dbw_mbox_fifo_push(q, &l); /* a full FIFO drops the line (counted by the FIFO) */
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
        dbw_gw_write_run_log(g, &g->log_srv);
    if (!f)
        return;
    dbw_gw_drain_logs(g, f);
    fprintf(f, "<6>dbw-gatewayd: task statistics (%s), times in us:\n",
            dbw_sched_is_rt(g->sched) ? "SCHED_FIFO" : "degraded, SCHED_OTHER");
    fprintf(f, "<6>dbw-gatewayd:   task           jobs exec_p50 exec_p99 exec_max resp_p50 "
               "resp_p99 resp_max  budget deadline misses overruns  rel_p50  rel_p99  rel_max "
               "worst_at_s\n");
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
        us(f, s.rel_p50_ns);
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
    if (g->auth_on)
        fprintf(f,
                "<6>dbw-gatewayd: CAN authentication: on, %u freshness syncs sent, epochs %" PRIu64
                " .. %" PRIu64 " of this start, %u frames not authenticated (not sent)\n",
                atomic_load(&g->auth_syncs), g->auth.epoch_limit - DBW_CAN_AUTH_EPOCH_BLOCK,
                g->auth.epoch, atomic_load(&g->auth_fail));
    fflush(f);
}
