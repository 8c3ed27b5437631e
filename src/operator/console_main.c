/* console_main.c: dbw-console, the operator's command line over DDS.
 *
 *   dbw-console [OPTIONS] COMMAND [ARGS]
 *     status | tasks | watch | start | stop | estop | speed V | path load FILE.csv |
 *     path show | tune KEY=VALUE... | log fetch OUT.csv | events | fleet | session
 *
 * session: one participant for many verbs, read from standard input one per
 * line ("[--vehicle NAME] [--request-vehicle NAME] [--timeout S] VERB ARGS",
 * words split at blanks, no quoting, '#' starts a comment line); each line's
 * output ends with "session: line N exit RC" on stdout. Its security
 * handshakes happen once, not per verb (in the TCG VM 10 to 20 s per
 * vehicle). Each verb's endpoints are deleted after it, as a one-shot
 * console's are at its exit; between lines it asserts its liveliness and
 * follows discovery. fleet, watch, session and --follow are not session verbs.
 *
 * Vehicles: on a fleet's domain each vehicle's topics are rt/NAME/dbw/...
 * (its [dds] vehicle); every verb but fleet talks to one: --vehicle NAME, or
 * the only vehicle found (two or more without --vehicle, or a NAME not among
 * those found: exit 2 naming the known ones).
 *
 * Exit status (also in `dbw-console --help`):
 *   0 done (accepted; for tune: accepted and applied)
 *   1 local input error (CSV file:line, KEY=VALUE syntax, output file)
 *   2 usage (also a --lease shorter than the vehicle's: both values named)
 *   3 refused by the vehicle: the message is the CommandAck's reason
 *   4 no vehicle / no answer within --timeout
 *   5 vehicle lost: its liveliness lease expired or telemetry missed its deadline
 *   6 refused by DDS Security (this identity may not do that, or bad credentials)
 *   7 other DDS failure */
#include <errno.h>
#include <inttypes.h>
#include <poll.h>
#include <sys/resource.h>
#include <math.h>
#include <signal.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#include "common/dbw_time.h"
#include "config/dbw_cfg_path.h"
#include "common/dbw_version.h"
#include "operator/dbw_op_dds.h"
#include "operator/dbw_op_validate.h"

enum {
    EX_DONE = 0,
    EX_INPUT = 1,
    EX_USAGEX = 2,
    EX_REFUSED = 3,
    EX_NO_VEHICLE = 4,
    EX_LOST = 5,
    EX_SECURITY = 6,
    EX_DDS = 7,
};

#define FLEET_MAX 128 /* vehicles a console tracks */
#define PUB_MAX 4096  /* telemetry publications tracked (one per vehicle, and history) */

/* What discovery (DCPSPublication) says about the vehicles on the domain: one
 * entry per vehicle whose telemetry writer is (or was) seen. */
struct vehicle_seen {
    char name[DBW_OP_VEHICLE_LEN];
    int writers;   /* telemetry writers alive now */
    double seen_s; /* when first seen (console's monotonic clock) */
};

struct console {
    struct dbw_op_dds_config dds;
    const char *vehicle_opt;              /* --vehicle (NULL: the only one found) */
    char vehicle[DBW_OP_VEHICLE_LEN];     /* the vehicle talked to */
    char req_vehicle[DBW_OP_VEHICLE_LEN]; /* named in requests (--request-vehicle; tests) */
    bool req_vehicle_set;
    bool commanding;    /* the verb commands (start, stop, estop, speed, path load, tune) */
    dds_entity_t r_pub; /* DCPSPublication: the vehicles on the domain */
    struct vehicle_seen seen[FLEET_MAX];
    int n_seen;
    struct {
        dds_instance_handle_t ih;
        int idx;
    } pubs[PUB_MAX];
    int n_pubs;
    /* the remote participants (DCPSParticipant), and whether discovery has
     * shown an endpoint of each (a secure one: its handshake is done) */
    dds_entity_t r_part, r_sub;
    dds_guid_t self;
    struct {
        dds_instance_handle_t ih;
        dds_guid_t key;
        bool alive, resolved;
    } parts[PUB_MAX];
    int n_parts;
    double changed_s; /* last time a participant or vehicle came or went */
    double start_s;
    double joined_s; /* when this participant joined (rejoin_if_refused) */
    int rejoins;
    double interval_s; /* fleet: table period */
    bool stats;        /* fleet: print discovery, latency and CPU at the end */
    double timeout_s;
    long count;  /* watch: stop after N samples (0: until ^C) */
    bool follow; /* events: keep printing */
    char issuer[DBW_OP_ISSUER_LEN];
    const char *identity;
    dds_entity_t pp;
    dds_entity_t r_tel;
    struct dbw_op_liveness veh; /* liveliness of the vehicle's telemetry writer */
    dbw_msgs_msg_dds__Telemetry_ tel;
    bool have_tel;
    /* the endpoints one verb made (make_writer, make_reader, open_session,
     * cmd_status): a session deletes them after the verb. A verb makes at
     * most 4 (tune: the telemetry reader, its writer and two readers), so the
     * 16 places never fill (remember would then leave one to the participant) */
    dds_entity_t made[16];
    int n_made;
};

static volatile sig_atomic_t interrupted;
static void on_sigint(int s)
{
    (void)s;
    interrupted = 1;
}

