/* dbw_can_e2e.c: alive counter and CRC-8 SAE J1850 (policy in the header). */
#include "can/dbw_can_e2e.h"

#include <string.h>

static const char *const reject_names[DBW_CAN_REJ_COUNT] = {
    [DBW_CAN_REJ_NONE] = "none",
    [DBW_CAN_REJ_UNKNOWN_ID] = "unknown-id",
    [DBW_CAN_REJ_DLC] = "dlc",
    [DBW_CAN_REJ_CRC] = "crc",
    [DBW_CAN_REJ_COUNTER_REPEATED] = "counter-repeated",
    [DBW_CAN_REJ_COUNTER_SKIPPED] = "counter-skipped",
    [DBW_CAN_REJ_RANGE] = "range",
    [DBW_CAN_REJ_AUTH] = "auth",
    [DBW_CAN_REJ_AUTH_UNSYNCED] = "auth-unsynced",
};

const char *dbw_can_reject_name(enum dbw_can_reject r)
{
    if ((unsigned)r >= DBW_CAN_REJ_COUNT)
        return "unknown-reject";
    return reject_names[r];
}

const char *dbw_can_e2e_alarm_name(enum dbw_can_e2e_alarm a)
{
    switch (a) {
    case DBW_CAN_E2E_ALARM_NONE: return "none";
    case DBW_CAN_E2E_ALARM_BURST: return "burst";
    case DBW_CAN_E2E_ALARM_CONFLICT: return "conflict";
    case DBW_CAN_E2E_ALARM_AUTH: return "auth";
    }
    return "unknown-alarm";
}

dbw_status_t dbw_can_reject_status(enum dbw_can_reject r)
{
    switch (r) {
    case DBW_CAN_REJ_NONE: return DBW_OK;
    case DBW_CAN_REJ_UNKNOWN_ID: return DBW_E_UNKNOWN_ID;
    case DBW_CAN_REJ_DLC: return DBW_E_DLC;
    case DBW_CAN_REJ_CRC: return DBW_E_CRC;
    case DBW_CAN_REJ_COUNTER_REPEATED:
    case DBW_CAN_REJ_COUNTER_SKIPPED: return DBW_E_COUNTER;
    case DBW_CAN_REJ_RANGE: return DBW_E_RANGE;
    case DBW_CAN_REJ_AUTH:
    case DBW_CAN_REJ_AUTH_UNSYNCED: return DBW_E_AUTH;
    case DBW_CAN_REJ_COUNT: break;
    }
    return DBW_E_INTERNAL;
}

/* One byte into the CRC register: MSB first, no branches on data. */
static uint8_t crc8_step(uint8_t crc, uint8_t byte)
{
    crc ^= byte;
    for (int i = 0; i < 8; i++) {
        uint8_t msb = (uint8_t)(crc >> 7);
        crc = (uint8_t)((uint8_t)(crc << 1) ^ (uint8_t)(0x1Du & (uint8_t)(0u - msb)));
    }
    return crc;
}

uint8_t dbw_can_crc8_j1850(const uint8_t *data, size_t len)
{
    uint8_t crc = 0xFF;
    for (size_t i = 0; i < len; i++)
        crc = crc8_step(crc, data[i]);
    return (uint8_t)(crc ^ 0xFF);
}

uint8_t dbw_can_e2e_crc(uint32_t id, const uint8_t *payload, size_t n)
{
    uint8_t crc = 0xFF;
    crc = crc8_step(crc, (uint8_t)((id >> 8) & 0xFFu));
    crc = crc8_step(crc, (uint8_t)(id & 0xFFu));
    for (size_t i = 0; i < n; i++)
        crc = crc8_step(crc, payload[i]);
    return (uint8_t)(crc ^ 0xFF);
}

void dbw_can_e2e_tx_init(struct dbw_can_e2e_tx *tx)
{
    if (tx)
        tx->next_counter = 0;
}

