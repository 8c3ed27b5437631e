/* dbw_plant.c: the emulated vehicle and its bus nodes. See dbw_plant.h. */
#include "plant/dbw_plant.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "can/dbw_can_auth.h"
#include "can/dbw_can_codec.h"
#include "estimation/dbw_est_geo.h"
#include "plant/dbw_plant_rng.h"
#include "plant/dbw_plant_steer.h"
#include "plant/dbw_plant_trac.h"

#define HIST_N 1024 /* per-step history for the GPS latency (<= 1 s) */

struct hist {
    double x, y, sog, cog_rad;
};

struct ev_state {
    int fired;
    dbw_time_ns start_ns;
    int active;
    int remaining;    /* one-shot frames left (corrupt / drop) */
    double flood_acc; /* fractional frames owed (flood) */
};

struct dbw_plant {
    struct ctl_vehicle_params veh;
    struct dbw_plant_scenario scn;
    struct ctl_plant *plant;
    struct dbw_est_geo_datum datum;
    struct dbw_plant_steer steer;
    struct dbw_plant_trac trac;
    struct dbw_can_rx rx;
    struct dbw_can_tx tx;
    struct dbw_plant_rng rng_gps, rng_compass, rng_wheel, rng_event;
    uint64_t tick; /* steps done; plant time = tick ms */
    double steer_setpoint, throttle, brake;
    struct ev_state ev[DBW_PLANT_EVENTS_MAX];
    struct hist hist[HIST_N];
    /* per-tick effects of the events */
    int gps_dropout, compass_stuck_on;
    double compass_stuck_deg;
    double last_lat, last_lon;
    int have_fix;
    double obstacle_dist_m;
    int obstacle_zone;
    uint8_t gps_counter_pair;
    struct dbw_plant_tx txq[DBW_PLANT_TX_RING];
    size_t tx_head, tx_len;
    struct dbw_plant_truth truth[DBW_PLANT_TRUTH_RING];
    size_t tr_head, tr_len;
    uint64_t truth_every;
    uint32_t flood_seq;
    struct dbw_plant_stats st;
    struct dbw_can_auth auth; /* keyed PLCs (st.keyed) */
};

static const uint32_t rx_ids[] = {MINIBAJA_GW_SYSTEM_CMD_FRAME_ID,
                                  MINIBAJA_GW_HEARTBEAT_FRAME_ID,
                                  MINIBAJA_GW_STEERING_CMD_FRAME_ID,
                                  MINIBAJA_GW_SPEED_CMD_FRAME_ID,
                                  MINIBAJA_GW_THROTTLE_BRAKE_CMD_FRAME_ID,
                                  MINIBAJA_GW_AUTH_SYNC_FRAME_ID,
                                  MINIBAJA_GW_SYSTEM_CMD_AUTH_FRAME_ID,
                                  MINIBAJA_GW_HEARTBEAT_AUTH_FRAME_ID,
                                  MINIBAJA_GW_STEERING_CMD_AUTH_FRAME_ID,
                                  MINIBAJA_GW_SPEED_CMD_AUTH_FRAME_ID,
                                  MINIBAJA_GW_THROTTLE_BRAKE_CMD_AUTH_FRAME_ID};

size_t dbw_plant_rx_ids(uint32_t *ids, size_t max)
{
    size_t n = sizeof rx_ids / sizeof rx_ids[0];
    for (size_t i = 0; i < n && i < max; i++)
        ids[i] = rx_ids[i];
    return n < max ? n : max;
}

static dbw_time_ns ms_timeout(size_t idx)
{
    return (dbw_time_ns)dbw_can_msg_at(idx)->timeout_ms * DBW_NS_PER_MS;
}