static double now_s(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static void nap_ms(long ms)
{
    struct timespec ts = {.tv_sec = ms / 1000, .tv_nsec = (ms % 1000) * DBW_NS_PER_MS};
    nanosleep(&ts, NULL);
}

static int fail(int code, const char *fmt, ...) __attribute__((format(printf, 2, 3)));
static int fail(int code, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    fprintf(stderr, "dbw-console: ");
    vfprintf(stderr, fmt, ap);
    fprintf(stderr, "\n");
    va_end(ap);
    return code;
}

static int dds_fail(const struct dbw_error *e)
{
    return fail(e->status == DBW_E_PERM ? EX_SECURITY : EX_DDS, "%s: %s",
                dbw_status_name(e->status), e->msg);
}

/* Keep endpoint e of this verb for end_verb (a session's clean-up); e < 0
 * passes through. */
static dds_entity_t remember(struct console *c, dds_entity_t e)
{
    if (e > 0 && c->n_made < (int)(sizeof c->made / sizeof c->made[0]))
        c->made[c->n_made++] = e;
    return e;
}

static const char *mode_name(unsigned m)
{
    static const char *const n[] = {"IDLE", "RUNNING", "STOPPING", "ESTOP", "FAULT"};
    return m < 5 ? n[m] : "?";
}

/* Take every pending telemetry sample, keep the last. */
static void pump_telemetry(struct console *c)
{
    dbw_msgs_msg_dds__Telemetry_ m;
    void *ptr = &m;
    dds_sample_info_t si;
    while (dds_take(c->r_tel, &ptr, &si, 1, 1) > 0)
        if (si.valid_data) {
            c->tel = m;
            c->have_tel = true;
        }
}

/* The vehicle is lost if its lease expired, or its telemetry (once seen)
 * missed the deadline. Returns EX_LOST with a message, or 0. */
static int check_lost(struct console *c)
{
    uint32_t lost = atomic_load(&c->veh.lost);
    uint32_t dl = atomic_load(&c->veh.deadline_missed);
    if (lost > 0)
        return fail(EX_LOST,
                    "vehicle lost: liveliness lease (%.2f s) of its writer expired (vehicle %s)",
                    c->dds.liveliness_lease_s, "dead, hung or cut off");
    if (dl > 0 && c->have_tel)
        return fail(EX_LOST, "vehicle lost: telemetry missed its %.2f s deadline",
                    c->dds.deadline_s);
    return 0;
}

/* One 20 ms step of every wait loop: assert our liveliness, take telemetry,
 * check for a lost vehicle. */
static int step(struct console *c)
{
    nap_ms(20);
    dds_assert_liveliness(c->pp);
    pump_telemetry(c);
    if (interrupted)
        return fail(EX_NO_VEHICLE, "interrupted");
    return check_lost(c);
}

/* Take what discovery learnt since the last call: vehicles whose telemetry
 * writer appeared (rt/NAME/dbw/telemetry, or rt/dbw/telemetry: the unnamed
 * one) or went away. */
static void pump_participants(struct console *c)
{
    void *buf[64] = {NULL};
    dds_sample_info_t si[64];
    int n;
    while ((n = dds_take(c->r_part, buf, si, 64, 64)) > 0) {
        for (int i = 0; i < n; i++) {
            const dds_builtintopic_participant_t *p = buf[i];
            int k = 0;
            while (k < c->n_parts && c->parts[k].ih != si[i].instance_handle)
                k++;
            if (si[i].valid_data && si[i].instance_state == DDS_IST_ALIVE) {
                if (k < c->n_parts || c->n_parts >= PUB_MAX ||
                    !memcmp(&p->key, &c->self, sizeof c->self))
                    continue; /* known, too many, or this console */
                c->parts[k].ih = si[i].instance_handle;
                c->parts[k].key = p->key;
                c->parts[k].alive = true;
                c->parts[k].resolved = false;
                c->n_parts++;
                c->changed_s = now_s();
            } else if (si[i].instance_state != DDS_IST_ALIVE && k < c->n_parts) {
                c->parts[k].alive = false;
                c->changed_s = now_s();
            }
        }
        dds_return_loan(c->r_part, buf, n);
    }
}

/* The remote participant of key has shown an endpoint: its handshake is done. */
static void mark_resolved(struct console *c, const dds_guid_t *key)
{
    for (int k = 0; k < c->n_parts; k++)
        if (!memcmp(&c->parts[k].key, key, sizeof *key))
            c->parts[k].resolved = true;
}

/* A participant with a reader is resolved too (a console that only reads). */
static void pump_subscriptions(struct console *c)
{
    void *buf[64] = {NULL};
    dds_sample_info_t si[64];
    int n;
    while ((n = dds_take(c->r_sub, buf, si, 64, 64)) > 0) {
        for (int i = 0; i < n; i++) {
            const dds_builtintopic_endpoint_t *ep = buf[i];
            if (si[i].valid_data)
                mark_resolved(c, &ep->participant_key);
        }
        dds_return_loan(c->r_sub, buf, n);
    }
}

/* Every remote participant known has shown an endpoint (none is still in
 * its security handshake, which in the TCG VM takes seconds per vehicle). */
static bool participants_resolved(const struct console *c)
{
    for (int k = 0; k < c->n_parts; k++)
        if (c->parts[k].alive && !c->parts[k].resolved)
            return false;
    return true;
}

static void pump_discovery(struct console *c)
{
    void *buf[64] = {NULL};
    dds_sample_info_t si[64];
    int n;
    pump_participants(c);
    pump_subscriptions(c);
    while ((n = dds_take(c->r_pub, buf, si, 64, 64)) > 0) {
        for (int i = 0; i < n; i++) {
            const dds_builtintopic_endpoint_t *ep = buf[i];
            if (si[i].valid_data)
                mark_resolved(c, &ep->participant_key);
            int k = 0;
            while (k < c->n_pubs && c->pubs[k].ih != si[i].instance_handle)
                k++;
            if (si[i].valid_data && si[i].instance_state == DDS_IST_ALIVE) {
                char name[DBW_OP_VEHICLE_LEN];
                if (k < c->n_pubs || !ep->topic_name ||
                    !dbw_op_dds_topic_vehicle(ep->topic_name, DBW_OP_T_TELEMETRY, name) ||
                    c->n_pubs >= PUB_MAX)
                    continue; /* known, not a vehicle's telemetry, or too many */
                int v = 0;
                while (v < c->n_seen && strcmp(c->seen[v].name, name) != 0)
                    v++;
                if (v == c->n_seen) {
                    if (c->n_seen >= FLEET_MAX)
                        continue;
                    dbw_op_strlcpy(c->seen[v].name, name, sizeof c->seen[v].name);
                    c->seen[v].writers = 0;
                    c->seen[v].seen_s = now_s();
                    c->n_seen++;
                }
                c->seen[v].writers++;
                c->changed_s = now_s();
                c->pubs[c->n_pubs].ih = si[i].instance_handle;
                c->pubs[c->n_pubs].idx = v;
                c->n_pubs++;
            } else if (si[i].instance_state != DDS_IST_ALIVE && k < c->n_pubs &&
                       c->pubs[k].idx >= 0) {
                c->seen[c->pubs[k].idx].writers--;
                c->changed_s = now_s();
                c->pubs[k].idx = -1; /* gone (the entry stays: its handle is not reused) */
            }
        }
        dds_return_loan(c->r_pub, buf, n);
    }
}

static const char *shown_name(const char *v)
{
    return v[0] ? v : "(unnamed: rt/dbw)";
}

/* "a, b, c": the vehicles alive now. */
static void known_list(const struct console *c, char *out, size_t cap)
{
    size_t len = 0;
    out[0] = 0;
    for (int v = 0; v < c->n_seen; v++)
        if (c->seen[v].writers > 0 && len < cap) {
            int w = snprintf(out + len, cap - len, "%s%s", len ? ", " : "",
                             shown_name(c->seen[v].name));
            len += w > 0 ? (size_t)w : 0;
        }
    if (!out[0])
        snprintf(out, cap, "none");
}

static int rejoin_if_refused(struct console *c);

/* Choose the vehicle of this session: --vehicle NAME once discovery shows
 * it, or the only one found (to command a named one, --vehicle is required:
 * discovery cannot prove that no other vehicle is about to appear). "Found" waits until discovery
 * has settled: every remote participant known has shown its endpoints (no security handshake still
 * running) and nothing came or went for 1 s; one console on a fleet must not guess. An unknown NAME
 * is named at --timeout with the vehicles known. */
static int resolve_vehicle(struct console *c)
{
    const double quiet_s = 1.0;
    double t_end = now_s() + c->timeout_s;
    char list[1024];
    for (;;) {
        pump_discovery(c);
        int alive = 0, match = -1;
        for (int v = 0; v < c->n_seen; v++)
            if (c->seen[v].writers > 0) {
                alive++;
                if (c->vehicle_opt && !strcmp(c->seen[v].name, c->vehicle_opt))
                    match = v;
            }
        if (match >= 0) {
            dbw_op_strlcpy(c->vehicle, c->seen[match].name, sizeof c->vehicle);
            return 0;
        }
        bool settled = alive > 0 && participants_resolved(c) && now_s() > c->changed_s + quiet_s;
        bool late = now_s() > t_end;
        if (!c->vehicle_opt && alive == 1 && (settled || late)) {
            for (int v = 0; v < c->n_seen; v++)
                if (c->seen[v].writers > 0)
                    dbw_op_strlcpy(c->vehicle, c->seen[v].name, sizeof c->vehicle);
            /* a named vehicle is one of a fleet, whose other vehicles may not
             * be discovered yet: a command never goes to a vehicle it guessed */
            if (c->vehicle[0] && c->commanding)
                return fail(EX_USAGEX,
                            "vehicle '%s' is one of a fleet (its topics are named): give "
                            "--vehicle %s to command it (vehicles found so far: %s)",
                            c->vehicle, c->vehicle, c->vehicle);
            return 0;
        }
        if (!c->vehicle_opt && alive > 1 && (settled || late)) {
            known_list(c, list, sizeof list);
            return fail(EX_USAGEX, "%d vehicles on domain %u: give --vehicle NAME (known: %s)",
                        alive, (unsigned)c->dds.domain_id, list);
        }
        /* an unknown NAME only at --timeout: a vehicle whose discovery message
         * Cyclone refused (its start-up race) is not known yet when the others
         * have settled */
        if (c->vehicle_opt && alive > 0 && late) {
            known_list(c, list, sizeof list);
            return fail(EX_USAGEX, "no vehicle '%s' on domain %u (known: %s)", c->vehicle_opt,
                        (unsigned)c->dds.domain_id, list);
        }
        if (late) {
            if (c->vehicle_opt)
                return fail(EX_NO_VEHICLE,
                            "no vehicle '%s' on domain %u within %.1f s (no vehicle found: not "
                            "running, another domain, or not authenticated by DDS Security)",
                            c->vehicle_opt, (unsigned)c->dds.domain_id, c->timeout_s);
            return fail(EX_NO_VEHICLE,
                        "no vehicle on domain %u within %.1f s (not running, another domain, or "
                        "not authenticated by DDS Security)",
                        (unsigned)c->dds.domain_id, c->timeout_s);
        }
        int rj = rejoin_if_refused(c);
        if (rj < 0)
            return -rj;
        nap_ms(20);
        dds_assert_liveliness(c->pp);
        if (interrupted)
            return fail(EX_NO_VEHICLE, "interrupted");
    }
}

/* Cyclone's log, counted: "Remote secure participant ... not allowed"
 * (Cyclone 0.10 refuses a remote secure participant whose discovery message
 * arrives while this participant's own security set-up is not done, and then
 * may not take that participant's later discovery messages either: seen in
 * the TCG VM with three vehicles, no vehicle found in 120 s). Counted and not
 * printed (rejoin_if_refused says what it does about them); every other
 * message goes to stderr as Cyclone's default sink does. Called on Cyclone's
 * threads: an atomic and stderr only. */
static _Atomic unsigned refused_participants;
static void log_sink(void *user, const dds_log_data_t *d)
{
    (void)user;
    if (d->message && strstr(d->message, "Remote secure participant") &&
        strstr(d->message, "not allowed")) {
        atomic_fetch_add(&refused_participants, 1);
        return;
    }
    if (d->message)
        fwrite(d->message, 1, d->size, stderr);
}

/* Join the domain and start discovery (every verb). */
static int open_domain(struct console *c)
{
    struct dbw_error e = {0};
    atomic_store(&refused_participants, 0);
    c->joined_s = now_s();
    c->n_seen = 0;
    c->n_pubs = 0;
    if (dbw_op_dds_open(&c->dds, &c->pp, &e) != DBW_OK)
        return dds_fail(&e);
    c->n_parts = 0;
    c->changed_s = now_s();
    dds_get_guid(c->pp, &c->self);
    c->r_pub = dds_create_reader(c->pp, DDS_BUILTIN_TOPIC_DCPSPUBLICATION, NULL, NULL);
    c->r_part = dds_create_reader(c->pp, DDS_BUILTIN_TOPIC_DCPSPARTICIPANT, NULL, NULL);
    c->r_sub = dds_create_reader(c->pp, DDS_BUILTIN_TOPIC_DCPSSUBSCRIPTION, NULL, NULL);
    if (c->r_pub < 0 || c->r_part < 0 || c->r_sub < 0)
        return fail(EX_DDS, "DDS: discovery readers: %s",
                    dds_strretcode(c->r_pub < 0    ? c->r_pub
                                   : c->r_part < 0 ? c->r_part
                                                   : c->r_sub));
    return 0;
}

/* Choose the vehicle and read its telemetry (every verb but fleet). */
static int open_session(struct console *c)
{
    struct dbw_error e = {0};
    int rc = resolve_vehicle(c);
    if (rc)
        return rc;
    c->dds.vehicle = c->vehicle;
    if (!c->req_vehicle_set)
        dbw_op_strlcpy(c->req_vehicle, c->vehicle, sizeof c->req_vehicle);
    /* the reader keeps a copy of the listener (Cyclone copies it on create):
     * ours is deleted here (LeakSanitizer found the 216-byte object) */
    dds_listener_t *l = dbw_op_dds_liveness_listener(&c->veh);
    c->r_tel = remember(c, dbw_op_dds_reader(c->pp, DBW_OP_T_TELEMETRY, &c->dds, l, &e));
    dds_delete_listener(l);
    if (c->r_tel < 0)
        return dds_fail(&e);
    return 0;
}

static void close_session(struct console *c)
{
    if (c->pp > 0) {
        dds_entity_t dom = dds_get_parent(c->pp);
        dds_delete(c->pp);
        if (dom > 0)
            dds_delete(dom);
    }
    c->pp = 0;
    c->n_made = 0; /* deleted with the participant */
}

/* No remote participant taken 10 s after joining while Cyclone refused
 * remote secure participants (log_sink): leave the domain and join it again
 * with a new participant, at most twice. (A participant that was taken and
 * is in its handshake is never cut off: in the TCG VM a handshake takes 10 to
 * 20 s; and peers that repeat their discovery message every few seconds,
 * Cyclone's Discovery/SPDPInterval, get past the refusal by themselves.) Returns 1 when it
 * rejoined, 0 when not, or an exit status (<0 never) when the new join failed (negated: -EX_...).
 */
static int rejoin_if_refused(struct console *c)
{
    const double wait_s = 10.0;
    unsigned refused = atomic_load(&refused_participants);
    int known = 0; /* remote participants taken since (in their handshake or done) */
    for (int k = 0; k < c->n_parts; k++)
        known += c->parts[k].alive;
    if (known > 0 || c->n_seen > 0 || refused == 0 || now_s() < c->joined_s + wait_s ||
        c->rejoins >= 2)
        return 0;
    c->rejoins++;
    fprintf(
        stderr,
        "dbw-console: DDS Security refused %u discovery message%s of remote participants and no "
        "vehicle was found in %.0f s (Cyclone's start-up race): joining domain %u again "
        "(%d of 2)\n",
        refused, refused == 1 ? "" : "s", wait_s, (unsigned)c->dds.domain_id, c->rejoins);
    close_session(c);
    int rc = open_domain(c);
    return rc ? -rc : 1;
}

static uint64_t new_command_id(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_REALTIME, &ts);
    return (uint64_t)ts.tv_sec * 1000000000u + (uint64_t)ts.tv_nsec;
}