void dbw_can_e2e_rx_init(struct dbw_can_e2e_rx *rx)
{
    if (rx)
        memset(rx, 0, sizeof *rx);
}

/* The generator guarantees COUNTER is 4 Intel bits inside one byte. */
static void counter_pos(const struct dbw_can_msg_desc *d, unsigned *byte, unsigned *shift)
{
    unsigned sb = d->signals[d->counter_sig].start_bit;
    *byte = sb / 8u;
    *shift = sb % 8u;
}

int dbw_can_e2e_counter_of(const struct dbw_can_msg_desc *desc, const uint8_t *data)
{
    if (!desc || !data || !desc->e2e || desc->counter_sig < 0)
        return -1;
    unsigned byte, shift;
    counter_pos(desc, &byte, &shift);
    return (data[byte] >> shift) & 0x0F;
}

dbw_status_t dbw_can_e2e_protect(const struct dbw_can_msg_desc *desc, struct dbw_can_e2e_tx *tx,
                                 uint8_t *data, size_t dlc, struct dbw_error *err)
{
    if (!desc || !tx || !data)
        return dbw_error_set(err, DBW_E_INVALID_ARG, "e2e protect: NULL argument");
    if (dlc != desc->dlc)
        return dbw_error_set(err, DBW_E_INVALID_ARG, "e2e protect: %s (0x%03x) has DLC %u, not %zu",
                             desc->name, (unsigned)desc->id, (unsigned)desc->dlc, dlc);
    if (!desc->e2e)
        return DBW_OK;
    unsigned byte, shift;
    counter_pos(desc, &byte, &shift);
    uint8_t c = (uint8_t)(tx->next_counter & 0x0F);
    data[byte] = (uint8_t)((data[byte] & ~(0x0Fu << shift)) | ((unsigned)c << shift));
    data[dlc - 1] = dbw_can_e2e_crc(desc->id, data, dlc - 1);
    tx->next_counter = (uint8_t)((c + 1u) & 0x0F);
    return DBW_OK;
}

static dbw_status_t reject(struct dbw_can_e2e_rx *rx, enum dbw_can_reject r,
                           enum dbw_can_reject *why)
{
    dbw_can_e2e_count_reject(rx, r);
    if (why)
        *why = r;
    return dbw_can_reject_status(r);
}

/* A conflict event at t: CONFLICT when the last DBW_CAN_E2E_CONFLICT_EVENTS
 * events (this one included) lie within the window. */
static void conflict_event(struct dbw_can_e2e_rx *rx, dbw_time_ns t)
{
    rx->conflict_events++;
    rx->conflict_head = (uint8_t)((rx->conflict_head + 1u) % DBW_CAN_E2E_CONFLICT_EVENTS);
    rx->conflict_ns[rx->conflict_head] = t;
    if (rx->conflict_n < DBW_CAN_E2E_CONFLICT_EVENTS)
        rx->conflict_n++;
    if (rx->conflict_n < DBW_CAN_E2E_CONFLICT_EVENTS)
        return;
    /* the oldest kept event is the one after the newest in the ring */
    dbw_time_ns oldest = rx->conflict_ns[(rx->conflict_head + 1u) % DBW_CAN_E2E_CONFLICT_EVENTS];
    if (t - oldest <= (dbw_time_ns)DBW_CAN_E2E_CONFLICT_WINDOW_MS * DBW_NS_PER_MS) {
        rx->alarm = DBW_CAN_E2E_ALARM_CONFLICT;
        rx->conflicts++;
    }
}