dbw_status_t dbw_plant_create(const struct ctl_vehicle_params *veh,
                              const struct dbw_plant_scenario *scn, uint64_t seed,
                              struct dbw_plant **out, struct dbw_error *err)
{
    *out = NULL;
    if (!veh || !scn)
        return dbw_error_set(err, DBW_E_INVALID_ARG, "dbw_plant_create: NULL argument");
    dbw_status_t st = ctl_vehicle_validate(veh, err);
    if (st != DBW_OK)
        return st;
    struct dbw_plant *p = calloc(1, sizeof *p);
    if (!p)
        return dbw_error_set(err, DBW_E_NOMEM, "dbw_plant_create: out of memory");
    p->veh = *veh;
    p->scn = *scn;
    st = dbw_est_geo_datum(&p->datum, scn->lat0_deg, scn->lon0_deg, scn->alt0_m, err);
    if (st != DBW_OK) {
        free(p);
        return st;
    }
    st =
        ctl_plant_create(veh, scn->model ? CTL_PLANT_DYNAMIC : CTL_PLANT_KINEMATIC, &p->plant, err);
    if (st != DBW_OK) {
        free(p);
        return st;
    }
    struct ctl_pose pose = {scn->x0_m, scn->y0_m, scn->theta0_rad};
    st = ctl_plant_reset(p->plant, &pose, scn->speed0_m_s);
    if (st != DBW_OK) {
        ctl_plant_destroy(p->plant);
        free(p);
        return dbw_error_set(err, st, "ctl_plant_reset: initial pose/speed rejected");
    }
    struct dbw_plant_plc_timing tm = {
        .sys_timeout_ns = ms_timeout(MINIBAJA_IDX_GW_SYSTEM_CMD),
        .hb_timeout_ns = ms_timeout(MINIBAJA_IDX_GW_HEARTBEAT),
    };
    struct dbw_plant_steer_cfg sc = {
        .tm = tm,
        .cmd_timeout_ns = ms_timeout(MINIBAJA_IDX_GW_STEERING_CMD),
        .angle_max_rad = veh->steer_max_rad,
        .rate_max_rad_s = veh->steer_rate_max_rad_s,
    };
    dbw_plant_steer_init(&p->steer, &sc, 0.0);
    struct dbw_plant_trac_cfg tc = {
        .tm = tm,
        .cmd_timeout_ns = ms_timeout(MINIBAJA_IDX_GW_SPEED_CMD),
        .mass_kg = veh->mass_kg,
        .drive_force_max_n = veh->drive_force_max_n,
        .brake_force_max_n = veh->brake_force_max_n,
        .rolling_resist_n = veh->rolling_resist_n,
        .accel_max_m_s2 = veh->accel_max_m_s2,
        .decel_max_m_s2 = veh->decel_max_m_s2,
        .stop_decel_m_s2 = scn->trac_stop_decel_m_s2,
        .kp_1_s = scn->trac_kp_1_s,
        .ki_1_s2 = scn->trac_ki_1_s2,
        .integ_max_m_s2 = 1.0,
        .hold_brake = scn->trac_hold_brake,
        .standstill_m_s = 0.05,
    };
    dbw_plant_trac_init(&p->trac, &tc, scn->speed0_m_s);
    dbw_can_rx_init(&p->rx);
    dbw_can_tx_init(&p->tx);
    dbw_plant_rng_seed(&p->rng_gps, seed, 1);
    dbw_plant_rng_seed(&p->rng_compass, seed, 2);
    dbw_plant_rng_seed(&p->rng_wheel, seed, 3);
    dbw_plant_rng_seed(&p->rng_event, seed, 4);
    p->steer_setpoint = 0.0;
    uint64_t every = (uint64_t)llround(1000.0 / scn->truth_rate_hz);
    p->truth_every = every ? every : 1;
    p->obstacle_dist_m = scn->crash_range_m;
    struct ctl_plant_state s;
    ctl_plant_state(p->plant, &s);
    for (size_t i = 0; i < HIST_N; i++)
        p->hist[i] = (struct hist){s.x_m, s.y_m, s.vf_m_s, s.theta_rad};
    *out = p;
    return DBW_OK;
}

void dbw_plant_destroy(struct dbw_plant *p)
{
    if (!p)
        return;
    ctl_plant_destroy(p->plant);
    dbw_can_auth_close(&p->auth);
    free(p);
}

dbw_time_ns dbw_plant_now(const struct dbw_plant *p)
{
    return (dbw_time_ns)p->tick * DBW_PLANT_STEP_NS;
}

void dbw_plant_vehicle_state(const struct dbw_plant *p, struct ctl_plant_state *out)
{
    ctl_plant_state(p->plant, out);
}

void dbw_plant_stats(const struct dbw_plant *p, struct dbw_plant_stats *out)
{
    *out = p->st;
    for (int i = 0; i < DBW_PLANT_REJ_COUNT; i++) {
        out->rej_steer[i] = p->steer.plc.rejected[i];
        out->rej_trac[i] = p->trac.plc.rejected[i];
    }
    for (int i = 0; i < DBW_PLANT_REFUSE_COUNT && i < 8; i++) {
        out->refused_steer[i] = p->steer.plc.refused[i];
        out->refused_trac[i] = p->trac.plc.refused[i];
    }
    out->engaged_steer = p->steer.plc.engagements;
    out->engaged_trac = p->trac.plc.engagements;
    out->bursts_steer = p->steer.plc.bursts;
    out->bursts_trac = p->trac.plc.bursts;
    out->conflicts_steer = p->steer.plc.conflicts;
    out->conflicts_trac = p->trac.plc.conflicts;
    out->auths_steer = p->steer.plc.auths;
    out->auths_trac = p->trac.plc.auths;
    out->auth_syncs_ok = p->auth.syncs_ok;
    out->auth_syncs_rejected = p->auth.syncs_rejected;
    out->auth_unsynced = p->auth.unsynced;
    out->auth_syncs_early = p->auth.syncs_early;
}

