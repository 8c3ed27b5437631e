/* dbw_can_codec.c: lookup, range checks, encode/decode with E2E, freshness. */
#include "can/dbw_can_codec.h"

#include <string.h>

size_t dbw_can_msg_count(void)
{
    return DBW_CAN_N_MESSAGES;
}

const struct dbw_can_msg_desc *dbw_can_msg_at(size_t i)
{
    return i < DBW_CAN_N_MESSAGES ? &minibaja_table[i] : NULL;
}

const struct dbw_can_msg_desc *dbw_can_msg_by_id(uint32_t id)
{
    size_t lo = 0, hi = DBW_CAN_N_MESSAGES;
    while (lo < hi) {
        size_t mid = lo + (hi - lo) / 2;
        uint32_t m = minibaja_table[mid].id;
        if (m == id)
            return &minibaja_table[mid];
        if (m < id)
            lo = mid + 1;
        else
            hi = mid;
    }
    return NULL;
}

const struct dbw_can_msg_desc *dbw_can_msg_by_name(const char *name)
{
    if (!name)
        return NULL;
    for (size_t i = 0; i < DBW_CAN_N_MESSAGES; i++)
        if (strcmp(minibaja_table[i].name, name) == 0)
            return &minibaja_table[i];
    return NULL;
}

int dbw_can_signal_index(const struct dbw_can_msg_desc *desc, const char *name)
{
    if (!desc || !name)
        return -1;
    for (size_t i = 0; i < desc->n_signals; i++)
        if (strcmp(desc->signals[i].name, name) == 0)
            return (int)i;
    return -1;
}

void dbw_can_tx_init(struct dbw_can_tx *tx)
{
    if (!tx)
        return;
    for (size_t i = 0; i < DBW_CAN_N_MESSAGES; i++)
        dbw_can_e2e_tx_init(&tx->msg[i]);
    tx->auth_tag = NULL;
    tx->auth = NULL;
}

void dbw_can_tx_set_auth(struct dbw_can_tx *tx, dbw_can_auth_tag_fn fn, void *ctx)
{
    if (!tx)
        return;
    tx->auth_tag = fn;
    tx->auth = fn ? ctx : NULL;
}

void dbw_can_rx_set_auth(struct dbw_can_rx *rx, dbw_can_auth_check_fn fn, void *ctx)
{
    if (!rx)
        return;
    rx->auth_check = fn;
    rx->auth = fn ? ctx : NULL;
}

void dbw_can_rx_init(struct dbw_can_rx *rx)
{
    if (!rx)
        return;
    for (size_t i = 0; i < DBW_CAN_N_MESSAGES; i++)
        dbw_can_e2e_rx_init(&rx->msg[i]);
    rx->unknown_id = 0;
    rx->auth_check = NULL;
    rx->auth = NULL;
    memset(rx->refuse, 0, sizeof rx->refuse);
}

/* desc must be an entry of the generated table (its state lives at index). */
static bool desc_ok(const struct dbw_can_msg_desc *desc)
{
    return desc && desc->index < DBW_CAN_N_MESSAGES && desc == &minibaja_table[desc->index];
}

dbw_status_t dbw_can_rx_refuse(struct dbw_can_rx *rx, const struct dbw_can_msg_desc *desc,
                               struct dbw_error *err)
{
    if (!rx || !desc_ok(desc))
        return dbw_error_set(err, DBW_E_INVALID_ARG,
                             "refuse: NULL argument or a descriptor not from the table");
    rx->refuse[desc->index] = true;
    return DBW_OK;
}

dbw_status_t dbw_can_auth_tag_as_given(void *ctx, const struct dbw_can_msg_desc *desc,
                                       const void *msg, const uint8_t payload[4],
                                       uint32_t *freshness, uint32_t *mac, struct dbw_error *err)
{
    (void)ctx, (void)payload;
    if (!desc_ok(desc) || !msg || !freshness || !mac || desc->fresh_sig < 0 || desc->mac_sig < 0)
        return dbw_error_set(err, DBW_E_INVALID_ARG,
                             "auth tag as given: not an authenticated "
                             "message from the table, or NULL");
    *freshness = (uint32_t)desc->signals[desc->fresh_sig].get_raw(msg);
    *mac = (uint32_t)desc->signals[desc->mac_sig].get_raw(msg);
    return DBW_OK;
}