/* Wait until writer w and the ack reader are matched with the vehicle. */
static int wait_matched(struct console *c, dds_entity_t w, dds_entity_t r_ack, const char *what)
{
    double t_end = now_s() + c->timeout_s;
    for (;;) {
        dds_publication_matched_status_t pm;
        dds_subscription_matched_status_t sm;
        dds_get_publication_matched_status(w, &pm);
        dds_get_subscription_matched_status(r_ack, &sm);
        if (pm.current_count > 0 && sm.current_count > 0)
            return 0;
        if (now_s() > t_end)
            return fail(EX_NO_VEHICLE,
                        "%s: no vehicle on domain %u within %.1f s (not running, another domain, "
                        "or not authenticated by DDS Security)",
                        what, (unsigned)c->dds.domain_id, c->timeout_s);
        int rc = step(c);
        if (rc)
            return rc;
    }
}

/* Wait for the ack of (id, our issuer). */
static int wait_ack(struct console *c, dds_entity_t r_ack, uint64_t id, const char *what)
{
    double t_end = now_s() + c->timeout_s;
    for (;;) {
        dbw_msgs_msg_dds__CommandAck_ a;
        void *ptr = &a;
        dds_sample_info_t si;
        while (dds_take(r_ack, &ptr, &si, 1, 1) > 0) {
            if (!si.valid_data || a.command_id != id || strcmp(a.issuer, c->issuer) != 0)
                continue;
            if (a.accepted) {
                printf("%s: accepted (id %" PRIu64 ")\n", what, id);
                return 0;
            }
            return fail(EX_REFUSED, "%s refused by the vehicle (%s): %s", what,
                        dbw_status_name((dbw_status_t)a.reason_code), a.reason);
        }
        if (now_s() > t_end)
            return fail(EX_NO_VEHICLE, "%s: no answer from the vehicle within %.1f s", what,
                        c->timeout_s);
        int rc = step(c);
        if (rc)
            return rc;
    }
}

static int make_writer(struct console *c, enum dbw_op_topic t, dds_entity_t *w)
{
    struct dbw_error e = {0};
    char tn[DBW_OP_TOPIC_NAME_LEN];
    *w = remember(c, dbw_op_dds_writer(c->pp, t, &c->dds, &e));
    if (*w < 0) {
        if (e.status == DBW_E_PERM)
            return fail(EX_SECURITY,
                        "refused by DDS Security: identity '%s' may not publish %s (not allowed "
                        "to command vehicle %s)",
                        c->identity ? c->identity : "(none)",
                        dbw_op_dds_topic_name(c->vehicle, t, tn), shown_name(c->vehicle));
        return dds_fail(&e);
    }
    return 0;
}

static int make_reader(struct console *c, enum dbw_op_topic t, dds_entity_t *r)
{
    struct dbw_error e = {0};
    char tn[DBW_OP_TOPIC_NAME_LEN];
    *r = remember(c, dbw_op_dds_reader(c->pp, t, &c->dds, NULL, &e));
    if (*r < 0) {
        if (e.status == DBW_E_PERM)
            return fail(
                EX_SECURITY, "refused by DDS Security: identity '%s' may not subscribe to %s",
                c->identity ? c->identity : "(none)", dbw_op_dds_topic_name(c->vehicle, t, tn));
        return dds_fail(&e);
    }
    return 0;
}

/* ---- commands --------------------------------------------------------------- */

static int cmd_command(struct console *c, uint8_t kind, double value)
{
    dds_entity_t w, r_ack;
    int rc;
    if ((rc = make_writer(c, DBW_OP_T_COMMAND, &w)) || (rc = make_reader(c, DBW_OP_T_ACK, &r_ack)))
        return rc;
    const char *what = dbw_op_cmd_name(kind);
    if ((rc = wait_matched(c, w, r_ack, what)))
        return rc;
    dbw_msgs_msg_dds__Command_ m = {.command_id = new_command_id(), .kind = kind, .value = value};
    dbw_op_strlcpy(m.issuer, c->issuer, sizeof m.issuer);
    dbw_op_strlcpy(m.vehicle, c->req_vehicle, sizeof m.vehicle);
    dds_return_t wr = dds_write(w, &m);
    if (wr < 0)
        return fail(EX_DDS, "%s: write failed: %s", what, dds_strretcode(wr));
    return wait_ack(c, r_ack, m.command_id, what);
}

/* The path of `path load`, read before joining the domain by the one path
 * parser of every entry point (src/config/dbw_cfg_path.h: the same syntax,
 * number rules and path limits as the vehicle's files and its validation). */
static struct ctl_waypoint path_pts[DBW_OP_PATH_MAX_POINTS];
static size_t path_n;
static int path_has_speed;

static int read_path(const char *fname)
{
    struct dbw_error e = {0};
    if (dbw_cfg_path_load(fname, path_pts, DBW_OP_PATH_MAX_POINTS, &path_n, &path_has_speed, &e) !=
        DBW_OK)
        return fail(EX_INPUT, "%s", e.msg);
    return 0;
}

static int cmd_path_load(struct console *c)
{
    int rc;
    /* this vehicle's speed limit is the vehicle's to judge */
    dds_entity_t w, r_ack;
    if ((rc = make_writer(c, DBW_OP_T_PATH, &w)) || (rc = make_reader(c, DBW_OP_T_ACK, &r_ack)))
        return rc;
    if ((rc = wait_matched(c, w, r_ack, "path")))
        return rc;
    static dbw_msgs_msg_dds__Waypoint_ wp[DBW_OP_PATH_MAX_POINTS];
    size_t n = path_n;
    for (size_t i = 0; i < n; i++)
        wp[i] = (dbw_msgs_msg_dds__Waypoint_){path_pts[i].x_m, path_pts[i].y_m,
                                              path_pts[i].speed_m_s, path_has_speed != 0};
    dbw_msgs_msg_dds__Path_ m = {.command_id = new_command_id()};
    dbw_op_strlcpy(m.issuer, c->issuer, sizeof m.issuer);
    dbw_op_strlcpy(m.vehicle, c->req_vehicle, sizeof m.vehicle);
    m.points._buffer = wp;
    m.points._length = (uint32_t)n;
    m.points._maximum = DBW_OP_PATH_MAX_POINTS;
    m.points._release = false;
    dds_return_t wr = dds_write(w, &m);
    if (wr < 0)
        return fail(EX_DDS, "path: write failed: %s", dds_strretcode(wr));
    char what[64];
    snprintf(what, sizeof what, "path (%zu points)", n);
    return wait_ack(c, r_ack, m.command_id, what);
}

static void print_tuning(const dbw_msgs_msg_dds__Tuning_ *m)
{
    printf("tuning id %" PRIu64 " from %s:", m->command_id,
           m->issuer[0] ? m->issuer : "(defaults)");
    printf(
        " n2_yl=%d n2_theta=%d nu=%d q_y=%g q_theta=%g r=%g lookahead_base_m=%g lookahead_gain=%g"
        " lookahead_min_m=%g lookahead_max_m=%g steer_max_rad=%g steer_rate_max_rad_s=%g "
        "speed_max_m_s=%g\n",
        (int)m->n2_yl, (int)m->n2_theta, (int)m->nu, m->q_y, m->q_theta, m->r, m->lookahead_base_m,
        m->lookahead_gain, m->lookahead_min_m, m->lookahead_max_m, m->steer_max_rad,
        m->steer_rate_max_rad_s, m->speed_max_m_s);
}

