/* dbw_op_dds.c: topics, QoS, domain configuration and liveliness
 * bookkeeping shared by the bridge and dbw-console. */
#include "operator/dbw_op_dds.h"

#include <errno.h>
#include <limits.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

/* The topics' names within a vehicle's namespace: rt/dbw/NAME on a
 * one-vehicle domain, rt/VEHICLE/dbw/NAME on a fleet (ROS 2's /VEHICLE/dbw/NAME). */
static const struct {
    const char *name;
    const dds_topic_descriptor_t *desc;
} topics[DBW_OP_T_COUNT] = {
    [DBW_OP_T_TELEMETRY] = {"telemetry", &dbw_msgs_msg_dds__Telemetry__desc},
    [DBW_OP_T_TASK_STATS] = {"task_stats", &dbw_msgs_msg_dds__TaskStats__desc},
    [DBW_OP_T_COMMAND] = {"command", &dbw_msgs_msg_dds__Command__desc},
    [DBW_OP_T_PATH] = {"path", &dbw_msgs_msg_dds__Path__desc},
    [DBW_OP_T_TUNING] = {"tuning", &dbw_msgs_msg_dds__Tuning__desc},
    [DBW_OP_T_ACK] = {"command_ack", &dbw_msgs_msg_dds__CommandAck__desc},
    [DBW_OP_T_EVENT] = {"event", &dbw_msgs_msg_dds__Event__desc},
    [DBW_OP_T_RUN_LOG] = {"run_log", &dbw_msgs_msg_dds__RunLog__desc},
    [DBW_OP_T_PATH_ACTIVE] = {"path_active", &dbw_msgs_msg_dds__Path__desc},
    [DBW_OP_T_TUNING_ACTIVE] = {"tuning_active", &dbw_msgs_msg_dds__Tuning__desc},
};

/* Every thread Cyclone 0.10 may create (see its config reference,
 * Threads/Thread[@Name]); all are pinned to the timeshare class so that a
 * daemon started with an RT policy (unit file, chrt) never runs DDS work at
 * an RT priority. (Names Cyclone does not know make it refuse the config.) The application thread
 * that calls the bridge is the daemon's own normal thread. */
static const char *const cyclone_threads[] = {
    "gc", "recv", "tev", "dq.builtins", "dq.user", "lease", "fsm", "xmit.user",
};

const char *dbw_op_dds_topic_base(enum dbw_op_topic t)
{
    return (unsigned)t < DBW_OP_T_COUNT ? topics[t].name : "?";
}

const char *dbw_op_dds_topic_name(const char *vehicle, enum dbw_op_topic t,
                                  char out[DBW_OP_TOPIC_NAME_LEN])
{
    if (vehicle && *vehicle)
        snprintf(out, DBW_OP_TOPIC_NAME_LEN, "rt/%.31s/dbw/%s", vehicle, dbw_op_dds_topic_base(t));
    else
        snprintf(out, DBW_OP_TOPIC_NAME_LEN, "rt/dbw/%s", dbw_op_dds_topic_base(t));
    return out;
}

bool dbw_op_dds_topic_vehicle(const char *topic_name, enum dbw_op_topic t,
                              char vehicle[DBW_OP_VEHICLE_LEN])
{
    if (!topic_name || strncmp(topic_name, "rt/", 3) != 0)
        return false;
    const char *rest = topic_name + 3;
    char tail[DBW_OP_TOPIC_NAME_LEN];
    snprintf(tail, sizeof tail, "dbw/%s", dbw_op_dds_topic_base(t));
    if (strcmp(rest, tail) == 0) { /* rt/dbw/NAME: the one vehicle without a name */
        vehicle[0] = 0;
        return true;
    }
    const char *slash = strchr(rest, '/');
    size_t n = slash ? (size_t)(slash - rest) : 0;
    if (n == 0 || n >= DBW_OP_VEHICLE_LEN || strcmp(slash + 1, tail) != 0)
        return false;
    memcpy(vehicle, rest, n);
    vehicle[n] = 0;
    return dbw_op_validate_vehicle_name(vehicle, NULL) == DBW_OK;
}

void dbw_op_strlcpy(char *dst, const char *src, size_t cap)
{
    if (cap == 0)
        return;
    size_t n = src ? strnlen(src, cap - 1) : 0;
    if (n)
        memcpy(dst, src, n);
    dst[n] = 0;
}

struct sbuf {
    char *p;
    size_t cap, len;
    bool overflow;
};

__attribute__((format(printf, 2, 3))) static void sb_add(struct sbuf *b, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    size_t room = b->cap > b->len ? b->cap - b->len : 0;
    int n = vsnprintf(b->p + b->len, room, fmt, ap);
    va_end(ap);
    if (n < 0 || (size_t)n >= room)
        b->overflow = true;
    else
        b->len += (size_t)n;
}

