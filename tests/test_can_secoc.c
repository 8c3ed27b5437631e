/* test_can_secoc.c: SecOC-style authentication (src/can/dbw_can_secoc): the
 * RFC 4493 AES-CMAC examples bit for bit, the frame authenticator and its
 * truncation, sender freshness (limit, resume), receiver freshness (wrap of
 * the low bits, window edge, replay, old frames, bad MAC, resync), the key
 * file's errors, and no allocation per frame after start-up. */
#include <inttypes.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <string.h>
#include <sys/stat.h>

#include <cmocka.h>

#include "ctl_alloc_count.h"
#include "dbw_test_assert.h"
#include "dbw_test_tmpdir.h"

#include "can/dbw_can_secoc.h"

/* RFC 4493 section 4: the key and the message of the examples */
static const uint8_t rfc_key[16] = {0x2b, 0x7e, 0x15, 0x16, 0x28, 0xae, 0xd2, 0xa6,
                                    0xab, 0xf7, 0x15, 0x88, 0x09, 0xcf, 0x4f, 0x3c};
static const char rfc_key_hex[] = "2b7e151628aed2a6abf7158809cf4f3c";
static const uint8_t rfc_msg[64] = {
    0x6b, 0xc1, 0xbe, 0xe2, 0x2e, 0x40, 0x9f, 0x96, 0xe9, 0x3d, 0x7e, 0x11, 0x73, 0x93, 0x17, 0x2a,
    0xae, 0x2d, 0x8a, 0x57, 0x1e, 0x03, 0xac, 0x9c, 0x9e, 0xb7, 0x6f, 0xac, 0x45, 0xaf, 0x8e, 0x51,
    0x30, 0xc8, 0x1c, 0x46, 0xa3, 0x5c, 0xe4, 0x11, 0xe5, 0xfb, 0xc1, 0x19, 0x1a, 0x0a, 0x52, 0xef,
    0xf6, 0x9f, 0x24, 0x45, 0xdf, 0x4f, 0x9b, 0x17, 0xad, 0x2b, 0x41, 0x7b, 0xe6, 0x6c, 0x37, 0x10};

static char dir[64];

static int setup(void **state)
{
    (void)state;
    return dbw_test_tmpdir_make(dir, sizeof dir, "test_can_secoc");
}

static int teardown(void **state)
{
    (void)state;
    return dbw_test_tmpdir_remove(dir);
}

/* a context with the RFC key and profile (mac_bits, fv_bits, window) */
static void make(struct dbw_can_secoc *s, unsigned mac_bits, unsigned fv_bits, uint32_t window)
{
    struct dbw_error err = {0};
    const struct dbw_can_secoc_cfg cfg = {mac_bits, fv_bits, window};
    memset(s, 0, sizeof *s);
    assert_status_err(dbw_can_secoc_init(s, rfc_key, &cfg, &err), DBW_OK, &err);
}

static void rfc4493_examples_bit_for_bit(void **state)
{
    (void)state;
    static const struct {
        size_t len;
        uint8_t tag[16];
    } ex[] = {
        {0,
         {0xbb, 0x1d, 0x69, 0x29, 0xe9, 0x59, 0x37, 0x28, 0x7f, 0xa3, 0x7d, 0x12, 0x9b, 0x75, 0x67,
          0x46}},
        {16,
         {0x07, 0x0a, 0x16, 0xb4, 0x6b, 0x4d, 0x41, 0x44, 0xf7, 0x9b, 0xdd, 0x9d, 0xd0, 0x4a, 0x28,
          0x7c}},
        {40,
         {0xdf, 0xa6, 0x67, 0x47, 0xde, 0x9a, 0xe6, 0x30, 0x30, 0xca, 0x32, 0x61, 0x14, 0x97, 0xc8,
          0x27}},
        {64,
         {0x51, 0xf0, 0xbe, 0xbf, 0x7e, 0x3b, 0x9d, 0x92, 0xfc, 0x49, 0x74, 0x17, 0x79, 0x36, 0x3c,
          0xfe}},
    };
    struct dbw_can_secoc s;
    make(&s, 24, 4, 8);
    for (size_t i = 0; i < sizeof ex / sizeof ex[0]; i++) {
        uint8_t tag[16];
        struct dbw_error err = {0};
        memset(tag, 0xa5, sizeof tag);
        assert_status_err(dbw_can_secoc_cmac(&s, ex[i].len ? rfc_msg : NULL, ex[i].len, tag, &err),
                          DBW_OK, &err);
        assert_memory_equal(tag, ex[i].tag, 16);
        /* twice: the restart of the context leaves nothing of the last message */
        memset(tag, 0xa5, sizeof tag);
        assert_status(dbw_can_secoc_cmac(&s, rfc_msg, ex[i].len, tag, NULL), DBW_OK);
        assert_memory_equal(tag, ex[i].tag, 16);
    }
    dbw_can_secoc_fini(&s);
    assert_null(s.mac);
    dbw_can_secoc_fini(&s); /* a second fini is a no-op */
}

