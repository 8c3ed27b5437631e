/* dbw_can_secoc.c: truncated AES-128-CMAC and freshness of CAN frames (the
 * contract is in the header). */
#include "can/dbw_can_secoc.h"

#include <errno.h>
#include <fcntl.h>
#include <inttypes.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include <openssl/core_names.h>
#include <openssl/crypto.h>
#include <openssl/err.h>
#include <openssl/evp.h>
#include <openssl/params.h>

/* the largest CAN ID (29 bits); flags (EFF, RTR, ERR) are not part of it */
#define SECOC_ID_MAX 0x1FFFFFFFu
/* ID + payload + freshness */
#define SECOC_DATA_MAX (4 + DBW_CAN_SECOC_PAYLOAD_MAX + 8)
/* a key file is 32 hex digits and an optional newline; a wrong one's length
 * is told up to KEY_FILE_READ_MAX bytes */
#define KEY_HEX_DIGITS (2 * DBW_CAN_SECOC_KEY_BYTES)
#define KEY_FILE_READ_MAX 95

static const char *const result_names[DBW_CAN_SECOC_RESULT_COUNT] = {
    [DBW_CAN_SECOC_OK] = "ok",
    [DBW_CAN_SECOC_BAD_MAC] = "bad-mac",
    [DBW_CAN_SECOC_REPLAY] = "replay",
    [DBW_CAN_SECOC_OUT_OF_WINDOW] = "out-of-window",
};

const char *dbw_can_secoc_result_name(enum dbw_can_secoc_result r)
{
    if ((unsigned)r >= DBW_CAN_SECOC_RESULT_COUNT)
        return "unknown-result";
    return result_names[r];
}

/* err = s with what and OpenSSL's oldest queued error (its queue emptied). */
static dbw_status_t ossl_fail(struct dbw_error *err, dbw_status_t s, const char *what)
{
    unsigned long e = ERR_get_error();
    char text[160] = "no OpenSSL error queued";
    if (e != 0)
        ERR_error_string_n(e, text, sizeof text);
    ERR_clear_error();
    return dbw_error_set(err, s, "secoc: %s failed: %s", what, text);
}

dbw_status_t dbw_can_secoc_cfg_check(const struct dbw_can_secoc_cfg *cfg, struct dbw_error *err)
{
    if (!cfg)
        return dbw_error_set(err, DBW_E_INVALID_ARG, "secoc: NULL profile");
    if (cfg->mac_bits < DBW_CAN_SECOC_MAC_BITS_MIN || cfg->mac_bits > DBW_CAN_SECOC_MAC_BITS_MAX)
        return dbw_error_set(err, DBW_E_RANGE, "secoc: mac_bits %u outside %d .. %d", cfg->mac_bits,
                             DBW_CAN_SECOC_MAC_BITS_MIN, DBW_CAN_SECOC_MAC_BITS_MAX);
    if (cfg->fv_bits < DBW_CAN_SECOC_FV_BITS_MIN || cfg->fv_bits > DBW_CAN_SECOC_FV_BITS_MAX)
        return dbw_error_set(err, DBW_E_RANGE, "secoc: fv_bits %u outside %d .. %d", cfg->fv_bits,
                             DBW_CAN_SECOC_FV_BITS_MIN, DBW_CAN_SECOC_FV_BITS_MAX);
    uint64_t period = UINT64_C(1) << cfg->fv_bits;
    if (cfg->window < 1 || (uint64_t)cfg->window >= period)
        return dbw_error_set(err, DBW_E_RANGE,
                             "secoc: window %" PRIu32 " outside 1 .. %" PRIu64
                             " (2^fv_bits - 1 with fv_bits %u)",
                             cfg->window, period - 1, cfg->fv_bits);
    return DBW_OK;
}

/* 0..15 for a hex digit, -1 otherwise */
static int hex_value(unsigned char c)
{
    if (c >= '0' && c <= '9')
        return c - '0';
    if (c >= 'a' && c <= 'f')
        return c - 'a' + 10;
    if (c >= 'A' && c <= 'F')
        return c - 'A' + 10;
    return -1;
}

