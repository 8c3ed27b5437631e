/* dbw_op_bridge.c: daemon-side DDS bridge (see dbw_op_bridge.h). */
#include "operator/dbw_op_bridge.h"

#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "operator/dbw_op_dds.h"

#define RUNLOG_CHUNKS_MAX 64

struct dbw_op_bridge {
    struct dbw_op_bridge_config cfg;
    struct dbw_op_dds_config dds;
    dds_entity_t pp;
    dds_entity_t w_telemetry, w_task_stats, w_ack, w_event, w_run_log, w_path_active,
        w_tuning_active;
    dds_entity_t r_command, r_path, r_tuning;
    dds_listener_t *cmd_listener;
    struct dbw_op_liveness consoles; /* liveliness of the command writers */
    uint32_t lost_seen;
    uint32_t event_seq;
    uint32_t rejected;
    uint32_t not_for_vehicle;
    char vehicle[DBW_OP_VEHICLE_LEN];
    struct dbw_op_waypoint *path_buf;        /* DBW_OP_PATH_MAX_POINTS, allocated at create */
    dbw_msgs_msg_dds__Path_ path_sample;     /* for taking paths (Cyclone manages its buffer) */
    dbw_msgs_msg_dds__RunLog_ runlog_sample; /* buffer of RUNLOG_CHUNK_MAX, allocated at create */
};

const char *dbw_op_lost_policy_name(enum dbw_op_lost_policy p)
{
    switch (p) {
    case DBW_OP_LOST_IGNORE: return "ignore";
    case DBW_OP_LOST_STOP: return "stop";
    case DBW_OP_LOST_ESTOP: return "estop";
    }
    return "unknown";
}

dbw_status_t dbw_op_lost_policy_parse(const char *s, enum dbw_op_lost_policy *p,
                                      struct dbw_error *err)
{
    for (int i = DBW_OP_LOST_IGNORE; i <= DBW_OP_LOST_ESTOP; i++)
        if (s && strcmp(s, dbw_op_lost_policy_name((enum dbw_op_lost_policy)i)) == 0) {
            *p = (enum dbw_op_lost_policy)i;
            return DBW_OK;
        }
    return dbw_error_set(err, DBW_E_INVALID_ARG,
                         "lost-console policy '%s': expected ignore, stop or estop", s ? s : "");
}

void dbw_op_bridge_config_default(struct dbw_op_bridge_config *c)
{
    memset(c, 0, sizeof *c);
    c->security = true;
    c->liveliness_lease_s = 1.0;
    c->telemetry_deadline_s = 1.0;
    c->lost_console = DBW_OP_LOST_STOP;
    dbw_op_limits_default(&c->limits);
    c->source = "dbw-gatewayd";
}

static void blog(struct dbw_op_bridge *b, int sev, const char *fmt, ...)
    __attribute__((format(printf, 3, 4)));
static void blog(struct dbw_op_bridge *b, int sev, const char *fmt, ...)
{
    char m[320];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(m, sizeof m, fmt, ap);
    va_end(ap);
    if (b->cfg.log)
        b->cfg.log(b->cfg.user, sev, m);
    else
        fprintf(stderr, "dbw-op-bridge: %s: %s\n",
                sev == DBW_OP_SEV_ERROR ? "error"
                : sev                   ? "warning"
                                        : "info",
                m);
}

/* snprintf that may truncate on purpose (reasons are bounded strings). */
static void fmt_reason(char *dst, size_t cap, const char *fmt, ...)
    __attribute__((format(printf, 3, 4)));
static void fmt_reason(char *dst, size_t cap, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(dst, cap, fmt, ap);
    va_end(ap);
}

static dbw_time_ns mono_ns(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (dbw_time_ns)ts.tv_sec * DBW_NS_PER_S + ts.tv_nsec;
}

void dbw_op_bridge_destroy(struct dbw_op_bridge *b)
{
    if (!b)
        return;
    if (b->pp > 0) {
        /* the domain too: dds_create_domain made it explicitly */
        dds_entity_t dom = dds_get_parent(b->pp);
        dds_delete(b->pp);
        if (dom > 0)
            dds_delete(dom);
    }
    if (b->cmd_listener)
        dds_delete_listener(b->cmd_listener);
    dds_sample_free(&b->path_sample, &dbw_msgs_msg_dds__Path__desc, DDS_FREE_CONTENTS);
    free(b->runlog_sample.samples._buffer);
    free(b->path_buf);
    free(b);
}