static dbw_status_t abs_file(const char *what, const char *path, char *out, struct dbw_error *err)
{
    if (!path || !*path)
        return dbw_error_set(err, DBW_E_INVALID_ARG, "security: no %s file given", what);
    if (!realpath(path, out))
        return dbw_error_set(err, DBW_E_IO, "security: %s file '%s': %s", what, path,
                             strerror(errno));
    if (access(out, R_OK) != 0)
        return dbw_error_set(err, DBW_E_IO, "security: %s file '%s' not readable: %s", what, path,
                             strerror(errno));
    return DBW_OK;
}

dbw_status_t dbw_op_dds_compose_config(const struct dbw_op_dds_config *c, char *out, size_t cap,
                                       struct dbw_error *err)
{
    struct sbuf b = {out, cap, 0, false};
    const char *user = c->dds_config ? c->dds_config : getenv("CYCLONEDDS_URI");
    if (user && *user)
        sb_add(&b, "%s,", user);
    sb_add(&b, "<CycloneDDS><Domain Id=\"any\"><Threads>");
    for (size_t i = 0; i < sizeof cyclone_threads / sizeof cyclone_threads[0]; i++)
        sb_add(&b,
               "<Thread Name=\"%s\"><Scheduling><Class>timeshare</Class><Priority>0</Priority>"
               "</Scheduling></Thread>",
               cyclone_threads[i]);
    /* one receive thread ("recv"): the extra ones (recvUC, recvMC) cannot
     * be named in Threads and would inherit the creator's policy */
    sb_add(&b,
           "</Threads><Internal><MultipleReceiveThreads>false</MultipleReceiveThreads></Internal>"
           "</Domain></CycloneDDS>");
    if (c->security) {
        char ica[PATH_MAX], crt[PATH_MAX], key[PATH_MAX], pca[PATH_MAX], gov[PATH_MAX],
            perm[PATH_MAX];
        dbw_status_t s;
        if ((s = abs_file("identity CA", c->identity_ca, ica, err)) != DBW_OK ||
            (s = abs_file("identity certificate", c->identity_cert, crt, err)) != DBW_OK ||
            (s = abs_file("private key", c->private_key, key, err)) != DBW_OK ||
            (s = abs_file("permissions CA", c->permissions_ca, pca, err)) != DBW_OK ||
            (s = abs_file("governance", c->governance, gov, err)) != DBW_OK ||
            (s = abs_file("permissions", c->permissions, perm, err)) != DBW_OK)
            return s;
        sb_add(&b,
               ",<CycloneDDS><Domain Id=\"any\"><Security>"
               "<Authentication>"
               "<Library path=\"dds_security_auth\" initFunction=\"init_authentication\" "
               "finalizeFunction=\"finalize_authentication\"/>"
               "<IdentityCA>file:%s</IdentityCA>"
               "<IdentityCertificate>file:%s</IdentityCertificate>"
               "<PrivateKey>file:%s</PrivateKey>"
               "</Authentication>"
               "<AccessControl>"
               "<Library path=\"dds_security_ac\" initFunction=\"init_access_control\" "
               "finalizeFunction=\"finalize_access_control\"/>"
               "<PermissionsCA>file:%s</PermissionsCA>"
               "<Governance>file:%s</Governance>"
               "<Permissions>file:%s</Permissions>"
               "</AccessControl>"
               "<Cryptographic>"
               "<Library path=\"dds_security_crypto\" initFunction=\"init_crypto\" "
               "finalizeFunction=\"finalize_crypto\"/>"
               "</Cryptographic>"
               "</Security></Domain></CycloneDDS>",
               ica, crt, key, pca, gov, perm);
    }
    if (b.overflow)
        return dbw_error_set(err, DBW_E_NOBUFS,
                             "DDS config: composed configuration exceeds %zu bytes", cap);
    return DBW_OK;
}

dbw_status_t dbw_op_dds_status(dds_return_t rc)
{
    switch (rc) {
    case DDS_RETCODE_OK: return DBW_OK;
    case DDS_RETCODE_NOT_ALLOWED_BY_SECURITY: return DBW_E_PERM;
    case DDS_RETCODE_TIMEOUT: return DBW_E_TIMEOUT;
    case DDS_RETCODE_OUT_OF_RESOURCES: return DBW_E_NOBUFS;
    case DDS_RETCODE_BAD_PARAMETER: return DBW_E_INVALID_ARG;
    case DDS_RETCODE_PRECONDITION_NOT_MET: return DBW_E_STATE;
    default: return DBW_E_IO;
    }
}

