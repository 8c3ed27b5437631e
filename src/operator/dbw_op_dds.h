/* dbw_op_dds.h: the DDS plumbing shared by the daemon-side bridge and
 * dbw-console: topics, per-topic QoS, the Cyclone domain configuration
 * (thread scheduling class, security) and liveliness bookkeeping.
 *
 * Internal to src/operator/ (and the test peer): the daemon includes only
 * dbw_op_bridge.h, never this header nor the generated DDS types. */
#ifndef DBW_OP_DDS_H
#define DBW_OP_DDS_H

#include <stdatomic.h>
#include <stdbool.h>
#include <stdint.h>

#include <dds/dds.h>

#include "common/dbw_status.h"
#include "dbw_msgs.h"
#include "operator/dbw_op_validate.h"

#define DBW_OP_TOPIC_NAME_LEN 64 /* "rt/" + vehicle (<= 31) + "/dbw/" + name, with NUL */

enum dbw_op_topic {
    DBW_OP_T_TELEMETRY,
    DBW_OP_T_TASK_STATS,
    DBW_OP_T_COMMAND,
    DBW_OP_T_PATH,
    DBW_OP_T_TUNING,
    DBW_OP_T_ACK,
    DBW_OP_T_EVENT,
    DBW_OP_T_RUN_LOG,
    DBW_OP_T_PATH_ACTIVE,
    DBW_OP_T_TUNING_ACTIVE,
    DBW_OP_T_COUNT
};

/* Where and how to join the DDS domain (security files are paths). */
struct dbw_op_dds_config {
    uint32_t domain_id;
    const char *vehicle;        /* the vehicle's namespace (topics rt/VEHICLE/dbw/...);
                                   NULL or "": rt/dbw/... (one vehicle on the domain) */
    const char *dds_config;     /* Cyclone config: "file://a.xml", a list, or inline
                                   XML; NULL: $CYCLONEDDS_URI (or Cyclone's defaults) */
    bool security;              /* DDS Security on (all six files required) */
    const char *identity_ca;    /* PEM */
    const char *identity_cert;  /* PEM */
    const char *private_key;    /* PEM */
    const char *permissions_ca; /* PEM */
    const char *governance;     /* S/MIME-signed governance.p7s */
    const char *permissions;    /* S/MIME-signed permissions.p7s */
    double liveliness_lease_s;  /* lease of every writer (manual by participant) */
    double deadline_s;          /* telemetry deadline (writer offers, reader requests) */
};

/* The topic's name within a namespace ("telemetry", "command_ack", ...). */
const char *dbw_op_dds_topic_base(enum dbw_op_topic t);

/* The topic's DDS name for vehicle (validated name, NULL or ""): into out,
 * which is returned: "rt/baja1/dbw/telemetry", or "rt/dbw/telemetry" without
 * a name. */
const char *dbw_op_dds_topic_name(const char *vehicle, enum dbw_op_topic t,
                                  char out[DBW_OP_TOPIC_NAME_LEN]);

/* Whether topic_name is topic t of some vehicle; if so its name into
 * vehicle ("" for rt/dbw/...). Names that are not valid vehicle names are not. */
bool dbw_op_dds_topic_vehicle(const char *topic_name, enum dbw_op_topic t,
                              char vehicle[DBW_OP_VEHICLE_LEN]);

/* Compose the Cyclone configuration string for c: the user's config first,
 * then a fragment that puts every Cyclone thread in the normal (timeshare)
 * scheduling class, then (security on) the Security section with the six
 * files as absolute file: URIs. Fails with DBW_E_IO naming a missing
 * security file, DBW_E_NOBUFS if out (cap bytes) is too small. */
dbw_status_t dbw_op_dds_compose_config(const struct dbw_op_dds_config *c, char *out, size_t cap,
                                       struct dbw_error *err);

/* Create the domain (with the composed config) and one participant in it.
 * Start-up only (allocates, may take a while with security). Refusals by
 * DDS Security (bad certificate, permissions not signed by the CA, ...) come
 * back as DBW_E_PERM. */
dbw_status_t dbw_op_dds_open(const struct dbw_op_dds_config *c, dds_entity_t *participant,
                             struct dbw_error *err);

/* Find-or-create vehicle's topic t in participant pp (negative dds_return_t on failure). */
dds_entity_t dbw_op_dds_topic(dds_entity_t pp, enum dbw_op_topic t, const char *vehicle);

/* The QoS of topic t for a writer (writer = true) or a reader, per the
 * table in src/operator/README.md. Caller deletes it (dds_delete_qos). */
dds_qos_t *dbw_op_dds_qos(enum dbw_op_topic t, bool writer, const struct dbw_op_dds_config *c);

/* Create a writer/reader of topic t of vehicle c->vehicle with its QoS and
 * an optional listener.
 * Returns the entity or a negative dds_return_t; err names the topic. */
dds_entity_t dbw_op_dds_writer(dds_entity_t pp, enum dbw_op_topic t,
                               const struct dbw_op_dds_config *c, struct dbw_error *err);
dds_entity_t dbw_op_dds_reader(dds_entity_t pp, enum dbw_op_topic t,
                               const struct dbw_op_dds_config *c, dds_listener_t *listener,
                               struct dbw_error *err);

/* Liveliness of the remote writers matched by one reader, maintained by a
 * listener on a Cyclone thread (atomics only: no lock, no daemon state). */
struct dbw_op_liveness {
    _Atomic int32_t alive; /* writers alive now */
    _Atomic uint32_t lost; /* writers whose lease expired (not a clean leave) */
    _Atomic uint32_t left; /* writers that went away cleanly */
    _Atomic uint32_t deadline_missed;
    _Atomic uint32_t matched; /* writers ever seen alive */
};

/* A listener updating lv (liveliness changed, requested deadline missed). The
 * caller deletes it (dds_delete_listener) once the entities using it exist:
 * Cyclone copies a listener into each entity created with it. */
dds_listener_t *dbw_op_dds_liveness_listener(struct dbw_op_liveness *lv);

/* Map a negative dds_return_t to a dbw status (DDS_RETCODE_NOT_ALLOWED_BY_SECURITY -> DBW_E_PERM).
 */
dbw_status_t dbw_op_dds_status(dds_return_t rc);

/* Bounded copy of a C string into a fixed char[] (always NUL-terminated). */
void dbw_op_strlcpy(char *dst, const char *src, size_t cap);

#endif
