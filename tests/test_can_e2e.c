/* test_can_e2e.c: CRC-8 SAE J1850 vectors, counter and CRC on transmit, the
 * receive policy (repeat, skip, wrap, resynchronisation after a gap), the
 * bad-frame alarms (strike score BURST, sequence CONFLICT) with frames
 * injected. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <string.h>

#include <cmocka.h>

#include "dbw_test_assert.h"

#include "can/dbw_can_codec.h"
#include "can/dbw_can_e2e.h"

#define MS DBW_NS_PER_MS

static const struct dbw_can_msg_desc *steer_cmd(void)
{
    return &minibaja_table[MINIBAJA_IDX_GW_STEERING_CMD];
}

/* A valid GW_STEERING_CMD payload (ANGLE 0.1234 rad, RATE_LIMIT 0.5 rad/s)
 * with counter c and a correct CRC. */
static void steer_frame(uint8_t *d, uint8_t c)
{
    static const uint8_t base[6] = {0xd2, 0x04, 0x88, 0x13, 0x00, 0x00};
    memcpy(d, base, sizeof base);
    d[4] = (uint8_t)(c & 0x0F);
    d[5] = dbw_can_e2e_crc(0x100, d, 5);
}

static void crc8_check_value_of_123456789_is_0x4b(void **state)
{
    (void)state;
    assert_int_equal(dbw_can_crc8_j1850((const uint8_t *)"123456789", 9), 0x4B);
}

/* Expected values computed independently with crccheck 1.3.1 Crc8SaeJ1850 in
 * the project venv (they are also the AUTOSAR CRC library's SAE J1850 table). */
static void crc8_matches_independent_vectors(void **state)
{
    (void)state;
    static const struct {
        uint8_t data[9];
        size_t len;
        uint8_t crc;
    } v[] = {
        {{0}, 0, 0x00},
        {{0x00}, 1, 0x3B},
        {{0xFF}, 1, 0xFF},
        {{0x00, 0x00, 0x00, 0x00}, 4, 0x59},
        {{0xF2, 0x01, 0x83}, 3, 0x37},
        {{0x0F, 0xAA, 0x00, 0x55}, 4, 0x79},
        {{0x00, 0xFF, 0x55, 0x11}, 4, 0xB8},
        {{0x33, 0x22, 0x55, 0xAA, 0xBB, 0xCC, 0xDD, 0xEE, 0xFF}, 9, 0xCB},
        {{0x92, 0x6B, 0x55}, 3, 0x8C},
        {{0xFF, 0xFF, 0xFF, 0xFF}, 4, 0x74},
    };
    for (size_t i = 0; i < sizeof v / sizeof v[0]; i++)
        assert_int_equal(dbw_can_crc8_j1850(v[i].data, v[i].len), v[i].crc);
}

/* crccheck: Crc8SaeJ1850.calc(bytes([0x01, 0x00, 0xd2, 0x04, 0x88, 0x13, 0x03])) = 0x14 */
static void e2e_crc_covers_id_big_endian_then_payload(void **state)
{
    (void)state;
    const uint8_t payload[5] = {0xd2, 0x04, 0x88, 0x13, 0x03};
    const uint8_t all[7] = {0x01, 0x00, 0xd2, 0x04, 0x88, 0x13, 0x03};
    assert_int_equal(dbw_can_e2e_crc(0x100, payload, 5), 0x14);
    assert_int_equal(dbw_can_e2e_crc(0x100, payload, 5), dbw_can_crc8_j1850(all, 7));
    /* the same payload under another ID gives another CRC */
    assert_int_not_equal(dbw_can_e2e_crc(0x101, payload, 5), 0x14);
}

static void protect_sets_counter_and_crc_and_wraps_after_15(void **state)
{
    (void)state;
    const struct dbw_can_msg_desc *d = steer_cmd();
    struct dbw_can_e2e_tx tx;
    dbw_can_e2e_tx_init(&tx);
    for (int i = 0; i < 40; i++) {
        uint8_t f[6] = {0x11, 0x22, 0x33,
                        0x44, 0xF0, 0x00}; /* high nibble of byte 4 is not COUNTER */
        assert_status(dbw_can_e2e_protect(d, &tx, f, 6, NULL), DBW_OK);
        assert_int_equal(dbw_can_e2e_counter_of(d, f), i % 16);
        assert_int_equal(f[4] & 0xF0, 0xF0);
        assert_int_equal(f[5], dbw_can_e2e_crc(0x100, f, 5));
        assert_int_equal(f[0], 0x11);
    }
}

static void protect_rejects_a_wrong_length_and_changes_nothing(void **state)
{
    (void)state;
    struct dbw_can_e2e_tx tx;
    struct dbw_error e;
    dbw_can_e2e_tx_init(&tx);
    uint8_t f[8] = {0};
    assert_status_err(dbw_can_e2e_protect(steer_cmd(), &tx, f, 8, &e), DBW_E_INVALID_ARG, &e);
    assert_non_null(strstr(e.msg, "GW_STEERING_CMD"));
    assert_int_equal(tx.next_counter, 0);
    for (int i = 0; i < 8; i++)
        assert_int_equal(f[i], 0);
    assert_status(dbw_can_e2e_protect(NULL, &tx, f, 6, NULL), DBW_E_INVALID_ARG);
    assert_status_err(dbw_can_e2e_protect(steer_cmd(), NULL, f, 6, &e), DBW_E_INVALID_ARG, &e);
    assert_non_null(strstr(e.msg, "NULL"));
    assert_status(dbw_can_e2e_protect(steer_cmd(), &tx, NULL, 6, NULL), DBW_E_INVALID_ARG);
    assert_int_equal(tx.next_counter, 0);
}

