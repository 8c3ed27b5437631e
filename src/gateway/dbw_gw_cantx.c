/* dbw_gw_cantx.c: the cantx thread (sporadic, every 20 ms): the commands,
 * the heartbeat and GW_FAULT built from the mailboxes (see dbw_gw.h). */
#include "gateway/dbw_gw_internal.h"

#include <errno.h>

#define TX_PERIOD_NS (20 * DBW_NS_PER_MS)
#define STEER_CMD_MAX_AGE_NS (50 * DBW_NS_PER_MS)
#define TRAC_CMD_MAX_AGE_NS (60 * DBW_NS_PER_MS)

/* a new freshness epoch every 10 cycles (200 ms, GW_AUTH_SYNC's cycle): 10
 * frames of a 20 ms command and 2 heartbeats per epoch, below
 * DBW_CAN_AUTH_FRAMES_PER_EPOCH */
#define AUTH_SYNC_CYCLES 10

/* ---- cantx ------------------------------------------------------------------ */

/* Start a new epoch and send its GW_AUTH_SYNC (authenticated commands only). */
static void auth_sync(struct dbw_gw *g)
{
    uint32_t low = 0;
    dbw_can_any_msg m;
    struct can_frame fr;
    memset(&m, 0, sizeof m);
    if (dbw_can_auth_next_epoch(&g->auth, &low, NULL) == DBW_OK) {
        m.gw_auth_sync.epoch = low;
        if (dbw_can_encode(g->d_auth_sync, &m, &g->tx, &fr, NULL) == DBW_OK) {
            (void)dbw_can_port_send(&g->port, &fr, NULL);
            atomic_fetch_add_explicit(&g->auth_syncs, 1, memory_order_relaxed);
            return;
        }
    }
    /* the persisted block is spent: no new epoch, so the commands stop once
     * this one is used up and the PLCs' watchdogs stop the car */
    atomic_fetch_add_explicit(&g->auth_fail, 1, memory_order_relaxed);
}

static void tx(struct dbw_gw *g, const struct dbw_can_msg_desc *d, const void *m)
{
    struct can_frame fr;
    dbw_can_any_msg am;
    const struct dbw_can_msg_desc *t = g->auth_on ? g->auth_twin[d->index] : NULL;
    if (t) {
        /* the authenticated twin: the same raw values, signal by signal (the
         * twin's layout is checked at start-up) */
        memset(&am, 0, sizeof am);
        for (size_t j = 0; j + 2 < t->n_signals; j++)
            t->signals[j].set_raw(&am, d->signals[j].get_raw(m));
        d = t;
        m = &am;
    }
    dbw_status_t st = dbw_can_encode(d, m, &g->tx, &fr, NULL);
    if (st == DBW_E_STATE && t) {
        auth_sync(g); /* this epoch's frames are used up: a new one, once */
        st = dbw_can_encode(d, m, &g->tx, &fr, NULL);
    }
    if (st == DBW_OK)
        (void)dbw_can_port_send(&g->port, &fr, NULL); /* ENOBUFS counted, frame dropped */
    else if (t && st != DBW_E_RANGE)                  /* not authenticated: not sent, counted */
        atomic_fetch_add_explicit(&g->auth_fail, 1, memory_order_relaxed);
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
    case DBW_GW_FAULT_AUTH: return 13;           /* AUTH: commands that failed authentication */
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
    case DBW_GW_FAULT_AUTH:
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
    if (g->auth_on && k % AUTH_SYNC_CYCLES == 0)
        auth_sync(g);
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

void *dbw_gw_cantx_main(void *arg)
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
