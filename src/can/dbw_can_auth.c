/* dbw_can_auth.c: authenticated command frames and the freshness sync
 * (protocol in the header). */
#include "can/dbw_can_auth.h"

#include <errno.h>
#include <fcntl.h>
#include <inttypes.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#define STATE_TAG "dbw-auth-epoch "

static const struct dbw_can_secoc_cfg profile = {
    .mac_bits = DBW_CAN_AUTH_MAC_BITS,
    .fv_bits = DBW_CAN_AUTH_FV_BITS,
    .window = DBW_CAN_AUTH_WINDOW,
};

/* Read "dbw-auth-epoch N\n" from path into *epoch; a missing file gives 0
 * (a first start). */
static dbw_status_t state_read(const char *path, uint64_t *epoch, struct dbw_error *err)
{
    *epoch = 0;
    int fd = open(path, O_RDONLY | O_CLOEXEC);
    if (fd < 0) {
        if (errno == ENOENT)
            return DBW_OK;
        return dbw_error_set(err, DBW_E_IO, "freshness state %s: %s", path, strerror(errno));
    }
    char buf[64];
    ssize_t n = read(fd, buf, sizeof buf - 1);
    int e = errno;
    close(fd);
    if (n < 0)
        return dbw_error_set(err, DBW_E_IO, "freshness state %s: %s", path, strerror(e));
    buf[n] = '\0';
    size_t tag = strlen(STATE_TAG);
    char *end = NULL;
    errno = 0;
    unsigned long long v = 0;
    bool ok =
        (size_t)n > tag && strncmp(buf, STATE_TAG, tag) == 0 && buf[tag] >= '0' && buf[tag] <= '9';
    if (ok) {
        v = strtoull(buf + tag, &end, 10);
        ok = errno == 0 && (*end == '\0' || (end[0] == '\n' && end[1] == '\0'));
    }
    if (!ok)
        return dbw_error_set(err, DBW_E_PARSE,
                             "freshness state %s: not one line \"" STATE_TAG "N\" (N decimal)",
                             path);
    if (v > DBW_CAN_AUTH_EPOCH_MAX)
        return dbw_error_set(err, DBW_E_RANGE, "freshness state %s: epoch %llu above %" PRIu64,
                             path, v, DBW_CAN_AUTH_EPOCH_MAX);
    *epoch = v;
    return DBW_OK;
}

/* Write "dbw-auth-epoch N\n" to path durably: a temporary file beside it,
 * fsync, renamed over it, fsync of the folder. */
static dbw_status_t state_write(const char *path, uint64_t epoch, struct dbw_error *err)
{
    char tmp[DBW_CAN_AUTH_PATH_MAX + 8];
    if (snprintf(tmp, sizeof tmp, "%s.tmp", path) >= (int)sizeof tmp)
        return dbw_error_set(err, DBW_E_RANGE, "freshness state %s: path too long", path);
    int fd = open(tmp, O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0600);
    if (fd < 0)
        return dbw_error_set(err, DBW_E_IO, "freshness state %s: %s", tmp, strerror(errno));
    char line[64];
    int len = snprintf(line, sizeof line, STATE_TAG "%" PRIu64 "\n", epoch);
    bool ok = write(fd, line, (size_t)len) == len && fsync(fd) == 0;
    int e = errno;
    if (close(fd) != 0 && ok) {
        ok = false;
        e = errno;
    }
    if (!ok || rename(tmp, path) != 0) {
        if (ok)
            e = errno;
        unlink(tmp);
        return dbw_error_set(err, DBW_E_IO, "freshness state %s: %s", path, strerror(e));
    }
    char dir[DBW_CAN_AUTH_PATH_MAX];
    snprintf(dir, sizeof dir, "%s", path);
    char *slash = strrchr(dir, '/');
    if (slash == dir)
        slash[1] = '\0';
    else if (slash)
        *slash = '\0';
    else
        snprintf(dir, sizeof dir, ".");
    int dfd = open(dir, O_RDONLY | O_DIRECTORY | O_CLOEXEC);
    if (dfd < 0 || fsync(dfd) != 0) {
        e = errno;
        if (dfd >= 0)
            close(dfd);
        return dbw_error_set(err, DBW_E_IO, "freshness state %s: folder %s: %s", path, dir,
                             strerror(e));
    }
    close(dfd);
    return DBW_OK;
}