dbw_status_t dbw_op_bridge_create(const struct dbw_op_bridge_config *c, struct dbw_op_bridge **out,
                                  struct dbw_error *err)
{
    *out = NULL;
    if (!c->on_command || !c->on_path || !c->on_tuning)
        return dbw_error_set(err, DBW_E_INVALID_ARG,
                             "bridge: on_command, on_path and on_tuning are required");
    if (!(c->liveliness_lease_s >= 0.05 && c->liveliness_lease_s <= 60.0))
        return dbw_error_set(err, DBW_E_RANGE, "bridge: liveliness_lease_s = %g outside [0.05, 60]",
                             c->liveliness_lease_s);
    if (!(c->telemetry_deadline_s >= 0.05 && c->telemetry_deadline_s <= 60.0))
        return dbw_error_set(err, DBW_E_RANGE,
                             "bridge: telemetry_deadline_s = %g outside [0.05, 60]",
                             c->telemetry_deadline_s);
    if ((unsigned)c->lost_console > DBW_OP_LOST_ESTOP)
        return dbw_error_set(err, DBW_E_INVALID_ARG, "bridge: unknown lost-console policy %d",
                             (int)c->lost_console);
    struct dbw_error ve = {0};
    if (c->vehicle && dbw_op_validate_vehicle_name(c->vehicle, &ve) != DBW_OK)
        return dbw_error_set(err, ve.status, "bridge: %s", ve.msg);
    struct dbw_op_bridge *b = calloc(1, sizeof *b);
    if (!b)
        return dbw_error_set(err, DBW_E_NOMEM, "bridge: out of memory");
    b->cfg = *c;
    dbw_op_strlcpy(b->vehicle, c->vehicle, sizeof b->vehicle);
    b->cfg.vehicle = b->vehicle;
    b->path_buf = calloc(DBW_OP_PATH_MAX_POINTS, sizeof *b->path_buf);
    b->runlog_sample.samples._buffer =
        calloc(DBW_OP_RUNLOG_CHUNK, sizeof(dbw_msgs_msg_dds__RunSample_));
    if (!b->path_buf || !b->runlog_sample.samples._buffer) {
        dbw_op_bridge_destroy(b);
        return dbw_error_set(err, DBW_E_NOMEM, "bridge: out of memory");
    }
    b->runlog_sample.samples._maximum = DBW_OP_RUNLOG_CHUNK;
    b->dds = (struct dbw_op_dds_config){
        .domain_id = c->domain_id,
        .vehicle = b->vehicle,
        .dds_config = c->dds_config,
        .security = c->security,
        .identity_ca = c->identity_ca,
        .identity_cert = c->identity_cert,
        .private_key = c->private_key,
        .permissions_ca = c->permissions_ca,
        .governance = c->governance,
        .permissions = c->permissions,
        .liveliness_lease_s = c->liveliness_lease_s,
        .deadline_s = c->telemetry_deadline_s,
    };
    dbw_status_t s = dbw_op_dds_open(&b->dds, &b->pp, err);
    if (s != DBW_OK) {
        dbw_op_bridge_destroy(b);
        return s;
    }
    b->cmd_listener = dbw_op_dds_liveness_listener(&b->consoles);
    struct {
        dds_entity_t *e;
        enum dbw_op_topic t;
        bool writer;
    } eps[] = {
        {&b->w_telemetry, DBW_OP_T_TELEMETRY, true},
        {&b->w_task_stats, DBW_OP_T_TASK_STATS, true},
        {&b->w_ack, DBW_OP_T_ACK, true},
        {&b->w_event, DBW_OP_T_EVENT, true},
        {&b->w_run_log, DBW_OP_T_RUN_LOG, true},
        {&b->w_path_active, DBW_OP_T_PATH_ACTIVE, true},
        {&b->w_tuning_active, DBW_OP_T_TUNING_ACTIVE, true},
        {&b->r_command, DBW_OP_T_COMMAND, false},
        {&b->r_path, DBW_OP_T_PATH, false},
        {&b->r_tuning, DBW_OP_T_TUNING, false},
    };
    for (size_t i = 0; i < sizeof eps / sizeof eps[0]; i++) {
        *eps[i].e =
            eps[i].writer
                ? dbw_op_dds_writer(b->pp, eps[i].t, &b->dds, err)
                : dbw_op_dds_reader(b->pp, eps[i].t, &b->dds,
                                    eps[i].t == DBW_OP_T_COMMAND ? b->cmd_listener : NULL, err);
        if (*eps[i].e < 0) {
            s = err ? err->status : DBW_E_IO;
            dbw_op_bridge_destroy(b);
            return s;
        }
    }
    if (!c->security) {
        blog(b, DBW_OP_SEV_WARNING,
             "DDS Security is OFF by configuration: any participant on domain %u can "
             "see and command this vehicle",
             (unsigned)c->domain_id);
        struct dbw_op_event ev = {
            .stamp_ns = mono_ns(), .severity = DBW_OP_SEV_WARNING, .kind = DBW_OP_EV_SECURITY};
        snprintf(ev.reason, sizeof ev.reason,
                 "DDS Security is off by configuration (security = false)");
        dbw_op_bridge_publish_event(b, &ev);
    }
    *out = b;
    return DBW_OK;
}

