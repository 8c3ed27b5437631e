/* dbw_op_validate.h: the operator's requests as plain C structs, and their
 * validation (pure functions: no I/O, no clock, no allocation, no DDS).
 *
 * Every request is checked whole: the first problem found rejects it, and
 * the reason (struct dbw_error) names the offending index or key. Nothing is
 * half-applied: a caller applies a request only after DBW_OK.
 *
 * Used by the daemon-side bridge (dbw_op_bridge.c) before a request reaches
 * the daemon's callbacks, by dbw-console before sending (early, friendlier
 * errors), and by the test peer. A path file is read by the one path parser
 * of every entry point, dbw_cfg_path_load (src/config/dbw_cfg_path.h). */
#ifndef DBW_OP_VALIDATE_H
#define DBW_OP_VALIDATE_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "common/dbw_status.h"

#define DBW_OP_PATH_MAX_POINTS 4096 /* = dbw_msgs::msg::dds_::PATH_MAX_POINTS */
#define DBW_OP_ISSUER_LEN 32        /* char[] size incl. NUL (IDL string<31>) */
#define DBW_OP_REASON_LEN 256       /* char[] size incl. NUL (IDL string<255>) */
#define DBW_OP_VEHICLE_LEN 32       /* char[] size incl. NUL (IDL string<31>) */

/* Command kinds (= IDL CMD_*). */
enum dbw_op_cmd_kind {
    DBW_OP_CMD_START = 1,
    DBW_OP_CMD_STOP = 2,
    DBW_OP_CMD_ESTOP = 3,
    DBW_OP_CMD_SET_SPEED = 4,
};

struct dbw_op_command {
    uint64_t command_id;
    char issuer[DBW_OP_ISSUER_LEN];
    uint8_t kind; /* enum dbw_op_cmd_kind */
    double value; /* SET_SPEED: m/s */
};

struct dbw_op_waypoint {
    double x_m;
    double y_m;
    double speed_m_s; /* meaningful only if has_speed */
    bool has_speed;
};

/* A path as received: points[0..n-1], owned by the caller of the callback. */
struct dbw_op_path {
    uint64_t command_id;
    char issuer[DBW_OP_ISSUER_LEN];
    size_t n;
    const struct dbw_op_waypoint *points;
};

/* Tuning keys: bit i of set_mask selects the i-th field (same order as the
 * IDL Tuning_ and as dbw_op_tune_keys()). */
enum dbw_op_tune_bit {
    DBW_OP_TUNE_N2_YL,
    DBW_OP_TUNE_N2_THETA,
    DBW_OP_TUNE_NU,
    DBW_OP_TUNE_Q_Y,
    DBW_OP_TUNE_Q_THETA,
    DBW_OP_TUNE_R,
    DBW_OP_TUNE_LOOKAHEAD_BASE_M,
    DBW_OP_TUNE_LOOKAHEAD_GAIN,
    DBW_OP_TUNE_LOOKAHEAD_MIN_M,
    DBW_OP_TUNE_LOOKAHEAD_MAX_M,
    DBW_OP_TUNE_STEER_MAX_RAD,
    DBW_OP_TUNE_STEER_RATE_MAX_RAD_S,
    DBW_OP_TUNE_SPEED_MAX_M_S,
    DBW_OP_TUNE_COUNT
};
#define DBW_OP_TUNE_ALL ((UINT32_C(1) << DBW_OP_TUNE_COUNT) - 1)

/* Controller tuning. Lookahead law (Pure-Pursuit approach path):
 *   lookahead = clamp(lookahead_base_m + lookahead_gain * |lateral distance to
 *               the path|, lookahead_min_m, lookahead_max_m)
 * (lookahead_gain = 0: the constant lookahead of the paper's experiment 1). */
struct dbw_op_tuning {
    uint64_t command_id;
    char issuer[DBW_OP_ISSUER_LEN];
    uint32_t set_mask; /* which fields are meant (DBW_OP_TUNE_*) */
    int32_t n2_yl;     /* [N2yL] lateral-position prediction horizon */
    int32_t n2_theta;  /* [N2theta] heading prediction horizon */
    int32_t nu;        /* [Nu] control horizon */
    double q_y;        /* [Qb] weight of the lateral error */
    double q_theta;    /* [Qb] weight of the heading error */
    double r;          /* [Rb] weight of the steering increments */
    double lookahead_base_m;
    double lookahead_gain; /* m of lookahead per m of distance to the path */
    double lookahead_min_m;
    double lookahead_max_m;
    double steer_max_rad;        /* |delta| limit used by the law */
    double steer_rate_max_rad_s; /* steering-rate limit used by the law */
    double speed_max_m_s;        /* speed limit of the run */
};