static dbw_status_t open_common(struct dbw_can_auth *a, const char *key_path,
                                const char *state_path, struct dbw_error *err)
{
    if (!a || !key_path)
        return dbw_error_set(err, DBW_E_INVALID_ARG, "auth open: NULL argument");
    memset(a, 0, sizeof *a);
    if (state_path && strlen(state_path) >= sizeof a->state_path)
        return dbw_error_set(err, DBW_E_RANGE, "freshness state %s: longer than %d bytes",
                             state_path, DBW_CAN_AUTH_PATH_MAX - 1);
    if (state_path)
        snprintf(a->state_path, sizeof a->state_path, "%s", state_path);
    return dbw_can_secoc_init_from_file(&a->secoc, key_path, &profile, err);
}

dbw_status_t dbw_can_auth_open_tx(struct dbw_can_auth *a, const char *key_path,
                                  const char *state_path, struct dbw_error *err)
{
    if (!state_path || !*state_path)
        return dbw_error_set(err, DBW_E_INVALID_ARG,
                             "auth open: a sender needs a freshness state file");
    dbw_status_t st = open_common(a, key_path, state_path, err);
    if (st != DBW_OK)
        return st;
    uint64_t first = 0;
    st = state_read(a->state_path, &first, err);
    if (st == DBW_OK && first == 0) /* a first start (no file) or a file saying 0 */
        first = 1;
    if (st == DBW_OK && first > DBW_CAN_AUTH_EPOCH_MAX - DBW_CAN_AUTH_EPOCH_BLOCK)
        st = dbw_error_set(err, DBW_E_RANGE,
                           "freshness state %s: epoch %" PRIu64 " leaves no block of %" PRIu64
                           " below %" PRIu64 " (the epochs are spent: a new key starts again)",
                           a->state_path, first, DBW_CAN_AUTH_EPOCH_BLOCK, DBW_CAN_AUTH_EPOCH_MAX);
    if (st == DBW_OK)
        st = state_write(a->state_path, first + DBW_CAN_AUTH_EPOCH_BLOCK, err);
    if (st != DBW_OK) {
        dbw_can_auth_close(a);
        return st;
    }
    a->sender = true;
    a->epoch = first - 1;
    a->epoch_limit = first + DBW_CAN_AUTH_EPOCH_BLOCK;
    return DBW_OK;
}

dbw_status_t dbw_can_auth_open_rx(struct dbw_can_auth *a, const char *key_path,
                                  const char *state_path, struct dbw_error *err)
{
    dbw_status_t st = open_common(a, key_path, state_path && *state_path ? state_path : NULL, err);
    if (st != DBW_OK)
        return st;
    if (a->state_path[0])
        st = state_read(a->state_path, &a->epoch, err);
    a->stored = a->epoch;
    if (st != DBW_OK) {
        dbw_can_auth_close(a);
        return st;
    }
    for (size_t i = 0; i < DBW_CAN_N_MESSAGES; i++)
        dbw_can_secoc_rx_init(&a->rx[i], 16 * a->epoch);
    return DBW_OK;
}

void dbw_can_auth_close(struct dbw_can_auth *a)
{
    if (a)
        dbw_can_secoc_fini(&a->secoc);
}

dbw_status_t dbw_can_auth_next_epoch(struct dbw_can_auth *a, uint32_t *epoch_low,
                                     struct dbw_error *err)
{
    if (!a || !epoch_low || !a->sender)
        return dbw_error_set(err, DBW_E_INVALID_ARG, "next epoch: NULL argument or not a sender");
    if (a->epoch + 1 >= a->epoch_limit)
        return dbw_error_set(err, DBW_E_STATE,
                             "next epoch: the persisted block ends at %" PRIu64
                             " (restart the gateway)",
                             a->epoch_limit);
    a->epoch++;
    memset(a->sent, 0, sizeof a->sent);
    *epoch_low = (uint32_t)a->epoch;
    return DBW_OK;
}

