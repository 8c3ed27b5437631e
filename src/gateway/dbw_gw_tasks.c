/* dbw_gw_tasks.c: the periodic task bodies tau4 (estimation), tau1
 * (kinematic stage), tau8 (dynamic stage) and tau9 (speed stage) (see dbw_gw.h). */
#include "gateway/dbw_gw_internal.h"

/* now in seconds since create (t_base): the stages' and the run log's clock */
static double ts(const struct dbw_gw *g, dbw_time_ns t)
{
    return (double)(t - g->t_base) * 1e-9;
}

static struct dbw_gw_mode_output mode_out(struct dbw_gw *g, dbw_time_ns now, bool *ok)
{
    struct mode_pub mp;
    *ok = fresh(&g->mb_mode, &mp, now, MODE_MAX_AGE_NS + grace(g), NULL);
    if (!*ok)
        memset(&mp, 0, sizeof mp);
    return mp.out;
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