dbw_status_t dbw_can_auth_unverified(void *ctx, const struct dbw_can_msg_desc *desc,
                                     const void *msg, const uint8_t payload[4], uint32_t freshness,
                                     uint32_t mac, enum dbw_can_reject *why, struct dbw_error *err)
{
    (void)ctx, (void)desc, (void)msg, (void)payload, (void)freshness, (void)mac, (void)why,
        (void)err;
    return DBW_OK;
}

/* The authenticated encode: pack with FRESHNESS = MAC = 0, the hook tags the
 * authentic payload (bytes 0..3), pack again with the tags. */
static dbw_status_t encode_auth(const struct dbw_can_msg_desc *desc, const void *msg,
                                struct dbw_can_tx *tx, uint8_t *data, struct dbw_error *err)
{
    if (!tx->auth_tag)
        return dbw_error_set(err, DBW_E_STATE,
                             "encode: %s (0x%03x) is authenticated and this node has no key",
                             desc->name, (unsigned)desc->id);
    dbw_can_any_msg tmp;
    memcpy(&tmp, msg, desc->struct_size);
    const struct dbw_can_signal_desc *fs = &desc->signals[desc->fresh_sig];
    const struct dbw_can_signal_desc *ms = &desc->signals[desc->mac_sig];
    fs->set_raw(&tmp, 0);
    ms->set_raw(&tmp, 0);
    int n = desc->pack(data, &tmp, CAN_MAX_DLEN);
    if (n != (int)desc->dlc)
        return dbw_error_set(err, DBW_E_INTERNAL,
                             "encode: %s (0x%03x): pack returned %d, DLC is %u", desc->name,
                             (unsigned)desc->id, n, (unsigned)desc->dlc);
    uint32_t fresh = 0, mac = 0;
    dbw_status_t st = tx->auth_tag(tx->auth, desc, msg, data, &fresh, &mac, err);
    if (st != DBW_OK)
        return st;
    fs->set_raw(&tmp, fresh);
    ms->set_raw(&tmp, mac);
    n = desc->pack(data, &tmp, CAN_MAX_DLEN);
    if (n != (int)desc->dlc)
        return dbw_error_set(err, DBW_E_INTERNAL,
                             "encode: %s (0x%03x): pack returned %d, DLC is %u", desc->name,
                             (unsigned)desc->id, n, (unsigned)desc->dlc);
    return DBW_OK;
}

static bool raw_in_choices(const struct dbw_can_signal_desc *s, int64_t raw)
{
    for (size_t i = 0; i < s->n_choices; i++)
        if (s->choices[i] == raw)
            return true;
    return false;
}

dbw_status_t dbw_can_check_ranges(const struct dbw_can_msg_desc *desc, const void *msg,
                                  int *bad_signal, struct dbw_error *err)
{
    if (bad_signal)
        *bad_signal = -1;
    if (!desc || !msg)
        return dbw_error_set(err, DBW_E_INVALID_ARG, "range check: NULL argument");
    for (size_t i = 0; i < desc->n_signals; i++) {
        if ((int)i == desc->counter_sig || (int)i == desc->crc_sig || (int)i == desc->fresh_sig ||
            (int)i == desc->mac_sig)
            continue;
        const struct dbw_can_signal_desc *s = &desc->signals[i];
        int64_t raw = s->get_raw(msg);
        bool ok = raw >= s->raw_min && raw <= s->raw_max;
        if (ok && s->n_choices > 0 && !raw_in_choices(s, raw)) {
            if (bad_signal)
                *bad_signal = (int)i;
            return dbw_error_set(err, DBW_E_RANGE,
                                 "%s (0x%03x) %s: raw %lld is not in its value table", desc->name,
                                 (unsigned)desc->id, s->name, (long long)raw);
        }
        if (!ok) {
            if (bad_signal)
                *bad_signal = (int)i;
            return dbw_error_set(err, DBW_E_RANGE, "%s (0x%03x) %s: %g %s outside [%g, %g]",
                                 desc->name, (unsigned)desc->id, s->name,
                                 (double)raw * s->scale + s->offset, s->unit, s->min, s->max);
        }
    }
    return DBW_OK;
}