static uint32_t epoch_field(const struct dbw_can_msg_desc *desc, const void *msg)
{
    /* the sync's only payload signal, EPOCH: the first signal of the message
     * that is neither FRESHNESS nor MAC (the generator checks the layout) */
    for (size_t i = 0; i < desc->n_signals; i++)
        if ((int)i != desc->fresh_sig && (int)i != desc->mac_sig)
            return (uint32_t)desc->signals[i].get_raw(msg);
    return 0;
}

dbw_status_t dbw_can_auth_tag(void *ctx, const struct dbw_can_msg_desc *desc, const void *msg,
                              const uint8_t payload[4], uint32_t *freshness, uint32_t *mac,
                              struct dbw_error *err)
{
    struct dbw_can_auth *a = ctx;
    if (!a || !desc || !msg || !payload || !freshness || !mac || !a->sender || !desc->secoc ||
        desc->index >= DBW_CAN_N_MESSAGES)
        return dbw_error_set(err, DBW_E_INVALID_ARG,
                             "auth tag: NULL argument, not a sender or not authenticated");
    if (a->epoch == 0)
        return dbw_error_set(err, DBW_E_STATE, "%s: no epoch yet (send a GW_AUTH_SYNC first)",
                             desc->name);
    uint32_t n = 0;
    if (desc->secoc == 2) {
        if (epoch_field(desc, msg) != (uint32_t)a->epoch)
            return dbw_error_set(err, DBW_E_STATE,
                                 "%s: EPOCH %" PRIu32 " is not the current epoch's low bits",
                                 desc->name, epoch_field(desc, msg));
    } else {
        if (a->sent[desc->index] >= DBW_CAN_AUTH_FRAMES_PER_EPOCH)
            return dbw_error_set(err, DBW_E_STATE,
                                 "%s: %d frames in this epoch already (send a GW_AUTH_SYNC first)",
                                 desc->name, DBW_CAN_AUTH_FRAMES_PER_EPOCH);
        n = a->sent[desc->index] + 1u;
    }
    uint32_t m = 0;
    dbw_status_t st =
        dbw_can_secoc_mac(&a->secoc, desc->id, payload, 4, 16 * a->epoch + n, &m, err);
    if (st != DBW_OK)
        return st;
    if (desc->secoc == 1)
        a->sent[desc->index] = (uint8_t)n;
    *freshness = n;
    *mac = m;
    return DBW_OK;
}