static void send_ack(struct dbw_op_bridge *b, uint64_t id, const char *issuer, uint8_t topic,
                     dbw_status_t st, const char *reason)
{
    dbw_msgs_msg_dds__CommandAck_ a;
    memset(&a, 0, sizeof a);
    a.command_id = id;
    dbw_op_strlcpy(a.issuer, issuer, sizeof a.issuer);
    a.topic = topic;
    a.accepted = st == DBW_OK;
    a.reason_code = (int32_t)st;
    dbw_op_strlcpy(a.reason, st == DBW_OK ? "accepted" : reason, sizeof a.reason);
    dds_return_t rc = dds_write(b->w_ack, &a);
    if (rc < 0)
        blog(b, DBW_OP_SEV_WARNING, "ack of request %llu from %s not sent: %s",
             (unsigned long long)id, issuer, dds_strretcode(rc));
}

static void reject(struct dbw_op_bridge *b, uint64_t id, const char *issuer, uint8_t topic,
                   const char *what, const struct dbw_error *e, struct dbw_op_poll_result *r)
{
    b->rejected++;
    r->rejected++;
    send_ack(b, id, issuer, topic, e->status, e->msg);
    struct dbw_op_event ev = {.stamp_ns = mono_ns(),
                              .severity = DBW_OP_SEV_WARNING,
                              .kind = DBW_OP_EV_REJECTED,
                              .reason_code = e->status};
    fmt_reason(ev.reason, sizeof ev.reason, "%s %llu from %s rejected (%s): %s", what,
               (unsigned long long)id, issuer, dbw_status_name(e->status), e->msg);
    dbw_op_bridge_publish_event(b, &ev);
}

/* A reason the daemon left empty still says who refused. */
static void fill_reason(struct dbw_error *e, dbw_status_t s, const char *what)
{
    e->status = s;
    if (!e->msg[0])
        fmt_reason(e->msg, sizeof e->msg, "%s refused by the vehicle (%s)", what,
                   dbw_status_name(s));
}

/* A request whose vehicle is not this one (a console's mistake or a sample
 * written into this vehicle's topics for another): ignored, counted, logged.
 * Returns true when it is not for this vehicle. */
static bool not_for_vehicle(struct dbw_op_bridge *b, const char *what, uint64_t id,
                            const char *issuer, const char *vehicle)
{
    if (strncmp(vehicle, b->vehicle, sizeof b->vehicle) == 0)
        return false;
    b->not_for_vehicle++;
    struct dbw_op_event ev = {.stamp_ns = mono_ns(),
                              .severity = DBW_OP_SEV_WARNING,
                              .kind = DBW_OP_EV_REJECTED,
                              .reason_code = DBW_E_INVALID_ARG};
    fmt_reason(
        ev.reason, sizeof ev.reason,
        "%s %llu from %s ignored: it is for vehicle '%.31s', this is '%s' (%u ignored so far)",
        what, (unsigned long long)id, issuer, vehicle, b->vehicle, b->not_for_vehicle);
    dbw_op_bridge_publish_event(b, &ev);
    return true;
}