/* The frame layout: ID 4 bytes big-endian, payload, freshness 8 bytes
 * big-endian, the MAC the most significant bits of the CMAC. The reference
 * tag of this 18-byte string was computed by OpenSSL's command line, not by
 * this module: printf '\x00\x00\x01\x00\xd2\x04\x88\x13\x00\x00\x00\x00\x00\x01\x00\x00\x00\x05'
 * | openssl mac -cipher AES-128-CBC -macopt hexkey:2b7e1516...4f3c CMAC
 * = 82D07D2046092D1BDDEC8CDF8233A58E. */
static void authenticator_is_the_truncated_cmac_of_id_payload_freshness(void **state)
{
    (void)state;
    static const uint8_t payload[6] = {0xd2, 0x04, 0x88, 0x13, 0x00, 0x00};
    static const uint8_t ref_tag[16] = {0x82, 0xD0, 0x7D, 0x20, 0x46, 0x09, 0x2D, 0x1B,
                                        0xDD, 0xEC, 0x8C, 0xDF, 0x82, 0x33, 0xA5, 0x8E};
    const uint64_t fv = UINT64_C(0x0000000100000005);
    struct dbw_can_secoc s24, s28, s32, s8;
    make(&s24, 24, 4, 8);
    make(&s28, 28, 4, 8);
    make(&s32, 32, 8, 200);
    make(&s8, 8, 4, 8);
    uint32_t m24 = 0, m28 = 0, m32 = 0, m8 = 0;
    struct dbw_error err = {0};
    assert_status_err(dbw_can_secoc_mac(&s24, 0x100, payload, 6, fv, &m24, &err), DBW_OK, &err);
    assert_status(dbw_can_secoc_mac(&s28, 0x100, payload, 6, fv, &m28, NULL), DBW_OK);
    assert_status(dbw_can_secoc_mac(&s32, 0x100, payload, 6, fv, &m32, NULL), DBW_OK);
    assert_status(dbw_can_secoc_mac(&s8, 0x100, payload, 6, fv, &m8, NULL), DBW_OK);
    assert_int_equal(m24, 0x82D07D);
    assert_int_equal(m28, 0x82D07D2);
    assert_int_equal(m32, 0x82D07D20);
    assert_int_equal(m8, 0x82);

    /* the same bytes through the full CMAC */
    uint8_t data[18], tag[16];
    const uint8_t id_be[4] = {0x00, 0x00, 0x01, 0x00};
    const uint8_t fv_be[8] = {0x00, 0x00, 0x00, 0x01, 0x00, 0x00, 0x00, 0x05};
    memcpy(data, id_be, 4);
    memcpy(data + 4, payload, 6);
    memcpy(data + 10, fv_be, 8);
    assert_status(dbw_can_secoc_cmac(&s24, data, sizeof data, tag, NULL), DBW_OK);
    assert_memory_equal(tag, ref_tag, 16);

    /* every input is covered: ID, each payload byte, each freshness byte */
    uint32_t m = 0;
    assert_status(dbw_can_secoc_mac(&s32, 0x101, payload, 6, fv, &m, NULL), DBW_OK);
    assert_int_not_equal(m, m32);
    for (int i = 0; i < 6; i++) {
        uint8_t p[6];
        memcpy(p, payload, 6);
        p[i] ^= 0x01;
        assert_status(dbw_can_secoc_mac(&s32, 0x100, p, 6, fv, &m, NULL), DBW_OK);
        assert_int_not_equal(m, m32);
    }
    for (int b = 0; b < 64; b += 8) {
        assert_status(dbw_can_secoc_mac(&s32, 0x100, payload, 6, fv ^ (UINT64_C(1) << b), &m, NULL),
                      DBW_OK);
        assert_int_not_equal(m, m32);
    }
    /* the length is covered too: one payload byte less is another string */
    assert_status(dbw_can_secoc_mac(&s32, 0x100, payload, 5, fv, &m, NULL), DBW_OK);
    assert_int_not_equal(m, m32);

    /* bad arguments */
    assert_status(dbw_can_secoc_mac(&s24, 0x20000000, payload, 6, fv, &m, &err), DBW_E_INVALID_ARG);
    assert_non_null(strstr(err.msg, "29 bits"));
    assert_status(
        dbw_can_secoc_mac(&s24, 0x100, payload, DBW_CAN_SECOC_PAYLOAD_MAX + 1, fv, &m, &err),
        DBW_E_INVALID_ARG);
    assert_status(dbw_can_secoc_mac(&s24, 0x100, NULL, 1, fv, &m, NULL), DBW_E_INVALID_ARG);
    assert_status(dbw_can_secoc_mac(&s24, 0x100, NULL, 0, fv, &m, NULL), DBW_OK);
    struct dbw_can_secoc none = {0};
    assert_status(dbw_can_secoc_mac(&none, 0x100, payload, 6, fv, &m, NULL), DBW_E_INVALID_ARG);
    assert_status(dbw_can_secoc_cmac(&none, data, 1, tag, NULL), DBW_E_INVALID_ARG);
    dbw_can_secoc_fini(&s24);
    dbw_can_secoc_fini(&s28);
    dbw_can_secoc_fini(&s32);
    dbw_can_secoc_fini(&s8);
}

