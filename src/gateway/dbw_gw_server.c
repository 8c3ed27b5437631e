/* dbw_gw_server.c: the aperiodic server's jobs: J2 law redesign, J3 path
 * reload (and the path file read it shares with start-up), J5 run log, J6
 * start, J7 stop (see dbw_gw.h). */
#include "gateway/dbw_gw_internal.h"

#include <errno.h>
#include <fcntl.h>
#include <stdarg.h>
#include <stdio.h>
#include <unistd.h>

/* ---- aperiodic jobs ------------------------------------------------------------------ */
/* Read the path file into J3's buffers and rebuild p from it (start-up and
 * J3: no allocation). A refusal leaves p as it was. */
dbw_status_t dbw_gw_load_path(struct dbw_gw *g, const char *file, struct ctl_path *p, size_t *npts,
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

void dbw_gw_j2_body(void *ctx, const struct dbw_sched_activation *a)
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
            dbw_gw_logq(&g->log_srv, 3, "J2: tuning %llu not applied, the law stays: %s",
                        (unsigned long long)t.command_id, e.msg);
            return;
        }
        struct ctl_lgpc_config keep = g->law.cfg;
        g->law.cfg.q_y = t.q_y;
        g->law.cfg.q_theta = t.q_theta;
        g->law.cfg.r = t.r;
        if (dbw_gw_law_redesign(&g->law, v, &e) != DBW_OK) {
            g->law.cfg = keep;
            dbw_gw_logq(&g->log_srv, 3, "J2: tuning %llu not applied, the law stays: %s",
                        (unsigned long long)t.command_id, e.msg);
            return;
        }
        atomic_store(&g->tuning_id, t.command_id);
        (void)dbw_mbox_latest_write(&g->mb_applied, &t, dbw_sched_now());
        dbw_gw_logq(&g->log_srv, 5,
                    "J2: tuning %llu applied in law %llu (q_y %g, q_theta %g, r %g) for %.3f m/s; "
                    "lookahead "
                    "clamp(%g + %g |e|, %g, %g) m from tau1's next period",
                    (unsigned long long)t.command_id, (unsigned long long)g->law.version, t.q_y,
                    t.q_theta, t.r, v, la.ld0_m, la.k_lat, la.ld_min_m, la.ld_max_m);
        return;
    }
    if (dbw_gw_law_redesign(&g->law, v, &e) != DBW_OK)
        dbw_gw_logq(&g->log_srv, 4, "J2: redesign for %.3f m/s failed: %s", v, e.msg);
    else if (g->law.designs <= 3 || g->law.designs % 50 == 0)
        dbw_gw_logq(&g->log_srv, 7, "J2: law %llu designed for %.3f m/s",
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
        dbw_gw_logq(&g->log_srv, 3,
                    "J3: no spare path object (a broken invariant), nothing changed");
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
            dbw_gw_logq(&g->log_srv, 3, "J3: operator path %llu refused, the old one stays: %s",
                        (unsigned long long)op->command_id, e0.msg);
            return;
        }
        j3_hand_over(g, p);
        atomic_store(&g->op_path_points, op->n);
        atomic_store(&g->path_id, op->command_id);
        atomic_store(&g->have_path, 1);
        dbw_gw_logq(&g->log_srv, 5,
                    "J3: operator path %llu: %u points, %.2f m (installed by tau1 while stopped)",
                    (unsigned long long)op->command_id, op->n, ctl_path_length_m(p));
        return;
    }
    if (!g->cfg.path_file[0]) {
        dbw_gw_logq(&g->log_srv, 4, "J3: no [path] file configured, nothing to reload");
        return;
    }
    size_t n = 0;
    struct dbw_error e;
    if (dbw_gw_load_path(g, g->path_path, p, &n, &e) != DBW_OK) {
        dbw_gw_logq(&g->log_srv, 3, "J3: path refused, the old one stays: %s", e.msg);
        return;
    }
    j3_hand_over(g, p);
    dbw_gw_logq(&g->log_srv, 5, "J3: path %s: %zu points, %.2f m (installed by tau1 while stopped)",
                g->path_path, n, ctl_path_length_m(p));
}

void dbw_gw_j3_body(void *ctx, const struct dbw_sched_activation *a)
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

void dbw_gw_write_run_log(struct dbw_gw *g, struct dbw_mbox_fifo *q)
{
    if (!g->cfg.run_log[0])
        return;
    char path[2 * DBW_GW_FILE_MAX];
    snprintf(path, sizeof path, "%s", g->cfg.run_log);
    struct run_log_out o = {.fd = open(path, O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644),
                            .cap = sizeof g->j5_buf,
                            .buf = g->j5_buf};
    if (o.fd < 0) {
        dbw_gw_logq(q, 3, "J5: run log %s: %s", path, strerror(errno));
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
    dbw_gw_logq(q, bad ? 3 : 6, "J5: run log %s: %llu samples%s", path,
                (unsigned long long)(n - first), bad ? " (write error)" : "");
}

void dbw_gw_j5_body(void *ctx, const struct dbw_sched_activation *a)
{
    (void)a;
    struct dbw_gw *g = ctx;
    dbw_gw_write_run_log(g, &g->log_srv);
}

void dbw_gw_j6_body(void *ctx, const struct dbw_sched_activation *a)
{
    (void)a;
    struct dbw_gw *g = ctx;
    int ev = EV_START;
    if (dbw_mbox_fifo_push(&g->ev, &ev) != DBW_OK)
        dbw_gw_logq(&g->log_srv, 4, "J6: start dropped (event queue full)");
}

void dbw_gw_j7_body(void *ctx, const struct dbw_sched_activation *a)
{
    (void)a;
    struct dbw_gw *g = ctx;
    int ev = EV_STOP;
    if (dbw_mbox_fifo_push(&g->ev, &ev) != DBW_OK)
        dbw_gw_logq(&g->log_srv, 4, "J7: stop dropped (event queue full)");
}