dbw_status_t dbw_op_dds_open(const struct dbw_op_dds_config *c, dds_entity_t *participant,
                             struct dbw_error *err)
{
    static char cfg[16384];
    dbw_status_t s = dbw_op_dds_compose_config(c, cfg, sizeof cfg, err);
    if (s != DBW_OK)
        return s;
    dds_entity_t dom = dds_create_domain((dds_domainid_t)c->domain_id, cfg);
    if (dom < 0)
        return dbw_error_set(err, dbw_op_dds_status(dom),
                             "DDS: cannot create domain %u (%s); check the Cyclone config",
                             (unsigned)c->domain_id, dds_strretcode(dom));
    dds_entity_t pp = dds_create_participant((dds_domainid_t)c->domain_id, NULL, NULL);
    if (pp < 0) {
        dds_delete(dom);
        if (c->security)
            return dbw_error_set(
                err, DBW_E_PERM,
                "DDS Security refused the participant on domain %u (%s): identity, "
                "permissions or governance not valid for this CA",
                (unsigned)c->domain_id, dds_strretcode(pp));
        return dbw_error_set(err, dbw_op_dds_status(pp),
                             "DDS: cannot create participant on domain %u (%s)",
                             (unsigned)c->domain_id, dds_strretcode(pp));
    }
    *participant = pp;
    return DBW_OK;
}

dds_entity_t dbw_op_dds_topic(dds_entity_t pp, enum dbw_op_topic t, const char *vehicle)
{
    if ((unsigned)t >= DBW_OP_T_COUNT)
        return DDS_RETCODE_BAD_PARAMETER;
    char name[DBW_OP_TOPIC_NAME_LEN];
    return dds_create_topic(pp, topics[t].desc, dbw_op_dds_topic_name(vehicle, t, name), NULL,
                            NULL);
}

dds_qos_t *dbw_op_dds_qos(enum dbw_op_topic t, bool writer, const struct dbw_op_dds_config *c)
{
    dds_qos_t *q = dds_create_qos();
    const dds_duration_t lease = (dds_duration_t)(c->liveliness_lease_s * 1e9);
    const dds_duration_t deadline = (dds_duration_t)(c->deadline_s * 1e9);
    /* Writers assert liveliness through their participant (the bridge's and
     * the console's poll loops call dds_assert_liveliness), so a hung
     * process, not only a dead one, loses its lease. Readers keep the
     * default request (automatic, infinite) so any writer matches. */
    if (writer)
        dds_qset_liveliness(q, DDS_LIVELINESS_MANUAL_BY_PARTICIPANT, lease);
    switch (t) {
    case DBW_OP_T_TELEMETRY:
        dds_qset_reliability(q, DDS_RELIABILITY_BEST_EFFORT, 0);
        dds_qset_history(q, DDS_HISTORY_KEEP_LAST, 1);
        dds_qset_deadline(q, deadline);
        break;
    case DBW_OP_T_TASK_STATS:
        dds_qset_reliability(q, DDS_RELIABILITY_BEST_EFFORT, 0);
        dds_qset_history(q, DDS_HISTORY_KEEP_LAST, 1);
        break;
    case DBW_OP_T_COMMAND:
        /* every command counts: keep-all, bounded by resource limits; a full
         * writer history makes the (console's) write wait at most 100 ms */
        dds_qset_reliability(q, DDS_RELIABILITY_RELIABLE, DDS_MSECS(100));
        dds_qset_history(q, DDS_HISTORY_KEEP_ALL, 0);
        dds_qset_resource_limits(q, 64, DDS_LENGTH_UNLIMITED, DDS_LENGTH_UNLIMITED);
        break;
    case DBW_OP_T_PATH:
    case DBW_OP_T_TUNING:
    case DBW_OP_T_PATH_ACTIVE:
    case DBW_OP_T_TUNING_ACTIVE:
        dds_qset_reliability(q, DDS_RELIABILITY_RELIABLE, DDS_MSECS(writer ? 10 : 100));
        dds_qset_durability(q, DDS_DURABILITY_TRANSIENT_LOCAL);
        dds_qset_history(q, DDS_HISTORY_KEEP_LAST, 1);
        break;
    case DBW_OP_T_ACK:
        /* transient local: a console's ack reader that the vehicle's writer
         * matches only after it wrote the ack (discovery is not symmetric:
         * the console sees its reader matched first) still gets it; a
         * volatile ack was lost so in hil/run's first command in the TCG VM
         * ("no answer from the vehicle", the path installed) */
        dds_qset_reliability(q, DDS_RELIABILITY_RELIABLE, DDS_MSECS(10));
        dds_qset_durability(q, DDS_DURABILITY_TRANSIENT_LOCAL);
        dds_qset_history(q, DDS_HISTORY_KEEP_LAST, 32);
        break;
    case DBW_OP_T_EVENT:
        dds_qset_reliability(q, DDS_RELIABILITY_RELIABLE, DDS_MSECS(10));
        dds_qset_durability(q, DDS_DURABILITY_TRANSIENT_LOCAL);
        dds_qset_history(q, DDS_HISTORY_KEEP_LAST, 64);
        break;
    case DBW_OP_T_RUN_LOG:
        /* J5, only while stopped: the writer may wait up to 200 ms per chunk */
        dds_qset_reliability(q, DDS_RELIABILITY_RELIABLE, DDS_MSECS(200));
        dds_qset_durability(q, DDS_DURABILITY_TRANSIENT_LOCAL);
        dds_qset_history(q, DDS_HISTORY_KEEP_LAST, 64);
        break;
    case DBW_OP_T_COUNT: break;
    }
    /* Cyclone keeps for late joiners what durability_service.history says
     * (default: the last 1), not what history says: make them agree. */
    int32_t depth = 0;
    dds_history_kind_t hk;
    dds_durability_kind_t dk;
    if (dds_qget_durability(q, &dk) && dk == DDS_DURABILITY_TRANSIENT_LOCAL &&
        dds_qget_history(q, &hk, &depth))
        dds_qset_durability_service(q, 0, DDS_HISTORY_KEEP_LAST, depth, DDS_LENGTH_UNLIMITED,
                                    DDS_LENGTH_UNLIMITED, DDS_LENGTH_UNLIMITED);
    return q;
}