static bool take_command(struct dbw_op_bridge *b, struct dbw_op_poll_result *r)
{
    dbw_msgs_msg_dds__Command_ m;
    void *ptr = &m;
    dds_sample_info_t si;
    dds_return_t n = dds_take(b->r_command, &ptr, &si, 1, 1);
    if (n <= 0)
        return false;
    if (!si.valid_data || not_for_vehicle(b, "command", m.command_id, m.issuer, m.vehicle))
        return true;
    r->commands++;
    struct dbw_op_command c = {.command_id = m.command_id, .kind = m.kind, .value = m.value};
    dbw_op_strlcpy(c.issuer, m.issuer, sizeof c.issuer);
    struct dbw_error e = {0};
    dbw_status_t s = dbw_op_validate_command(&c, &b->cfg.limits, &e);
    if (s == DBW_OK) {
        e.msg[0] = 0;
        s = b->cfg.on_command(b->cfg.user, &c, &e);
        if (s != DBW_OK)
            fill_reason(&e, s, dbw_op_cmd_name(c.kind));
    }
    if (s != DBW_OK)
        reject(b, c.command_id, c.issuer, dbw_msgs_msg_dds__ACK_COMMAND, dbw_op_cmd_name(c.kind),
               &e, r);
    else
        send_ack(b, c.command_id, c.issuer, dbw_msgs_msg_dds__ACK_COMMAND, DBW_OK, NULL);
    return true;
}

static void publish_path_active(struct dbw_op_bridge *b, const dbw_msgs_msg_dds__Path_ *m)
{
    dds_return_t rc = dds_write(b->w_path_active, m);
    if (rc < 0)
        blog(b, DBW_OP_SEV_WARNING, "active path %llu not published: %s",
             (unsigned long long)m->command_id, dds_strretcode(rc));
}

static bool take_path(struct dbw_op_bridge *b, struct dbw_op_poll_result *r)
{
    void *ptr = &b->path_sample;
    dds_sample_info_t si;
    dds_return_t n = dds_take(b->r_path, &ptr, &si, 1, 1);
    if (n <= 0)
        return false;
    if (!si.valid_data || not_for_vehicle(b, "path", b->path_sample.command_id,
                                          b->path_sample.issuer, b->path_sample.vehicle))
        return true;
    r->paths++;
    const dbw_msgs_msg_dds__Path_ *m = &b->path_sample;
    struct dbw_op_path p = {.command_id = m->command_id, .points = b->path_buf};
    dbw_op_strlcpy(p.issuer, m->issuer, sizeof p.issuer);
    struct dbw_error e = {0};
    dbw_status_t s = DBW_OK;
    if (m->points._length > DBW_OP_PATH_MAX_POINTS) {
        s = dbw_error_set(&e, DBW_E_RANGE, "path: %u points, at most %d allowed",
                          (unsigned)m->points._length, DBW_OP_PATH_MAX_POINTS);
    } else {
        p.n = m->points._length;
        for (size_t i = 0; i < p.n; i++) {
            const dbw_msgs_msg_dds__Waypoint_ *w = &m->points._buffer[i];
            b->path_buf[i] = (struct dbw_op_waypoint){w->x_m, w->y_m, w->speed_m_s, w->has_speed};
        }
        s = dbw_op_validate_path(b->path_buf, p.n, &b->cfg.limits, &e);
    }
    if (s == DBW_OK) {
        e.msg[0] = 0;
        s = b->cfg.on_path(b->cfg.user, &p, &e);
        if (s != DBW_OK)
            fill_reason(&e, s, "path");
    }
    if (s != DBW_OK) {
        reject(b, p.command_id, p.issuer, dbw_msgs_msg_dds__ACK_PATH, "path", &e, r);
    } else {
        send_ack(b, p.command_id, p.issuer, dbw_msgs_msg_dds__ACK_PATH, DBW_OK, NULL);
        publish_path_active(b, m);
    }
    return true;
}

