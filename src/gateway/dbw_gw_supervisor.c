/* dbw_gw_supervisor.c: the supervisor (periodic 100 ms): mode machine,
 * faults, the operator's commands and snapshots, the watchdog and STATUS=
 * words, and dbw_gw_notify, which sends them from the main thread (see dbw_gw.h). */
#include "gateway/dbw_gw_internal.h"

#include <systemd/sd-daemon.h>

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
    dbw_gw_logq(&g->log_sup, prio, "mode %s: %s", dbw_gw_mode_name(g->modem.mode), g->modem.why);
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
            dbw_gw_logq(&g->log_sup, 5, "%s: speed setpoint %.2f m/s (command %llu)", who, oc.value,
                        (unsigned long long)oc.command_id);
            continue;
        default: continue;
        }
        if (st == DBW_OK)
            log_change(g);
        else
            dbw_gw_logq(&g->log_sup, 4, "%s %s (command %llu): %s", who, dbw_op_cmd_name(oc.kind),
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
            dbw_gw_logq(&g->log_sup, 4, "%s", e.msg);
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
        dbw_gw_logq(&g->log_sup, g->sup_dr ? 4 : 5,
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
        dbw_gw_logq(&g->log_sup, 3, "scheduler fault: %s", sf.msg);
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
        dbw_gw_logq(&g->log_sup, 4,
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
        dbw_gw_logq(&g->log_sup, 4, "CAN: %s alarm on %s while not driving (counted)",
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