/* buf[0..n-1] (a key file's bytes) -> key; the reason names path. */
static dbw_status_t key_parse(const char *path, const unsigned char *buf, size_t n, bool longer,
                              uint8_t key[DBW_CAN_SECOC_KEY_BYTES], struct dbw_error *err)
{
    if (!longer && n > 0 && buf[n - 1] == '\n')
        n--;
    if (longer || n != KEY_HEX_DIGITS) {
        if (longer)
            return dbw_error_set(err, DBW_E_PARSE,
                                 "key file %s: longer than %d bytes, want %d hex digits "
                                 "(a 128-bit key) and an optional newline",
                                 path, KEY_FILE_READ_MAX, KEY_HEX_DIGITS);
        return dbw_error_set(err, DBW_E_PARSE,
                             "key file %s: %zu characters, want %d hex digits "
                             "(a 128-bit key) and an optional newline",
                             path, n, KEY_HEX_DIGITS);
    }
    for (size_t i = 0; i < KEY_HEX_DIGITS; i += 2) {
        int hi = hex_value(buf[i]), lo = hex_value(buf[i + 1]);
        if (hi < 0 || lo < 0)
            return dbw_error_set(err, DBW_E_PARSE,
                                 "key file %s: character %zu is not a hex digit (want %d hex "
                                 "digits and an optional newline)",
                                 path, i + (hi < 0 ? 1 : 2), KEY_HEX_DIGITS);
        key[i / 2] = (uint8_t)(hi << 4 | lo);
    }
    return DBW_OK;
}

dbw_status_t dbw_can_secoc_key_load(const char *path, uint8_t key[DBW_CAN_SECOC_KEY_BYTES],
                                    struct dbw_error *err)
{
    if (!key)
        return dbw_error_set(err, DBW_E_INVALID_ARG, "secoc: NULL key buffer");
    memset(key, 0, DBW_CAN_SECOC_KEY_BYTES);
    if (!path)
        return dbw_error_set(err, DBW_E_INVALID_ARG, "secoc: NULL key file name");
    int fd = open(path, O_RDONLY | O_CLOEXEC | O_NOCTTY | O_NONBLOCK);
    if (fd < 0)
        return dbw_error_set(err, DBW_E_IO, "key file %s: cannot open: %s", path, strerror(errno));
    struct stat st;
    if (fstat(fd, &st) != 0) {
        int e = errno;
        close(fd);
        return dbw_error_set(err, DBW_E_IO, "key file %s: fstat: %s", path, strerror(e));
    }
    if (!S_ISREG(st.st_mode)) {
        close(fd);
        return dbw_error_set(err, DBW_E_IO, "key file %s: not a regular file", path);
    }
    if (st.st_mode & (S_IROTH | S_IWOTH | S_IWGRP)) {
        close(fd);
        return dbw_error_set(err, DBW_E_PERM,
                             "key file %s: mode %04o lets others read it or group or others "
                             "write it; want 0400 (a systemd credential) or 0600: chmod 0600 %s",
                             path, (unsigned)(st.st_mode & 07777), path);
    }
    /* one byte more than the longest length told, to see a longer file */
    unsigned char buf[KEY_FILE_READ_MAX + 1];
    size_t n = 0;
    dbw_status_t s = DBW_OK;
    while (n < sizeof buf) {
        ssize_t r = read(fd, buf + n, sizeof buf - n);
        if (r < 0 && errno == EINTR)
            continue;
        if (r < 0) {
            s = dbw_error_set(err, DBW_E_IO, "key file %s: read: %s", path, strerror(errno));
            break;
        }
        if (r == 0)
            break;
        n += (size_t)r;
    }
    close(fd);
    if (s == DBW_OK)
        s = key_parse(path, buf, n > KEY_FILE_READ_MAX ? KEY_FILE_READ_MAX : n,
                      n > KEY_FILE_READ_MAX, key, err);
    OPENSSL_cleanse(buf, sizeof buf);
    if (s != DBW_OK)
        OPENSSL_cleanse(key, DBW_CAN_SECOC_KEY_BYTES);
    return s;
}