static void tuning_from_msg(struct dbw_op_tuning *t, const dbw_msgs_msg_dds__Tuning_ *m)
{
    t->command_id = m->command_id;
    dbw_op_strlcpy(t->issuer, m->issuer, sizeof t->issuer);
    t->set_mask = m->set_mask;
    t->n2_yl = m->n2_yl;
    t->n2_theta = m->n2_theta;
    t->nu = m->nu;
    t->q_y = m->q_y;
    t->q_theta = m->q_theta;
    t->r = m->r;
    t->lookahead_base_m = m->lookahead_base_m;
    t->lookahead_gain = m->lookahead_gain;
    t->lookahead_min_m = m->lookahead_min_m;
    t->lookahead_max_m = m->lookahead_max_m;
    t->steer_max_rad = m->steer_max_rad;
    t->steer_rate_max_rad_s = m->steer_rate_max_rad_s;
    t->speed_max_m_s = m->speed_max_m_s;
}

static void tuning_to_msg(dbw_msgs_msg_dds__Tuning_ *m, const struct dbw_op_tuning *t,
                          const char *b_vehicle)
{
    memset(m, 0, sizeof *m);
    m->command_id = t->command_id;
    dbw_op_strlcpy(m->issuer, t->issuer, sizeof m->issuer);
    dbw_op_strlcpy(m->vehicle, b_vehicle, sizeof m->vehicle);
    m->set_mask = t->set_mask;
    m->n2_yl = t->n2_yl;
    m->n2_theta = t->n2_theta;
    m->nu = t->nu;
    m->q_y = t->q_y;
    m->q_theta = t->q_theta;
    m->r = t->r;
    m->lookahead_base_m = t->lookahead_base_m;
    m->lookahead_gain = t->lookahead_gain;
    m->lookahead_min_m = t->lookahead_min_m;
    m->lookahead_max_m = t->lookahead_max_m;
    m->steer_max_rad = t->steer_max_rad;
    m->steer_rate_max_rad_s = t->steer_rate_max_rad_s;
    m->speed_max_m_s = t->speed_max_m_s;
}

static bool take_tuning(struct dbw_op_bridge *b, struct dbw_op_poll_result *r)
{
    dbw_msgs_msg_dds__Tuning_ m;
    void *ptr = &m;
    dds_sample_info_t si;
    dds_return_t n = dds_take(b->r_tuning, &ptr, &si, 1, 1);
    if (n <= 0)
        return false;
    if (!si.valid_data || not_for_vehicle(b, "tuning", m.command_id, m.issuer, m.vehicle))
        return true;
    r->tunings++;
    struct dbw_op_tuning t;
    tuning_from_msg(&t, &m);
    struct dbw_error e = {0};
    dbw_status_t s = dbw_op_validate_tuning(&t, &e);
    if (s == DBW_OK) {
        e.msg[0] = 0;
        s = b->cfg.on_tuning(b->cfg.user, &t, &e);
        if (s != DBW_OK)
            fill_reason(&e, s, "tuning");
    }
    if (s != DBW_OK)
        reject(b, t.command_id, t.issuer, dbw_msgs_msg_dds__ACK_TUNING, "tuning", &e, r);
    else
        send_ack(b, t.command_id, t.issuer, dbw_msgs_msg_dds__ACK_TUNING, DBW_OK, NULL);
    return true;
}

dbw_status_t dbw_op_bridge_poll(struct dbw_op_bridge *b, unsigned max_requests,
                                struct dbw_op_poll_result *res)
{
    struct dbw_op_poll_result r = {0};
    unsigned budget = max_requests;
    while (budget > 0 && take_command(b, &r))
        budget--;
    while (budget > 0 && take_path(b, &r))
        budget--;
    while (budget > 0 && take_tuning(b, &r))
        budget--;
    uint32_t lost = atomic_load(&b->consoles.lost);
    r.consoles_alive = atomic_load(&b->consoles.alive);
    if (lost != b->lost_seen) {
        r.consoles_lost = lost - b->lost_seen;
        b->lost_seen = lost;
        struct dbw_op_event ev = {.stamp_ns = mono_ns(),
                                  .severity = DBW_OP_SEV_WARNING,
                                  .kind = DBW_OP_EV_CONSOLE_LOST,
                                  .reason_code = DBW_E_TIMEOUT};
        snprintf(ev.reason, sizeof ev.reason,
                 "%u console%s lost (liveliness lease %.2f s expired), %d alive; policy: %s",
                 r.consoles_lost, r.consoles_lost == 1 ? "" : "s", b->cfg.liveliness_lease_s,
                 r.consoles_alive, dbw_op_lost_policy_name(b->cfg.lost_console));
        dbw_op_bridge_publish_event(b, &ev);
        if (b->cfg.on_console_lost)
            b->cfg.on_console_lost(b->cfg.user, b->cfg.lost_console, r.consoles_lost,
                                   r.consoles_alive);
    }
    dds_return_t rc = dds_assert_liveliness(b->pp);
    if (res)
        *res = r;
    return rc < 0 ? DBW_E_IO : DBW_OK;
}