static void profile_checks_name_the_field(void **state)
{
    (void)state;
    struct dbw_error err = {0};
    struct dbw_can_secoc_cfg c = {24, 4, 15};
    assert_status(dbw_can_secoc_cfg_check(&c, &err), DBW_OK);
    c.window = 16;
    assert_status(dbw_can_secoc_cfg_check(&c, &err), DBW_E_RANGE);
    assert_non_null(strstr(err.msg, "window 16"));
    c.window = 0;
    assert_status(dbw_can_secoc_cfg_check(&c, &err), DBW_E_RANGE);
    c = (struct dbw_can_secoc_cfg){33, 4, 8};
    assert_status(dbw_can_secoc_cfg_check(&c, &err), DBW_E_RANGE);
    assert_non_null(strstr(err.msg, "mac_bits 33"));
    c = (struct dbw_can_secoc_cfg){7, 4, 8};
    assert_status(dbw_can_secoc_cfg_check(&c, &err), DBW_E_RANGE);
    c = (struct dbw_can_secoc_cfg){24, 0, 1};
    assert_status(dbw_can_secoc_cfg_check(&c, &err), DBW_E_RANGE);
    assert_non_null(strstr(err.msg, "fv_bits 0"));
    c = (struct dbw_can_secoc_cfg){24, 33, 1};
    assert_status(dbw_can_secoc_cfg_check(&c, &err), DBW_E_RANGE);
    c = (struct dbw_can_secoc_cfg){32, 32, UINT32_MAX};
    assert_status(dbw_can_secoc_cfg_check(&c, &err), DBW_OK);
    assert_status(dbw_can_secoc_cfg_check(NULL, &err), DBW_E_INVALID_ARG);
    /* init refuses a bad profile and leaves the context not made */
    struct dbw_can_secoc s;
    c = (struct dbw_can_secoc_cfg){24, 4, 16};
    assert_status(dbw_can_secoc_init(&s, rfc_key, &c, &err), DBW_E_RANGE);
    assert_null(s.mac);
}

/* the sender side of one frame: fv_low and mac as they go on the bus */
static struct dbw_can_secoc_auth send_fv(struct dbw_can_secoc *s, uint32_t id, const uint8_t *p,
                                         size_t n, uint64_t fv)
{
    struct dbw_can_secoc_auth a = {fv, 0, 0};
    assert_status(dbw_can_secoc_mac(s, id, p, n, fv, &a.mac, NULL), DBW_OK);
    a.fv_low = (uint32_t)(fv & ((UINT64_C(1) << s->cfg.fv_bits) - 1));
    return a;
}

/* receive a, return the verdict; *fv_out the value it is about */
static enum dbw_can_secoc_result recv(struct dbw_can_secoc *s, struct dbw_can_secoc_rx *rx,
                                      uint32_t id, const uint8_t *p, size_t n,
                                      struct dbw_can_secoc_auth a, uint64_t *fv_out)
{
    enum dbw_can_secoc_result r = DBW_CAN_SECOC_RESULT_COUNT;
    struct dbw_error err = {0};
    uint64_t fv = 0;
    dbw_status_t st = dbw_can_secoc_rx_check(s, rx, id, p, n, a.fv_low, a.mac, &r, &fv, &err);
    assert_true(r < DBW_CAN_SECOC_RESULT_COUNT);
    assert_status(st, r == DBW_CAN_SECOC_OK ? DBW_OK : DBW_E_PERM);
    if (r != DBW_CAN_SECOC_OK) {
        char id_text[16];
        snprintf(id_text, sizeof id_text, "0x%" PRIx32, id);
        assert_non_null(strstr(err.msg, id_text));
        assert_non_null(strstr(err.msg, r == DBW_CAN_SECOC_BAD_MAC  ? "bad MAC"
                                        : r == DBW_CAN_SECOC_REPLAY ? "replay"
                                                                    : "out of the window"));
    }
    if (fv_out)
        *fv_out = fv;
    return r;
}

static const uint8_t pay[6] = {0x11, 0x22, 0x33, 0x44, 0x55, 0x66};

