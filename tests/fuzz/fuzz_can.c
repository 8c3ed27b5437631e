/* tests/fuzz/fuzz_can.c: the receive side of the bus contract, as a hostile
 * bus would drive it: a sequence of frames into dbw_can_decode() (which runs
 * the E2E checks of dbw_can_e2e.c: DLC, CRC-8, alive counter) on one
 * receiver state, with receive times advancing by the input's gaps.
 *
 * Input: records of 14 bytes, one frame each:
 *   sel    bit0 ID = table entry (idx % N) instead of the raw 11-bit ID
 *          bit1 fix the CRC byte up (so the counter and range checks are reached)
 *          bit2 set the COUNTER to the receiver's reference + 1 (in sequence)
 *          bit3 take the length byte as is (0..255) instead of the DBC DLC
 *          bit4..5 set CAN_EFF_FLAG / CAN_RTR_FLAG, bit6 CAN_ERR_FLAG
 *   idx    2 bytes: table index or raw ID
 *   len    1 byte
 *   gap    2 bytes: receive time advance, 0.1 ms units
 *   data   8 bytes
 * Oracles (abort = finding): a delivered frame has reason NONE, its
 * message in range, re-encodes (dbw_can_encode) and decodes back to the same
 * signals on a fresh receiver; a rejected frame leaves the output struct
 * untouched and counts exactly one rejection of its reason. */
#include <linux/can.h>
#include <string.h>

#include "can/dbw_can_codec.h"
#include "can/dbw_can_e2e.h"
#include "fuzz_support.h"

#define REC 14

static void check_roundtrip(const struct dbw_can_msg_desc *d, const dbw_can_any_msg *msg,
                            const uint8_t *rx_data)
{
    struct dbw_error e;
    int bad = -2;
    FUZZ_CHECK(dbw_can_check_ranges(d, msg, &bad, &e) == DBW_OK);
    struct dbw_can_tx tx;
    dbw_can_tx_init(&tx);
    int ctr = dbw_can_e2e_counter_of(d, rx_data);
    if (ctr >= 0)
        tx.msg[d->index].next_counter = (uint8_t)ctr;
    struct can_frame f;
    memset(&f, 0, sizeof f);
    FUZZ_CHECK(dbw_can_encode(d, msg, &tx, &f, &e) == DBW_OK);
    FUZZ_CHECK(f.can_id == d->id && f.len == d->dlc);
    struct dbw_can_rx rx2;
    dbw_can_rx_init(&rx2);
    dbw_can_any_msg back;
    memset(&back, 0, sizeof back);
    struct dbw_can_rx_info info;
    FUZZ_CHECK(dbw_can_decode(&rx2, &f, 1, &back, sizeof back, &info, &e) == DBW_OK);
    for (size_t i = 0; i < d->n_signals; i++) {
        if ((int)i == d->crc_sig)
            continue; /* recomputed over the packed bytes (unused bits are zero now) */
        FUZZ_CHECK(d->signals[i].get_raw(&back) == d->signals[i].get_raw(msg));
    }
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    struct dbw_can_rx rx;
    dbw_can_rx_init(&rx);
    size_t n_msgs = dbw_can_msg_count();
    dbw_time_ns t = 1000000000;
    struct fuzz_in in = {data, size};
    while (in.n >= REC) {
        uint8_t sel = fuzz_u8(&in);
        uint16_t idx = fuzz_u16(&in);
        uint8_t len = fuzz_u8(&in);
        uint16_t gap = fuzz_u16(&in);
        struct can_frame f;
        memset(&f, 0, sizeof f);
        fuzz_take(&in, f.data, 8);
        const struct dbw_can_msg_desc *d = NULL;
        if (sel & 1) {
            d = dbw_can_msg_at(idx % n_msgs);
            f.can_id = d->id;
        } else {
            f.can_id = idx & CAN_SFF_MASK;
            d = dbw_can_msg_by_id(f.can_id);
        }
        f.len = (sel & 8) ? len : (d ? d->dlc : (uint8_t)(len % 9));
        if (d && d->e2e && (sel & 4) && f.len == d->dlc) {
            const struct dbw_can_signal_desc *cs = &d->signals[d->counter_sig];
            uint8_t want = (uint8_t)((rx.msg[d->index].ref_counter + 1) & 15);
            unsigned byte = cs->start_bit / 8, shift = cs->start_bit % 8;
            f.data[byte] = (uint8_t)((f.data[byte] & ~(15u << shift)) | ((unsigned)want << shift));
        }
        if (d && d->e2e && (sel & 2) && f.len == d->dlc && f.len >= 1)
            f.data[f.len - 1] = dbw_can_e2e_crc(d->id, f.data, (size_t)f.len - 1);
        if (sel & 16)
            f.can_id |= CAN_EFF_FLAG;
        if (sel & 32)
            f.can_id |= CAN_RTR_FLAG;
        if (sel & 64)
            f.can_id |= CAN_ERR_FLAG;
        t += (dbw_time_ns)gap * 100000;

        dbw_can_any_msg out;
        memset(&out, 0xA5, sizeof out);
        dbw_can_any_msg pattern;
        memset(&pattern, 0xA5, sizeof pattern);
        uint32_t before[DBW_CAN_REJ_COUNT];
        for (int r = 0; r < DBW_CAN_REJ_COUNT; r++)
            before[r] = dbw_can_rejects(&rx, d, (enum dbw_can_reject)r);
        uint32_t unknown_before = rx.unknown_id;
        struct dbw_can_rx_info info;
        struct dbw_error e;
        dbw_status_t st = dbw_can_decode(&rx, &f, t, &out, sizeof out, &info, &e);
        FUZZ_CHECK(st != DBW_E_INVALID_ARG);
        if (st == DBW_OK) {
            FUZZ_CHECK(info.reject == DBW_CAN_REJ_NONE && info.desc == d && d != NULL);
            FUZZ_CHECK(!(f.can_id & (CAN_EFF_FLAG | CAN_RTR_FLAG | CAN_ERR_FLAG)));
            FUZZ_CHECK(f.len == d->dlc);
            FUZZ_CHECK(dbw_can_fresh(&rx, d, t));
            check_roundtrip(d, &out, f.data);
        } else {
            FUZZ_CHECK(memcmp(&out, &pattern, sizeof out) == 0);
            FUZZ_CHECK(dbw_can_reject_status(info.reject) == st);
            if (info.reject == DBW_CAN_REJ_UNKNOWN_ID) {
                /* counted in rx->unknown_id, whatever the descriptor */
                FUZZ_CHECK(info.desc == NULL && rx.unknown_id == unknown_before + 1);
            } else {
                FUZZ_CHECK(info.desc == d && d != NULL);
                for (int r = 0; r < DBW_CAN_REJ_COUNT; r++) {
                    uint32_t now = dbw_can_rejects(&rx, d, (enum dbw_can_reject)r);
                    FUZZ_CHECK(now == before[r] + (r == (int)info.reject ? 1u : 0u));
                }
            }
        }
    }
    return 0;
}
