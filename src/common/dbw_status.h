/* dbw_status.h: the one result enum of the project, and a result that carries
 * a reason.
 *
 * Every fallible function returns a dbw_status_t (DBW_OK is 0). Functions that
 * can explain a failure also fill a struct dbw_error, whose message names the
 * offending thing (file:line, key, frame ID, signal, ...). */
#ifndef DBW_STATUS_H
#define DBW_STATUS_H

#include <stddef.h>

#ifdef __cplusplus
extern "C" {
#endif

typedef enum dbw_status {
    DBW_OK = 0,
    DBW_E_INVALID_ARG,   /* caller passed a bad argument (NULL, NaN, size) */
    DBW_E_RANGE,         /* a value outside its documented range */
    DBW_E_PARSE,         /* malformed text input (config, path, scenario) */
    DBW_E_IO,            /* a system call failed; errno in the message */
    DBW_E_NO_DEVICE,     /* CAN interface missing or down */
    DBW_E_AGAIN,         /* nothing to do now (non-blocking I/O) */
    DBW_E_NOBUFS,        /* a bounded queue or kernel buffer is full */
    DBW_E_TIMEOUT,       /* an input or peer is older than its timeout */
    DBW_E_CRC,           /* E2E: CRC-8 mismatch */
    DBW_E_COUNTER,       /* E2E: alive counter repeated or skipped */
    DBW_E_DLC,           /* E2E: wrong data length for the frame ID */
    DBW_E_UNKNOWN_ID,    /* a frame ID the contract does not know */
    DBW_E_INFEASIBLE,    /* an optimisation problem has no solution */
    DBW_E_NUMERIC,       /* NaN/inf or a singular matrix in a computation */
    DBW_E_STATE,         /* operation not allowed in the current mode */
    DBW_E_UNSCHEDULABLE, /* the task table fails its analysis */
    DBW_E_PERM,          /* not permitted (RT scheduling, security) */
    DBW_E_NOMEM,         /* allocation failed (start-up only) */
    DBW_E_INTERNAL,      /* a broken invariant: a bug */
    DBW_E_AUTH,          /* SecOC: a frame failed authentication or freshness */
    DBW_STATUS_COUNT
} dbw_status_t;

/* A failure with its reason. msg is always NUL-terminated. */
struct dbw_error {
    dbw_status_t status;
    char msg[256];
};

/* Short stable name of a status ("ok", "crc", ...); never NULL. */
const char *dbw_status_name(dbw_status_t s);

/* Set err (if not NULL) to status s with a printf-style reason; returns s.
 * Usable from hot paths: formats into the fixed buffer, never allocates. */
dbw_status_t dbw_error_set(struct dbw_error *err, dbw_status_t s, const char *fmt, ...)
    __attribute__((format(printf, 3, 4)));

#ifdef __cplusplus
}
#endif

#endif