dbw_status_t dbw_can_e2e_check(const struct dbw_can_msg_desc *desc, struct dbw_can_e2e_rx *rx,
                               const uint8_t *data, size_t dlc, dbw_time_ns rx_ns,
                               enum dbw_can_reject *why, struct dbw_error *err)
{
    if (why)
        *why = DBW_CAN_REJ_NONE;
    if (!desc || !rx || (!data && dlc > 0))
        return dbw_error_set(err, DBW_E_INVALID_ARG, "e2e check: NULL argument");
    dbw_time_ns timeout_ns = (dbw_time_ns)desc->timeout_ms * DBW_NS_PER_MS;
    rx->alarm = DBW_CAN_E2E_ALARM_NONE;
    rx->last_check_ns = rx_ns;
    if (rx->strikes && rx_ns - rx->last_strike_ns > timeout_ns)
        rx->strikes = 0; /* a quiet timeout forgets the score */
    if (dlc != desc->dlc) {
        dbw_error_set(err, DBW_E_DLC, "%s (0x%03x): DLC %zu, the contract says %u", desc->name,
                      (unsigned)desc->id, dlc, (unsigned)desc->dlc);
        return reject(rx, DBW_CAN_REJ_DLC, why);
    }
    if (!desc->e2e) {
        rx->seen = true;
        rx->last_seen_ns = rx_ns;
        return DBW_OK;
    }
    uint8_t want = dbw_can_e2e_crc(desc->id, data, dlc - 1);
    if (data[dlc - 1] != want) {
        dbw_error_set(err, DBW_E_CRC, "%s (0x%03x): CRC 0x%02x, computed 0x%02x", desc->name,
                      (unsigned)desc->id, data[dlc - 1], want);
        return reject(rx, DBW_CAN_REJ_CRC, why);
    }
    uint8_t c = (uint8_t)dbw_can_e2e_counter_of(desc, data);
    bool gap = rx->seen && rx_ns - rx->last_seen_ns > timeout_ns;
    rx->seen = true;
    rx->last_seen_ns = rx_ns;
    bool prev_in_seq = rx->last_in_seq, prev_skip = rx->last_skip;
    rx->last_in_seq = false;
    rx->last_skip = false;
    if (!rx->synced || gap) {
        rx->synced = true;
        rx->ref_counter = c;
        rx->cand = false;
        rx->cand_contested = false;
        rx->last_in_seq = true;
        rx->resyncs++;
        return DBW_OK;
    }
    uint8_t delta = (uint8_t)((c - rx->ref_counter) & 0x0F);
    if (delta == 1) {
        rx->ref_counter = c;
        rx->last_in_seq = true;
        if (rx->cand)
            rx->cand_contested =
                true; /* the reference goes on: the candidate is another sender's */
        if (prev_skip)
            conflict_event(rx, rx_ns); /* (a): another sequence between two of ours */
        return DBW_OK;
    }
    if (rx->cand && ((c - rx->cand_counter) & 0x0F) == 1) {
        if (rx->cand_contested) {
            /* (c): the other sequence goes on too: never followed, a conflict */
            dbw_error_set(
                err, DBW_E_COUNTER,
                "%s (0x%03x): counter %u continues a second sequence (after %u) while %u goes on",
                desc->name, (unsigned)desc->id, c, rx->cand_counter, rx->ref_counter);
            rx->cand_counter = c;
            rx->cand_contested = false;
            rx->last_skip = true;
            conflict_event(rx, rx_ns);
            return reject(rx, DBW_CAN_REJ_COUNTER_SKIPPED, why);
        }
        /* (d): switching twice within 2 cycles is two sequences taking turns
         * (single lost frames put 3 cycles at least between two switches) */
        if (rx->switches &&
            rx_ns - rx->last_switch_ns <= 2 * (dbw_time_ns)desc->cycle_ms * DBW_NS_PER_MS)
            conflict_event(rx, rx_ns);
        rx->ref_counter = c;
        rx->cand = false;
        rx->switches++;
        rx->last_switch_ns = rx_ns;
        rx->last_in_seq = true;
        return DBW_OK;
    }
    if (delta == 0) {
        dbw_error_set(err, DBW_E_COUNTER, "%s (0x%03x): counter %u repeated", desc->name,
                      (unsigned)desc->id, c);
        if (prev_in_seq)
            conflict_event(rx, rx_ns); /* (b): two frames with one counter value */
        return reject(rx, DBW_CAN_REJ_COUNTER_REPEATED, why);
    }
    dbw_error_set(err, DBW_E_COUNTER, "%s (0x%03x): counter %u after %u, %u frame(s) skipped",
                  desc->name, (unsigned)desc->id, c, rx->ref_counter, (unsigned)(delta - 1));
    rx->lost += (uint32_t)(delta - 1);
    if (rx->cand && !rx->cand_contested)
        rx->ref_counter = rx->cand_counter; /* two skips in a row: the reference went quiet, follow
                                             * the stream (it never wraps onto ref or ref + 1) */
    rx->cand = true;
    rx->cand_contested = false;
    rx->cand_counter = c; /* its successor is accepted: a real loss costs one frame */
    rx->last_skip = true;
    return reject(rx, DBW_CAN_REJ_COUNTER_SKIPPED, why);
}