/* ---- receive ----------------------------------------------------------------- */

dbw_status_t dbw_plant_set_auth(struct dbw_plant *p, const char *key_path, const char *state_path,
                                struct dbw_error *err)
{
    if (!p || !key_path)
        return dbw_error_set(err, DBW_E_INVALID_ARG, "dbw_plant_set_auth: NULL argument");
    dbw_status_t st = dbw_can_auth_open_rx(&p->auth, key_path, state_path, err);
    if (st != DBW_OK)
        return st;
    static const size_t plain[] = {MINIBAJA_IDX_GW_SYSTEM_CMD, MINIBAJA_IDX_GW_HEARTBEAT,
                                   MINIBAJA_IDX_GW_STEERING_CMD, MINIBAJA_IDX_GW_SPEED_CMD,
                                   MINIBAJA_IDX_GW_THROTTLE_BRAKE_CMD};
    for (size_t i = 0; i < sizeof plain / sizeof plain[0]; i++)
        (void)dbw_can_rx_refuse(&p->rx, dbw_can_msg_at(plain[i]), NULL);
    dbw_can_rx_set_auth(&p->rx, dbw_can_auth_check, &p->auth);
    p->st.keyed = true;
    return DBW_OK;
}

/* The unauthenticated command an authenticated one stands for (same
 * signals), or idx itself. */
static size_t plain_of(size_t idx)
{
    switch (idx) {
    case MINIBAJA_IDX_GW_SYSTEM_CMD_AUTH: return MINIBAJA_IDX_GW_SYSTEM_CMD;
    case MINIBAJA_IDX_GW_HEARTBEAT_AUTH: return MINIBAJA_IDX_GW_HEARTBEAT;
    case MINIBAJA_IDX_GW_STEERING_CMD_AUTH: return MINIBAJA_IDX_GW_STEERING_CMD;
    case MINIBAJA_IDX_GW_SPEED_CMD_AUTH: return MINIBAJA_IDX_GW_SPEED_CMD;
    case MINIBAJA_IDX_GW_THROTTLE_BRAKE_CMD_AUTH: return MINIBAJA_IDX_GW_THROTTLE_BRAKE_CMD;
    default: return idx;
    }
}

static double get(const struct dbw_can_msg_desc *d, const void *msg, const char *name)
{
    int i = dbw_can_signal_index(d, name);
    return i < 0 ? 0.0 : d->signals[i].get(msg);
}

static enum dbw_plant_reject map_reject(enum dbw_can_reject r)
{
    switch (r) {
    case DBW_CAN_REJ_DLC: return DBW_PLANT_REJ_DLC;
    case DBW_CAN_REJ_CRC: return DBW_PLANT_REJ_CRC;
    case DBW_CAN_REJ_RANGE: return DBW_PLANT_REJ_RANGE;
    case DBW_CAN_REJ_AUTH: return DBW_PLANT_REJ_AUTH;
    default: return DBW_PLANT_REJ_COUNTER;
    }
}