/* dbw_can_e2e_count_reject counts only real reasons: NONE, an out-of-range
 * reason and a NULL state change nothing (not a byte of the state). */
static void count_reject_ignores_none_out_of_range_and_null(void **state)
{
    (void)state;
    struct {
        struct dbw_can_e2e_rx rx;
        uint32_t guard[4];
    } w, before;
    memset(&w, 0xA5, sizeof w);
    dbw_can_e2e_rx_init(&w.rx);
    memcpy(&before, &w, sizeof w);
    dbw_can_e2e_count_reject(&w.rx, DBW_CAN_REJ_NONE);
    dbw_can_e2e_count_reject(&w.rx, DBW_CAN_REJ_COUNT);
    dbw_can_e2e_count_reject(&w.rx, (enum dbw_can_reject)(DBW_CAN_REJ_COUNT + 3));
    dbw_can_e2e_count_reject(NULL, DBW_CAN_REJ_CRC);
    assert_memory_equal(&w, &before, sizeof w);
    dbw_can_e2e_count_reject(&w.rx, DBW_CAN_REJ_RANGE);
    assert_int_equal(w.rx.rejected[DBW_CAN_REJ_RANGE], 1);
    assert_int_equal(w.rx.strikes, 1); /* a range rejection is a strike too */
    w.rx.rejected[DBW_CAN_REJ_RANGE] = 0;
    w.rx.strikes = 0;
    assert_memory_equal(&w, &before, sizeof w);
}

static void first_frame_is_accepted_whatever_its_counter(void **state)
{
    (void)state;
    struct dbw_can_e2e_rx rx;
    dbw_can_e2e_rx_init(&rx);
    uint8_t f[6];
    steer_frame(f, 9);
    enum dbw_can_reject why = DBW_CAN_REJ_COUNT;
    assert_status(dbw_can_e2e_check(steer_cmd(), &rx, f, 6, 1000 * MS, &why, NULL), DBW_OK);
    assert_int_equal(why, DBW_CAN_REJ_NONE);
    assert_int_equal(rx.resyncs, 1);
    assert_int_equal(rx.ref_counter, 9);
}

static void in_sequence_frames_pass_across_the_wrap(void **state)
{
    (void)state;
    struct dbw_can_e2e_rx rx;
    dbw_can_e2e_rx_init(&rx);
    uint8_t f[6];
    for (int i = 0; i < 50; i++) {
        steer_frame(f, (uint8_t)((12 + i) & 0x0F));
        assert_status(dbw_can_e2e_check(steer_cmd(), &rx, f, 6, i * 20 * MS, NULL, NULL), DBW_OK);
    }
    assert_int_equal(rx.resyncs, 1);
    for (int r = 0; r < DBW_CAN_REJ_COUNT; r++)
        assert_int_equal(rx.rejected[r], 0);
}

static void repeated_counter_is_rejected_and_keeps_the_reference(void **state)
{
    (void)state;
    struct dbw_can_e2e_rx rx;
    struct dbw_error e;
    dbw_can_e2e_rx_init(&rx);
    uint8_t f[6];
    steer_frame(f, 4);
    assert_status(dbw_can_e2e_check(steer_cmd(), &rx, f, 6, 0, NULL, NULL), DBW_OK);
    enum dbw_can_reject why;
    assert_status_err(dbw_can_e2e_check(steer_cmd(), &rx, f, 6, 20 * MS, &why, &e), DBW_E_COUNTER,
                      &e);
    assert_int_equal(why, DBW_CAN_REJ_COUNTER_REPEATED);
    assert_non_null(strstr(e.msg, "repeated"));
    assert_int_equal(rx.rejected[DBW_CAN_REJ_COUNTER_REPEATED], 1);
    assert_int_equal(rx.rejected[DBW_CAN_REJ_COUNTER_SKIPPED], 0);
    assert_int_equal(rx.ref_counter, 4);
    steer_frame(f, 5);
    assert_status(dbw_can_e2e_check(steer_cmd(), &rx, f, 6, 40 * MS, NULL, NULL), DBW_OK);
}

static void skipped_counter_is_rejected_then_resynchronises(void **state)
{
    (void)state;
    struct dbw_can_e2e_rx rx;
    dbw_can_e2e_rx_init(&rx);
    uint8_t f[6];
    steer_frame(f, 14);
    assert_status(dbw_can_e2e_check(steer_cmd(), &rx, f, 6, 0, NULL, NULL), DBW_OK);
    steer_frame(f, 2); /* 15, 0, 1 lost: delta 4 across the wrap */
    enum dbw_can_reject why;
    assert_status(dbw_can_e2e_check(steer_cmd(), &rx, f, 6, 80 * MS, &why, NULL), DBW_E_COUNTER);
    assert_int_equal(why, DBW_CAN_REJ_COUNTER_SKIPPED);
    assert_int_equal(rx.rejected[DBW_CAN_REJ_COUNTER_SKIPPED], 1);
    assert_int_equal(rx.lost, 3);
    steer_frame(f, 3);
    assert_status(dbw_can_e2e_check(steer_cmd(), &rx, f, 6, 100 * MS, &why, NULL), DBW_OK);
    assert_int_equal(why, DBW_CAN_REJ_NONE);
}

/* dbw_can_e2e.h: delta >= 2 means delta - 1 frames skipped and is rejected.
 * Every jump from 2 (exactly one lost frame, the smallest skip) to 15 (one
 * behind: 14 lost), each from a fresh reference, across the wrap too. */