dbw_status_t dbw_can_secoc_init(struct dbw_can_secoc *s, const uint8_t key[DBW_CAN_SECOC_KEY_BYTES],
                                const struct dbw_can_secoc_cfg *cfg, struct dbw_error *err)
{
    if (!s || !key)
        return dbw_error_set(err, DBW_E_INVALID_ARG, "secoc: NULL context or key");
    s->mac = NULL;
    dbw_status_t st = dbw_can_secoc_cfg_check(cfg, err);
    if (st != DBW_OK)
        return st;
    EVP_MAC *mac = EVP_MAC_fetch(NULL, "CMAC", NULL);
    if (!mac)
        return ossl_fail(err, DBW_E_INTERNAL, "EVP_MAC_fetch(CMAC)");
    EVP_MAC_CTX *ctx = EVP_MAC_CTX_new(mac);
    EVP_MAC_free(mac); /* the context holds its own reference */
    if (!ctx)
        return ossl_fail(err, DBW_E_NOMEM, "EVP_MAC_CTX_new(CMAC)");
    char cipher[] = "AES-128-CBC";
    OSSL_PARAM params[] = {
        OSSL_PARAM_construct_utf8_string(OSSL_MAC_PARAM_CIPHER, cipher, 0),
        OSSL_PARAM_construct_end(),
    };
    if (EVP_MAC_init(ctx, key, DBW_CAN_SECOC_KEY_BYTES, params) != 1) {
        EVP_MAC_CTX_free(ctx);
        return ossl_fail(err, DBW_E_INTERNAL, "EVP_MAC_init(CMAC, AES-128-CBC)");
    }
    if (EVP_MAC_CTX_get_mac_size(ctx) != DBW_CAN_SECOC_CMAC_BYTES) {
        EVP_MAC_CTX_free(ctx);
        return dbw_error_set(err, DBW_E_INTERNAL, "secoc: CMAC size is not %d bytes",
                             DBW_CAN_SECOC_CMAC_BYTES);
    }
    s->mac = ctx;
    s->cfg = *cfg;
    return DBW_OK;
}

dbw_status_t dbw_can_secoc_init_from_file(struct dbw_can_secoc *s, const char *path,
                                          const struct dbw_can_secoc_cfg *cfg,
                                          struct dbw_error *err)
{
    uint8_t key[DBW_CAN_SECOC_KEY_BYTES];
    dbw_status_t st = dbw_can_secoc_key_load(path, key, err);
    if (st == DBW_OK)
        st = dbw_can_secoc_init(s, key, cfg, err);
    OPENSSL_cleanse(key, sizeof key);
    return st;
}

void dbw_can_secoc_fini(struct dbw_can_secoc *s)
{
    if (!s || !s->mac)
        return;
    EVP_MAC_CTX_free(s->mac);
    s->mac = NULL;
}

/* The CMAC of data[0..len-1] into out, with the context's key: EVP_MAC_init
 * with a NULL key and no parameters restarts CMAC on the key schedule
 * already in the context (no allocation, unlike EVP_MAC_CTX_dup). */
static dbw_status_t cmac_run(struct dbw_can_secoc *s, const uint8_t *data, size_t len,
                             uint8_t out[DBW_CAN_SECOC_CMAC_BYTES], struct dbw_error *err)
{
    size_t outl = 0;
    if (EVP_MAC_init(s->mac, NULL, 0, NULL) != 1)
        return ossl_fail(err, DBW_E_INTERNAL, "EVP_MAC_init (restart)");
    if (len > 0 && EVP_MAC_update(s->mac, data, len) != 1)
        return ossl_fail(err, DBW_E_INTERNAL, "EVP_MAC_update");
    if (EVP_MAC_final(s->mac, out, &outl, DBW_CAN_SECOC_CMAC_BYTES) != 1)
        return ossl_fail(err, DBW_E_INTERNAL, "EVP_MAC_final");
    if (outl != DBW_CAN_SECOC_CMAC_BYTES)
        return dbw_error_set(err, DBW_E_INTERNAL, "secoc: CMAC gave %zu bytes, want %d", outl,
                             DBW_CAN_SECOC_CMAC_BYTES);
    return DBW_OK;
}

dbw_status_t dbw_can_secoc_cmac(struct dbw_can_secoc *s, const void *data, size_t len,
                                uint8_t out[DBW_CAN_SECOC_CMAC_BYTES], struct dbw_error *err)
{
    if (!s || !s->mac || !out || (!data && len > 0))
        return dbw_error_set(err, DBW_E_INVALID_ARG, "secoc: NULL argument or context not made");
    return cmac_run(s, data, len, out, err);
}

/* The truncated MAC of a frame; arguments already checked. */
static dbw_status_t frame_mac(struct dbw_can_secoc *s, uint32_t id, const uint8_t *payload,
                              size_t len, uint64_t fv, uint32_t *mac, struct dbw_error *err)
{
    uint8_t data[SECOC_DATA_MAX];
    uint8_t tag[DBW_CAN_SECOC_CMAC_BYTES];
    for (int i = 0; i < 4; i++)
        data[i] = (uint8_t)(id >> (24 - 8 * i));
    if (len > 0)
        memcpy(data + 4, payload, len);
    for (int i = 0; i < 8; i++)
        data[4 + len + (size_t)i] = (uint8_t)(fv >> (56 - 8 * i));
    dbw_status_t st = cmac_run(s, data, 4 + len + 8, tag, err);
    if (st != DBW_OK)
        return st;
    uint32_t first =
        (uint32_t)tag[0] << 24 | (uint32_t)tag[1] << 16 | (uint32_t)tag[2] << 8 | (uint32_t)tag[3];
    *mac = first >> (32 - s->cfg.mac_bits);
    return DBW_OK;
}

