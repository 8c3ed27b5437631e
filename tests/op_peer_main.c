/* op_peer_main.c: dbw-op-peer, a TEST STAND-IN for dbw-gatewayd on the DDS
 * side, for hosts without SocketCAN (the operator tests run against the real
 * daemon inside hil/vm).
 *
 * It runs the real bridge (src/operator/dbw_op_bridge) with the real
 * validation, and behind it a tiny in-memory "vehicle": IDLE/RUNNING/ESTOP,
 * the accepted path and tuning stored, and FAKE telemetry (the pose walks
 * along the stored path at the set speed; steering and errors are made-up
 * numbers). Its telemetry says so in Telemetry_.source. Nothing here is the
 * daemon's behaviour; the HIL tests use it to exercise the DDS interface.
 *
 *   dbw-op-peer [--domain N] [--config URI] [--no-security | --sec-dir DIR
 *               [--identity NAME]] [--lost-console ignore|stop|estop]
 *               [--lease S] [--period-ms MS] [--vmax M_S] [--path-max N]
 *               [--vehicle NAME]   (topics rt/NAME/dbw/...; a fleet's stand-in)
 *
 * Runs until SIGINT/SIGTERM. */
#include <math.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#include "common/dbw_version.h"
#include "operator/dbw_op_bridge.h"

#define RUN_MAX 16384

struct peer {
    enum dbw_op_mode mode;
    struct dbw_op_waypoint path[DBW_OP_PATH_MAX_POINTS];
    size_t path_n;
    uint64_t path_id;
    struct dbw_op_tuning tuning; /* the full tuning in "the law" */
    bool tuning_dirty;           /* accepted, not yet "designed" (J2 stand-in) */
    double speed_set_m_s;
    double s_m; /* distance travelled along the path */
    uint32_t seq;
    uint64_t run_id;
    struct dbw_op_run_sample run[RUN_MAX];
    size_t run_n;
    bool run_log_pending;
    struct dbw_op_bridge *bridge;
    struct dbw_op_limits limits;
};

static volatile sig_atomic_t stop_flag;
static void on_signal(int sig)
{
    (void)sig;
    stop_flag = 1;
}

static dbw_time_ns now_ns(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (dbw_time_ns)ts.tv_sec * DBW_NS_PER_S + ts.tv_nsec;
}

static const char *mode_name(enum dbw_op_mode m)
{
    switch (m) {
    case DBW_OP_MODE_IDLE: return "IDLE";
    case DBW_OP_MODE_RUNNING: return "RUNNING";
    case DBW_OP_MODE_STOPPING: return "STOPPING";
    case DBW_OP_MODE_ESTOP: return "ESTOP";
    case DBW_OP_MODE_FAULT: return "FAULT";
    }
    return "?";
}

static void set_mode(struct peer *p, enum dbw_op_mode m, const char *why)
{
    if (p->mode == m)
        return;
    struct dbw_op_event ev = {.stamp_ns = now_ns(),
                              .severity =
                                  m == DBW_OP_MODE_ESTOP ? DBW_OP_SEV_WARNING : DBW_OP_SEV_INFO,
                              .kind = DBW_OP_EV_MODE};
    snprintf(ev.reason, sizeof ev.reason, "mode %s -> %s: %.200s", mode_name(p->mode), mode_name(m),
             why);
    p->mode = m;
    dbw_op_bridge_publish_event(p->bridge, &ev);
    fprintf(stderr, "dbw-op-peer: %s\n", ev.reason);
}

static void end_run(struct peer *p, enum dbw_op_mode m, const char *why)
{
    bool was_running = p->mode == DBW_OP_MODE_RUNNING;
    set_mode(p, m, why);
    if (was_running)
        p->run_log_pending = true; /* J5: sent once stopped */
}