static void every_counter_jump_from_2_to_15_is_a_rejected_skip(void **state)
{
    (void)state;
    const struct dbw_can_msg_desc *d = steer_cmd();
    for (unsigned ref = 0; ref < 16; ref += 5) {
        for (unsigned delta = 2; delta <= 15; delta++) {
            struct dbw_can_e2e_rx rx;
            struct dbw_error e;
            dbw_can_e2e_rx_init(&rx);
            uint8_t f[6];
            steer_frame(f, (uint8_t)ref);
            assert_status(dbw_can_e2e_check(d, &rx, f, 6, 0, NULL, NULL), DBW_OK);
            uint8_t c = (uint8_t)((ref + delta) & 0x0F);
            steer_frame(f, c);
            enum dbw_can_reject why = DBW_CAN_REJ_NONE;
            assert_status_err(dbw_can_e2e_check(d, &rx, f, 6, 20 * MS, &why, &e), DBW_E_COUNTER,
                              &e);
            assert_int_equal(why, DBW_CAN_REJ_COUNTER_SKIPPED);
            assert_int_equal(rx.lost, delta - 1);
            assert_int_equal(rx.rejected[DBW_CAN_REJ_COUNTER_SKIPPED], 1);
            assert_int_equal(rx.rejected[DBW_CAN_REJ_COUNTER_REPEATED], 0);
            assert_int_equal(rx.resyncs, 1);       /* a skip is not a resynchronisation */
            assert_int_equal(rx.ref_counter, ref); /* the reference stays ... */
            assert_true(rx.cand);
            assert_int_equal(rx.cand_counter, c); /* ... the skipped frame is the candidate */
            char want[64];
            snprintf(want, sizeof want, "%u frame(s) skipped", delta - 1);
            assert_non_null(strstr(e.msg, want));
            /* the candidate's successor passes (a real loss costs one frame) */
            steer_frame(f, (uint8_t)((c + 1) & 0x0F));
            assert_status(dbw_can_e2e_check(d, &rx, f, 6, 40 * MS, &why, NULL), DBW_OK);
            assert_int_equal(why, DBW_CAN_REJ_NONE);
            assert_int_equal(rx.ref_counter, (c + 1) & 0x0F);
            assert_int_equal(rx.switches, 1);
        }
    }
}

/* One lost frame in a running stream (the case of a single dropped frame on
 * the bus): 3, 4, [5 lost], 6 -> 6 rejected, 7 accepted. */
static void one_lost_frame_in_a_stream_rejects_the_next_frame(void **state)
{
    (void)state;
    const struct dbw_can_msg_desc *d = steer_cmd();
    struct dbw_can_e2e_rx rx;
    dbw_can_e2e_rx_init(&rx);
    uint8_t f[6];
    static const uint8_t seq[] = {3, 4, 6, 7};
    static const dbw_status_t want[] = {DBW_OK, DBW_OK, DBW_E_COUNTER, DBW_OK};
    int delivered = 0;
    for (int i = 0; i < 4; i++) {
        steer_frame(f, seq[i]);
        dbw_time_ns t = (dbw_time_ns)(i + (i >= 2)) * 20 * MS; /* every 20 ms, frame 5 missing */
        dbw_status_t st = dbw_can_e2e_check(d, &rx, f, 6, t, NULL, NULL);
        assert_int_equal(st, want[i]);
        if (st == DBW_OK) {
            dbw_can_e2e_deliver(&rx, t);
            delivered++;
        }
    }
    assert_int_equal(delivered, 3);
    assert_int_equal(rx.accepted, 3);
    assert_int_equal(rx.lost, 1);
    assert_int_equal(rx.rejected[DBW_CAN_REJ_COUNTER_SKIPPED], 1);
}

static void wrong_crc_is_rejected_and_leaves_the_counter_state(void **state)
{
    (void)state;
    struct dbw_can_e2e_rx rx;
    struct dbw_error e;
    dbw_can_e2e_rx_init(&rx);
    uint8_t f[6];
    steer_frame(f, 1);
    assert_status(dbw_can_e2e_check(steer_cmd(), &rx, f, 6, 0, NULL, NULL), DBW_OK);
    steer_frame(f, 2);
    f[1] ^= 0x10; /* one flipped payload bit */
    enum dbw_can_reject why;
    assert_status_err(dbw_can_e2e_check(steer_cmd(), &rx, f, 6, 20 * MS, &why, &e), DBW_E_CRC, &e);
    assert_int_equal(why, DBW_CAN_REJ_CRC);
    assert_non_null(strstr(e.msg, "0x100"));
    assert_int_equal(rx.rejected[DBW_CAN_REJ_CRC], 1);
    assert_int_equal(rx.ref_counter, 1);
    assert_int_equal(rx.last_seen_ns, 0);
    steer_frame(f, 2);
    assert_status(dbw_can_e2e_check(steer_cmd(), &rx, f, 6, 40 * MS, NULL, NULL), DBW_OK);
}

static void wrong_dlc_is_rejected_before_the_crc(void **state)
{
    (void)state;
    struct dbw_can_e2e_rx rx;
    dbw_can_e2e_rx_init(&rx);
    uint8_t f[8] = {0};
    steer_frame(f, 0);
    enum dbw_can_reject why;
    assert_status(dbw_can_e2e_check(steer_cmd(), &rx, f, 5, 0, &why, NULL), DBW_E_DLC);
    assert_int_equal(why, DBW_CAN_REJ_DLC);
    assert_status(dbw_can_e2e_check(steer_cmd(), &rx, f, 8, 0, &why, NULL), DBW_E_DLC);
    assert_int_equal(rx.rejected[DBW_CAN_REJ_DLC], 2);
    assert_int_equal(rx.rejected[DBW_CAN_REJ_CRC], 0);
    assert_false(rx.seen);
}