/* The wall-clock time (CLOCK_REALTIME) of the monotonic instant mono_stamp,
 * as a ROS 2 builtin_interfaces/Time (the stamp of a ROS 2 header): now's
 * wall time less the age of the sample. */
static void wall_stamp(dbw_time_ns mono_stamp, builtin_interfaces_msg_dds__Time_ *out)
{
    struct timespec rt, mo;
    clock_gettime(CLOCK_REALTIME, &rt);
    clock_gettime(CLOCK_MONOTONIC, &mo);
    dbw_time_ns age = (dbw_time_ns)mo.tv_sec * DBW_NS_PER_S + mo.tv_nsec - mono_stamp;
    dbw_time_ns wall = (dbw_time_ns)rt.tv_sec * DBW_NS_PER_S + rt.tv_nsec - age;
    if (wall < 0)
        wall = 0;
    out->sec = (int32_t)(wall / DBW_NS_PER_S);
    out->nanosec = (uint32_t)(wall % DBW_NS_PER_S);
}

dbw_status_t dbw_op_bridge_publish_telemetry(struct dbw_op_bridge *b,
                                             const struct dbw_op_telemetry *t)
{
    dbw_msgs_msg_dds__Telemetry_ m;
    memset(&m, 0, sizeof m);
    m.stamp_ns = t->stamp_ns;
    wall_stamp(t->stamp_ns, &m.stamp);
    m.seq = t->seq;
    m.mode = t->mode;
    m.x_m = t->x_m;
    m.y_m = t->y_m;
    m.theta_rad = t->theta_rad;
    m.speed_m_s = t->speed_m_s;
    m.speed_set_m_s = t->speed_set_m_s;
    m.steer_act_rad = t->steer_act_rad;
    m.steer_cmd_rad = t->steer_cmd_rad;
    m.lateral_err_m = t->lateral_err_m;
    m.heading_err_rad = t->heading_err_rad;
    m.sensor_health = t->sensor_health;
    m.rej_crc = t->rej_crc;
    m.rej_counter = t->rej_counter;
    m.rej_dlc = t->rej_dlc;
    m.rej_unknown_id = t->rej_unknown_id;
    m.rej_stale = t->rej_stale;
    m.rej_other = t->rej_other;
    m.commands_rejected = t->commands_rejected + b->rejected;
    m.path_id = t->path_id;
    m.path_points = t->path_points;
    m.tuning_id = t->tuning_id;
    m.steer_disengage_reason = t->steer_disengage_reason;
    m.trac_disengage_reason = t->trac_disengage_reason;
    dbw_op_strlcpy(m.source, b->cfg.source ? b->cfg.source : "", sizeof m.source);
    dbw_op_strlcpy(m.vehicle, b->vehicle, sizeof m.vehicle);
    m.requests_not_for_vehicle = b->not_for_vehicle;
    dds_return_t rc = dds_write(b->w_telemetry, &m);
    return rc < 0 ? dbw_op_dds_status(rc) : DBW_OK;
}