static void in_sequence_frames_are_accepted_through_the_wrap_of_the_low_bits(void **state)
{
    (void)state;
    struct dbw_can_secoc s;
    make(&s, 24, 4, 8);
    struct dbw_can_secoc_rx rx;
    dbw_can_secoc_rx_init(&rx, 0);
    /* 1 .. 40: the 4 low bits wrap twice (15 -> 0 at 16 and at 32) */
    for (uint64_t v = 1; v <= 40; v++) {
        uint64_t got = 0;
        struct dbw_can_secoc_auth a = send_fv(&s, 0x100, pay, 6, v);
        assert_true(a.fv_low < 16);
        assert_int_equal(recv(&s, &rx, 0x100, pay, 6, a, &got), DBW_CAN_SECOC_OK);
        assert_int_equal(got, v);
        assert_int_equal(rx.last, v);
    }
    assert_int_equal(rx.count[DBW_CAN_SECOC_OK], 40);
    /* a wrap of the high bits far up: 0x...FFFE -> 0x...FFFF -> 0x1...0000 */
    dbw_can_secoc_rx_init(&rx, UINT64_C(0x00000000FFFFFFFD));
    for (uint64_t v = UINT64_C(0xFFFFFFFE); v <= UINT64_C(0x100000002); v++) {
        uint64_t got = 0;
        assert_int_equal(recv(&s, &rx, 0x100, pay, 6, send_fv(&s, 0x100, pay, 6, v), &got),
                         DBW_CAN_SECOC_OK);
        assert_int_equal(got, v);
    }
    dbw_can_secoc_fini(&s);
}

static void window_edge_lost_frames(void **state)
{
    (void)state;
    struct dbw_can_secoc s;
    make(&s, 24, 4, 8);
    struct dbw_can_secoc_rx rx;
    uint64_t got = 0;
    /* window 8: 7 frames lost (a jump of 8) is accepted, also across a wrap */
    dbw_can_secoc_rx_init(&rx, 12);
    assert_int_equal(recv(&s, &rx, 0x100, pay, 6, send_fv(&s, 0x100, pay, 6, 20), &got),
                     DBW_CAN_SECOC_OK);
    assert_int_equal(got, 20);
    /* 8 lost (a jump of 9): out of the window, last stays */
    assert_int_equal(recv(&s, &rx, 0x100, pay, 6, send_fv(&s, 0x100, pay, 6, 29), &got),
                     DBW_CAN_SECOC_OUT_OF_WINDOW);
    assert_int_equal(rx.last, 20);
    assert_int_equal(rx.count[DBW_CAN_SECOC_OUT_OF_WINDOW], 1);
    /* the largest jump, 15 = 2^4 - 1: out of the window too */
    assert_int_equal(recv(&s, &rx, 0x100, pay, 6, send_fv(&s, 0x100, pay, 6, 35), &got),
                     DBW_CAN_SECOC_OUT_OF_WINDOW);
    assert_int_equal(rx.last, 20);
    /* the sender's next frames after the long loss stay out until a resync */
    assert_int_equal(recv(&s, &rx, 0x100, pay, 6, send_fv(&s, 0x100, pay, 6, 36), &got),
                     DBW_CAN_SECOC_OUT_OF_WINDOW); /* 36 = 20 + 16: C = 36, O = 20 */
    struct dbw_error err = {0};
    assert_status(dbw_can_secoc_rx_sync(&rx, 36, &err), DBW_OK);
    assert_int_equal(recv(&s, &rx, 0x100, pay, 6, send_fv(&s, 0x100, pay, 6, 37), &got),
                     DBW_CAN_SECOC_OK);
    assert_status(dbw_can_secoc_rx_sync(&rx, 30, &err), DBW_E_RANGE);
    assert_int_equal(rx.last, 37);
    /* a wider window follows a longer loss: 14 lost with window 15 */
    struct dbw_can_secoc w;
    make(&w, 28, 4, 15);
    dbw_can_secoc_rx_init(&rx, 100);
    assert_int_equal(recv(&w, &rx, 0x100, pay, 6, send_fv(&w, 0x100, pay, 6, 115), &got),
                     DBW_CAN_SECOC_OK);
    dbw_can_secoc_fini(&w);
    dbw_can_secoc_fini(&s);
}