static dbw_status_t on_command(void *user, const struct dbw_op_command *c, struct dbw_error *reason)
{
    struct peer *p = user;
    char why[96];
    snprintf(why, sizeof why, "%s command %llu from %.31s", dbw_op_cmd_name(c->kind),
             (unsigned long long)c->command_id, c->issuer);
    switch (c->kind) {
    case DBW_OP_CMD_START:
        if (p->mode == DBW_OP_MODE_RUNNING)
            return dbw_error_set(reason, DBW_E_STATE, "start: already running");
        if (p->mode == DBW_OP_MODE_ESTOP)
            return dbw_error_set(reason, DBW_E_STATE,
                                 "start: emergency stop latched (send stop to reset)");
        if (p->path_n < 2)
            return dbw_error_set(reason, DBW_E_STATE, "start: no path loaded");
        if (p->speed_set_m_s <= 0.0)
            return dbw_error_set(reason, DBW_E_STATE,
                                 "start: set speed is 0 m/s (send speed V first)");
        p->s_m = 0.0;
        p->run_n = 0;
        p->run_id++;
        set_mode(p, DBW_OP_MODE_RUNNING, why);
        return DBW_OK;
    case DBW_OP_CMD_STOP: end_run(p, DBW_OP_MODE_IDLE, why); return DBW_OK;
    case DBW_OP_CMD_ESTOP: end_run(p, DBW_OP_MODE_ESTOP, why); return DBW_OK;
    case DBW_OP_CMD_SET_SPEED: p->speed_set_m_s = c->value; return DBW_OK;
    }
    return dbw_error_set(reason, DBW_E_INTERNAL, "command kind %u passed validation",
                         (unsigned)c->kind);
}

static dbw_status_t on_path(void *user, const struct dbw_op_path *path, struct dbw_error *reason)
{
    struct peer *p = user;
    if (p->mode != DBW_OP_MODE_IDLE)
        return dbw_error_set(reason, DBW_E_STATE, "path: only accepted while stopped (mode %s)",
                             mode_name(p->mode));
    memcpy(p->path, path->points, path->n * sizeof path->points[0]);
    p->path_n = path->n;
    p->path_id = path->command_id;
    return DBW_OK;
}

static dbw_status_t on_tuning(void *user, const struct dbw_op_tuning *t, struct dbw_error *reason)
{
    struct peer *p = user;
    struct dbw_op_tuning merged;
    dbw_status_t s = dbw_op_tuning_merge(&p->tuning, t, &merged, reason);
    if (s != DBW_OK)
        return s;
    p->tuning = merged;
    p->tuning_dirty = true; /* "J2" applies it on the next period */
    return DBW_OK;
}

static void on_console_lost(void *user, enum dbw_op_lost_policy policy, unsigned lost, int alive)
{
    struct peer *p = user;
    fprintf(stderr, "dbw-op-peer: %u console(s) lost, %d alive, policy %s\n", lost, alive,
            dbw_op_lost_policy_name(policy));
    if (p->mode != DBW_OP_MODE_RUNNING)
        return;
    if (policy == DBW_OP_LOST_STOP)
        end_run(p, DBW_OP_MODE_IDLE, "console lost (policy stop)");
    else if (policy == DBW_OP_LOST_ESTOP)
        end_run(p, DBW_OP_MODE_ESTOP, "console lost (policy estop)");
}