static int cmd_tune(struct console *c, int argc, char **argv)
{
    struct dbw_op_tuning t = {0};
    struct dbw_error e = {0};
    if (argc == 0)
        return fail(EX_USAGEX, "tune: give KEY=VALUE...");
    for (int i = 0; i < argc; i++)
        if (dbw_op_tuning_parse_kv(&t, argv[i], &e) != DBW_OK)
            return fail(EX_INPUT, "%s", e.msg);
    dds_entity_t w, r_ack, r_act;
    int rc;
    if ((rc = make_writer(c, DBW_OP_T_TUNING, &w)) || (rc = make_reader(c, DBW_OP_T_ACK, &r_ack)) ||
        (rc = make_reader(c, DBW_OP_T_TUNING_ACTIVE, &r_act)))
        return rc;
    if ((rc = wait_matched(c, w, r_ack, "tune")))
        return rc;
    dbw_msgs_msg_dds__Tuning_ m = {.command_id = new_command_id(),
                                   .set_mask = t.set_mask,
                                   .n2_yl = t.n2_yl,
                                   .n2_theta = t.n2_theta,
                                   .nu = t.nu,
                                   .q_y = t.q_y,
                                   .q_theta = t.q_theta,
                                   .r = t.r,
                                   .lookahead_base_m = t.lookahead_base_m,
                                   .lookahead_gain = t.lookahead_gain,
                                   .lookahead_min_m = t.lookahead_min_m,
                                   .lookahead_max_m = t.lookahead_max_m,
                                   .steer_max_rad = t.steer_max_rad,
                                   .steer_rate_max_rad_s = t.steer_rate_max_rad_s,
                                   .speed_max_m_s = t.speed_max_m_s};
    dbw_op_strlcpy(m.issuer, c->issuer, sizeof m.issuer);
    dbw_op_strlcpy(m.vehicle, c->req_vehicle, sizeof m.vehicle);
    dds_return_t wr = dds_write(w, &m);
    if (wr < 0)
        return fail(EX_DDS, "tune: write failed: %s", dds_strretcode(wr));
    if ((rc = wait_ack(c, r_ack, m.command_id, "tune")))
        return rc;
    /* accepted: now wait until the vehicle's law uses it */
    double t_end = now_s() + c->timeout_s;
    for (;;) {
        dbw_msgs_msg_dds__Tuning_ a;
        void *ptr = &a;
        dds_sample_info_t si;
        while (dds_take(r_act, &ptr, &si, 1, 1) > 0)
            if (si.valid_data && a.command_id == m.command_id) {
                printf("applied: ");
                print_tuning(&a);
                return 0;
            }
        if (now_s() > t_end)
            return fail(EX_NO_VEHICLE, "tune: accepted but not applied within %.1f s",
                        c->timeout_s);
        if ((rc = step(c)))
            return rc;
    }
}

/* The vehicle's telemetry writer offers a deadline (= its dds.lease); our
 * reader requests --lease. An offer longer than the request is incompatible:
 * DDS never matches the two and no sample arrives. Our reader sees it as a
 * requested-incompatible-QoS (DEADLINE) status; the vehicle's offer is in
 * discovery (DCPSPublication). Returns EX_USAGEX naming both values, or 0. */
static int check_lease_mismatch(struct console *c)
{
    dds_requested_incompatible_qos_status_t st;
    dds_subscription_matched_status_t sm;
    char tn[DBW_OP_TOPIC_NAME_LEN];
    dbw_op_dds_topic_name(c->vehicle, DBW_OP_T_TELEMETRY, tn);
    if (dds_get_requested_incompatible_qos_status(c->r_tel, &st) != DDS_RETCODE_OK ||
        st.total_count == 0 || st.last_policy_id != DDS_DEADLINE_QOS_POLICY_ID)
        return 0;
    if (dds_get_subscription_matched_status(c->r_tel, &sm) == DDS_RETCODE_OK &&
        sm.current_count > 0)
        return 0; /* another vehicle's telemetry matches: wait for it */
    double offered_s = -1;
    dds_entity_t rd = dds_create_reader(c->pp, DDS_BUILTIN_TOPIC_DCPSPUBLICATION, NULL, NULL);
    if (rd > 0) {
        void *buf[16] = {NULL};
        dds_sample_info_t si[16];
        int n = dds_read(rd, buf, si, 16, 16);
        for (int i = 0; i < n; i++) {
            const dds_builtintopic_endpoint_t *ep = buf[i];
            dds_duration_t d;
            if (si[i].valid_data && ep->topic_name && !strcmp(ep->topic_name, tn) && ep->qos &&
                dds_qget_deadline(ep->qos, &d) && d != DDS_INFINITY && 1e-9 * (double)d > offered_s)
                offered_s = 1e-9 * (double)d;
        }
        if (n > 0)
            dds_return_loan(rd, buf, n);
        dds_delete(rd);
    }
    if (offered_s > 0)
        return fail(
            EX_USAGEX,
            "no telemetry: this console's --lease %.2f s is shorter than the vehicle's lease %.2f "
            "s "
            "(its telemetry deadline), so DDS does not match them; give --lease %.2f or more",
            c->dds.deadline_s, offered_s, offered_s);
    return fail(EX_USAGEX,
                "no telemetry: a vehicle's telemetry offers a longer deadline than this console's "
                "--lease %.2f s "
                "(DDS does not match them); give --lease as long as the vehicle's dds.lease",
                c->dds.deadline_s);
}

static int wait_telemetry(struct console *c)
{
    double t_end = now_s() + c->timeout_s;
    while (!c->have_tel) {
        int rc = check_lease_mismatch(c);
        if (rc)
            return rc;
        if (now_s() > t_end)
            return fail(EX_NO_VEHICLE, "no telemetry from a vehicle on domain %u within %.1f s",
                        (unsigned)c->dds.domain_id, c->timeout_s);
        rc = step(c);
        if (rc)
            return rc;
    }
    return 0;
}

static void format_line(const dbw_msgs_msg_dds__Telemetry_ *t, char *out, size_t cap)
{
    snprintf(out, cap,
             "%-8s x %8.2f y %8.2f th %6.3f | v %5.2f/%5.2f m/s | steer %6.3f/%6.3f rad | e_y "
             "%6.3f m e_th "
             "%6.3f rad | health %02x | rej %u | seq %u",
             mode_name(t->mode), t->x_m, t->y_m, t->theta_rad, t->speed_m_s, t->speed_set_m_s,
             t->steer_act_rad, t->steer_cmd_rad, t->lateral_err_m, t->heading_err_rad,
             (unsigned)t->sensor_health,
             (unsigned)(t->rej_crc + t->rej_counter + t->rej_dlc + t->rej_unknown_id +
                        t->rej_stale + t->rej_other + t->commands_rejected),
             (unsigned)t->seq);
}

static int cmd_status(struct console *c)
{
    int rc = wait_telemetry(c);
    if (rc)
        return rc;
    const dbw_msgs_msg_dds__Telemetry_ *t = &c->tel;
    printf("vehicle: %s (%s)\n", shown_name(t->vehicle), t->source);
    printf("mode: %s\n", mode_name(t->mode));
    printf("pose: x %.3f m, y %.3f m, theta %.4f rad\n", t->x_m, t->y_m, t->theta_rad);
    printf("speed: %.3f m/s (set %.3f m/s)\n", t->speed_m_s, t->speed_set_m_s);
    printf("steering: actual %.4f rad, commanded %.4f rad\n", t->steer_act_rad, t->steer_cmd_rad);
    printf("errors: lateral %.4f m, heading %.4f rad\n", t->lateral_err_m, t->heading_err_rad);
    printf("sensor health: 0x%02x\n", (unsigned)t->sensor_health);
    printf("rejected frames: crc %u counter %u dlc %u unknown-id %u stale %u other %u; requests "
           "rejected %u\n",
           (unsigned)t->rej_crc, (unsigned)t->rej_counter, (unsigned)t->rej_dlc,
           (unsigned)t->rej_unknown_id, (unsigned)t->rej_stale, (unsigned)t->rej_other,
           (unsigned)t->commands_rejected);
    printf("requests for other vehicles (ignored): %u\n", (unsigned)t->requests_not_for_vehicle);
    printf("PLC disengage reason: steering %u, traction %u (DBC DISENGAGE_REASON; 5 E2E_ERROR, 10 "
           "SENDER_CONFLICT)\n",
           (unsigned)t->steer_disengage_reason, (unsigned)t->trac_disengage_reason);
    printf("path: id %" PRIu64 ", %u points\n", t->path_id, (unsigned)t->path_points);
    printf("tuning in use: id %" PRIu64 "\n", t->tuning_id);
    /* the full tuning, if this identity may read it */
    struct dbw_error e = {0};
    dds_entity_t r =
        remember(c, dbw_op_dds_reader(c->pp, DBW_OP_T_TUNING_ACTIVE, &c->dds, NULL, &e));
    if (r > 0) {
        double t_end = now_s() + 1.0;
        while (now_s() < t_end) {
            dbw_msgs_msg_dds__Tuning_ a;
            void *ptr = &a;
            dds_sample_info_t si;
            if (dds_take(r, &ptr, &si, 1, 1) > 0 && si.valid_data) {
                print_tuning(&a);
                break;
            }
            nap_ms(20);
        }
    }
    return 0;
}

/* Wait for one valid sample of reader r into *m (timeout c->timeout_s);
 * EX_NO_VEHICLE naming what when none arrives. */