static void replay_of_the_last_accepted_and_older_frames_are_replays(void **state)
{
    (void)state;
    struct dbw_can_secoc s;
    make(&s, 24, 4, 8);
    struct dbw_can_secoc_rx rx;
    dbw_can_secoc_rx_init(&rx, 0);
    struct dbw_can_secoc_auth sent[30];
    for (uint64_t v = 1; v <= 30; v++) {
        sent[v - 1] = send_fv(&s, 0x100, pay, 6, v);
        assert_int_equal(recv(&s, &rx, 0x100, pay, 6, sent[v - 1], NULL), DBW_CAN_SECOC_OK);
    }
    uint64_t got = 0;
    /* the last accepted frame again */
    assert_int_equal(recv(&s, &rx, 0x100, pay, 6, sent[29], &got), DBW_CAN_SECOC_REPLAY);
    assert_int_equal(got, 30);
    assert_int_equal(rx.last, 30);
    /* older ones: 1 .. 15 behind are recognised whatever the window */
    for (int back = 1; back <= 15; back++) {
        assert_int_equal(recv(&s, &rx, 0x100, pay, 6, sent[29 - back], &got), DBW_CAN_SECOC_REPLAY);
        assert_int_equal(got, 30 - (uint64_t)back);
        assert_int_equal(rx.last, 30);
    }
    /* 16 and more behind (values 14 .. 1): C and O are both other values, so
     * such a frame is not told from a forgery, and is never accepted */
    for (int back = 16; back <= 29; back++) {
        enum dbw_can_secoc_result r = recv(&s, &rx, 0x100, pay, 6, sent[29 - back], NULL);
        assert_true(r == DBW_CAN_SECOC_BAD_MAC || r == DBW_CAN_SECOC_OUT_OF_WINDOW);
        assert_int_equal(rx.last, 30);
    }
    assert_int_equal(rx.count[DBW_CAN_SECOC_REPLAY], 16);
    assert_int_equal(rx.count[DBW_CAN_SECOC_OK], 30);
    assert_int_equal(rx.count[DBW_CAN_SECOC_BAD_MAC] + rx.count[DBW_CAN_SECOC_OUT_OF_WINDOW], 14);
    /* the genuine stream goes on */
    assert_int_equal(recv(&s, &rx, 0x100, pay, 6, send_fv(&s, 0x100, pay, 6, 31), NULL),
                     DBW_CAN_SECOC_OK);
    /* a frame of another ID with the same freshness is not this ID's */
    struct dbw_can_secoc_auth other = send_fv(&s, 0x101, pay, 6, 32);
    assert_int_equal(recv(&s, &rx, 0x100, pay, 6, other, NULL), DBW_CAN_SECOC_BAD_MAC);
    assert_int_equal(rx.last, 31);
    dbw_can_secoc_fini(&s);
}

static void a_bad_mac_is_counted_and_does_not_advance_last(void **state)
{
    (void)state;
    struct dbw_can_secoc s;
    make(&s, 28, 4, 8);
    struct dbw_can_secoc_rx rx;
    dbw_can_secoc_rx_init(&rx, 41);
    uint64_t got = 0;
    struct dbw_can_secoc_auth a = send_fv(&s, 0x102, pay, 6, 42);
    /* each bit of the 28-bit MAC flipped */
    for (int b = 0; b < 28; b++) {
        struct dbw_can_secoc_auth bad = a;
        bad.mac ^= UINT32_C(1) << b;
        assert_int_equal(recv(&s, &rx, 0x102, pay, 6, bad, &got), DBW_CAN_SECOC_BAD_MAC);
        assert_int_equal(got, 42);
        assert_int_equal(rx.last, 41);
    }
    /* a payload changed under the genuine MAC */
    uint8_t p[6];
    memcpy(p, pay, 6);
    p[3] ^= 0x80;
    assert_int_equal(recv(&s, &rx, 0x102, p, 6, a, NULL), DBW_CAN_SECOC_BAD_MAC);
    /* bits above mac_bits are not read */
    struct dbw_can_secoc_auth high = a;
    high.mac |= UINT32_C(0xF0000000);
    high.fv_low |= UINT32_C(0xFFFFFFF0);
    assert_int_equal(rx.count[DBW_CAN_SECOC_BAD_MAC], 29);
    assert_int_equal(recv(&s, &rx, 0x102, pay, 6, high, &got), DBW_CAN_SECOC_OK);
    assert_int_equal(got, 42);
    assert_int_equal(rx.count[DBW_CAN_SECOC_OK], 1);
    /* a forger's guesses at the next value: 2^28 MACs, none of 2000 random ones passes */
    uint32_t x = 12345, guesses = 0;
    const uint32_t genuine = send_fv(&s, 0x102, pay, 6, 43).mac;
    for (int i = 0; i < 2000; i++) {
        x = x * 1103515245u + 12345u;
        struct dbw_can_secoc_auth f = {0, 43 & 15, x & 0x0FFFFFFF};
        if (f.mac == genuine)
            continue;
        assert_int_equal(recv(&s, &rx, 0x102, pay, 6, f, NULL), DBW_CAN_SECOC_BAD_MAC);
        guesses++;
    }
    assert_int_equal(rx.last, 42);
    /* bad arguments count nothing */
    struct dbw_error err = {0};
    assert_status(dbw_can_secoc_rx_check(&s, &rx, 0x102, pay, 65, 0, 0, NULL, NULL, &err),
                  DBW_E_INVALID_ARG);
    assert_status(dbw_can_secoc_rx_check(&s, NULL, 0x102, pay, 6, 0, 0, NULL, NULL, &err),
                  DBW_E_INVALID_ARG);
    assert_int_equal(rx.count[DBW_CAN_SECOC_BAD_MAC], 29 + guesses);
    dbw_can_secoc_fini(&s);
}