dbw_status_t dbw_can_encode(const struct dbw_can_msg_desc *desc, const void *msg,
                            struct dbw_can_tx *tx, struct can_frame *out, struct dbw_error *err)
{
    if (!desc_ok(desc) || !msg || !tx || !out)
        return dbw_error_set(err, DBW_E_INVALID_ARG,
                             "encode: NULL argument or a descriptor not from the table");
    dbw_status_t st = dbw_can_check_ranges(desc, msg, NULL, err);
    if (st != DBW_OK)
        return st;
    uint8_t data[CAN_MAX_DLEN] = {0};
    if (desc->secoc) {
        st = encode_auth(desc, msg, tx, data, err);
        if (st != DBW_OK)
            return st;
    } else {
        int n = desc->pack(data, msg, sizeof data);
        if (n != (int)desc->dlc)
            return dbw_error_set(err, DBW_E_INTERNAL,
                                 "encode: %s (0x%03x): pack returned %d, DLC is %u", desc->name,
                                 (unsigned)desc->id, n, (unsigned)desc->dlc);
        st = dbw_can_e2e_protect(desc, &tx->msg[desc->index], data, desc->dlc, err);
        if (st != DBW_OK)
            return st;
    }
    memset(out, 0, sizeof *out);
    out->can_id = desc->id & CAN_SFF_MASK;
    out->len = desc->dlc;
    memcpy(out->data, data, desc->dlc);
    return DBW_OK;
}

static dbw_status_t reject_unknown(struct dbw_can_rx *rx, struct dbw_can_rx_info *info,
                                   struct dbw_error *err, const char *what, uint32_t id)
{
    rx->unknown_id++;
    if (info)
        info->reject = DBW_CAN_REJ_UNKNOWN_ID;
    return dbw_error_set(err, DBW_E_UNKNOWN_ID, "%s 0x%03x is not in the bus contract", what,
                         (unsigned)id);
}