static int take_one(struct console *c, dds_entity_t r, void *m, const char *what)
{
    double t_end = now_s() + c->timeout_s;
    for (;;) {
        void *ptr = m;
        dds_sample_info_t si;
        int rc;
        if (dds_take(r, &ptr, &si, 1, 1) > 0 && si.valid_data)
            return 0;
        if (now_s() > t_end)
            return fail(EX_NO_VEHICLE, "%s from a vehicle within %.1f s", what, c->timeout_s);
        if ((rc = step(c)))
            return rc;
    }
}

static int cmd_tasks(struct console *c)
{
    dds_entity_t r;
    int rc = make_reader(c, DBW_OP_T_TASK_STATS, &r);
    if (rc)
        return rc;
    dbw_msgs_msg_dds__TaskStats_ m;
    memset(&m, 0, sizeof m);
    if ((rc = take_one(c, r, &m, "tasks: no task statistics")))
        return rc;
    printf("%-15s %9s %25s %25s %20s %9s %7s %12s\n", "task", "period_us", "exec p50/p99/max us",
           "response p50/p99/max us", "release p99/max us", "overruns", "misses", "releases");
    for (uint32_t i = 0; i < m.tasks._length; i++) {
        const dbw_msgs_msg_dds__TaskStat_ *t = &m.tasks._buffer[i];
        char ex[40], re[40], rl[28];
        snprintf(ex, sizeof ex, "%u/%u/%u", (unsigned)t->exec_p50_us, (unsigned)t->exec_p99_us,
                 (unsigned)t->exec_max_us);
        snprintf(re, sizeof re, "%u/%u/%u", (unsigned)t->resp_p50_us, (unsigned)t->resp_p99_us,
                 (unsigned)t->resp_max_us);
        snprintf(rl, sizeof rl, "%u/%u", (unsigned)t->rel_p99_us, (unsigned)t->rel_max_us);
        printf("%-15s %9u %25s %25s %20s %9u %7u %12" PRIu64 "\n", t->name, (unsigned)t->period_us,
               ex, re, rl, (unsigned)t->overruns, (unsigned)t->misses, t->releases);
    }
    dds_sample_free(&m, &dbw_msgs_msg_dds__TaskStats__desc, DDS_FREE_CONTENTS);
    return 0;
}

static int cmd_watch(struct console *c)
{
    /* a console that watches is an operator's console: announce presence with
     * a command writer (liveliness), if this identity may */
    struct dbw_error e = {0};
    (void)dbw_op_dds_writer(c->pp, DBW_OP_T_COMMAND, &c->dds, &e);
    int rc = wait_telemetry(c);
    if (rc)
        return rc;
    bool tty = isatty(STDOUT_FILENO);
    uint32_t last_seq = 0;
    long shown = 0;
    c->have_tel = true;
    for (;;) {
        if (c->tel.seq != last_seq) {
            last_seq = c->tel.seq;
            char line[256];
            format_line(&c->tel, line, sizeof line);
            printf("\r%s%s", line, tty ? "\033[K" : "");
            fflush(stdout);
            if (c->count > 0 && ++shown >= c->count) {
                printf("\n");
                return 0;
            }
        }
        rc = step(c);
        if (rc) {
            printf("\n");
            return interrupted ? 0 : rc;
        }
    }
}

static int cmd_path_show(struct console *c)
{
    dds_entity_t r;
    int rc = make_reader(c, DBW_OP_T_PATH_ACTIVE, &r);
    if (rc)
        return rc;
    dbw_msgs_msg_dds__Path_ m;
    memset(&m, 0, sizeof m);
    if ((rc = take_one(c, r, &m, "path show: no active path")))
        return rc;
    printf("# active path id %" PRIu64 " from %s, %u points\n", m.command_id, m.issuer,
           (unsigned)m.points._length);
    printf("x_m,y_m,speed_m_s\n");
    for (uint32_t i = 0; i < m.points._length; i++) {
        const dbw_msgs_msg_dds__Waypoint_ *w = &m.points._buffer[i];
        if (w->has_speed)
            printf("%.6g,%.6g,%.6g\n", w->x_m, w->y_m, w->speed_m_s);
        else
            printf("%.6g,%.6g\n", w->x_m, w->y_m);
    }
    dds_sample_free(&m, &dbw_msgs_msg_dds__Path__desc, DDS_FREE_CONTENTS);
    return 0;
}

static int cmd_log_fetch(struct console *c, const char *out)
{
    dds_entity_t r;
    int rc = make_reader(c, DBW_OP_T_RUN_LOG, &r);
    if (rc)
        return rc;
    enum { CHUNKS = 64 };
    static dbw_msgs_msg_dds__RunSample_ buf[CHUNKS][dbw_msgs_msg_dds__RUNLOG_CHUNK_MAX];
    static uint32_t len[CHUNKS];
    static bool have[CHUNKS];
    uint64_t run = 0;
    uint32_t count = 0, total = 0;
    double t_end = now_s() + c->timeout_s;
    dbw_msgs_msg_dds__RunLog_ m;
    memset(&m, 0, sizeof m);
    for (;;) {
        void *ptr = &m;
        dds_sample_info_t si;
        while (dds_take(r, &ptr, &si, 1, 1) > 0) {
            if (!si.valid_data || m.chunk_count == 0 || m.chunk_count > CHUNKS ||
                m.chunk_index >= m.chunk_count ||
                m.samples._length > dbw_msgs_msg_dds__RUNLOG_CHUNK_MAX || m.run_id < run)
                continue;
            if (m.run_id > run) { /* a newer run: start over */
                run = m.run_id;
                memset(have, 0, sizeof have);
                count = m.chunk_count;
                total = m.total_samples;
            }
            memcpy(buf[m.chunk_index], m.samples._buffer, m.samples._length * sizeof buf[0][0]);
            len[m.chunk_index] = m.samples._length;
            have[m.chunk_index] = true;
        }
        bool complete = count > 0;
        for (uint32_t i = 0; i < count; i++)
            complete = complete && have[i];
        if (complete)
            break;
        if (now_s() > t_end) {
            dds_sample_free(&m, &dbw_msgs_msg_dds__RunLog__desc, DDS_FREE_CONTENTS);
            if (count == 0)
                return fail(EX_NO_VEHICLE,
                            "log fetch: no run log from a vehicle within %.1f s (no run "
                            "recorded yet?)",
                            c->timeout_s);
            return fail(EX_NO_VEHICLE, "log fetch: run %" PRIu64 " incomplete after %.1f s", run,
                        c->timeout_s);
        }
        if ((rc = step(c)))
            return rc;
    }
    dds_sample_free(&m, &dbw_msgs_msg_dds__RunLog__desc, DDS_FREE_CONTENTS);
    FILE *f = fopen(out, "w");
    if (!f)
        return fail(EX_INPUT, "%s: %s", out, strerror(errno));
    fprintf(f, "t_s,x_m,y_m,theta_rad,speed_m_s,steer_cmd_rad,steer_act_rad,lateral_err_m\n");
    uint32_t n = 0;
    int64_t t0 = count > 0 && len[0] > 0 ? buf[0][0].t_ns : 0;
    for (uint32_t i = 0; i < count; i++)
        for (uint32_t k = 0; k < len[i]; k++, n++) {
            const dbw_msgs_msg_dds__RunSample_ *s = &buf[i][k];
            fprintf(f, "%.6f,%.6g,%.6g,%.6g,%.6g,%.6g,%.6g,%.6g\n", 1e-9 * (double)(s->t_ns - t0),
                    s->x_m, s->y_m, s->theta_rad, s->speed_m_s, s->steer_cmd_rad, s->steer_act_rad,
                    s->lateral_err_m);
        }
    if (fclose(f) != 0)
        return fail(EX_INPUT, "%s: %s", out, strerror(errno));
    printf("run %" PRIu64 ": %u samples (of %u) written to %s\n", run, (unsigned)n, (unsigned)total,
           out);
    return n == total ? 0
                      : fail(EX_DDS, "run %" PRIu64 ": got %u samples, expected %u", run, n, total);
}

static int cmd_events(struct console *c)
{
    dds_entity_t r;
    int rc = make_reader(c, DBW_OP_T_EVENT, &r);
    if (rc)
        return rc;
    static const char *const sev[] = {"info", "warning", "error"};
    double t_end = now_s() + c->timeout_s, settle = -1;
    unsigned shown = 0, shown_before = 0;
    for (;;) {
        dbw_msgs_msg_dds__Event_ m;
        void *ptr = &m;
        dds_sample_info_t si;
        while (dds_take(r, &ptr, &si, 1, 1) > 0) {
            if (!si.valid_data)
                continue;
            time_t wt = (time_t)(m.wall_ns / DBW_NS_PER_S);
            struct tm tm;
            char ts[32];
            gmtime_r(&wt, &tm);
            strftime(ts, sizeof ts, "%H:%M:%S", &tm);
            printf("%s.%03d #%u %-7s kind %u (%s): %s\n", ts,
                   (int)((m.wall_ns / DBW_NS_PER_MS) % 1000), (unsigned)m.seq,
                   m.severity < 3 ? sev[m.severity] : "?", (unsigned)m.kind,
                   dbw_status_name((dbw_status_t)m.reason_code), m.reason);
            shown++;
        }
        fflush(stdout);
        dds_subscription_matched_status_t sm;
        dds_get_subscription_matched_status(r, &sm);
        /* the history arrives after the match: done 0.5 s after its last
         * event, or 3 s after the match if none came (a loaded host, the TCG
         * VM: 0.5 s after the match was not enough there) */
        if (sm.current_count > 0 && settle < 0)
            settle = now_s() + 3.0;
        if (settle > 0 && shown != shown_before) {
            shown_before = shown;
            settle = now_s() + 0.5;
        }
        if (!c->follow && settle > 0 && now_s() > settle)
            return 0;
        if (!c->follow && now_s() > t_end)
            return fail(EX_NO_VEHICLE, "events: no vehicle on domain %u within %.1f s",
                        (unsigned)c->dds.domain_id, c->timeout_s);
        if ((rc = step(c)))
            return interrupted ? 0 : rc;
    }
}

