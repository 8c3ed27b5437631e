/* dbw_gw_op.c: operator hand-over of dbw-gatewayd (see dbw_gw_op.h). */
#include "gateway/dbw_gw_op.h"

#include <stdlib.h>
#include <string.h>

dbw_status_t dbw_gw_op_init(struct dbw_gw_op *o, const struct dbw_op_limits *lim,
                            const struct dbw_op_tuning *tuning0, struct dbw_error *err)
{
    memset(o, 0, sizeof *o);
    struct dbw_error e;
    if (dbw_op_validate_tuning(tuning0, &e) != DBW_OK || tuning0->set_mask != DBW_OP_TUNE_ALL)
        return dbw_error_set(err, DBW_E_INVALID_ARG, "operator: initial tuning: %s",
                             tuning0->set_mask != DBW_OP_TUNE_ALL ? "not a full set" : e.msg);
    o->limits = *lim;
    o->tuning = *tuning0;
    o->applicable_mask = DBW_OP_TUNE_ALL;
    o->staging = calloc(1, sizeof *o->staging);
    if (!o->staging)
        return dbw_error_set(err, DBW_E_NOMEM, "operator: path staging buffer");
    dbw_status_t st = dbw_mbox_latest_init(&o->state, sizeof(struct dbw_gw_op_state), err);
    if (st == DBW_OK)
        st = dbw_mbox_fifo_init(&o->cmds, sizeof(struct dbw_gw_op_cmd), DBW_GW_OP_CMD_FIFO, err);
    if (st == DBW_OK)
        st = dbw_mbox_latest_init(&o->path, sizeof(struct dbw_gw_op_path), err);
    if (st == DBW_OK)
        st =
            dbw_mbox_fifo_init(&o->tunings, sizeof(struct dbw_op_tuning), DBW_GW_OP_TUNE_FIFO, err);
    if (st != DBW_OK)
        dbw_gw_op_destroy(o);
    return st;
}

void dbw_gw_op_destroy(struct dbw_gw_op *o)
{
    if (o->state.words)
        dbw_mbox_latest_destroy(&o->state);
    if (o->cmds.slots)
        dbw_mbox_fifo_destroy(&o->cmds);
    if (o->path.words)
        dbw_mbox_latest_destroy(&o->path);
    if (o->tunings.slots)
        dbw_mbox_fifo_destroy(&o->tunings);
    free(o->staging);
    o->staging = NULL;
}

dbw_status_t dbw_gw_op_publish_state(struct dbw_gw_op *o, const struct dbw_gw_op_state *s,
                                     dbw_time_ns now)
{
    return dbw_mbox_latest_write(&o->state, s, now);
}

static dbw_status_t snapshot(struct dbw_gw_op *o, struct dbw_gw_op_state *s,
                             struct dbw_error *reason)
{
    if (dbw_mbox_latest_read(&o->state, s, NULL, NULL) != DBW_OK)
        return dbw_error_set(reason, DBW_E_AGAIN, "vehicle state not available yet (try again)");
    return DBW_OK;
}

static dbw_status_t reject(struct dbw_gw_op *o, dbw_status_t st)
{
    o->rejected++;
    return st;
}

static bool moving(int mode)
{
    return mode == DBW_GW_STARTING || mode == DBW_GW_RUNNING || mode == DBW_GW_STOPPING;
}

static dbw_status_t push_cmd(struct dbw_gw_op *o, const struct dbw_gw_op_cmd *c,
                             struct dbw_error *reason)
{
    if (dbw_mbox_fifo_push(&o->cmds, c) != DBW_OK)
        return reject(o, dbw_error_set(reason, DBW_E_NOBUFS,
                                       "command queue full (%d pending): the supervisor is behind",
                                       DBW_GW_OP_CMD_FIFO));
    return DBW_OK;
}