void dbw_plant_on_frame(struct dbw_plant *p, const struct can_frame *f)
{
    dbw_time_ns now = dbw_plant_now(p);
    dbw_can_any_msg m;
    struct dbw_can_rx_info info;
    p->st.frames_rx++;
    dbw_status_t st = dbw_can_decode(&p->rx, f, now, &m, sizeof m, &info, NULL);
    if (!info.desc) {
        p->st.frames_unknown++;
        return;
    }
    const struct dbw_can_msg_desc *d = info.desc;
    size_t idx = plain_of(d->index); /* an authenticated command acts as its twin */
    bool sync = d->index == MINIBAJA_IDX_GW_AUTH_SYNC;
    /* which PLCs receive this message */
    bool to_steer = sync || idx == MINIBAJA_IDX_GW_SYSTEM_CMD || idx == MINIBAJA_IDX_GW_HEARTBEAT ||
                    idx == MINIBAJA_IDX_GW_STEERING_CMD;
    bool to_trac = sync || idx == MINIBAJA_IDX_GW_SYSTEM_CMD || idx == MINIBAJA_IDX_GW_HEARTBEAT ||
                   idx == MINIBAJA_IDX_GW_SPEED_CMD || idx == MINIBAJA_IDX_GW_THROTTLE_BRAKE_CMD;
    /* the bad-frame policy (dbw_plant_plc.h): a rejected frame is counted and
     * dropped; only the receiver's alarms disengage, before any content is used */
    if (info.alarm == DBW_CAN_E2E_ALARM_BURST) {
        if (to_steer)
            dbw_plant_plc_burst(&p->steer.plc);
        if (to_trac)
            dbw_plant_plc_burst(&p->trac.plc);
    } else if (info.alarm == DBW_CAN_E2E_ALARM_CONFLICT) {
        if (to_steer)
            dbw_plant_plc_conflict(&p->steer.plc);
        if (to_trac)
            dbw_plant_plc_conflict(&p->trac.plc);
    } else if (info.alarm == DBW_CAN_E2E_ALARM_AUTH) {
        if (to_steer)
            dbw_plant_plc_auth(&p->steer.plc);
        if (to_trac)
            dbw_plant_plc_auth(&p->trac.plc);
    }
    if (st != DBW_OK && info.reject == DBW_CAN_REJ_AUTH_UNSYNCED)
        return; /* dropped before the first sync: not a bad frame */
    if (st != DBW_OK) {
        enum dbw_plant_reject why = map_reject(info.reject);
        if (to_steer)
            dbw_plant_steer_on_reject(&p->steer, why);
        if (to_trac)
            dbw_plant_trac_on_reject(&p->trac, why);
        return;
    }
    switch (idx) {
    case MINIBAJA_IDX_GW_SYSTEM_CMD: {
        int req = (int)llround(get(d, &m, "REQUEST"));
        int reason = (int)llround(get(d, &m, "REASON"));
        dbw_plant_steer_on_system(&p->steer, now, req, reason);
        dbw_plant_trac_on_system(&p->trac, now, req, reason);
        break;
    }
    case MINIBAJA_IDX_GW_HEARTBEAT:
        dbw_plant_steer_on_heartbeat(&p->steer, now);
        dbw_plant_trac_on_heartbeat(&p->trac, now);
        break;
    case MINIBAJA_IDX_GW_STEERING_CMD:
        dbw_plant_steer_on_cmd(&p->steer, now, get(d, &m, "ANGLE"), get(d, &m, "RATE_LIMIT"));
        break;
    case MINIBAJA_IDX_GW_SPEED_CMD:
        dbw_plant_trac_on_speed_cmd(&p->trac, now, get(d, &m, "SPEED"), get(d, &m, "ACCEL_LIMIT"),
                                    get(d, &m, "DECEL_LIMIT"));
        break;
    case MINIBAJA_IDX_GW_THROTTLE_BRAKE_CMD:
        dbw_plant_trac_on_tb_cmd(&p->trac, now, get(d, &m, "THROTTLE"), get(d, &m, "BRAKE"));
        break;
    default: break;
    }
}

/* ---- transmit ---------------------------------------------------------------- */

static void put(const struct dbw_can_msg_desc *d, void *msg, const char *name, double v)
{
    int i = dbw_can_signal_index(d, name);
    if (i < 0)
        return;
    const struct dbw_can_signal_desc *s = &d->signals[i];
    if (!isfinite(v))
        v = 0.0;
    if (v < s->min)
        v = s->min;
    if (v > s->max)
        v = s->max;
    (void)s->set(msg, v);
}

static void queue(struct dbw_plant *p, const struct can_frame *f, int port)
{
    if (p->tx_len == DBW_PLANT_TX_RING) {
        p->st.tx_ring_full++;
        return;
    }
    struct dbw_plant_tx *t = &p->txq[(p->tx_head + p->tx_len) % DBW_PLANT_TX_RING];
    t->frame = *f;
    t->port = port;
    p->tx_len++;
    p->st.tx_queued++;
}

/* Apply the corrupt / drop events of node to a frame; 0 = drop it. */
static int frame_events(struct dbw_plant *p, int node, struct can_frame *f)
{
    int keep = 1;
    for (int i = 0; i < DBW_PLANT_EVENTS_MAX; i++) {
        const struct dbw_plant_event *e = &p->scn.ev[i];
        struct ev_state *es = &p->ev[i];
        if ((e->type != DBW_PLANT_EV_CORRUPT && e->type != DBW_PLANT_EV_DROP) || e->node != node ||
            !es->active)
            continue;
        int hit;
        if (e->count > 0) {
            hit = es->remaining > 0;
            if (hit)
                es->remaining--;
        } else {
            hit = dbw_plant_rng_uniform(&p->rng_event) < e->probability;
        }
        if (!hit)
            continue;
        if (e->type == DBW_PLANT_EV_DROP) {
            keep = 0;
            p->st.tx_dropped_event++;
        } else if (f->can_dlc > 0) {
            f->data[f->can_dlc - 1] ^= 0x01; /* the CRC byte no longer matches */
            p->st.tx_corrupted_event++;
        }
    }
    return keep;
}

static void send_msg(struct dbw_plant *p, size_t idx, const void *msg, int node)
{
    struct can_frame f;
    if (dbw_can_encode(dbw_can_msg_at(idx), msg, &p->tx, &f, NULL) != DBW_OK)
        return;
    if (frame_events(p, node, &f))
        queue(p, &f, 0);
}