static void a_gap_longer_than_the_timeout_resynchronises(void **state)
{
    (void)state;
    const struct dbw_can_msg_desc *d = steer_cmd(); /* timeout 100 ms */
    struct dbw_can_e2e_rx rx;
    dbw_can_e2e_rx_init(&rx);
    uint8_t f[6];
    steer_frame(f, 7);
    assert_status(dbw_can_e2e_check(d, &rx, f, 6, 0, NULL, NULL), DBW_OK);
    /* exactly the timeout later: still synchronised, the repeat is caught */
    assert_status(dbw_can_e2e_check(d, &rx, f, 6, 100 * MS, NULL, NULL), DBW_E_COUNTER);
    /* the repeat was authentic: the gap counts from it. Just over 100 ms
     * later, the same counter is accepted as a resynchronisation. */
    assert_status(dbw_can_e2e_check(d, &rx, f, 6, 200 * MS + 1, NULL, NULL), DBW_OK);
    assert_int_equal(rx.resyncs, 2);
    /* and a jump after another gap is not a skip either */
    steer_frame(f, 1);
    assert_status(dbw_can_e2e_check(d, &rx, f, 6, 400 * MS, NULL, NULL), DBW_OK);
    assert_int_equal(rx.resyncs, 3);
    assert_int_equal(rx.rejected[DBW_CAN_REJ_COUNTER_SKIPPED], 0);
}

static void a_sender_stuck_on_one_counter_never_resynchronises(void **state)
{
    (void)state;
    const struct dbw_can_msg_desc *d = steer_cmd();
    struct dbw_can_e2e_rx rx;
    dbw_can_e2e_rx_init(&rx);
    uint8_t f[6];
    steer_frame(f, 3);
    assert_status(dbw_can_e2e_check(d, &rx, f, 6, 0, NULL, NULL), DBW_OK);
    for (int i = 1; i <= 100; i++) /* 2 s of the same frame every 20 ms */
        assert_status(dbw_can_e2e_check(d, &rx, f, 6, i * 20 * MS, NULL, NULL), DBW_E_COUNTER);
    assert_int_equal(rx.rejected[DBW_CAN_REJ_COUNTER_REPEATED], 100);
    assert_int_equal(rx.resyncs, 1);
}

static void corrupt_frames_do_not_hold_off_the_resynchronisation(void **state)
{
    (void)state;
    const struct dbw_can_msg_desc *d = steer_cmd();
    struct dbw_can_e2e_rx rx;
    dbw_can_e2e_rx_init(&rx);
    uint8_t f[6];
    steer_frame(f, 3);
    assert_status(dbw_can_e2e_check(d, &rx, f, 6, 0, NULL, NULL), DBW_OK);
    uint8_t bad[6];
    steer_frame(bad, 4);
    bad[5] ^= 1;
    for (int i = 1; i <= 10; i++)
        assert_status(dbw_can_e2e_check(d, &rx, bad, 6, i * 20 * MS, NULL, NULL), DBW_E_CRC);
    steer_frame(f, 12); /* 220 ms after the last authentic frame */
    assert_status(dbw_can_e2e_check(d, &rx, f, 6, 220 * MS, NULL, NULL), DBW_OK);
}

static void messages_without_e2e_only_check_the_dlc(void **state)
{
    (void)state;
    const struct dbw_can_msg_desc *d = &minibaja_table[MINIBAJA_IDX_GW_CAN_DIAG];
    assert_false(d->e2e);
    assert_int_equal(d->counter_sig, -1);
    assert_int_equal(d->crc_sig, -1);
    struct dbw_can_e2e_rx rx;
    struct dbw_can_e2e_tx tx;
    dbw_can_e2e_rx_init(&rx);
    dbw_can_e2e_tx_init(&tx);
    uint8_t f[8] = {1, 2, 3, 4, 5, 6, 7, 8};
    assert_status(dbw_can_e2e_protect(d, &tx, f, 8, NULL), DBW_OK);
    assert_int_equal(f[7], 8);  /* untouched */
    for (int i = 0; i < 3; i++) /* identical frames are fine */
        assert_status(dbw_can_e2e_check(d, &rx, f, 8, i * 1000 * MS, NULL, NULL), DBW_OK);
    assert_status(dbw_can_e2e_check(d, &rx, f, 7, 0, NULL, NULL), DBW_E_DLC);
    assert_int_equal(dbw_can_e2e_counter_of(d, f), -1);
}

static void every_reject_reason_has_its_own_name_and_code(void **state)
{
    (void)state;
    for (int i = 0; i < DBW_CAN_REJ_COUNT; i++)
        for (int j = 0; j < i; j++)
            assert_string_not_equal(dbw_can_reject_name((enum dbw_can_reject)i),
                                    dbw_can_reject_name((enum dbw_can_reject)j));
    assert_status(dbw_can_reject_status(DBW_CAN_REJ_NONE), DBW_OK);
    assert_status(dbw_can_reject_status(DBW_CAN_REJ_UNKNOWN_ID), DBW_E_UNKNOWN_ID);
    assert_status(dbw_can_reject_status(DBW_CAN_REJ_DLC), DBW_E_DLC);
    assert_status(dbw_can_reject_status(DBW_CAN_REJ_CRC), DBW_E_CRC);
    assert_status(dbw_can_reject_status(DBW_CAN_REJ_COUNTER_REPEATED), DBW_E_COUNTER);
    assert_status(dbw_can_reject_status(DBW_CAN_REJ_COUNTER_SKIPPED), DBW_E_COUNTER);
    assert_status(dbw_can_reject_status(DBW_CAN_REJ_RANGE), DBW_E_RANGE);
    assert_string_equal(dbw_can_reject_name(DBW_CAN_REJ_COUNT), "unknown-reject");
}

/* ---- bad-frame alarms (strike score, sequence conflicts) ------------------------ */