static dbw_status_t check_sync(struct dbw_can_auth *a, const struct dbw_can_msg_desc *desc,
                               const void *msg, const uint8_t payload[4], uint32_t freshness,
                               uint32_t mac, enum dbw_can_reject *why, struct dbw_error *err)
{
    uint32_t low = epoch_field(desc, msg);
    uint64_t e = (a->epoch & ~UINT64_C(0xFFFFFFFF)) | low;
    if (e <= a->epoch)
        e += UINT64_C(1) << 32;
    if (freshness != 0 || e > DBW_CAN_AUTH_EPOCH_MAX) {
        a->syncs_rejected++;
        return dbw_error_set(err, DBW_E_AUTH,
                             "%s: FRESHNESS %" PRIu32 " (must be 0) or epoch %" PRIu64
                             " out of range",
                             desc->name, freshness, e);
    }
    uint32_t want = 0;
    dbw_status_t st = dbw_can_secoc_mac(&a->secoc, desc->id, payload, 4, 16 * e, &want, err);
    if (st != DBW_OK)
        return st;
    uint32_t mac28 = mac & ((UINT32_C(1) << DBW_CAN_AUTH_MAC_BITS) - 1);
    bool authentic = want == mac28;
    uint64_t o = e - (UINT64_C(1) << 32); /* the same low bits at or below the last epoch */
    if (!authentic && !a->synced && e >= (UINT64_C(1) << 32) && o <= a->epoch &&
        o + DBW_CAN_AUTH_RX_AHEAD > a->epoch) {
        /* after a power cycle: an authentic sync at or below the stored epoch
         * (persisted ahead of what was accepted) is the genuine sender not yet
         * past it: dropped without a strike, at most DBW_CAN_AUTH_RX_AHEAD of them */
        st = dbw_can_secoc_mac(&a->secoc, desc->id, payload, 4, 16 * o, &want, err);
        if (st != DBW_OK)
            return st;
        if (want == mac28) {
            a->syncs_early++;
            if (why)
                *why = DBW_CAN_REJ_AUTH_UNSYNCED;
            return dbw_error_set(err, DBW_E_AUTH,
                                 "%s: epoch %" PRIu64 " is not above the stored %" PRIu64
                                 " (persisted ahead): waiting for a newer sync",
                                 desc->name, o, a->epoch);
        }
    }
    if (!authentic) {
        a->syncs_rejected++;
        return dbw_error_set(err, DBW_E_AUTH,
                             "%s: bad MAC for epoch %" PRIu64
                             " (forged, or replayed from an earlier epoch; last accepted %" PRIu64
                             ")",
                             desc->name, e, a->epoch);
    }
    if (a->state_path[0] && e >= a->stored) {
        /* persist ahead, before accepting: after a power cycle the PLC refuses
         * every epoch up to the stored one, so it is never behind what it has
         * accepted; a PLC that cannot persist accepts nothing newer (fail safe) */
        uint64_t ahead = e + DBW_CAN_AUTH_RX_AHEAD;
        struct dbw_error we;
        if (state_write(a->state_path, ahead, &we) != DBW_OK) {
            a->state_write_errors++;
            if (why)
                *why = DBW_CAN_REJ_AUTH_UNSYNCED;
            return dbw_error_set(err, DBW_E_AUTH,
                                 "%s: epoch %" PRIu64 " not taken: its freshness state cannot be "
                                 "kept (%s)",
                                 desc->name, e, we.msg);
        }
        a->stored = ahead;
    }
    a->epoch = e;
    a->synced = true;
    a->syncs_ok++;
    for (size_t i = 0; i < DBW_CAN_N_MESSAGES; i++)
        if (a->rx[i].last < 16 * e)
            (void)dbw_can_secoc_rx_sync(&a->rx[i], 16 * e, NULL);
    return DBW_OK;
}

dbw_status_t dbw_can_auth_check(void *ctx, const struct dbw_can_msg_desc *desc, const void *msg,
                                const uint8_t payload[4], uint32_t freshness, uint32_t mac,
                                enum dbw_can_reject *why, struct dbw_error *err)
{
    struct dbw_can_auth *a = ctx;
    if (why)
        *why = DBW_CAN_REJ_AUTH;
    if (!a || !desc || !msg || !payload || a->sender || !desc->secoc ||
        desc->index >= DBW_CAN_N_MESSAGES)
        return dbw_error_set(err, DBW_E_AUTH,
                             "auth check: NULL argument, not a receiver or not authenticated");
    if (desc->secoc == 2)
        return check_sync(a, desc, msg, payload, freshness, mac, why, err);
    if (!a->synced) {
        a->unsynced++;
        if (why)
            *why = DBW_CAN_REJ_AUTH_UNSYNCED;
        return dbw_error_set(err, DBW_E_AUTH,
                             "%s (0x%03x): dropped, no freshness sync (GW_AUTH_SYNC) since start",
                             desc->name, (unsigned)desc->id);
    }
    enum dbw_can_secoc_result r = DBW_CAN_SECOC_OK;
    dbw_status_t st = dbw_can_secoc_rx_check(&a->secoc, &a->rx[desc->index], desc->id, payload, 4,
                                             freshness, mac, &r, NULL, err);
    if (st == DBW_OK)
        return DBW_OK;
    if (st == DBW_E_PERM) {
        if (err)
            err->status = DBW_E_AUTH; /* the verdict's text stays */
        return DBW_E_AUTH;
    }
    return st;
}

uint32_t dbw_can_auth_count(const struct dbw_can_auth *a, const struct dbw_can_msg_desc *desc,
                            enum dbw_can_secoc_result r)
{
    if (!a || !desc || desc->index >= DBW_CAN_N_MESSAGES ||
        (unsigned)r >= DBW_CAN_SECOC_RESULT_COUNT)
        return 0;
    return a->rx[desc->index].count[r];
}