static void send_steering_report(struct dbw_plant *p, dbw_time_ns now)
{
    const struct dbw_can_msg_desc *d = dbw_can_msg_at(MINIBAJA_IDX_STEERING_REPORT);
    struct dbw_plant_steer_report r;
    dbw_plant_steer_report(&p->steer, now, &r);
    struct minibaja_steering_report_t m;
    memset(&m, 0, sizeof m);
    put(d, &m, "ANGLE_ACTUAL", r.angle_actual_rad);
    put(d, &m, "ANGLE_CMD", r.angle_cmd_rad);
    put(d, &m, "ENABLED", r.enabled);
    put(d, &m, "OVERRIDE", r.override);
    put(d, &m, "FAULT_SENSOR", r.fault_sensor);
    put(d, &m, "FAULT_DRIVE", r.fault_drive);
    put(d, &m, "FAULT_CMD_TIMEOUT", r.fault_cmd_timeout);
    put(d, &m, "FAULT_CMD_E2E", r.fault_cmd_e2e);
    put(d, &m, "FAULT_HEARTBEAT", r.fault_heartbeat);
    put(d, &m, "FAULT_POWER", r.fault_power);
    put(d, &m, "DISENGAGE_REASON", r.disengage_reason);
    send_msg(p, MINIBAJA_IDX_STEERING_REPORT, &m, DBW_PLANT_NODE_STEERING);
}

static void send_traction_report(struct dbw_plant *p, dbw_time_ns now,
                                 const struct ctl_plant_state *s)
{
    const struct dbw_can_msg_desc *d = dbw_can_msg_at(MINIBAJA_IDX_TRACTION_REPORT);
    struct dbw_plant_trac_report r;
    dbw_plant_trac_report(&p->trac, now, s->drive_force_n / p->veh.drive_force_max_n,
                          s->brake_force_n / p->veh.brake_force_max_n, &r);
    struct minibaja_traction_report_t m;
    memset(&m, 0, sizeof m);
    put(d, &m, "MODE", r.mode);
    put(d, &m, "ENABLED", r.enabled);
    put(d, &m, "OVERRIDE", r.override);
    put(d, &m, "FAULT_THROTTLE", r.fault_throttle);
    put(d, &m, "FAULT_BRAKE", r.fault_brake);
    put(d, &m, "FAULT_CMD_TIMEOUT", r.fault_cmd_timeout);
    put(d, &m, "FAULT_CMD_E2E", r.fault_cmd_e2e);
    put(d, &m, "THROTTLE_ACTUAL", r.throttle_actual);
    put(d, &m, "BRAKE_ACTUAL", r.brake_actual);
    put(d, &m, "DISENGAGE_REASON", r.disengage_reason);
    put(d, &m, "SPEED", r.fault_speed_sensor ? 0.0 : s->speed_m_s);
    put(d, &m, "FAULT_HEARTBEAT", r.fault_heartbeat);
    put(d, &m, "FAULT_CMD_CONFLICT", r.fault_cmd_conflict);
    put(d, &m, "FAULT_SPEED_SENSOR", r.fault_speed_sensor);
    send_msg(p, MINIBAJA_IDX_TRACTION_REPORT, &m, DBW_PLANT_NODE_TRACTION);
}

static void send_wheel_speed(struct dbw_plant *p, const struct ctl_plant_state *s)
{
    const struct dbw_can_msg_desc *d = dbw_can_msg_at(MINIBAJA_IDX_WHEEL_SPEED_REPORT);
    struct minibaja_wheel_speed_report_t m;
    memset(&m, 0, sizeof m);
    double half = 0.5 * p->scn.track_m * s->yaw_rate_rad_s;
    double nl = p->scn.wheel_noise_m_s * dbw_plant_rng_normal(&p->rng_wheel);
    double nr = p->scn.wheel_noise_m_s * dbw_plant_rng_normal(&p->rng_wheel);
    double vl = s->speed_m_s - half, vr = s->speed_m_s + half;
    /* a wheel at rest reads 0: no noise on a standing car */
    put(d, &m, "REAR_LEFT", fabs(s->speed_m_s) > 1e-3 ? vl + nl : 0.0);
    put(d, &m, "REAR_RIGHT", fabs(s->speed_m_s) > 1e-3 ? vr + nr : 0.0);
    send_msg(p, MINIBAJA_IDX_WHEEL_SPEED_REPORT, &m, DBW_PLANT_NODE_WHEEL_SPEED);
}

static void send_crash(struct dbw_plant *p)
{
    const struct dbw_can_msg_desc *d = dbw_can_msg_at(MINIBAJA_IDX_CRASH_SENSOR_REPORT);
    struct minibaja_crash_sensor_report_t m;
    memset(&m, 0, sizeof m);
    put(d, &m, "OBSTACLE", p->obstacle_zone);
    put(d, &m, "STATUS", 0);
    put(d, &m, "DISTANCE", p->obstacle_dist_m);
    send_msg(p, MINIBAJA_IDX_CRASH_SENSOR_REPORT, &m, DBW_PLANT_NODE_CRASH);
}