/* check one frame at t, deliver it when accepted (as the codec does) */
static dbw_status_t feed(struct dbw_can_e2e_rx *rx, const uint8_t *f, dbw_time_ns t)
{
    dbw_status_t st = dbw_can_e2e_check(steer_cmd(), rx, f, 6, t, NULL, NULL);
    if (st == DBW_OK)
        dbw_can_e2e_deliver(rx, t);
    return st;
}

static void bad_crc_frame(uint8_t *f, uint8_t c)
{
    steer_frame(f, c);
    f[5] ^= 0x5a;
}

/* One invalid frame is a strike, no alarm; the sender's next frame passes. */
static void one_invalid_frame_is_a_strike_not_an_alarm(void **state)
{
    (void)state;
    struct dbw_can_e2e_rx rx;
    dbw_can_e2e_rx_init(&rx);
    uint8_t f[6];
    for (int i = 0; i < 10; i++) {
        steer_frame(f, (uint8_t)i);
        assert_status(feed(&rx, f, i * 20 * MS), DBW_OK);
    }
    bad_crc_frame(f, 10);
    assert_status(feed(&rx, f, 200 * MS), DBW_E_CRC);
    assert_int_equal(rx.strikes, 1);
    assert_int_equal(dbw_can_e2e_alarm(&rx), DBW_CAN_E2E_ALARM_NONE);
    steer_frame(f, 10); /* the genuine frame (its corrupted copy was 10 too) */
    assert_status(feed(&rx, f, 210 * MS), DBW_OK);
    assert_int_equal(rx.strikes, 0);
    assert_int_equal(dbw_can_e2e_alarm(&rx), DBW_CAN_E2E_ALARM_NONE);
}

/* DBW_CAN_E2E_STRIKE_LIMIT (4) invalid frames in a row raise BURST on the
 * fourth, 3 do not; every reason counts (DLC, CRC, counter, range). */
static void four_invalid_frames_in_a_row_raise_burst_three_do_not(void **state)
{
    (void)state;
    assert_int_equal(DBW_CAN_E2E_STRIKE_LIMIT, 4);
    for (int kind = 0; kind < 4; kind++) {
        struct dbw_can_e2e_rx rx;
        dbw_can_e2e_rx_init(&rx);
        uint8_t f[6];
        steer_frame(f, 0);
        assert_status(feed(&rx, f, 0), DBW_OK);
        for (int k = 1; k <= 4; k++) {
            dbw_time_ns t = k * 5 * MS;
            if (kind == 0) {
                bad_crc_frame(f, (uint8_t)k);
                assert_status(feed(&rx, f, t), DBW_E_CRC);
            } else if (kind == 1) {
                steer_frame(f, 0); /* the first frame replayed */
                assert_status(feed(&rx, f, t), DBW_E_COUNTER);
            } else if (kind == 2) {
                assert_status(dbw_can_e2e_check(steer_cmd(), &rx, f, 5, t, NULL, NULL), DBW_E_DLC);
            } else {
                /* passes the checks, the caller's range check refuses it */
                steer_frame(f, (uint8_t)k);
                assert_status(dbw_can_e2e_check(steer_cmd(), &rx, f, 6, t, NULL, NULL), DBW_OK);
                dbw_can_e2e_count_reject(&rx, DBW_CAN_REJ_RANGE);
            }
            assert_int_equal(rx.strikes, k);
            assert_int_equal(dbw_can_e2e_alarm(&rx),
                             k < 4 ? DBW_CAN_E2E_ALARM_NONE : DBW_CAN_E2E_ALARM_BURST);
        }
        assert_int_equal(rx.bursts, 1);
    }
}

/* Valid frames forgive strikes one for one: invalid frames interleaved with
 * as many valid ones (50 % invalid) never raise BURST. */
static void valid_frames_forgive_strikes(void **state)
{
    (void)state;
    struct dbw_can_e2e_rx rx;
    dbw_can_e2e_rx_init(&rx);
    uint8_t f[6];
    dbw_time_ns t = 0;
    for (int i = 0; i < 500; i++, t += 10 * MS) {
        if (i % 2) {
            bad_crc_frame(f, 0);
            assert_status(feed(&rx, f, t), DBW_E_CRC);
        } else {
            steer_frame(f, (uint8_t)((i / 2) & 0x0F));
            assert_status(feed(&rx, f, t), DBW_OK);
        }
        assert_int_equal(dbw_can_e2e_alarm(&rx), DBW_CAN_E2E_ALARM_NONE);
        assert_true(rx.strikes <= 1);
    }
    assert_int_equal(rx.bursts, 0);
}

/* A message timeout (100 ms for GW_STEERING_CMD) without a rejection forgets
 * the score: 3 strikes, a quiet 101 ms, then 3 more do not reach the limit. */
static void a_quiet_timeout_forgets_the_strikes(void **state)
{
    (void)state;
    struct dbw_can_e2e_rx rx;
    dbw_can_e2e_rx_init(&rx);
    uint8_t f[6];
    bad_crc_frame(f, 0);
    for (int k = 0; k < 3; k++)
        assert_status(feed(&rx, f, k * MS), DBW_E_CRC);
    assert_int_equal(rx.strikes, 3);
    for (int k = 0; k < 3; k++)
        assert_status(feed(&rx, f, (103 + k) * MS), DBW_E_CRC);
    assert_int_equal(rx.strikes, 3);
    assert_int_equal(rx.bursts, 0);
    /* within the timeout they add up */
    assert_status(feed(&rx, f, 200 * MS), DBW_E_CRC);
    assert_int_equal(dbw_can_e2e_alarm(&rx), DBW_CAN_E2E_ALARM_BURST);
}

