/* dbw_status.c: names of the status enum and the reason formatter. */
#include "common/dbw_status.h"

#include <stdarg.h>
#include <stdio.h>

static const char *const status_names[DBW_STATUS_COUNT] = {
    [DBW_OK] = "ok",
    [DBW_E_INVALID_ARG] = "invalid-argument",
    [DBW_E_RANGE] = "out-of-range",
    [DBW_E_PARSE] = "parse-error",
    [DBW_E_IO] = "io-error",
    [DBW_E_NO_DEVICE] = "no-device",
    [DBW_E_AGAIN] = "again",
    [DBW_E_NOBUFS] = "no-buffers",
    [DBW_E_TIMEOUT] = "timeout",
    [DBW_E_CRC] = "crc",
    [DBW_E_COUNTER] = "counter",
    [DBW_E_DLC] = "dlc",
    [DBW_E_UNKNOWN_ID] = "unknown-id",
    [DBW_E_INFEASIBLE] = "infeasible",
    [DBW_E_NUMERIC] = "numeric",
    [DBW_E_STATE] = "state",
    [DBW_E_UNSCHEDULABLE] = "unschedulable",
    [DBW_E_PERM] = "permission",
    [DBW_E_NOMEM] = "no-memory",
    [DBW_E_INTERNAL] = "internal",
    [DBW_E_AUTH] = "auth",
};

const char *dbw_status_name(dbw_status_t s)
{
    if ((unsigned)s >= DBW_STATUS_COUNT || !status_names[s])
        return "unknown-status";
    return status_names[s];
}

dbw_status_t dbw_error_set(struct dbw_error *err, dbw_status_t s, const char *fmt, ...)
{
    if (err) {
        va_list ap;
        va_start(ap, fmt);
        err->status = s;
        vsnprintf(err->msg, sizeof err->msg, fmt, ap);
        va_end(ap);
    }
    return s;
}