/* One entry of the tuning bound table. */
struct dbw_op_tune_key {
    const char *key;  /* "r", "n2_yl", ... */
    unsigned bit;     /* enum dbw_op_tune_bit */
    bool is_int;      /* int32_t field, else double */
    size_t offset;    /* offsetof(struct dbw_op_tuning, field) */
    double min, max;  /* inclusive bounds */
    const char *unit; /* "", "m", "rad", ... */
};

/* Limits of the validation that come from the vehicle/daemon configuration. */
struct dbw_op_limits {
    double speed_max_m_s;   /* commands and path speeds: [0, speed_max_m_s] */
    size_t path_max_points; /* <= DBW_OP_PATH_MAX_POINTS */
};

/* Defaults: Mini-Baja top speed 2.77 m/s (10 km/h), 4096 points. */
void dbw_op_limits_default(struct dbw_op_limits *lim);

/* Validate a path: lim->path_max_points >= n >= 2, the rules every path of
 * every entry point obeys (src/config/dbw_cfg_path.h: finite coordinates
 * within +-100 km, finite speeds >= 0, consecutive points at least 1 mm
 * apart, at most 1000 m long and 25000 samples once resampled: "path: path is
 * 99999 m long: the limit is 1000 m"), and given speeds within
 * [0, speed_max_m_s]. Returns DBW_OK or DBW_E_NUMERIC / DBW_E_RANGE /
 * DBW_E_INVALID_ARG with a reason naming the point index (0-based, "path
 * point 7: ..."). Allocates nothing. */
dbw_status_t dbw_op_validate_path(const struct dbw_op_waypoint *pts, size_t n,
                                  const struct dbw_op_limits *lim, struct dbw_error *err);

/* Validate a (partial) tuning: set_mask names only known bits (at least one),
 * every field with its bit set is finite and within its bound table entry,
 * and where both sides of a cross-field rule are set (lookahead_min_m <=
 * lookahead_max_m, nu <= max(n2_yl, n2_theta)) it holds. The reason names
 * the key ("r = 2e+07 outside [0.001, 1e+06]"). */
dbw_status_t dbw_op_validate_tuning(const struct dbw_op_tuning *t, struct dbw_error *err);

/* out = cur with the fields of upd->set_mask replaced by upd's, then the
 * whole result validated (every field, every cross-field rule); out's
 * set_mask is DBW_OP_TUNE_ALL and its id/issuer are upd's. On failure out is
 * left untouched. out may alias cur. */
dbw_status_t dbw_op_tuning_merge(const struct dbw_op_tuning *cur, const struct dbw_op_tuning *upd,
                                 struct dbw_op_tuning *out, struct dbw_error *err);

/* The defaults: the paper's experiment 2 (N2 = [30 30], Nu = 30, Q = I,
 * R = 10, adaptive lookahead), Mini-Baja limits; set_mask = DBW_OP_TUNE_ALL. */
void dbw_op_tuning_defaults(struct dbw_op_tuning *t);

/* The bound table (DBW_OP_TUNE_COUNT entries, in bit order). */
const struct dbw_op_tune_key *dbw_op_tune_keys(size_t *n);

/* Parse "KEY=VALUE" (as typed after `dbw-console tune`) into t: finds the
 * key, parses the number whole (integers for horizons), checks its bound and
 * sets its bit in t->set_mask. DBW_E_INVALID_ARG for an unknown key,
 * DBW_E_PARSE for a malformed value, DBW_E_RANGE outside the bounds. */
dbw_status_t dbw_op_tuning_set_kv(struct dbw_op_tuning *t, const char *kv, struct dbw_error *err);

/* Like dbw_op_tuning_set_kv but without the bound check (dbw-console sends
 * the value as typed; the vehicle's validation is the authority). */
dbw_status_t dbw_op_tuning_parse_kv(struct dbw_op_tuning *t, const char *kv, struct dbw_error *err);

/* Read a field of t by bit, as double (integers converted). */
double dbw_op_tuning_get(const struct dbw_op_tuning *t, unsigned bit);

/* Validate a command: known kind; SET_SPEED value finite and within
 * [0, lim->speed_max_m_s]. */
dbw_status_t dbw_op_validate_command(const struct dbw_op_command *c,
                                     const struct dbw_op_limits *lim, struct dbw_error *err);

/* Validate a vehicle's name (the daemon's [dds] vehicle, dbw-console
 * --vehicle): 1..31 characters, a letter first, then letters, digits and
 * single underscores (a ROS 2 namespace token: the vehicle's topics are
 * rt/NAME/dbw/..., ROS 2's /NAME/dbw/...). "" (no name: one vehicle on the
 * domain, topics rt/dbw/...) is valid. DBW_E_INVALID_ARG naming the rule broken. */
dbw_status_t dbw_op_validate_vehicle_name(const char *name, struct dbw_error *err);

/* Stable lower-case name of a command kind ("start", ...; "unknown"). */
const char *dbw_op_cmd_name(unsigned kind);

#endif