/* A frame that passes the CRC by chance with a wrong counter (a random
 * frame, a replayed old one) costs the genuine sender nothing: its next frame
 * is in sequence with the reference. (Before: the reference jumped to the
 * chance frame and the genuine frame after it was rejected.) */
static void a_chance_crc_frame_does_not_lock_out_the_genuine_sender(void **state)
{
    (void)state;
    for (unsigned off = 2; off <= 15; off++) {
        struct dbw_can_e2e_rx rx;
        dbw_can_e2e_rx_init(&rx);
        uint8_t f[6];
        int delivered = 0;
        for (int i = 0; i < 40; i++) {
            steer_frame(f, (uint8_t)(i & 0x0F));
            assert_status(feed(&rx, f, i * 20 * MS), DBW_OK);
            delivered++;
            if (i == 20) {
                /* the foreign frame: counter off ahead of the expected one */
                steer_frame(f, (uint8_t)((i + off) & 0x0F));
                assert_status(feed(&rx, f, i * 20 * MS + 10 * MS), DBW_E_COUNTER);
            }
        }
        assert_int_equal(delivered, 40);
        assert_int_equal(rx.ref_counter, 39 & 0x0F);
        assert_int_equal(dbw_can_e2e_alarm(&rx), DBW_CAN_E2E_ALARM_NONE);
    }
}

/* A random-data flood (the finding: about 1 frame in 256 passes the
 * 8-bit CRC). xorshift32 payloads, deterministic. */
static uint32_t xs32(uint32_t *s)
{
    *s ^= *s << 13;
    *s ^= *s >> 17;
    *s ^= *s << 5;
    return *s;
}

static void random_frame(uint8_t *f, uint32_t *s)
{
    for (int i = 0; i < 6; i++)
        f[i] = (uint8_t)(xs32(s) >> 24);
}

/* Random frames at half the genuine rate: no genuine frame is lost except
 * the one right after a random frame that passed CRC and counter (1 in
 * 4096), no BURST ever. */
static void a_slow_random_flood_never_locks_out_the_genuine_sender(void **state)
{
    (void)state;
    struct dbw_can_e2e_rx rx;
    dbw_can_e2e_rx_init(&rx);
    uint32_t seed = 12345;
    uint8_t f[6];
    int genuine_ok = 0, genuine_rej = 0, random_ok = 0, chance_crc = 0;
    const int n = 20000;
    for (int i = 0; i < n; i++) {
        dbw_time_ns t = (dbw_time_ns)i * 20 * MS;
        steer_frame(f, (uint8_t)(i & 0x0F));
        bool prev_random_ok = false;
        if (i % 2) {
            uint8_t r[6];
            random_frame(r, &seed);
            dbw_status_t st = feed(&rx, r, t - 10 * MS);
            chance_crc += st != DBW_E_CRC;
            random_ok += st == DBW_OK;
            prev_random_ok = st == DBW_OK;
            assert_int_not_equal(dbw_can_e2e_alarm(&rx), DBW_CAN_E2E_ALARM_BURST);
        }
        dbw_status_t st = feed(&rx, f, t);
        if (st == DBW_OK)
            genuine_ok++;
        else {
            genuine_rej++;
            assert_true(prev_random_ok); /* only after an accepted random frame */
        }
        assert_int_not_equal(dbw_can_e2e_alarm(&rx), DBW_CAN_E2E_ALARM_BURST);
    }
    /* the numbers: 10000 random frames, ~39 pass the CRC, ~2-3 also the counter */
    assert_true(chance_crc > 15 && chance_crc < 80);
    assert_int_equal(genuine_rej, random_ok);
    assert_int_equal(genuine_ok + genuine_rej, n);
    print_message(
        "# slow random flood: %d random frames, %d passed the CRC, %d passed both; genuine "
        "%d accepted, %d rejected\n",
        n / 2, chance_crc, random_ok, genuine_ok, genuine_rej);
}

/* Random frames faster than the genuine sender (3 per genuine frame) raise
 * BURST within a few genuine periods. */
static void a_fast_random_flood_raises_burst(void **state)
{
    (void)state;
    struct dbw_can_e2e_rx rx;
    dbw_can_e2e_rx_init(&rx);
    uint32_t seed = 777;
    uint8_t f[6];
    int frames = 0;
    bool burst = false;
    for (int i = 0; i < 100 && !burst; i++) {
        steer_frame(f, (uint8_t)(i & 0x0F));
        feed(&rx, f, i * 20 * MS);
        frames++;
        for (int k = 1; k <= 3 && !burst; k++) {
            uint8_t r[6];
            random_frame(r, &seed);
            feed(&rx, r, i * 20 * MS + k * 5 * MS);
            frames++;
            burst = dbw_can_e2e_alarm(&rx) == DBW_CAN_E2E_ALARM_BURST;
        }
    }
    assert_true(burst);
    assert_true(frames <= 9); /* 1 genuine + 3 random strikes: net +2 per period */
}

/* A second sender on the ID at the genuine rate, its own counter sequence,
 * frames interleaved: CONFLICT within a few frames, before any BURST, and
 * none of its frames accepted. Every phase offset between the two sequences. */