dbw_status_t dbw_gw_op_on_command(void *user, const struct dbw_op_command *c,
                                  struct dbw_error *reason)
{
    struct dbw_gw_op *o = user;
    struct dbw_gw_op_state s;
    if (snapshot(o, &s, reason) != DBW_OK)
        return reject(o, reason->status);
    const char *mode = dbw_gw_mode_name((enum dbw_gw_mode)s.mode);
    switch (c->kind) {
    case DBW_OP_CMD_START:
        if (s.mode != DBW_GW_IDLE)
            return reject(o, dbw_error_set(reason, DBW_E_STATE,
                                           "start refused: %s (vehicle is %s; start needs IDLE)",
                                           moving(s.mode) ? "already running" : "not idle", mode));
        if (!s.have_path)
            return reject(o, dbw_error_set(reason, DBW_E_STATE, "start refused: no path loaded"));
        break;
    case DBW_OP_CMD_STOP:
        if (s.mode != DBW_GW_STARTING && s.mode != DBW_GW_RUNNING)
            return reject(o, dbw_error_set(reason, DBW_E_STATE,
                                           "stop refused: vehicle is %s (nothing to stop)", mode));
        break;
    case DBW_OP_CMD_ESTOP:
        if (s.quiet)
            return reject(
                o,
                dbw_error_set(reason, DBW_E_STATE,
                              "estop refused: vehicle is %s, already stopped and disabled", mode));
        break;
    case DBW_OP_CMD_SET_SPEED:
        if (!(c->value >= 0 && c->value <= o->limits.speed_max_m_s))
            return reject(o, dbw_error_set(reason, DBW_E_RANGE, "speed %g m/s outside [0, %g]",
                                           c->value, o->limits.speed_max_m_s));
        break;
    default:
        return reject(o, dbw_error_set(reason, DBW_E_INVALID_ARG, "unknown command kind %u",
                                       (unsigned)c->kind));
    }
    struct dbw_gw_op_cmd q = {.command_id = c->command_id, .kind = c->kind, .value = c->value};
    return push_cmd(o, &q, reason);
}

dbw_status_t dbw_gw_op_on_path(void *user, const struct dbw_op_path *p, struct dbw_error *reason)
{
    struct dbw_gw_op *o = user;
    struct dbw_gw_op_state s;
    if (snapshot(o, &s, reason) != DBW_OK)
        return reject(o, reason->status);
    if (!s.quiet)
        return reject(o, dbw_error_set(reason, DBW_E_STATE,
                                       "path refused: only accepted while stopped (vehicle is %s)",
                                       dbw_gw_mode_name((enum dbw_gw_mode)s.mode)));
    struct dbw_error e;
    if (dbw_op_validate_path(p->points, p->n, &o->limits, &e) != DBW_OK)
        return reject(o, dbw_error_set(reason, e.status, "%s", e.msg));
    o->staging->command_id = p->command_id;
    o->staging->n = (uint32_t)p->n;
    memcpy(o->staging->points, p->points, p->n * sizeof p->points[0]);
    dbw_status_t st = dbw_mbox_latest_write(&o->path, o->staging, 0);
    if (st != DBW_OK)
        return reject(o, dbw_error_set(reason, st, "path mailbox: second writer"));
    return DBW_OK;
}

dbw_status_t dbw_gw_op_on_tuning(void *user, const struct dbw_op_tuning *t,
                                 struct dbw_error *reason)
{
    struct dbw_gw_op *o = user;
    struct dbw_op_tuning merged;
    struct dbw_error e;
    uint32_t extra = t->set_mask & DBW_OP_TUNE_ALL & ~o->applicable_mask;
    if (extra) {
        size_t nk;
        const struct dbw_op_tune_key *k = dbw_op_tune_keys(&nk);
        unsigned b = 0;
        while (!(extra & (UINT32_C(1) << b)))
            b++;
        return reject(
            o, dbw_error_set(reason, DBW_E_INVALID_ARG,
                             "tuning key %s is not applied by this vehicle (nothing changed)",
                             b < nk ? k[b].key : "?"));
    }
    if (dbw_op_tuning_merge(&o->tuning, t, &merged, &e) != DBW_OK)
        return reject(o, dbw_error_set(reason, e.status, "%s", e.msg));
    if (merged.speed_max_m_s > o->limits.speed_max_m_s)
        return reject(o, dbw_error_set(reason, DBW_E_RANGE,
                                       "speed_max_m_s = %g exceeds the vehicle's %g m/s",
                                       merged.speed_max_m_s, o->limits.speed_max_m_s));
    if (dbw_mbox_fifo_push(&o->tunings, &merged) != DBW_OK)
        return reject(
            o, dbw_error_set(reason, DBW_E_NOBUFS,
                             "tuning queue full (%d pending): J2 has not taken the previous ones",
                             DBW_GW_OP_TUNE_FIFO));
    o->tuning = merged;
    return DBW_OK;
}