static dds_entity_t make_endpoint(dds_entity_t pp, enum dbw_op_topic t, bool writer,
                                  const struct dbw_op_dds_config *c, dds_listener_t *l,
                                  struct dbw_error *err)
{
    char name[DBW_OP_TOPIC_NAME_LEN];
    dbw_op_dds_topic_name(c->vehicle, t, name);
    dds_entity_t tp = dbw_op_dds_topic(pp, t, c->vehicle);
    if (tp < 0) {
        dbw_error_set(err, dbw_op_dds_status(tp), "DDS: topic %s: %s", name, dds_strretcode(tp));
        return tp;
    }
    dds_qos_t *q = dbw_op_dds_qos(t, writer, c);
    dds_entity_t e = writer ? dds_create_writer(pp, tp, q, l) : dds_create_reader(pp, tp, q, l);
    dds_delete_qos(q);
    if (e < 0)
        dbw_error_set(err, dbw_op_dds_status(e), "DDS: %s of %s refused: %s%s",
                      writer ? "writer" : "reader", name, dds_strretcode(e),
                      e == DDS_RETCODE_NOT_ALLOWED_BY_SECURITY
                          ? " (not in this identity's permissions)"
                          : "");
    return e;
}

dds_entity_t dbw_op_dds_writer(dds_entity_t pp, enum dbw_op_topic t,
                               const struct dbw_op_dds_config *c, struct dbw_error *err)
{
    return make_endpoint(pp, t, true, c, NULL, err);
}

dds_entity_t dbw_op_dds_reader(dds_entity_t pp, enum dbw_op_topic t,
                               const struct dbw_op_dds_config *c, dds_listener_t *listener,
                               struct dbw_error *err)
{
    return make_endpoint(pp, t, false, c, listener, err);
}

/* Listener callbacks: run on Cyclone threads; atomics only. */
static void on_liveliness(dds_entity_t rd, const dds_liveliness_changed_status_t st, void *arg)
{
    (void)rd;
    struct dbw_op_liveness *lv = arg;
    atomic_store(&lv->alive, (int32_t)st.alive_count);
    if (st.alive_count_change > 0)
        atomic_fetch_add(&lv->matched, (uint32_t)st.alive_count_change);
    if (st.not_alive_count_change > 0) {
        /* alive -> not alive: a lease expired (lost) */
        atomic_fetch_add(&lv->lost, (uint32_t)st.not_alive_count_change);
    } else if (st.alive_count_change < 0) {
        /* an alive writer went away without expiring: a clean leave */
        atomic_fetch_add(&lv->left, (uint32_t)(-st.alive_count_change));
    }
}

static void on_deadline(dds_entity_t rd, const dds_requested_deadline_missed_status_t st, void *arg)
{
    (void)rd;
    struct dbw_op_liveness *lv = arg;
    if (st.total_count_change > 0)
        atomic_fetch_add(&lv->deadline_missed, st.total_count_change);
}

dds_listener_t *dbw_op_dds_liveness_listener(struct dbw_op_liveness *lv)
{
    dds_listener_t *l = dds_create_listener(lv);
    dds_lset_liveliness_changed(l, on_liveliness);
    dds_lset_requested_deadline_missed(l, on_deadline);
    return l;
}