static void an_interleaved_second_sender_raises_conflict(void **state)
{
    (void)state;
    for (unsigned off = 2; off < 16; off++) {
        struct dbw_can_e2e_rx rx;
        dbw_can_e2e_rx_init(&rx);
        uint8_t f[6];
        int frames = 0, second_ok = 0;
        enum dbw_can_e2e_alarm a = DBW_CAN_E2E_ALARM_NONE;
        for (int i = 0; i < 50 && a == DBW_CAN_E2E_ALARM_NONE; i++) {
            steer_frame(f, (uint8_t)(i & 0x0F));
            feed(&rx, f, i * 20 * MS);
            frames++;
            a = dbw_can_e2e_alarm(&rx);
            if (a != DBW_CAN_E2E_ALARM_NONE || i < 5)
                continue; /* the second sender starts 100 ms in */
            steer_frame(f, (uint8_t)((i + off) & 0x0F));
            second_ok += feed(&rx, f, i * 20 * MS + 10 * MS) == DBW_OK;
            frames++;
            a = dbw_can_e2e_alarm(&rx);
        }
        assert_int_equal(a, DBW_CAN_E2E_ALARM_CONFLICT);
        assert_true(frames - 6 <= 6);   /* within 3 frames of each sender: <= 60 ms */
        assert_int_equal(second_ok, 0); /* the second sender was never followed */
        assert_int_equal(rx.bursts, 0);
    }
}

/* A second sender in phase (the same counter values, right after the genuine
 * frames: a replayer, or a sender that copies the counter): every frame of it
 * is a repeat right after an in-sequence frame: CONFLICT on its third. */
static void an_in_phase_second_sender_raises_conflict(void **state)
{
    (void)state;
    struct dbw_can_e2e_rx rx;
    dbw_can_e2e_rx_init(&rx);
    uint8_t f[6];
    int second = 0;
    enum dbw_can_e2e_alarm a = DBW_CAN_E2E_ALARM_NONE;
    for (int i = 0; i < 20 && a == DBW_CAN_E2E_ALARM_NONE; i++) {
        steer_frame(f, (uint8_t)(i & 0x0F));
        assert_status(feed(&rx, f, i * 20 * MS), DBW_OK);
        f[0] ^= 0x40; /* other content, the same counter, a valid CRC */
        f[5] = dbw_can_e2e_crc(0x100, f, 5);
        assert_status(feed(&rx, f, i * 20 * MS + 1 * MS), DBW_E_COUNTER);
        second++;
        a = dbw_can_e2e_alarm(&rx);
    }
    assert_int_equal(a, DBW_CAN_E2E_ALARM_CONFLICT);
    assert_int_equal(second, DBW_CAN_E2E_CONFLICT_EVENTS);
}

/* A single sender that loses frames (every 5th frame, 10 per second) and a
 * sender stuck on one counter value are not second senders: no CONFLICT;
 * the stuck one raises BURST. */
static void lost_frames_and_a_stuck_counter_are_not_a_conflict(void **state)
{
    (void)state;
    struct dbw_can_e2e_rx rx;
    dbw_can_e2e_rx_init(&rx);
    uint8_t f[6];
    int ok = 0;
    for (int i = 0; i < 500; i++) {
        if (i % 5 == 4)
            continue; /* lost on the bus */
        steer_frame(f, (uint8_t)(i & 0x0F));
        ok += feed(&rx, f, i * 20 * MS) == DBW_OK;
        assert_int_equal(dbw_can_e2e_alarm(&rx), DBW_CAN_E2E_ALARM_NONE);
    }
    assert_int_equal(ok,
                     301); /* 400 received; the one after each of the 99 followed losses rejected */
    assert_int_equal(rx.conflict_events, 0);
    assert_int_equal(rx.switches, 99);

    dbw_can_e2e_rx_init(&rx);
    steer_frame(f, 3);
    enum dbw_can_e2e_alarm a = DBW_CAN_E2E_ALARM_NONE;
    int n = 0;
    for (; n < 20 && a == DBW_CAN_E2E_ALARM_NONE; n++) {
        feed(&rx, f, n * 20 * MS);
        a = dbw_can_e2e_alarm(&rx);
    }
    assert_int_equal(a, DBW_CAN_E2E_ALARM_BURST);
    assert_int_equal(n, 1 + DBW_CAN_E2E_STRIKE_LIMIT);
    assert_int_equal(rx.conflict_events, 1); /* the first repeat only */
}

/* A replayer injecting pairs of old consecutive frames takes turns with the
 * genuine sequence (two switches 1 cycle apart, event (d)): CONFLICT. */
static void a_replayer_of_frame_pairs_raises_conflict(void **state)
{
    (void)state;
    struct dbw_can_e2e_rx rx;
    dbw_can_e2e_rx_init(&rx);
    uint8_t f[6];
    enum dbw_can_e2e_alarm a = DBW_CAN_E2E_ALARM_NONE;
    int c = 0, pairs = 0;
    for (int round = 0; round < 10 && a == DBW_CAN_E2E_ALARM_NONE; round++) {
        for (int k = 0; k < 10; k++, c++) {
            steer_frame(f, (uint8_t)(c & 0x0F));
            feed(&rx, f, (dbw_time_ns)c * 20 * MS);
        }
        /* replay two frames of 8 cycles ago, back to back */
        steer_frame(f, (uint8_t)((c - 8) & 0x0F));
        feed(&rx, f, (dbw_time_ns)c * 20 * MS - 15 * MS);
        steer_frame(f, (uint8_t)((c - 7) & 0x0F));
        feed(&rx, f, (dbw_time_ns)c * 20 * MS - 14 * MS);
        pairs++;
        /* the genuine sequence goes on: it is followed again at its second frame */
        for (int k = 0; k < 2 && a == DBW_CAN_E2E_ALARM_NONE; k++, c++) {
            steer_frame(f, (uint8_t)(c & 0x0F));
            feed(&rx, f, (dbw_time_ns)c * 20 * MS);
            a = dbw_can_e2e_alarm(&rx);
        }
    }
    assert_int_equal(a, DBW_CAN_E2E_ALARM_CONFLICT);
    assert_true(pairs <= 3);
}