dbw_status_t dbw_can_decode(struct dbw_can_rx *rx, const struct can_frame *in, dbw_time_ns rx_ns,
                            void *msg_out, size_t msg_out_size, struct dbw_can_rx_info *info,
                            struct dbw_error *err)
{
    if (info) {
        info->desc = NULL;
        info->reject = DBW_CAN_REJ_NONE;
        info->signal = -1;
        info->alarm = DBW_CAN_E2E_ALARM_NONE;
    }
    if (!rx || !in || !msg_out)
        return dbw_error_set(err, DBW_E_INVALID_ARG, "decode: NULL argument");
    if (in->can_id & CAN_ERR_FLAG)
        return reject_unknown(rx, info, err, "error frame", in->can_id & CAN_ERR_MASK);
    if (in->can_id & CAN_EFF_FLAG)
        return reject_unknown(rx, info, err, "extended frame", in->can_id & CAN_EFF_MASK);
    if (in->can_id & CAN_RTR_FLAG)
        return reject_unknown(rx, info, err, "remote frame", in->can_id & CAN_SFF_MASK);
    const struct dbw_can_msg_desc *desc = dbw_can_msg_by_id(in->can_id & CAN_SFF_MASK);
    if (!desc)
        return reject_unknown(rx, info, err, "frame", in->can_id & CAN_SFF_MASK);
    if (info)
        info->desc = desc;
    if (msg_out_size < desc->struct_size)
        return dbw_error_set(err, DBW_E_INVALID_ARG, "decode: %s needs %zu bytes, got %zu",
                             desc->name, desc->struct_size, msg_out_size);
    struct dbw_can_e2e_rx *st = &rx->msg[desc->index];
    size_t dlc = in->len;
    enum dbw_can_reject why = DBW_CAN_REJ_NONE;
    dbw_status_t s = dbw_can_e2e_check(desc, st, in->data, dlc, rx_ns, &why, err);
    if (s != DBW_OK) {
        if (info) {
            info->reject = why;
            info->alarm = dbw_can_e2e_alarm(st);
        }
        return s;
    }
    dbw_can_any_msg tmp;
    memset(&tmp, 0, sizeof tmp);
    if (desc->unpack(&tmp, in->data, dlc) != 0) {
        /* cannot happen after the DLC check; count it as a DLC problem */
        dbw_can_e2e_count_reject(st, DBW_CAN_REJ_DLC);
        if (info) {
            info->reject = DBW_CAN_REJ_DLC;
            info->alarm = dbw_can_e2e_alarm(st);
        }
        return dbw_error_set(err, DBW_E_DLC, "%s (0x%03x): unpack refused %zu bytes", desc->name,
                             (unsigned)desc->id, dlc);
    }
    if (rx->refuse[desc->index] || desc->secoc) {
        enum dbw_can_reject aw = DBW_CAN_REJ_AUTH;
        if (rx->refuse[desc->index])
            s = dbw_error_set(err, DBW_E_AUTH,
                              "%s (0x%03x) refused: this receiver obeys only authenticated "
                              "commands (%s_AUTH)",
                              desc->name, (unsigned)desc->id, desc->name);
        else if (!rx->auth_check)
            s = dbw_error_set(err, DBW_E_AUTH,
                              "%s (0x%03x) is authenticated and this receiver has no key",
                              desc->name, (unsigned)desc->id);
        else
            s = rx->auth_check(rx->auth, desc, &tmp, in->data,
                               (uint32_t)desc->signals[desc->fresh_sig].get_raw(&tmp),
                               (uint32_t)desc->signals[desc->mac_sig].get_raw(&tmp), &aw, err);
        if (s != DBW_OK) {
            if (aw != DBW_CAN_REJ_AUTH_UNSYNCED)
                aw = DBW_CAN_REJ_AUTH;
            dbw_can_e2e_count_reject(st, aw);
            if (info) {
                info->reject = aw;
                info->alarm = dbw_can_e2e_alarm(st);
            }
            return DBW_E_AUTH;
        }
    }
    int bad = -1;
    s = dbw_can_check_ranges(desc, &tmp, &bad, err);
    if (s != DBW_OK) {
        dbw_can_e2e_count_reject(st, DBW_CAN_REJ_RANGE);
        if (info) {
            info->reject = DBW_CAN_REJ_RANGE;
            info->signal = bad;
            info->alarm = dbw_can_e2e_alarm(st);
        }
        return s;
    }
    memcpy(msg_out, &tmp, desc->struct_size);
    dbw_can_e2e_deliver(st, rx_ns);
    if (info)
        info->alarm = dbw_can_e2e_alarm(st); /* CONFLICT can come with a delivered frame */
    return DBW_OK;
}

bool dbw_can_fresh(const struct dbw_can_rx *rx, const struct dbw_can_msg_desc *desc, dbw_time_ns t)
{
    if (!rx || !desc_ok(desc))
        return false;
    const struct dbw_can_e2e_rx *st = &rx->msg[desc->index];
    if (!st->valid)
        return false;
    return t - st->last_valid_ns <= (dbw_time_ns)desc->timeout_ms * DBW_NS_PER_MS;
}

bool dbw_can_last_valid(const struct dbw_can_rx *rx, const struct dbw_can_msg_desc *desc,
                        dbw_time_ns *when)
{
    if (!rx || !desc_ok(desc) || !rx->msg[desc->index].valid)
        return false;
    if (when)
        *when = rx->msg[desc->index].last_valid_ns;
    return true;
}

uint32_t dbw_can_rejects(const struct dbw_can_rx *rx, const struct dbw_can_msg_desc *desc,
                         enum dbw_can_reject r)
{
    if (!rx)
        return 0;
    if (!desc)
        return r == DBW_CAN_REJ_UNKNOWN_ID ? rx->unknown_id : 0;
    if (!desc_ok(desc) || (unsigned)r >= DBW_CAN_REJ_COUNT)
        return 0;
    return rx->msg[desc->index].rejected[r];
}