static double wrap360(double h)
{
    h = fmod(h, 360.0);
    if (h < 0.0)
        h += 360.0;
    if (h >= 359.995)
        h = 0.0; /* rounds to 360.00, outside the signal's range */
    return h;
}

static void send_compass(struct dbw_plant *p, const struct ctl_plant_state *s)
{
    const struct dbw_can_msg_desc *d = dbw_can_msg_at(MINIBAJA_IDX_COMPASS_HEADING);
    struct minibaja_compass_heading_t m;
    memset(&m, 0, sizeof m);
    double h = dbw_est_theta_to_compass(s->theta_rad) + p->scn.compass_bias_deg +
               p->scn.compass_noise_deg * dbw_plant_rng_normal(&p->rng_compass);
    if (p->compass_stuck_on)
        h = p->compass_stuck_deg;
    put(d, &m, "HEADING", wrap360(h));
    put(d, &m, "STATUS", 0);
    send_msg(p, MINIBAJA_IDX_COMPASS_HEADING, &m, DBW_PLANT_NODE_COMPASS);
}

static void send_gps(struct dbw_plant *p)
{
    uint64_t lag = (uint64_t)llround(p->scn.gps_latency_s * 1000.0);
    if (lag > p->tick)
        lag = p->tick;
    if (lag >= HIST_N)
        lag = HIST_N - 1;
    const struct hist *h = &p->hist[(p->tick - lag) % HIST_N];
    double nx = p->scn.gps_noise_m * dbw_plant_rng_normal(&p->rng_gps);
    double ny = p->scn.gps_noise_m * dbw_plant_rng_normal(&p->rng_gps);
    int fix = p->scn.gps_fix_quality, sats = p->scn.gps_satellites;
    double hdop = p->scn.gps_hdop;
    double lat = p->last_lat, lon = p->last_lon;
    if (p->gps_dropout) {
        fix = 0;
        sats = 0;
        hdop = 25.5;
        if (!p->have_fix) {
            lat = p->scn.lat0_deg;
            lon = p->scn.lon0_deg;
        }
    } else if (dbw_est_geo_from_local(&p->datum, h->x + nx, h->y + ny, &lat, &lon) == DBW_OK) {
        p->last_lat = lat;
        p->last_lon = lon;
        p->have_fix = 1;
    }
    /* both halves of a fix carry the same counter value (the DBC's pairing
     * rule): their tx counters advance together, one step per fix */
    const struct dbw_can_msg_desc *dl = dbw_can_msg_at(MINIBAJA_IDX_GPS_LATITUDE);
    struct minibaja_gps_latitude_t ml;
    memset(&ml, 0, sizeof ml);
    put(dl, &ml, "LATITUDE", lat);
    put(dl, &ml, "FIX_QUALITY", fix);
    put(dl, &ml, "SATELLITES", sats);
    put(dl, &ml, "HDOP", hdop);
    send_msg(p, MINIBAJA_IDX_GPS_LATITUDE, &ml, DBW_PLANT_NODE_GPS);
    const struct dbw_can_msg_desc *dn = dbw_can_msg_at(MINIBAJA_IDX_GPS_LONGITUDE);
    struct minibaja_gps_longitude_t mn;
    memset(&mn, 0, sizeof mn);
    put(dn, &mn, "LONGITUDE", lon);
    put(dn, &mn, "ALTITUDE", p->scn.alt0_m);
    send_msg(p, MINIBAJA_IDX_GPS_LONGITUDE, &mn, DBW_PLANT_NODE_GPS);
    const struct dbw_can_msg_desc *dv = dbw_can_msg_at(MINIBAJA_IDX_GPS_VELOCITY);
    struct minibaja_gps_velocity_t mv;
    memset(&mv, 0, sizeof mv);
    put(dv, &mv, "SPEED", p->gps_dropout ? 0.0 : h->sog);
    put(dv, &mv, "COURSE", wrap360(dbw_est_theta_to_compass(h->cog_rad)));
    send_msg(p, MINIBAJA_IDX_GPS_VELOCITY, &mv, DBW_PLANT_NODE_GPS);
}

/* ---- events -------------------------------------------------------------------- */