static void sender_never_repeats_across_a_restart(void **state)
{
    (void)state;
    struct dbw_can_secoc s;
    make(&s, 24, 8, 200);
    struct dbw_error err = {0};
    struct dbw_can_secoc_tx tx;
    struct dbw_can_secoc_auth a;
    dbw_can_secoc_tx_init(&tx);
    /* nothing allowed before a limit is persisted */
    assert_status(dbw_can_secoc_tx_protect(&s, &tx, 0x100, pay, 6, &a, &err), DBW_E_STATE);
    assert_non_null(strstr(err.msg, "persist"));
    assert_int_equal(dbw_can_secoc_tx_remaining(&tx), 0);
    /* run 1: floor 0 (first start), persisted limit 1024 */
    assert_status(dbw_can_secoc_tx_resume(&tx, 0, &err), DBW_OK);
    assert_status(dbw_can_secoc_tx_allow(&tx, 1024, &err), DBW_OK);
    assert_int_equal(dbw_can_secoc_tx_remaining(&tx), 1023);
    struct dbw_can_secoc_rx rx;
    dbw_can_secoc_rx_init(&rx, 0);
    uint64_t prev = 0;
    for (int i = 0; i < 100; i++) {
        assert_status_err(dbw_can_secoc_tx_protect(&s, &tx, 0x100, pay, 6, &a, &err), DBW_OK, &err);
        assert_true(a.fv > prev);
        prev = a.fv;
        assert_int_equal(a.fv_low, a.fv & 0xFF);
        assert_int_equal(recv(&s, &rx, 0x100, pay, 6, a, NULL), DBW_CAN_SECOC_OK);
    }
    assert_int_equal(prev, 100);
    /* a limit never goes back */
    assert_status(dbw_can_secoc_tx_allow(&tx, 1000, &err), DBW_E_RANGE);
    /* run 2 (restart): resumes from the persisted 1024; every value is new */
    struct dbw_can_secoc_tx tx2;
    dbw_can_secoc_tx_init(&tx2);
    assert_status(dbw_can_secoc_tx_resume(&tx2, 1024, &err), DBW_OK);
    assert_status(dbw_can_secoc_tx_allow(&tx2, 2048, &err), DBW_OK);
    assert_status(dbw_can_secoc_tx_protect(&s, &tx2, 0x100, pay, 6, &a, &err), DBW_OK);
    assert_int_equal(a.fv, 1024);
    /* the jump of 924 is beyond any window: the receiver needs a resync */
    assert_int_not_equal(recv(&s, &rx, 0x100, pay, 6, a, NULL), DBW_CAN_SECOC_OK);
    assert_status(dbw_can_secoc_rx_sync(&rx, 1023, &err), DBW_OK);
    assert_int_equal(recv(&s, &rx, 0x100, pay, 6, a, NULL), DBW_CAN_SECOC_OK);
    /* resume never lowers next */
    assert_status(dbw_can_secoc_tx_resume(&tx2, 5, &err), DBW_OK);
    assert_int_equal(tx2.next, 1025);
    /* the block runs out: DBW_E_STATE, nothing used, until a new limit */
    tx2.next = 2047;
    assert_status(dbw_can_secoc_tx_protect(&s, &tx2, 0x100, pay, 6, &a, &err), DBW_OK);
    assert_int_equal(a.fv, 2047);
    assert_status(dbw_can_secoc_tx_protect(&s, &tx2, 0x100, pay, 6, &a, &err), DBW_E_STATE);
    assert_int_equal(tx2.next, 2048);
    assert_status(dbw_can_secoc_tx_allow(&tx2, 3072, &err), DBW_OK);
    assert_status(dbw_can_secoc_tx_protect(&s, &tx2, 0x100, pay, 6, &a, &err), DBW_OK);
    assert_int_equal(a.fv, 2048);
    /* a bad frame does not use a value */
    assert_status(dbw_can_secoc_tx_protect(&s, &tx2, 0x100, pay, 65, &a, &err), DBW_E_INVALID_ARG);
    assert_int_equal(tx2.next, 2049);
    /* the last value is never reached */
    assert_status(dbw_can_secoc_tx_resume(&tx2, UINT64_MAX, &err), DBW_E_RANGE);
    dbw_can_secoc_fini(&s);
}

/* write text (n bytes) to dir/name with mode; returns the path */
static const char *key_file(const char *name, const char *text, size_t n, mode_t mode)
{
    static char path[128];
    snprintf(path, sizeof path, "%s/%s", dir, name);
    FILE *f = fopen(path, "wb");
    assert_non_null(f);
    assert_int_equal(fwrite(text, 1, n, f), n);
    assert_int_equal(fclose(f), 0);
    assert_int_equal(chmod(path, mode), 0);
    return path;
}