/* ---- fleet ------------------------------------------------------------------ */

struct fleet_row {
    dds_entity_t r;
    dbw_msgs_msg_dds__Telemetry_ tel;
    bool have;
    double rx_s;    /* last sample received (monotonic) */
    double first_s; /* first sample received, since the console started */
};

static double wall_s(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_REALTIME, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static double cpu_s(void)
{
    struct rusage ru;
    getrusage(RUSAGE_SELF, &ru);
    return (double)ru.ru_utime.tv_sec + 1e-6 * (double)ru.ru_utime.tv_usec +
           (double)ru.ru_stime.tv_sec + 1e-6 * (double)ru.ru_stime.tv_usec;
}

static int cmp_float(const void *a, const void *b)
{
    float x = *(const float *)a, y = *(const float *)b;
    return x < y ? -1 : x > y;
}

static void print_fleet(const struct console *c, const struct fleet_row *rows, bool tty)
{
    if (tty)
        printf("\033[H\033[J");
    printf("%-20s %-8s %9s %9s %8s %8s %7s %6s  %s\n", "VEHICLE", "MODE", "X_M", "Y_M", "THETA",
           "V_M_S", "HEALTH", "AGE_S", "SOURCE");
    double now = now_s();
    int shown = 0;
    for (int v = 0; v < c->n_seen; v++) {
        const struct fleet_row *f = &rows[v];
        const char *name = shown_name(c->seen[v].name);
        if (!f->have) {
            /* a vehicle whose lease (its telemetry deadline) is longer than our
             * --lease never matches (check_lease_mismatch): say so in its row */
            dds_requested_incompatible_qos_status_t iq;
            bool lease = f->r > 0 &&
                         dds_get_requested_incompatible_qos_status(f->r, &iq) == DDS_RETCODE_OK &&
                         iq.total_count > 0 && iq.last_policy_id == DDS_DEADLINE_QOS_POLICY_ID;
            printf("%-20s %-8s %9s %9s %8s %8s %7s %6s  %s\n", name, "-", "-", "-", "-", "-", "-",
                   "-",
                   c->seen[v].writers == 0 ? "(gone)"
                   : lease ? "(no telemetry: its lease is longer than this console's --lease)"
                           : "(no telemetry yet)");
        } else {
            const dbw_msgs_msg_dds__Telemetry_ *t = &f->tel;
            printf("%-20s %-8s %9.2f %9.2f %8.3f %8.2f %7s %6.1f  %s%s\n", name, mode_name(t->mode),
                   t->x_m, t->y_m, t->theta_rad, t->speed_m_s,
                   (t->sensor_health & 0x7f) == 0x7f ? "ok" : "FAULT", now - f->rx_s, t->source,
                   c->seen[v].writers > 0 ? "" : " (gone)");
        }
        shown++;
    }
    if (!shown)
        printf("(no vehicle on domain %u yet)\n", (unsigned)c->dds.domain_id);
    if (!tty)
        printf("\n");
    fflush(stdout);
}

/* Every vehicle on the domain, a table refreshed every --interval s (--count
 * tables, 0: until ^C). --stats: when the last of --expect N vehicles (or
 * of those found) first sent telemetry, the latency of telemetry (its wall
 * stamp to this console's take, same-host clocks) and this console's CPU. */
static int cmd_fleet(struct console *c, long expect)
{
    static struct fleet_row rows[FLEET_MAX];
    enum { LAT_MAX = 1 << 21 };
    static float lat_ms[LAT_MAX];
    size_t n_lat = 0, n_samples = 0;
    dds_entity_t ws = dds_create_waitset(c->pp);
    if (ws < 0)
        return fail(EX_DDS, "DDS: waitset: %s", dds_strretcode(ws));
    bool tty = isatty(STDOUT_FILENO);
    double next_table = now_s() + c->interval_s, all_s = -1, win_start = -1, cpu0 = 0;
    long tables = 0;
    int opened = 0;
    for (;;) {
        int rj = rejoin_if_refused(c);
        if (rj < 0)
            return -rj;
        if (rj > 0 && (ws = dds_create_waitset(c->pp)) < 0)
            return fail(EX_DDS, "DDS: waitset: %s", dds_strretcode(ws));
        pump_discovery(c);
        for (; opened < c->n_seen; opened++) { /* a new vehicle: read its telemetry */
            struct dbw_error e = {0};
            struct dbw_op_dds_config d = c->dds;
            d.vehicle = c->seen[opened].name;
            rows[opened].r = dbw_op_dds_reader(c->pp, DBW_OP_T_TELEMETRY, &d, NULL, &e);
            if (rows[opened].r < 0)
                return e.status == DBW_E_PERM
                           ? fail(EX_SECURITY,
                                  "refused by DDS Security: identity '%s' may not read vehicle "
                                  "%s's telemetry",
                                  c->identity ? c->identity : "(none)",
                                  shown_name(c->seen[opened].name))
                           : dds_fail(&e);
            dds_set_status_mask(rows[opened].r, DDS_DATA_AVAILABLE_STATUS);
            dds_waitset_attach(ws, rows[opened].r, (dds_attach_t)opened);
        }
        dds_attach_t xs[FLEET_MAX];
        dds_return_t k = dds_waitset_wait(ws, xs, FLEET_MAX, DDS_MSECS(20));
        double rx_wall = wall_s(), rx = now_s();
        for (int i = 0; i < k && i < FLEET_MAX; i++) {
            struct fleet_row *f = &rows[(int)xs[i]];
            dbw_msgs_msg_dds__Telemetry_ m;
            void *ptr = &m;
            dds_sample_info_t si;
            while (dds_take(f->r, &ptr, &si, 1, 1) > 0) {
                if (!si.valid_data)
                    continue;
                if (!f->have)
                    f->first_s = rx - c->start_s;
                f->tel = m;
                f->have = true;
                f->rx_s = rx;
                if (win_start >= 0) {
                    n_samples++;
                    double l = 1e3 * (rx_wall - ((double)m.stamp.sec + 1e-9 * m.stamp.nanosec));
                    if (n_lat < LAT_MAX)
                        lat_ms[n_lat++] = (float)l;
                }
            }
        }
        dds_assert_liveliness(c->pp);
        int with_tel = 0;
        for (int v = 0; v < c->n_seen; v++)
            with_tel += rows[v].have;
        if (all_s < 0 && with_tel > 0 && with_tel >= (expect > 0 ? expect : c->n_seen)) {
            all_s = 0;
            for (int v = 0; v < c->n_seen; v++)
                if (rows[v].have && rows[v].first_s > all_s)
                    all_s = rows[v].first_s;
            win_start = now_s(); /* the measurement window: from here to the last table */
            cpu0 = cpu_s();
            next_table = win_start + c->interval_s;
        }
        if (expect > 0 && all_s < 0 && now_s() > c->start_s + c->timeout_s) {
            print_fleet(c, rows, false);
            return fail(EX_NO_VEHICLE, "fleet: telemetry from %d of %ld vehicles within %.1f s",
                        with_tel, expect, c->timeout_s);
        }
        if (now_s() >= next_table && (expect <= 0 || all_s >= 0)) {
            next_table += c->interval_s;
            print_fleet(c, rows, tty);
            if (c->count > 0 && ++tables >= c->count)
                break;
        }
        if (interrupted)
            break;
    }
    if (c->stats && win_start >= 0) {
        double win = now_s() - win_start, cpu = cpu_s() - cpu0;
        int with_tel = 0;
        for (int v = 0; v < c->n_seen; v++)
            with_tel += rows[v].have;
        qsort(lat_ms, n_lat, sizeof lat_ms[0], cmp_float);
        printf("fleet: vehicles %d, telemetry from %d; discovery: the last vehicle's first "
               "telemetry %.3f s after the console started\n",
               c->n_seen, with_tel, all_s);
        printf("fleet: %zu telemetry samples in %.2f s (%.1f Hz per vehicle); latency stamp to "
               "take p50 %.2f ms p99 %.2f ms max %.2f ms\n",
               n_samples, win, with_tel > 0 && win > 0 ? (double)n_samples / win / with_tel : 0.0,
               n_lat ? lat_ms[n_lat / 2] : 0.0,
               n_lat ? lat_ms[(size_t)(0.99 * (double)(n_lat - 1))] : 0.0,
               n_lat ? lat_ms[n_lat - 1] : 0.0);
        printf("fleet: console CPU %.1f %% of one core over %.2f s\n",
               win > 0 ? 100.0 * cpu / win : 0.0, win);
    }
    return 0;
}

static void usage(FILE *f)
{
    fprintf(
        f,
        "usage: dbw-console [OPTIONS] COMMAND [ARGS]\n"
        "commands:\n"
        "  status                 one telemetry snapshot and the tuning in use\n"
        "  tasks                  the schedule's task statistics (execution/response times)\n"
        "  watch                  live, one refreshed line (^C to end; --count N)\n"
        "  start | stop | estop   run control\n"
        "  speed V                set speed in m/s\n"
        "  path load FILE.csv     x,y[,speed] per line, header optional (only while stopped)\n"
        "  path show              the vehicle's active path as CSV\n"
        "  tune KEY=VALUE...      e.g. tune r=40 n2_yl=30; waits until applied\n"
        "  log fetch OUT.csv      the last recorded run (J5)\n"
        "  events                 recent events (--follow to keep printing)\n"
        "  fleet                  every vehicle on the domain: mode, pose, speed, health, age of\n"
        "                         its telemetry (refreshed every --interval s; --count N tables;\n"
        "                         --expect N waits for N vehicles; --stats: discovery, latency, "
        "CPU)\n"
        "  session                the verbs on standard input, one per line, on one participant\n"
        "                         (one security handshake per vehicle for all of them); a line:\n"
        "                         [--vehicle NAME] [--request-vehicle NAME] [--timeout S] VERB "
        "ARGS;\n"
        "                         each ends with 'session: line N exit RC' on stdout\n"
        "options:\n"
        "  --domain N             DDS domain (default 0)\n"
        "  --vehicle NAME         the vehicle (its [dds] vehicle); required when the domain has\n"
        "                         more than one; an unknown NAME lists the known ones (exit 2)\n"
        "  --config URI           Cyclone config (file://..., inline XML); default "
        "$CYCLONEDDS_URI\n"
        "  --sec-dir DIR          DDS Security files made by hil/security/make-pki.sh\n"
        "  --identity NAME        identity in DIR (default console)\n"
        "  --ca F --cert F --key F --perm-ca F --governance F --permissions F   explicit files\n"
        "  --no-security          join without DDS Security (the vehicle must allow it)\n"
        "  --timeout S            wait for the vehicle/answers (default 5)\n"
        "  --lease S              liveliness lease and telemetry deadline (default 1; a lost "
        "vehicle\n"
        "                         is reported within it; at least the vehicle's dds.lease: a "
        "shorter\n"
        "                         one is named, exit 2)\n"
        "  --issuer NAME          name in commands (default console-HOST-PID)\n"
        "  --count N  --follow    see watch / events / fleet\n"
        "  --interval S --expect N --stats   see fleet\n"
        "  --request-vehicle NAME name put in requests (default: --vehicle; to test a vehicle's\n"
        "                         refusal of requests for another)\n"
        "exit: 0 done, 1 input error, 2 usage, 3 refused by the vehicle (its reason), 4 no vehicle "
        "or no\n"
        "      answer in time, 5 vehicle lost, 6 refused by DDS Security, 7 other DDS failure\n");
}

/* ---- verbs and the session ------------------------------------------------ */

/* A verb line: the verb, its arguments and what they parse to. */
struct verb {
    const char *cmd;
    int nargs;
    char **args;
    double speed; /* speed V */
};

/* The usage errors of verb v, found before it touches DDS (a one-shot
 * console: before joining the domain); reads the file of `path load`. Sets
 * c->commanding. Returns 0 or the exit status after its message. In a session
 * (in_session) fleet, watch and session are refused. */
static int check_verb(struct console *c, struct verb *v, bool in_session)
{
    const char *cmd = v->cmd;
    int nargs = v->nargs;
    char **args = v->args;
    if (!strcmp(cmd, "speed")) {
        char *end = NULL;
        if (nargs != 1 || (v->speed = strtod(args[0], &end), end == args[0] || *end))
            return fail(EX_USAGEX, "speed: give one number in m/s");
    } else if (!strcmp(cmd, "path")) {
        if (!(nargs == 2 && !strcmp(args[0], "load")) && !(nargs == 1 && !strcmp(args[0], "show")))
            return fail(EX_USAGEX, "path: 'path load FILE.csv' or 'path show'");
        if (!strcmp(args[0], "load") && read_path(args[1])) /* a bad file, before joining */
            return EX_INPUT;
    } else if (!strcmp(cmd, "log")) {
        if (nargs != 2 || strcmp(args[0], "fetch"))
            return fail(EX_USAGEX, "log: 'log fetch OUT.csv'");
    } else if (!strcmp(cmd, "tune")) {
        if (nargs < 1)
            return fail(EX_USAGEX, "tune: give KEY=VALUE...");
    } else if (in_session &&
               (!strcmp(cmd, "fleet") || !strcmp(cmd, "watch") || !strcmp(cmd, "session"))) {
        return fail(EX_USAGEX, "%s is not a session verb (run it as a console of its own)", cmd);
    } else if (strcmp(cmd, "status") && strcmp(cmd, "tasks") && strcmp(cmd, "watch") &&
               strcmp(cmd, "start") && strcmp(cmd, "stop") && strcmp(cmd, "estop") &&
               strcmp(cmd, "events") && strcmp(cmd, "fleet")) {
        fprintf(stderr, "dbw-console: unknown command '%s'\n", cmd);
        if (!in_session)
            usage(stderr);
        return EX_USAGEX;
    } else if (nargs > 0) { /* e.g. an option after the command: it would be ignored */
        return fail(EX_USAGEX, "%s takes no arguments (got '%s'; options go before the command)",
                    cmd, args[0]);
    }
    c->commanding = !strcmp(cmd, "start") || !strcmp(cmd, "stop") || !strcmp(cmd, "estop") ||
                    !strcmp(cmd, "speed") || !strcmp(cmd, "tune") ||
                    (!strcmp(cmd, "path") && !strcmp(args[0], "load"));
    return 0;
}

/* Choose the vehicle and run verb v (checked by check_verb; not fleet) on
 * the joined domain. Returns its exit status. */
static int run_verb(struct console *c, const struct verb *v)
{
    const char *cmd = v->cmd;
    char **args = v->args;
    int rc = open_session(c);
    if (rc)
        return rc;
    if (!strcmp(cmd, "status"))
        rc = cmd_status(c);
    else if (!strcmp(cmd, "tasks"))
        rc = cmd_tasks(c);
    else if (!strcmp(cmd, "watch"))
        rc = cmd_watch(c);
    else if (!strcmp(cmd, "start"))
        rc = cmd_command(c, DBW_OP_CMD_START, 0);
    else if (!strcmp(cmd, "stop"))
        rc = cmd_command(c, DBW_OP_CMD_STOP, 0);
    else if (!strcmp(cmd, "estop"))
        rc = cmd_command(c, DBW_OP_CMD_ESTOP, 0);
    else if (!strcmp(cmd, "speed"))
        rc = cmd_command(c, DBW_OP_CMD_SET_SPEED, v->speed);
    else if (!strcmp(cmd, "path"))
        rc = !strcmp(args[0], "load") ? cmd_path_load(c) : cmd_path_show(c);
    else if (!strcmp(cmd, "tune"))
        rc = cmd_tune(c, v->nargs, v->args);
    else if (!strcmp(cmd, "log"))
        rc = cmd_log_fetch(c, args[1]);
    else if (!strcmp(cmd, "events"))
        rc = cmd_events(c);
    return rc;
}

/* After a session's verb: delete the endpoints (and their topic entities)
 * it made and forget its vehicle, so the next line starts clean. Returns 0,
 * or EX_DDS when DDS refused a delete (named). */
static int end_verb(struct console *c)
{
    int rc = 0;
    for (int k = c->n_made - 1; k >= 0; k--) {
        dds_entity_t tp = dds_get_topic(c->made[k]);
        dds_return_t d = dds_delete(c->made[k]);
        if (d == DDS_RETCODE_OK && tp > 0)
            d = dds_delete(tp);
        if (d != DDS_RETCODE_OK && !rc)
            rc =
                fail(EX_DDS, "session: deleting the endpoints of that verb: %s", dds_strretcode(d));
    }
    c->n_made = 0;
    c->r_tel = 0;
    c->vehicle[0] = 0;
    c->dds.vehicle = NULL;
    c->have_tel = false;
    atomic_store(&c->veh.alive, 0);
    atomic_store(&c->veh.lost, 0);
    atomic_store(&c->veh.left, 0);
    atomic_store(&c->veh.deadline_missed, 0);
    atomic_store(&c->veh.matched, 0);
    c->commanding = false;
    return rc;
}

/* One session line: per-line options, then the verb. Returns its exit
 * status (0 for a blank or comment line, *blank set). */
static int session_line(struct console *c, char *line, bool *blank)
{
    char *argv[64];
    int argc = 0;
    char *save = NULL;
    for (char *w = strtok_r(line, " \t\r", &save); w; w = strtok_r(NULL, " \t\r", &save)) {
        if (argc == 64)
            return fail(EX_USAGEX, "session: more than 64 words on one line");
        argv[argc++] = w;
    }
    *blank = argc == 0 || argv[0][0] == '#';
    if (*blank)
        return 0;
    const double timeout_s = c->timeout_s;
    c->vehicle_opt = NULL;
    c->req_vehicle_set = false;
    int i = 0, rc = 0;
    for (; i < argc && argv[i][0] == '-' && argv[i][1] == '-'; i += 2) {
        const char *a = argv[i], *v = i + 1 < argc ? argv[i + 1] : NULL;
        struct dbw_error e = {0};
        if (strcmp(a, "--vehicle") && strcmp(a, "--request-vehicle") && strcmp(a, "--timeout")) {
            rc = fail(EX_USAGEX,
                      "session: unknown line option %s (a line takes --vehicle, "
                      "--request-vehicle and --timeout)",
                      a);
            break;
        }
        if (!v) {
            rc = fail(EX_USAGEX, "session: %s needs a value", a);
            break;
        }
        if (!strcmp(a, "--timeout")) {
            char *end = NULL;
            double t = strtod(v, &end);
            if (end == v || *end || !(t > 0 && t <= 3600)) {
                rc = fail(EX_USAGEX, "session: --timeout must be in (0, 3600] s (got '%s')", v);
                break;
            }
            c->timeout_s = t;
        } else if (dbw_op_validate_vehicle_name(v, &e) != DBW_OK) {
            rc = fail(EX_USAGEX, "%s: %s", a, e.msg);
            break;
        } else if (!strcmp(a, "--vehicle")) {
            c->vehicle_opt = v;
        } else {
            dbw_op_strlcpy(c->req_vehicle, v, sizeof c->req_vehicle);
            c->req_vehicle_set = true;
        }
    }
    if (!rc && i >= argc)
        rc = fail(EX_USAGEX, "session: a line with options and no verb");
    if (!rc) {
        struct verb v = {.cmd = argv[i], .nargs = argc - i - 1, .args = argv + i + 1};
        rc = check_verb(c, &v, true);
        if (!rc)
            rc = run_verb(c, &v);
        int erc = end_verb(c);
        if (!rc)
            rc = erc;
    }
    c->timeout_s = timeout_s;
    c->vehicle_opt = NULL;
    return rc;
}

/* dbw-console session: verbs from standard input on one participant, until
 * end of input or ^C. Returns 0 when every verb exited 0, else the exit
 * status of the first that did not (each line's is in its "session: line N
 * exit RC"). */
static int cmd_session(struct console *c)
{
    static char buf[8192], line[8192];
    size_t len = 0;
    bool eof = false, overlong = false;
    int lineno = 0, verbs = 0, failed = 0, first_rc = 0;
    setvbuf(stdout, NULL, _IOLBF, 0);
    printf("session: joined domain %u as %s; one verb per line on standard input\n",
           (unsigned)c->dds.domain_id, c->identity ? c->identity : "(no security)");
    while (!interrupted) {
        char *nl = memchr(buf, '\n', len);
        if (!nl && !eof && len < sizeof buf - 1) {
            struct pollfd pfd = {.fd = STDIN_FILENO, .events = POLLIN};
            int pr = poll(&pfd, 1, 20);
            if (pr > 0) {
                ssize_t r = read(STDIN_FILENO, buf + len, sizeof buf - 1 - len);
                if (r == 0)
                    eof = true;
                else if (r > 0)
                    len += (size_t)r;
                else if (errno != EINTR && errno != EAGAIN)
                    return fail(EX_INPUT, "session: standard input: %s", strerror(errno));
            } else if (pr < 0 && errno != EINTR) {
                return fail(EX_INPUT, "session: standard input: %s", strerror(errno));
            }
            /* between lines: stay alive and follow discovery */
            dds_assert_liveliness(c->pp);
            pump_discovery(c);
            continue;
        }
        if (!nl && len == 0)
            break; /* end of input */
        size_t n = nl ? (size_t)(nl - buf) : len;
        bool whole = nl != NULL || eof;
        memcpy(line, buf, n);
        line[n] = 0;
        len -= nl ? n + 1 : n;
        memmove(buf, buf + (nl ? n + 1 : n), len);
        if (!whole || overlong) { /* a line longer than the buffer: refused whole */
            overlong = !whole;
            if (whole) {
                lineno++;
                verbs++;
                failed++;
                int rc = fail(EX_USAGEX, "session: line %d is longer than %zu bytes", lineno,
                              sizeof buf - 2);
                first_rc = first_rc ? first_rc : rc;
                printf("session: line %d exit %d\n", lineno, rc);
            }
            continue;
        }
        lineno++;
        bool blank = false;
        int rc = session_line(c, line, &blank);
        if (blank)
            continue;
        verbs++;
        fflush(stdout);
        printf("session: line %d exit %d\n", lineno, rc);
        if (rc) {
            failed++;
            first_rc = first_rc ? first_rc : rc;
        }
    }
    printf("session: end: %d verb%s, %d failed%s\n", verbs, verbs == 1 ? "" : "s", failed,
           interrupted ? " (interrupted)" : "");
    return first_rc;
}

int main(int argc, char **argv)
{
    if (dbw_version_arg(argc, argv, "dbw-console"))
        return 0;
    static struct console c;
    c.dds.liveliness_lease_s = 1.0;
    c.dds.deadline_s = 1.0;
    c.dds.security = true;
    c.timeout_s = 5.0;
    c.interval_s = 1.0;
    c.start_s = now_s();
    long expect = 0;
    const char *sec_dir = NULL;
    c.identity = "console";
    static char f[6][4096];
    const char *explicit_files[6] = {0};
    int i = 1;
    for (; i < argc && argv[i][0] == '-' && argv[i][1] == '-'; i++) {
        const char *a = argv[i];
        if (!strcmp(a, "--help")) {
            usage(stdout);
            return 0;
        }
        if (!strcmp(a, "--no-security")) {
            c.dds.security = false;
            continue;
        }
        if (!strcmp(a, "--follow")) {
            c.follow = true;
            continue;
        }
        if (!strcmp(a, "--stats")) {
            c.stats = true;
            continue;
        }
        if (i + 1 >= argc) {
            usage(stderr);
            return EX_USAGEX;
        }
        const char *v = argv[++i];
        if (!strcmp(a, "--domain"))
            c.dds.domain_id = (uint32_t)strtoul(v, NULL, 10);
        else if (!strcmp(a, "--config"))
            c.dds.dds_config = v;
        else if (!strcmp(a, "--sec-dir"))
            sec_dir = v;
        else if (!strcmp(a, "--identity"))
            c.identity = v;
        else if (!strcmp(a, "--ca"))
            explicit_files[0] = v;
        else if (!strcmp(a, "--cert"))
            explicit_files[1] = v;
        else if (!strcmp(a, "--key"))
            explicit_files[2] = v;
        else if (!strcmp(a, "--perm-ca"))
            explicit_files[3] = v;
        else if (!strcmp(a, "--governance"))
            explicit_files[4] = v;
        else if (!strcmp(a, "--permissions"))
            explicit_files[5] = v;
        else if (!strcmp(a, "--timeout"))
            c.timeout_s = strtod(v, NULL);
        else if (!strcmp(a, "--lease")) /* the telemetry deadline requested = lease */
            c.dds.liveliness_lease_s = c.dds.deadline_s = strtod(v, NULL);
        else if (!strcmp(a, "--issuer"))
            dbw_op_strlcpy(c.issuer, v, sizeof c.issuer);
        else if (!strcmp(a, "--count"))
            c.count = strtol(v, NULL, 10);
        else if (!strcmp(a, "--interval"))
            c.interval_s = strtod(v, NULL);
        else if (!strcmp(a, "--expect"))
            expect = strtol(v, NULL, 10);
        else if (!strcmp(a, "--vehicle") || !strcmp(a, "--request-vehicle")) {
            struct dbw_error e = {0};
            if (dbw_op_validate_vehicle_name(v, &e) != DBW_OK)
                return fail(EX_USAGEX, "%s: %s", a, e.msg);
            if (!strcmp(a, "--vehicle")) {
                c.vehicle_opt = v;
            } else {
                dbw_op_strlcpy(c.req_vehicle, v, sizeof c.req_vehicle);
                c.req_vehicle_set = true;
            }
        } else {
            fprintf(stderr, "dbw-console: unknown option %s\n", a);
            usage(stderr);
            return EX_USAGEX;
        }
    }
    if (i >= argc) {
        usage(stderr);
        return EX_USAGEX;
    }
    if (!(c.timeout_s > 0 && c.timeout_s <= 3600) ||
        !(c.dds.liveliness_lease_s >= 0.05 && c.dds.liveliness_lease_s <= 60))
        return fail(EX_USAGEX, "--timeout must be in (0, 3600] s and --lease in [0.05, 60] s");
    if (!(c.interval_s >= 0.05 && c.interval_s <= 3600) || expect < 0 || expect > FLEET_MAX)
        return fail(EX_USAGEX, "--interval must be in [0.05, 3600] s and --expect in [0, %d]",
                    FLEET_MAX);
    if (!c.issuer[0]) {
        char host[64] = "host";
        gethostname(host, sizeof host - 1);
        host[sizeof host - 1] = 0;
        snprintf(c.issuer, sizeof c.issuer, "console-%.16s-%d", host, (int)getpid());
    }
    if (c.dds.security) {
        const char *fmt[6] = {"%s/ca.pem", "%s/%s/cert.pem",    "%s/%s/key.pem",
                              "%s/ca.pem", "%s/governance.p7s", "%s/%s/permissions.p7s"};
        for (int k = 0; k < 6; k++) {
            if (explicit_files[k])
                dbw_op_strlcpy(f[k], explicit_files[k], sizeof f[k]);
            else if (sec_dir) {
                if (k == 0 || k == 3 || k == 4)
                    snprintf(f[k], sizeof f[k], fmt[k], sec_dir);
                else
                    snprintf(f[k], sizeof f[k], fmt[k], sec_dir, c.identity);
            } else {
                return fail(EX_USAGEX,
                            "security is on: give --sec-dir DIR [--identity NAME] (or the six file "
                            "options), or --no-security");
            }
        }
        c.dds.identity_ca = f[0];
        c.dds.identity_cert = f[1];
        c.dds.private_key = f[2];
        c.dds.permissions_ca = f[3];
        c.dds.governance = f[4];
        c.dds.permissions = f[5];
    } else {
        c.identity = NULL;
    }

    struct verb v = {.cmd = argv[i], .nargs = argc - i - 1, .args = argv + i + 1};
    bool session = !strcmp(v.cmd, "session");
    if (session && v.nargs > 0)
        return fail(EX_USAGEX, "session takes no arguments (its verbs come on standard input)");
    if (session && c.follow)
        return fail(EX_USAGEX, "--follow is not for a session (events ends after its history)");
    int rc = session ? 0 : check_verb(&c, &v, false); /* usage errors before joining the domain */
    if (rc)
        return rc;
    signal(SIGINT, on_sigint);
    signal(SIGTERM, on_sigint);
    dds_set_log_sink(log_sink, NULL);
    rc = open_domain(&c);
    if (!rc && session)
        rc = cmd_session(&c);
    else if (!rc && !strcmp(v.cmd, "fleet"))
        rc = cmd_fleet(&c, expect);
    else if (!rc)
        rc = run_verb(&c, &v);
    close_session(&c);
    return rc;
}