static void update_events(struct dbw_plant *p, dbw_time_ns now, const struct ctl_plant_state *s)
{
    unsigned sf = 0, tf = 0;
    int ov_steer = 0, ov_trac = 0, dropout = 0, stuck = 0;
    double best = p->scn.crash_range_m;
    for (int i = 0; i < DBW_PLANT_EVENTS_MAX; i++) {
        const struct dbw_plant_event *e = &p->scn.ev[i];
        struct ev_state *es = &p->ev[i];
        if (e->type == DBW_PLANT_EV_NONE)
            continue;
        if (!es->fired) {
            int go = e->trigger == DBW_PLANT_TRIG_TIME
                         ? now >= (dbw_time_ns)llround(e->at_s * 1e9)
                         : hypot(s->x_m - e->at_x_m, s->y_m - e->at_y_m) <= p->scn.trigger_radius_m;
            if (!go)
                continue;
            es->fired = 1;
            es->start_ns = now;
            es->remaining = e->count;
        }
        dbw_time_ns dur = (dbw_time_ns)llround(e->duration_s * 1e9);
        es->active = dur == 0 ? (e->type != DBW_PLANT_EV_OVERRIDE || now == es->start_ns)
                              : now < es->start_ns + dur;
        if (!es->active)
            continue;
        switch (e->type) {
        case DBW_PLANT_EV_OBSTACLE: {
            double dx = e->x_m - s->x_m, dy = e->y_m - s->y_m;
            double ax = cos(s->theta_rad) * dx + sin(s->theta_rad) * dy;
            double ay = -sin(s->theta_rad) * dx + cos(s->theta_rad) * dy;
            double half = p->scn.crash_half_cone_deg * M_PI / 180.0;
            if (ax > 0.0 && atan2(fabs(ay), ax) <= half && hypot(ax, ay) <= p->scn.crash_range_m &&
                ax < best)
                best = ax;
            break;
        }
        case DBW_PLANT_EV_GPS_DROPOUT: dropout = 1; break;
        case DBW_PLANT_EV_COMPASS_STUCK: stuck = 1; break;
        case DBW_PLANT_EV_ACTUATOR_FAULT:
            if (e->node == DBW_PLANT_NODE_STEERING)
                sf |= e->kind == DBW_PLANT_FK_DRIVE    ? DBW_PLANT_STEER_FAULT_DRIVE
                      : e->kind == DBW_PLANT_FK_SENSOR ? DBW_PLANT_STEER_FAULT_SENSOR
                                                       : DBW_PLANT_STEER_FAULT_POWER;
            else
                tf |= e->kind == DBW_PLANT_FK_THROTTLE ? DBW_PLANT_TRAC_FAULT_THROTTLE
                      : e->kind == DBW_PLANT_FK_BRAKE  ? DBW_PLANT_TRAC_FAULT_BRAKE
                                                       : DBW_PLANT_TRAC_FAULT_SPEED_SENSOR;
            break;
        case DBW_PLANT_EV_OVERRIDE:
            if (e->node == DBW_PLANT_NODE_STEERING)
                ov_steer = 1;
            else
                ov_trac = 1;
            break;
        case DBW_PLANT_EV_FLOOD: {
            es->flood_acc += e->rate_hz * 1e-3;
            while (es->flood_acc >= 1.0) {
                es->flood_acc -= 1.0;
                struct can_frame f;
                memset(&f, 0, sizeof f);
                f.can_id = (canid_t)e->id;
                f.can_dlc = 8;
                uint32_t q = p->flood_seq++;
                memcpy(f.data, &q, sizeof q);
                queue(p, &f, 1);
                p->st.flood_queued++;
            }
            break;
        }
        default: break;
        }
    }
    if (stuck && !p->compass_stuck_on)
        p->compass_stuck_deg =
            wrap360(dbw_est_theta_to_compass(s->theta_rad) + p->scn.compass_bias_deg);
    p->compass_stuck_on = stuck;
    p->gps_dropout = dropout;
    p->obstacle_dist_m = best;
    p->obstacle_zone = best <= p->scn.crash_stop_zone_m;
    dbw_plant_steer_set_faults(&p->steer, sf);
    dbw_plant_trac_set_faults(&p->trac, tf);
    dbw_plant_steer_override(&p->steer, ov_steer);
    dbw_plant_trac_override(&p->trac, ov_trac);
}

/* ---- the step ------------------------------------------------------------------ */

static void push_truth(struct dbw_plant *p, const struct ctl_plant_state *s)
{
    if (p->tr_len == DBW_PLANT_TRUTH_RING) {
        p->st.truth_ring_full++;
        return;
    }
    struct dbw_plant_truth *r = &p->truth[(p->tr_head + p->tr_len) % DBW_PLANT_TRUTH_RING];
    p->tr_len++;
    r->t_s = (double)p->tick * 1e-3;
    r->x_m = s->x_m;
    r->y_m = s->y_m;
    r->theta_rad = s->theta_rad;
    r->speed_m_s = s->speed_m_s;
    r->steer_rad = s->steer_rad;
    r->steer_setpoint_rad = p->steer_setpoint;
    r->steer_cmd_rad = p->steer.have_cmd ? p->steer.cmd_angle_rad : 0.0;
    r->beta_rad = s->beta_rad;
    r->yaw_rate_rad_s = s->yaw_rate_rad_s;
    r->throttle = p->throttle;
    r->brake = p->brake;
    r->drive_force_n = s->drive_force_n;
    r->brake_force_n = s->brake_force_n;
    r->steer_enabled = p->steer.plc.enabled;
    r->trac_enabled = p->trac.plc.enabled;
    r->trac_mode = p->trac.plc.enabled ? (int)p->trac.mode : 0;
    r->steer_reason = p->steer.plc.enabled ? 0 : p->steer.plc.reason;
    r->trac_reason = p->trac.plc.enabled ? 0 : p->trac.plc.reason;
    r->steer_faults = p->steer.hw_faults;
    r->trac_faults = p->trac.hw_faults;
    r->steer_refuse = p->steer.plc.last_refuse;
    r->trac_refuse = p->trac.plc.last_refuse;
    uint32_t rej = 0;
    for (int i = 0; i < DBW_PLANT_REJ_COUNT; i++)
        rej += p->steer.plc.rejected[i] + p->trac.plc.rejected[i];
    r->rejected = rej;
    r->obstacle_dist_m = p->obstacle_dist_m;
}