static void key_file_errors_name_the_file(void **state)
{
    (void)state;
    uint8_t key[16];
    struct dbw_error err = {0};
    char missing[128];
    snprintf(missing, sizeof missing, "%s/no-such.key", dir);
    assert_status(dbw_can_secoc_key_load(missing, key, &err), DBW_E_IO);
    assert_non_null(strstr(err.msg, missing));
    assert_non_null(strstr(err.msg, "No such file"));

    static const struct {
        const char *name, *text, *want;
    } bad[] = {
        {"empty.key", "", "0 characters"},
        {"short.key", "2b7e151628aed2a6abf7158809cf4f3\n", "31 characters"},
        {"long.key", "2b7e151628aed2a6abf7158809cf4f3c0", "33 characters"},
        {"two-newlines.key", "2b7e151628aed2a6abf7158809cf4f3c\n\n", "33 characters"},
        {"newline-first.key", "\n2b7e151628aed2a6abf7158809cf4f3c", "33 characters"},
        {"crlf.key", "2b7e151628aed2a6abf7158809cf4f3c\r\n", "33 characters"},
        {"aes256.key", "2b7e151628aed2a6abf7158809cf4f3c2b7e151628aed2a6abf7158809cf4f3c\n",
         "64 characters"},
        {"huge.key",
         "2b7e151628aed2a6abf7158809cf4f3c2b7e151628aed2a6abf7158809cf4f3c"
         "2b7e151628aed2a6abf7158809cf4f3c2b7e151628aed2a6abf7158809cf4f3c",
         "longer than 95 bytes"},
        {"g.key", "2b7e151628aed2a6abf7158809cf4g3c\n", "character 30 is not a hex digit"},
        {"space.key", " b7e151628aed2a6abf7158809cf4f3c", "character 1 is not a hex digit"},
        {"0x.key", "0x2b7e151628aed2a6abf7158809cf4f", "character 2 is not a hex digit"},
    };
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++) {
        const char *p = key_file(bad[i].name, bad[i].text, strlen(bad[i].text), 0600);
        memset(key, 0x5a, sizeof key);
        err = (struct dbw_error){0};
        assert_status(dbw_can_secoc_key_load(p, key, &err), DBW_E_PARSE);
        if (!strstr(err.msg, p) || !strstr(err.msg, bad[i].want))
            fail_msg("%s: reason '%s', want '%s' and the path", bad[i].name, err.msg, bad[i].want);
        /* never key material in the reason; the key is zeroed */
        assert_null(strstr(err.msg, "2b7e15"));
        const uint8_t zero[16] = {0};
        assert_memory_equal(key, zero, 16);
    }

    /* permissions: others may not read, group and others may not write */
    static const mode_t refused[] = {0644, 0604, 0620, 0602, 0666};
    for (size_t i = 0; i < sizeof refused / sizeof refused[0]; i++) {
        const char *p = key_file("mode.key", rfc_key_hex, 32, refused[i]);
        assert_status(dbw_can_secoc_key_load(p, key, &err), DBW_E_PERM);
        assert_non_null(strstr(err.msg, p));
        char mode_text[8];
        snprintf(mode_text, sizeof mode_text, "%04o", (unsigned)refused[i]);
        assert_non_null(strstr(err.msg, mode_text));
    }
    /* not a regular file */
    assert_status(dbw_can_secoc_key_load(dir, key, &err), DBW_E_IO);
    assert_non_null(strstr(err.msg, "not a regular file"));
    assert_status(dbw_can_secoc_key_load(NULL, key, &err), DBW_E_INVALID_ARG);

    /* accepted: 0400, 0600, 0440; with and without a newline; upper case */
    static const mode_t fine[] = {0400, 0600, 0440};
    for (size_t i = 0; i < sizeof fine / sizeof fine[0]; i++) {
        char text[40];
        snprintf(text, sizeof text, "%s\n", rfc_key_hex);
        const char *p = key_file(i == 0 ? "a.key" : i == 1 ? "b.key" : "c.key", text, 33, fine[i]);
        memset(key, 0, sizeof key);
        assert_status_err(dbw_can_secoc_key_load(p, key, &err), DBW_OK, &err);
        assert_memory_equal(key, rfc_key, 16);
    }
    const char *p = key_file("upper.key", "2B7E151628AED2A6ABF7158809CF4F3C", 32, 0400);
    assert_status_err(dbw_can_secoc_key_load(p, key, &err), DBW_OK, &err);
    assert_memory_equal(key, rfc_key, 16);

    /* init from the file: the RFC 4493 example 2 with the loaded key */
    struct dbw_can_secoc s = {0};
    const struct dbw_can_secoc_cfg cfg = {24, 4, 8};
    assert_status_err(dbw_can_secoc_init_from_file(&s, p, &cfg, &err), DBW_OK, &err);
    uint8_t tag[16];
    static const uint8_t ex2[16] = {0x07, 0x0a, 0x16, 0xb4, 0x6b, 0x4d, 0x41, 0x44,
                                    0xf7, 0x9b, 0xdd, 0x9d, 0xd0, 0x4a, 0x28, 0x7c};
    assert_status(dbw_can_secoc_cmac(&s, rfc_msg, 16, tag, NULL), DBW_OK);
    assert_memory_equal(tag, ex2, 16);
    dbw_can_secoc_fini(&s);
    assert_status(dbw_can_secoc_init_from_file(&s, missing, &cfg, &err), DBW_E_IO);
    assert_non_null(strstr(err.msg, missing));
    assert_null(s.mac);
}