void dbw_can_e2e_deliver(struct dbw_can_e2e_rx *rx, dbw_time_ns rx_ns)
{
    if (!rx)
        return;
    rx->valid = true;
    rx->last_valid_ns = rx_ns;
    rx->accepted++;
    if (rx->strikes)
        rx->strikes--;
}

void dbw_can_e2e_count_reject(struct dbw_can_e2e_rx *rx, enum dbw_can_reject r)
{
    if (!rx || (unsigned)r >= DBW_CAN_REJ_COUNT || r == DBW_CAN_REJ_NONE)
        return;
    rx->rejected[r]++;
    /* a skipped counter is evidence of lost frames (an overloaded receiver
     * or bus), not of bad data: counted, no strike (staleness covers it) */
    if (r == DBW_CAN_REJ_UNKNOWN_ID || r == DBW_CAN_REJ_COUNTER_SKIPPED ||
        r == DBW_CAN_REJ_AUTH_UNSYNCED)
        return;
    if (rx->strikes < DBW_CAN_E2E_STRIKE_LIMIT && ++rx->strikes == DBW_CAN_E2E_STRIKE_LIMIT)
        rx->bursts++; /* counted once per climb to the limit */
    rx->last_strike_ns = rx->last_check_ns;
    /* every rejection at the limit raises it (a receiver engaged again meanwhile sees it) */
    if (rx->strikes >= DBW_CAN_E2E_STRIKE_LIMIT && rx->alarm == DBW_CAN_E2E_ALARM_NONE)
        rx->alarm = r == DBW_CAN_REJ_AUTH ? DBW_CAN_E2E_ALARM_AUTH : DBW_CAN_E2E_ALARM_BURST;
    if (r == DBW_CAN_REJ_AUTH) {
        /* the unforgiven budget: the last DBW_CAN_E2E_AUTH_BUDGET failures in a ring */
        dbw_time_ns t = rx->last_check_ns;
        rx->auth_head = (uint8_t)((rx->auth_head + 1u) % DBW_CAN_E2E_AUTH_BUDGET);
        rx->auth_ns[rx->auth_head] = t;
        if (rx->auth_n < DBW_CAN_E2E_AUTH_BUDGET)
            rx->auth_n++;
        dbw_time_ns oldest = rx->auth_ns[(rx->auth_head + 1u) % DBW_CAN_E2E_AUTH_BUDGET];
        if (rx->auth_n == DBW_CAN_E2E_AUTH_BUDGET &&
            t - oldest <= (dbw_time_ns)DBW_CAN_E2E_AUTH_WINDOW_MS * DBW_NS_PER_MS)
            rx->alarm = DBW_CAN_E2E_ALARM_AUTH;
    }
}

enum dbw_can_e2e_alarm dbw_can_e2e_alarm(const struct dbw_can_e2e_rx *rx)
{
    return rx ? rx->alarm : DBW_CAN_E2E_ALARM_NONE;
}