dbw_status_t dbw_plant_tick(struct dbw_plant *p)
{
    dbw_time_ns now = dbw_plant_now(p);
    const double dt = 1e-3;
    struct ctl_plant_state s;
    ctl_plant_state(p->plant, &s);
    if (p->tick == 0)
        push_truth(p, &s); /* the initial state, row t = 0 */
    update_events(p, now, &s);
    p->steer_setpoint = dbw_plant_steer_step(&p->steer, now, dt, s.steer_rad);
    dbw_plant_trac_step(&p->trac, now, dt, s.speed_m_s, &p->throttle, &p->brake);
    dbw_status_t st = ctl_plant_step(p->plant, p->steer_setpoint, p->throttle, p->brake, dt);
    if (st != DBW_OK)
        return st;
    p->tick++;
    p->st.ticks = p->tick;
    now = dbw_plant_now(p);
    ctl_plant_state(p->plant, &s);
    /* the guiding point's velocity: body (u, vy + r df) at the front axle */
    double vyf = s.lat_vel_m_s + s.yaw_rate_rad_s * p->veh.cg_to_front_m;
    p->hist[p->tick % HIST_N] = (struct hist){s.x_m, s.y_m, hypot(s.speed_m_s, vyf),
                                              s.theta_rad + atan2(vyf, fmax(s.speed_m_s, 1e-9))};
    /* reports at their DBC cycle times, with fixed phases so they spread */
    uint64_t ms = p->tick;
    if (ms % 10 == 0)
        send_steering_report(p, now);
    if (ms % 20 == 5)
        send_traction_report(p, now, &s);
    if (ms % 20 == 7)
        send_wheel_speed(p, &s);
    if (ms % 20 == 13)
        send_crash(p);
    if (ms % 50 == 3)
        send_compass(p, &s);
    if (ms % 100 == 11)
        send_gps(p);
    if (ms % p->truth_every == 0)
        push_truth(p, &s);
    return DBW_OK;
}

int dbw_plant_tx_pop(struct dbw_plant *p, struct dbw_plant_tx *out)
{
    if (!p->tx_len)
        return 0;
    *out = p->txq[p->tx_head];
    p->tx_head = (p->tx_head + 1) % DBW_PLANT_TX_RING;
    p->tx_len--;
    return 1;
}

int dbw_plant_truth_pop(struct dbw_plant *p, struct dbw_plant_truth *out)
{
    if (!p->tr_len)
        return 0;
    *out = p->truth[p->tr_head];
    p->tr_head = (p->tr_head + 1) % DBW_PLANT_TRUTH_RING;
    p->tr_len--;
    return 1;
}

const char *dbw_plant_truth_header(void)
{
    return "t_s,x_m,y_m,theta_rad,speed_m_s,steer_rad,steer_setpoint_rad,steer_cmd_rad,beta_rad,"
           "yaw_rate_rad_s,throttle,brake,drive_force_n,brake_force_n,steer_enabled,trac_enabled,"
           "trac_mode,steer_reason,trac_reason,steer_faults,trac_faults,steer_refuse,trac_refuse,"
           "rejected,obstacle_dist_m";
}

int dbw_plant_truth_format(const struct dbw_plant_truth *r, char *buf, size_t n)
{
    return snprintf(buf, n,
                    "%.3f,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,"
                    "%.9g,%.9g,%d,%d,%d,%d,%d,%u,%u,%d,%d,%u,%.3f\n",
                    r->t_s, r->x_m, r->y_m, r->theta_rad, r->speed_m_s, r->steer_rad,
                    r->steer_setpoint_rad, r->steer_cmd_rad, r->beta_rad, r->yaw_rate_rad_s,
                    r->throttle, r->brake, r->drive_force_n, r->brake_force_n, r->steer_enabled,
                    r->trac_enabled, r->trac_mode, r->steer_reason, r->trac_reason, r->steer_faults,
                    r->trac_faults, r->steer_refuse, r->trac_refuse, r->rejected,
                    r->obstacle_dist_m);
}