/* The counter sees OpenSSL's allocations (OPENSSL_malloc is malloc), so a
 * zero below is a measurement, not a blind spot. */
static void alloc_counter_sees_openssl(void **state)
{
    (void)state;
    size_t a0 = ctl_alloc_count();
    struct dbw_can_secoc s;
    make(&s, 24, 4, 8);
    size_t setup_allocs = ctl_alloc_count() - a0;
    assert_true(setup_allocs > 0);
    print_message("# dbw_can_secoc_init: %zu allocations (start-up)\n", setup_allocs);
    dbw_can_secoc_fini(&s);
}

static void no_allocation_per_frame(void **state)
{
    (void)state;
    struct dbw_can_secoc s;
    make(&s, 24, 4, 8);
    struct dbw_error err = {0};
    struct dbw_can_secoc_tx tx;
    dbw_can_secoc_tx_init(&tx);
    assert_status(dbw_can_secoc_tx_allow(&tx, 1u << 20, &err), DBW_OK);
    struct dbw_can_secoc_rx rx;
    dbw_can_secoc_rx_init(&rx, 0);
    uint8_t tag[16];
    uint32_t m = 0;
    struct dbw_can_secoc_auth a = {0}, old = {0};
    size_t a0 = ctl_alloc_count();
    /* the first frame after start-up included */
    for (int i = 0; i < 1000; i++) {
        assert_status(dbw_can_secoc_tx_protect(&s, &tx, 0x100, pay, 6, &a, &err), DBW_OK);
        assert_status(
            dbw_can_secoc_rx_check(&s, &rx, 0x100, pay, 6, a.fv_low, a.mac, NULL, NULL, &err),
            DBW_OK);
        /* every rejection path too, with its reason formatted */
        assert_status(
            dbw_can_secoc_rx_check(&s, &rx, 0x100, pay, 6, a.fv_low, a.mac, NULL, NULL, &err),
            DBW_E_PERM); /* replay */
        assert_status(dbw_can_secoc_rx_check(&s, &rx, 0x100, pay, 6, a.fv_low + 1, a.mac ^ 1, NULL,
                                             NULL, &err),
                      DBW_E_PERM); /* bad MAC */
        assert_status(
            dbw_can_secoc_rx_check(&s, &rx, 0x100, pay, 6, a.fv_low + 12, a.mac, NULL, NULL, &err),
            DBW_E_PERM); /* out of window */
        if (i == 10)
            old = a;
        assert_status(dbw_can_secoc_mac(&s, 0x100, pay, 6, a.fv, &m, &err), DBW_OK);
        assert_status(dbw_can_secoc_cmac(&s, rfc_msg, (size_t)(i % 65), tag, &err), DBW_OK);
    }
    size_t allocs = ctl_alloc_count() - a0;
    assert_int_equal(allocs, 0);
    assert_int_equal(rx.count[DBW_CAN_SECOC_OK], 1000);
    assert_int_equal(rx.count[DBW_CAN_SECOC_REPLAY], 1000);
    assert_int_equal(rx.count[DBW_CAN_SECOC_BAD_MAC] + rx.count[DBW_CAN_SECOC_OUT_OF_WINDOW], 2000);
    assert_int_not_equal(old.fv, 0);
    dbw_can_secoc_fini(&s);
}

static void result_names_are_distinct(void **state)
{
    (void)state;
    for (int i = 0; i < DBW_CAN_SECOC_RESULT_COUNT; i++)
        for (int j = i + 1; j < DBW_CAN_SECOC_RESULT_COUNT; j++)
            assert_string_not_equal(dbw_can_secoc_result_name((enum dbw_can_secoc_result)i),
                                    dbw_can_secoc_result_name((enum dbw_can_secoc_result)j));
    assert_string_equal(dbw_can_secoc_result_name(DBW_CAN_SECOC_RESULT_COUNT), "unknown-result");
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(rfc4493_examples_bit_for_bit),
        cmocka_unit_test(authenticator_is_the_truncated_cmac_of_id_payload_freshness),
        cmocka_unit_test(profile_checks_name_the_field),
        cmocka_unit_test(in_sequence_frames_are_accepted_through_the_wrap_of_the_low_bits),
        cmocka_unit_test(window_edge_lost_frames),
        cmocka_unit_test(replay_of_the_last_accepted_and_older_frames_are_replays),
        cmocka_unit_test(a_bad_mac_is_counted_and_does_not_advance_last),
        cmocka_unit_test(sender_never_repeats_across_a_restart),
        cmocka_unit_test(key_file_errors_name_the_file),
        cmocka_unit_test(alloc_counter_sees_openssl),
        cmocka_unit_test(no_allocation_per_frame),
        cmocka_unit_test(result_names_are_distinct),
    };
    return cmocka_run_group_tests(tests, setup, teardown);
}
