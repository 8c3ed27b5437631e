/* dbw_gw_opthread.c: the operator thread (SCHED_OTHER, [dds] enabled): owns
 * the DDS bridge, polls it, publishes telemetry, events, task statistics and
 * the run log; the bridge's callbacks (dbw_gw_op.c is the hand-over they
 * use) (see dbw_gw.h). */
#include "gateway/dbw_gw_internal.h"

#include <errno.h>
#include <stdio.h>

#define OP_POLL_NS (50 * DBW_NS_PER_MS) /* operator thread period */

/* ---- operator thread (SCHED_OTHER; owns the DDS bridge; takes no PP mutex) ------------ */
static void op_log(void *user, int severity, const char *msg)
{
    struct dbw_gw *g = user;
    dbw_gw_logq(&g->log_op,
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
        dbw_gw_logq(&g->log_op, 4, "operator path %llu: J3 already pending, taken at its next run",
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
    dbw_gw_logq(&g->log_op, 4, "%u console(s) lost (%d alive), policy %s%s", lost, alive,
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
    dbw_gw_logq(&g->log_op, st == DBW_OK ? 6 : 4,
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

dbw_status_t dbw_gw_opthread_start(struct dbw_gw *g, struct dbw_error *err)
{
    struct dbw_op_bridge_config bc;
    dbw_op_bridge_config_default(&bc);
    bc.domain_id = (uint32_t)g->cfg.dds_domain;
    bc.vehicle = g->cfg.dds_vehicle;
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
        dbw_gw_logq(&g->log_op, 4,
                    "[dds] security = false: the operator interface is NOT authenticated");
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
    dbw_gw_logq(&g->log_op, 6,
                "operator bridge up: domain %d, vehicle %s, security %s, lost console: %s, "
                "lease %.2f s",
                g->cfg.dds_domain,
                g->cfg.dds_vehicle[0] ? g->cfg.dds_vehicle : "(none: topics rt/dbw/...)",
                g->cfg.dds_security ? "on" : "OFF", dbw_op_lost_policy_name(bc.lost_console),
                g->cfg.dds_lease_s);
    return DBW_OK;
}