/* Fake motion: walk s along the polyline; pose = point at s. */
static void fake_step(struct peer *p, double dt, struct dbw_op_telemetry *t)
{
    double speed = p->mode == DBW_OP_MODE_RUNNING ? p->speed_set_m_s : 0.0;
    p->s_m += speed * dt;
    double s = p->s_m;
    double x = 0, y = 0, th = 0;
    if (p->path_n >= 2) {
        size_t i = 0;
        for (; i + 1 < p->path_n; i++) {
            double seg =
                hypot(p->path[i + 1].x_m - p->path[i].x_m, p->path[i + 1].y_m - p->path[i].y_m);
            if (s <= seg || i + 2 == p->path_n) {
                double f = seg > 0 ? fmin(s / seg, 1.0) : 0.0;
                x = p->path[i].x_m + f * (p->path[i + 1].x_m - p->path[i].x_m);
                y = p->path[i].y_m + f * (p->path[i + 1].y_m - p->path[i].y_m);
                th =
                    atan2(p->path[i + 1].y_m - p->path[i].y_m, p->path[i + 1].x_m - p->path[i].x_m);
                if (f >= 1.0 && i + 2 == p->path_n && p->mode == DBW_OP_MODE_RUNNING)
                    end_run(p, DBW_OP_MODE_IDLE, "end of path reached");
                break;
            }
            s -= seg;
        }
    }
    memset(t, 0, sizeof *t);
    t->stamp_ns = now_ns();
    t->seq = ++p->seq;
    t->mode = (uint8_t)p->mode;
    t->x_m = x;
    t->y_m = y;
    t->theta_rad = th;
    t->speed_m_s = speed;
    t->speed_set_m_s = p->speed_set_m_s;
    /* made-up numbers, a function of the tuning so a change is visible */
    t->steer_cmd_rad =
        speed > 0 ? 0.05 * sin(1e-9 * (double)t->stamp_ns) / (1.0 + 0.01 * p->tuning.r) : 0.0;
    t->steer_act_rad = 0.9 * t->steer_cmd_rad;
    t->lateral_err_m = speed > 0 ? 0.02 / (1.0 + 0.01 * p->tuning.r) : 0.0;
    t->heading_err_rad = 0.5 * t->lateral_err_m;
    t->sensor_health = DBW_OP_HEALTH_GPS | DBW_OP_HEALTH_COMPASS | DBW_OP_HEALTH_WHEEL_SPEED |
                       DBW_OP_HEALTH_CRASH_SENSOR | DBW_OP_HEALTH_STEER_DRIVE |
                       DBW_OP_HEALTH_THROTTLE | DBW_OP_HEALTH_BRAKE;
    t->path_id = p->path_id;
    t->path_points = (uint32_t)p->path_n;
    t->tuning_id = p->tuning.command_id;
    if (p->mode == DBW_OP_MODE_RUNNING && p->run_n < RUN_MAX)
        p->run[p->run_n++] = (struct dbw_op_run_sample){
            t->stamp_ns, x, y, th, speed, t->steer_cmd_rad, t->steer_act_rad, t->lateral_err_m};
}

static void usage(void)
{
    fprintf(stderr,
            "usage: dbw-op-peer [--domain N] [--config URI] [--no-security | --sec-dir DIR "
            "[--identity NAME]] [--lost-console ignore|stop|estop] [--lease S] [--period-ms MS] "
            "[--vmax M_S] [--path-max N] [--vehicle NAME]\n");
}