/* The arguments every frame function shares. */
static dbw_status_t frame_args(const struct dbw_can_secoc *s, uint32_t id, const uint8_t *payload,
                               size_t len, struct dbw_error *err)
{
    if (!s || !s->mac)
        return dbw_error_set(err, DBW_E_INVALID_ARG, "secoc: context not made");
    if (id > SECOC_ID_MAX)
        return dbw_error_set(err, DBW_E_INVALID_ARG,
                             "secoc: ID 0x%" PRIx32 " has more than 29 bits (flags are not "
                             "part of the ID)",
                             id);
    if (len > DBW_CAN_SECOC_PAYLOAD_MAX || (!payload && len > 0))
        return dbw_error_set(err, DBW_E_INVALID_ARG,
                             "secoc: ID 0x%" PRIx32 ": payload of %zu bytes (at most %d, "
                             "NULL only if empty)",
                             id, len, DBW_CAN_SECOC_PAYLOAD_MAX);
    return DBW_OK;
}

dbw_status_t dbw_can_secoc_mac(struct dbw_can_secoc *s, uint32_t id, const uint8_t *payload,
                               size_t len, uint64_t fv, uint32_t *mac, struct dbw_error *err)
{
    if (!mac)
        return dbw_error_set(err, DBW_E_INVALID_ARG, "secoc: NULL MAC output");
    dbw_status_t st = frame_args(s, id, payload, len, err);
    if (st != DBW_OK)
        return st;
    return frame_mac(s, id, payload, len, fv, mac, err);
}

void dbw_can_secoc_tx_init(struct dbw_can_secoc_tx *tx)
{
    if (!tx)
        return;
    tx->next = 1;
    tx->limit = 0;
}

dbw_status_t dbw_can_secoc_tx_resume(struct dbw_can_secoc_tx *tx, uint64_t floor,
                                     struct dbw_error *err)
{
    if (!tx)
        return dbw_error_set(err, DBW_E_INVALID_ARG, "secoc: NULL sender");
    if (floor == UINT64_MAX)
        return dbw_error_set(err, DBW_E_RANGE, "secoc: freshness floor %" PRIu64 " is spent",
                             floor);
    if (floor > tx->next)
        tx->next = floor;
    return DBW_OK;
}

dbw_status_t dbw_can_secoc_tx_allow(struct dbw_can_secoc_tx *tx, uint64_t limit,
                                    struct dbw_error *err)
{
    if (!tx)
        return dbw_error_set(err, DBW_E_INVALID_ARG, "secoc: NULL sender");
    if (limit < tx->limit)
        return dbw_error_set(err, DBW_E_RANGE,
                             "secoc: freshness limit %" PRIu64 " below the current %" PRIu64, limit,
                             tx->limit);
    tx->limit = limit;
    return DBW_OK;
}

uint64_t dbw_can_secoc_tx_remaining(const struct dbw_can_secoc_tx *tx)
{
    if (!tx || tx->next >= tx->limit)
        return 0;
    return tx->limit - tx->next;
}

dbw_status_t dbw_can_secoc_tx_protect(struct dbw_can_secoc *s, struct dbw_can_secoc_tx *tx,
                                      uint32_t id, const uint8_t *payload, size_t len,
                                      struct dbw_can_secoc_auth *out, struct dbw_error *err)
{
    if (!tx || !out)
        return dbw_error_set(err, DBW_E_INVALID_ARG, "secoc: NULL sender or output");
    dbw_status_t st = frame_args(s, id, payload, len, err);
    if (st != DBW_OK)
        return st;
    if (tx->next >= tx->limit)
        return dbw_error_set(err, DBW_E_STATE,
                             "secoc: ID 0x%" PRIx32 ": freshness %" PRIu64
                             " not below the persisted limit %" PRIu64
                             ": persist and allow a new limit first",
                             id, tx->next, tx->limit);
    uint32_t mac = 0;
    st = frame_mac(s, id, payload, len, tx->next, &mac, err);
    if (st != DBW_OK)
        return st;
    out->fv = tx->next;
    out->fv_low = (uint32_t)(tx->next & ((UINT64_C(1) << s->cfg.fv_bits) - 1));
    out->mac = mac;
    tx->next++;
    return DBW_OK;
}