dbw_status_t dbw_op_bridge_publish_task_stats(struct dbw_op_bridge *b,
                                              const struct dbw_op_task_stat *s, size_t n,
                                              dbw_time_ns stamp_ns)
{
    if (n > DBW_OP_TASKS_MAX)
        return DBW_E_RANGE;
    dbw_msgs_msg_dds__TaskStat_ tasks[DBW_OP_TASKS_MAX];
    memset(tasks, 0, sizeof tasks);
    for (size_t i = 0; i < n; i++) {
        dbw_op_strlcpy(tasks[i].name, s[i].name, sizeof tasks[i].name);
        tasks[i].period_us = s[i].period_us;
        tasks[i].exec_p50_us = s[i].exec_p50_us;
        tasks[i].exec_p99_us = s[i].exec_p99_us;
        tasks[i].exec_max_us = s[i].exec_max_us;
        tasks[i].resp_p50_us = s[i].resp_p50_us;
        tasks[i].resp_p99_us = s[i].resp_p99_us;
        tasks[i].resp_max_us = s[i].resp_max_us;
        tasks[i].overruns = s[i].overruns;
        tasks[i].misses = s[i].misses;
        tasks[i].releases = s[i].releases;
        tasks[i].rel_p99_us = s[i].rel_p99_us;
        tasks[i].rel_max_us = s[i].rel_max_us;
    }
    dbw_msgs_msg_dds__TaskStats_ m = {.stamp_ns = stamp_ns};
    m.tasks._buffer = tasks;
    m.tasks._length = (uint32_t)n;
    m.tasks._maximum = DBW_OP_TASKS_MAX;
    m.tasks._release = false;
    dds_return_t rc = dds_write(b->w_task_stats, &m);
    return rc < 0 ? dbw_op_dds_status(rc) : DBW_OK;
}

dbw_status_t dbw_op_bridge_publish_event(struct dbw_op_bridge *b, const struct dbw_op_event *e)
{
    dbw_msgs_msg_dds__Event_ m;
    memset(&m, 0, sizeof m);
    struct timespec ts;
    clock_gettime(CLOCK_REALTIME, &ts);
    m.stamp_ns = e->stamp_ns;
    m.wall_ns = (int64_t)ts.tv_sec * DBW_NS_PER_S + ts.tv_nsec;
    m.seq = ++b->event_seq;
    m.severity = e->severity;
    m.kind = e->kind;
    m.reason_code = (int32_t)e->reason_code;
    dbw_op_strlcpy(m.reason, e->reason, sizeof m.reason);
    dds_return_t rc = dds_write(b->w_event, &m);
    return rc < 0 ? dbw_op_dds_status(rc) : DBW_OK;
}

dbw_status_t dbw_op_bridge_publish_run_log(struct dbw_op_bridge *b, uint64_t run_id,
                                           const struct dbw_op_run_sample *s, size_t n)
{
    size_t chunks = n == 0 ? 1 : (n + DBW_OP_RUNLOG_CHUNK - 1) / DBW_OP_RUNLOG_CHUNK;
    if (chunks > RUNLOG_CHUNKS_MAX)
        return DBW_E_RANGE;
    dbw_msgs_msg_dds__RunLog_ *m = &b->runlog_sample;
    for (size_t c = 0; c < chunks; c++) {
        size_t off = c * DBW_OP_RUNLOG_CHUNK;
        size_t len = n - off < DBW_OP_RUNLOG_CHUNK ? n - off : DBW_OP_RUNLOG_CHUNK;
        if (n == 0)
            len = 0;
        m->run_id = run_id;
        m->chunk_index = (uint32_t)c;
        m->chunk_count = (uint32_t)chunks;
        m->total_samples = (uint32_t)n;
        m->samples._length = (uint32_t)len;
        for (size_t i = 0; i < len; i++) {
            const struct dbw_op_run_sample *p = &s[off + i];
            m->samples._buffer[i] = (dbw_msgs_msg_dds__RunSample_){
                p->t_ns,      p->x_m,           p->y_m,           p->theta_rad,
                p->speed_m_s, p->steer_cmd_rad, p->steer_act_rad, p->lateral_err_m};
        }
        dds_return_t rc = dds_write(b->w_run_log, m);
        if (rc < 0)
            return dbw_op_dds_status(rc);
    }
    return DBW_OK;
}

dbw_status_t dbw_op_bridge_publish_tuning_applied(struct dbw_op_bridge *b,
                                                  const struct dbw_op_tuning *t)
{
    dbw_msgs_msg_dds__Tuning_ m;
    tuning_to_msg(&m, t, b->vehicle);
    dds_return_t rc = dds_write(b->w_tuning_active, &m);
    return rc < 0 ? dbw_op_dds_status(rc) : DBW_OK;
}

uint32_t dbw_op_bridge_rejected_count(const struct dbw_op_bridge *b)
{
    return b->rejected;
}

uint32_t dbw_op_bridge_not_for_vehicle_count(const struct dbw_op_bridge *b)
{
    return b->not_for_vehicle;
}