int main(int argc, char **argv)
{
    if (dbw_version_arg(argc, argv, "dbw-op-peer"))
        return 0;
    static struct peer p;
    struct dbw_op_bridge_config cfg;
    dbw_op_bridge_config_default(&cfg);
    cfg.source = "dbw-op-peer (FAKE vehicle, test stand-in)";
    const char *sec_dir = NULL, *identity = "vehicle";
    long period_ms = 100;
    for (int i = 1; i < argc; i++) {
        const char *a = argv[i];
        const char *v = i + 1 < argc ? argv[i + 1] : NULL;
        struct dbw_error e;
        if (!strcmp(a, "--no-security")) {
            cfg.security = false;
            continue;
        }
        if (!v) {
            usage();
            return 2;
        }
        i++;
        if (!strcmp(a, "--domain"))
            cfg.domain_id = (uint32_t)strtoul(v, NULL, 10);
        else if (!strcmp(a, "--config"))
            cfg.dds_config = v;
        else if (!strcmp(a, "--sec-dir"))
            sec_dir = v;
        else if (!strcmp(a, "--identity"))
            identity = v;
        else if (!strcmp(a, "--vehicle")) {
            if (dbw_op_validate_vehicle_name(v, &e) != DBW_OK) {
                fprintf(stderr, "dbw-op-peer: --vehicle: %s\n", e.msg);
                return 2;
            }
            cfg.vehicle = v;
        } else if (!strcmp(a, "--lease")) /* telemetry deadline = lease */
            cfg.liveliness_lease_s = cfg.telemetry_deadline_s = strtod(v, NULL);
        else if (!strcmp(a, "--period-ms"))
            period_ms = strtol(v, NULL, 10);
        else if (!strcmp(a, "--vmax"))
            cfg.limits.speed_max_m_s = strtod(v, NULL);
        else if (!strcmp(a, "--path-max"))
            cfg.limits.path_max_points = (size_t)strtoul(v, NULL, 10);
        else if (!strcmp(a, "--lost-console")) {
            if (dbw_op_lost_policy_parse(v, &cfg.lost_console, &e) != DBW_OK) {
                fprintf(stderr, "dbw-op-peer: %s\n", e.msg);
                return 2;
            }
        } else {
            usage();
            return 2;
        }
    }
    if (period_ms < 10 || period_ms > 1000) {
        fprintf(stderr, "dbw-op-peer: --period-ms %ld outside [10, 1000]\n", period_ms);
        return 2;
    }
    static char f[6][4096];
    if (cfg.security) {
        if (!sec_dir) {
            fprintf(
                stderr,
                "dbw-op-peer: security is on: give --sec-dir DIR (from hil/security/make-pki.sh) "
                "or --no-security\n");
            return 2;
        }
        snprintf(f[0], sizeof f[0], "%s/ca.pem", sec_dir);
        snprintf(f[1], sizeof f[1], "%s/%s/cert.pem", sec_dir, identity);
        snprintf(f[2], sizeof f[2], "%s/%s/key.pem", sec_dir, identity);
        snprintf(f[3], sizeof f[3], "%s/ca.pem", sec_dir);
        snprintf(f[4], sizeof f[4], "%s/governance.p7s", sec_dir);
        snprintf(f[5], sizeof f[5], "%s/%s/permissions.p7s", sec_dir, identity);
        cfg.identity_ca = f[0];
        cfg.identity_cert = f[1];
        cfg.private_key = f[2];
        cfg.permissions_ca = f[3];
        cfg.governance = f[4];
        cfg.permissions = f[5];
    }
    dbw_op_tuning_defaults(&p.tuning);
    p.limits = cfg.limits;
    cfg.user = &p;
    cfg.on_command = on_command;
    cfg.on_path = on_path;
    cfg.on_tuning = on_tuning;
    cfg.on_console_lost = on_console_lost;
    struct dbw_error err = {0};
    if (dbw_op_bridge_create(&cfg, &p.bridge, &err) != DBW_OK) {
        fprintf(stderr, "dbw-op-peer: %s: %s\n", dbw_status_name(err.status), err.msg);
        return err.status == DBW_E_PERM ? 6 : 1;
    }
    signal(SIGINT, on_signal);
    signal(SIGTERM, on_signal);
    dbw_op_bridge_publish_tuning_applied(p.bridge, &p.tuning);
    fprintf(stderr,
            "dbw-op-peer: up on domain %u, vehicle %s, security %s, lost-console policy %s (FAKE "
            "vehicle)\n",
            (unsigned)cfg.domain_id, cfg.vehicle && *cfg.vehicle ? cfg.vehicle : "(none)",
            cfg.security ? "on" : "OFF", dbw_op_lost_policy_name(cfg.lost_console));
    dbw_time_ns last = now_ns();
    unsigned tick = 0;
    while (!stop_flag) {
        struct timespec ts = {.tv_sec = 0, .tv_nsec = period_ms * DBW_NS_PER_MS};
        nanosleep(&ts, NULL);
        struct dbw_op_poll_result r;
        dbw_op_bridge_poll(p.bridge, 16, &r);
        if (p.tuning_dirty) { /* J2 stand-in: the "law" uses it from now on */
            p.tuning_dirty = false;
            dbw_op_bridge_publish_tuning_applied(p.bridge, &p.tuning);
        }
        dbw_time_ns now = now_ns();
        struct dbw_op_telemetry t;
        fake_step(&p, 1e-9 * (double)(now - last), &t);
        last = now;
        dbw_op_bridge_publish_telemetry(p.bridge, &t);
        if (p.run_log_pending && p.mode != DBW_OP_MODE_RUNNING) {
            p.run_log_pending = false;
            dbw_status_t s = dbw_op_bridge_publish_run_log(p.bridge, p.run_id, p.run, p.run_n);
            fprintf(stderr, "dbw-op-peer: run log %llu (%zu samples) published: %s\n",
                    (unsigned long long)p.run_id, p.run_n, dbw_status_name(s));
        }
        if (++tick % 10 == 0) {
            struct dbw_op_task_stat st[2] = {
                {.name = "peer_loop", .period_us = (uint32_t)(period_ms * 1000), .releases = tick},
                {.name = "fake_tau1",
                 .period_us = 50000,
                 .releases = tick * 2,
                 .rel_p99_us = 120,
                 .rel_max_us = 450}};
            dbw_op_bridge_publish_task_stats(p.bridge, st, 2, now);
        }
    }
    dbw_op_bridge_destroy(p.bridge);
    return 0;
}