void dbw_can_secoc_rx_init(struct dbw_can_secoc_rx *rx, uint64_t last)
{
    if (!rx)
        return;
    memset(rx, 0, sizeof *rx);
    rx->last = last;
}

dbw_status_t dbw_can_secoc_rx_sync(struct dbw_can_secoc_rx *rx, uint64_t fv, struct dbw_error *err)
{
    if (!rx)
        return dbw_error_set(err, DBW_E_INVALID_ARG, "secoc: NULL receiver");
    if (fv < rx->last)
        return dbw_error_set(
            err, DBW_E_RANGE,
            "secoc: sync to freshness %" PRIu64 " below the last accepted %" PRIu64, fv, rx->last);
    rx->last = fv;
    return DBW_OK;
}

/* received == computed, in constant time */
static bool mac_equal(uint32_t a, uint32_t b)
{
    return CRYPTO_memcmp(&a, &b, sizeof a) == 0;
}

dbw_status_t dbw_can_secoc_rx_check(struct dbw_can_secoc *s, struct dbw_can_secoc_rx *rx,
                                    uint32_t id, const uint8_t *payload, size_t len,
                                    uint32_t fv_low, uint32_t mac,
                                    enum dbw_can_secoc_result *result, uint64_t *fv,
                                    struct dbw_error *err)
{
    if (!rx)
        return dbw_error_set(err, DBW_E_INVALID_ARG, "secoc: NULL receiver");
    dbw_status_t st = frame_args(s, id, payload, len, err);
    if (st != DBW_OK)
        return st;
    const uint64_t period = UINT64_C(1) << s->cfg.fv_bits, mask = period - 1;
    const uint64_t last = rx->last;
    const uint32_t got = (uint32_t)(mac & (UINT32_MAX >> (32 - s->cfg.mac_bits)));
    /* C: the smallest value > last with these low bits; O = C - period */
    const uint64_t base = (last & ~mask) | ((uint64_t)fv_low & mask);
    bool has_c = true, has_o = true;
    uint64_t c = base, o = base;
    if (base > last) {
        has_o = base >= period;
        o = base - period;
    } else {
        has_c = base <= UINT64_MAX - period;
        c = base + period;
    }
    const bool in_window = has_c && c - last <= s->cfg.window;
    enum dbw_can_secoc_result r;
    uint64_t about = has_c ? c : o;
    uint32_t want = 0;
    if (in_window) {
        st = frame_mac(s, id, payload, len, c, &want, err);
        if (st != DBW_OK)
            return st;
        if (mac_equal(want, got)) {
            rx->last = c;
            rx->count[DBW_CAN_SECOC_OK]++;
            if (result)
                *result = DBW_CAN_SECOC_OK;
            if (fv)
                *fv = c;
            return DBW_OK;
        }
    }
    if (has_o) {
        st = frame_mac(s, id, payload, len, o, &want, err);
        if (st != DBW_OK)
            return st;
    }
    if (has_o && mac_equal(want, got)) {
        r = DBW_CAN_SECOC_REPLAY;
        about = o;
    } else {
        r = in_window ? DBW_CAN_SECOC_BAD_MAC : DBW_CAN_SECOC_OUT_OF_WINDOW;
    }
    rx->count[r]++;
    if (result)
        *result = r;
    if (fv)
        *fv = about;
    switch (r) {
    case DBW_CAN_SECOC_REPLAY:
        return dbw_error_set(err, DBW_E_PERM,
                             "secoc: ID 0x%" PRIx32 ": replay: authentic freshness %" PRIu64
                             " is not after the last accepted %" PRIu64,
                             id, o, last);
    case DBW_CAN_SECOC_BAD_MAC:
        return dbw_error_set(err, DBW_E_PERM,
                             "secoc: ID 0x%" PRIx32 ": bad MAC at freshness %" PRIu64
                             " (last accepted %" PRIu64 ")",
                             id, c, last);
    default:
        return dbw_error_set(err, DBW_E_PERM,
                             "secoc: ID 0x%" PRIx32 ": freshness low bits 0x%" PRIx64
                             " out of the window: %" PRIu32 " after the last accepted %" PRIu64,
                             id, (uint64_t)fv_low & mask, s->cfg.window, last);
    }
}