/* Skipped counters are lost frames, not bad data: a stream that loses every
 * other frame (an overloaded receiver) is rejected frame after frame but never
 * raises BURST (it goes stale: the receiver's timeout names it). Seen in the
 * HIL under VM stalls: STEERING_REPORT counter-skipped 24 times, BURST 5
 * times before this rule. */
static void skipped_counters_are_not_strikes(void **state)
{
    (void)state;
    struct dbw_can_e2e_rx rx;
    dbw_can_e2e_rx_init(&rx);
    uint8_t f[6];
    steer_frame(f, 0);
    assert_status(feed(&rx, f, 0), DBW_OK);
    for (int i = 1; i < 40; i++) {
        steer_frame(f, (uint8_t)((2 * i) & 0x0F));
        assert_status(feed(&rx, f, i * 40 * MS), DBW_E_COUNTER);
        assert_int_equal(dbw_can_e2e_alarm(&rx), DBW_CAN_E2E_ALARM_NONE);
    }
    assert_int_equal(rx.strikes, 0);
    assert_int_equal(rx.rejected[DBW_CAN_REJ_COUNTER_SKIPPED], 39);
    assert_int_equal(rx.conflict_events,
                     0); /* the reference follows the stream: never ref + 1 by wrap */
    assert_int_equal(rx.bursts, 0);
}

/* Conflict events further apart than the 1 s window do not add up. */
static void conflict_events_outside_the_window_do_not_add_up(void **state)
{
    (void)state;
    struct dbw_can_e2e_rx rx;
    dbw_can_e2e_rx_init(&rx);
    uint8_t f[6];
    int c = 0;
    for (int ev = 0; ev < 6; ev++) {
        dbw_time_ns t0 = (dbw_time_ns)ev * 600 * MS; /* an event every 600 ms */
        for (int k = 0; k < 3; k++, c++) {
            steer_frame(f, (uint8_t)(c & 0x0F));
            assert_status(feed(&rx, f, t0 + k * 20 * MS), DBW_OK);
        }
        feed(&rx, f, t0 + 50 * MS); /* the last frame again: event (b) */
        assert_int_equal(dbw_can_e2e_alarm(&rx), DBW_CAN_E2E_ALARM_NONE);
    }
    assert_int_equal(rx.conflict_events, 6);
    assert_int_equal(rx.conflicts, 0);
}

static void alarm_names_are_distinct(void **state)
{
    (void)state;
    assert_string_equal(dbw_can_e2e_alarm_name(DBW_CAN_E2E_ALARM_NONE), "none");
    assert_string_equal(dbw_can_e2e_alarm_name(DBW_CAN_E2E_ALARM_BURST), "burst");
    assert_string_equal(dbw_can_e2e_alarm_name(DBW_CAN_E2E_ALARM_CONFLICT), "conflict");
    assert_string_equal(dbw_can_e2e_alarm_name((enum dbw_can_e2e_alarm)7), "unknown-alarm");
    assert_int_equal(dbw_can_e2e_alarm(NULL), DBW_CAN_E2E_ALARM_NONE);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(crc8_check_value_of_123456789_is_0x4b),
        cmocka_unit_test(crc8_matches_independent_vectors),
        cmocka_unit_test(e2e_crc_covers_id_big_endian_then_payload),
        cmocka_unit_test(protect_sets_counter_and_crc_and_wraps_after_15),
        cmocka_unit_test(protect_rejects_a_wrong_length_and_changes_nothing),
        cmocka_unit_test(count_reject_ignores_none_out_of_range_and_null),
        cmocka_unit_test(first_frame_is_accepted_whatever_its_counter),
        cmocka_unit_test(in_sequence_frames_pass_across_the_wrap),
        cmocka_unit_test(repeated_counter_is_rejected_and_keeps_the_reference),
        cmocka_unit_test(skipped_counter_is_rejected_then_resynchronises),
        cmocka_unit_test(every_counter_jump_from_2_to_15_is_a_rejected_skip),
        cmocka_unit_test(one_lost_frame_in_a_stream_rejects_the_next_frame),
        cmocka_unit_test(wrong_crc_is_rejected_and_leaves_the_counter_state),
        cmocka_unit_test(wrong_dlc_is_rejected_before_the_crc),
        cmocka_unit_test(a_gap_longer_than_the_timeout_resynchronises),
        cmocka_unit_test(a_sender_stuck_on_one_counter_never_resynchronises),
        cmocka_unit_test(corrupt_frames_do_not_hold_off_the_resynchronisation),
        cmocka_unit_test(messages_without_e2e_only_check_the_dlc),
        cmocka_unit_test(every_reject_reason_has_its_own_name_and_code),
        cmocka_unit_test(one_invalid_frame_is_a_strike_not_an_alarm),
        cmocka_unit_test(four_invalid_frames_in_a_row_raise_burst_three_do_not),
        cmocka_unit_test(valid_frames_forgive_strikes),
        cmocka_unit_test(a_quiet_timeout_forgets_the_strikes),
        cmocka_unit_test(a_chance_crc_frame_does_not_lock_out_the_genuine_sender),
        cmocka_unit_test(a_slow_random_flood_never_locks_out_the_genuine_sender),
        cmocka_unit_test(a_fast_random_flood_raises_burst),
        cmocka_unit_test(an_interleaved_second_sender_raises_conflict),
        cmocka_unit_test(an_in_phase_second_sender_raises_conflict),
        cmocka_unit_test(lost_frames_and_a_stuck_counter_are_not_a_conflict),
        cmocka_unit_test(conflict_events_outside_the_window_do_not_add_up),
        cmocka_unit_test(a_replayer_of_frame_pairs_raises_conflict),
        cmocka_unit_test(skipped_counters_are_not_strikes),
        cmocka_unit_test(alarm_names_are_distinct),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