int dbw_gw_op_lost_action(struct dbw_gw_op *o, enum dbw_op_lost_policy policy)
{
    struct dbw_gw_op_state s;
    struct dbw_error e;
    if (policy == DBW_OP_LOST_IGNORE || snapshot(o, &s, &e) != DBW_OK || !moving(s.mode))
        return 0;
    struct dbw_gw_op_cmd q = {.kind =
                                  policy == DBW_OP_LOST_ESTOP ? DBW_OP_CMD_ESTOP : DBW_OP_CMD_STOP,
                              .lost_console = true};
    if (q.kind == DBW_OP_CMD_STOP && s.mode == DBW_GW_STOPPING)
        return 0; /* already stopping */
    return push_cmd(o, &q, &e) == DBW_OK ? q.kind : 0;
}

void dbw_gw_op_on_console_lost(void *user, enum dbw_op_lost_policy policy, unsigned lost, int alive)
{
    (void)alive;
    if (lost > 0)
        (void)dbw_gw_op_lost_action(user, policy);
}

dbw_status_t dbw_gw_op_take_command(struct dbw_gw_op *o, struct dbw_gw_op_cmd *out)
{
    return dbw_mbox_fifo_pop(&o->cmds, out);
}

dbw_status_t dbw_gw_op_take_tuning(struct dbw_gw_op *o, struct dbw_op_tuning *out)
{
    dbw_status_t st = dbw_mbox_fifo_pop(&o->tunings, out);
    /* only the newest matters: drain older ones */
    while (st == DBW_OK && dbw_mbox_fifo_pop(&o->tunings, out) == DBW_OK) {
    }
    return st;
}

dbw_status_t dbw_gw_op_take_path(struct dbw_gw_op *o, struct dbw_gw_op_path *out)
{
    uint32_t v = 0;
    dbw_status_t st = dbw_mbox_latest_read(&o->path, out, NULL, &v);
    if (st != DBW_OK)
        return st;
    if (v == o->path_version_seen)
        return DBW_E_AGAIN;
    o->path_version_seen = v;
    return DBW_OK;
}

enum dbw_op_mode dbw_gw_op_mode(int gw_mode, int stop_reason)
{
    switch (gw_mode) {
    case DBW_GW_STARTING:
    case DBW_GW_RUNNING: return DBW_OP_MODE_RUNNING;
    case DBW_GW_STOPPING:
        return stop_reason == DBW_GW_REASON_ESTOP ? DBW_OP_MODE_ESTOP : DBW_OP_MODE_STOPPING;
    case DBW_GW_SAFE_STOP:
        return stop_reason == DBW_GW_REASON_ESTOP ? DBW_OP_MODE_ESTOP : DBW_OP_MODE_FAULT;
    default: return DBW_OP_MODE_IDLE;
    }
}

void dbw_gw_op_tuning_from_config(const struct dbw_gw_config *c, double steer_max_rad,
                                  double steer_rate_max_rad_s, struct dbw_op_tuning *t)
{
    dbw_op_tuning_defaults(t);
    t->n2_yl = c->ctl.n2_y;
    t->n2_theta = c->ctl.n2_theta;
    t->nu = c->ctl.nu;
    t->q_y = c->ctl.q_y;
    t->q_theta = c->ctl.q_theta;
    t->r = c->ctl.r;
    t->lookahead_base_m = c->ctl.ld0_m;
    t->lookahead_gain = c->ctl.k_lat;
    t->lookahead_min_m = c->ctl.ld_min_m;
    t->lookahead_max_m = c->ctl.ld_max_m;
    if (steer_max_rad > 0)
        t->steer_max_rad = steer_max_rad;
    if (steer_rate_max_rad_s > 0)
        t->steer_rate_max_rad_s = steer_rate_max_rad_s;
    t->set_mask = DBW_OP_TUNE_ALL;
    t->command_id = 0;
}

void dbw_gw_op_tuning_to_config(const struct dbw_op_tuning *t, struct dbw_gw_config *c)
{
    c->ctl.n2_y = t->n2_yl;
    c->ctl.n2_theta = t->n2_theta;
    c->ctl.nu = t->nu;
    c->ctl.q_y = t->q_y;
    c->ctl.q_theta = t->q_theta;
    c->ctl.r = t->r;
    c->ctl.ld0_m = t->lookahead_base_m;
    c->ctl.k_lat = t->lookahead_gain;
    c->ctl.ld_min_m = t->lookahead_min_m;
    c->ctl.ld_max_m = t->lookahead_max_m;
}
