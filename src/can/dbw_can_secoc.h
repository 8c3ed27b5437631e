/* dbw_can_secoc.h: SecOC-style message authentication of CAN frames (issue
 * 16, foundation): a truncated AES-128-CMAC over the frame ID, the payload and
 * the full 64-bit freshness value, with the low bits of that value carried in
 * the frame. Pure and testable: no bus, no clock, no file except the key
 * file; the bus does not use it yet (README "Message authentication (issue
 * 16, foundation)").
 *
 * Crypto: OpenSSL 3 libcrypto, EVP_MAC "CMAC" with cipher AES-128-CBC (RFC
 * 4493 AES-CMAC). No hand-written AES or CMAC.
 *
 * Data to authenticate (the authenticator's input, AUTOSAR SecOC's
 * DataToAuthenticator in the same order):
 *     CAN ID (4 bytes, big-endian) || payload (n bytes) || freshness (8 bytes,
 *     big-endian)
 * The payload is whatever bytes the caller authenticates (for a frame that
 * carries the MAC and freshness fields: its data with those fields left out
 * or zeroed; the integration decides). The authenticator is the first
 * mac_bits bits of the 16-byte CMAC (most significant first, SecOC's
 * truncation), returned right-aligned in a uint32_t.
 *
 * Freshness:
 *   - Sender (struct dbw_can_secoc_tx): a 64-bit counter, +1 per frame, that
 *     never repeats across restarts: values may be used only below a limit
 *     the caller has persisted first (dbw_can_secoc_tx_allow), and a restart
 *     resumes from at least that persisted limit (dbw_can_secoc_tx_resume).
 *     E.g. persist F + 1024, allow F + 1024, use values up to it, persist
 *     the next block before dbw_can_secoc_tx_remaining() reaches 0. The value
 *     0 is never sent. Only its fv_bits low bits go on the bus.
 *   - Receiver (struct dbw_can_secoc_rx): from the fv_bits received low bits
 *     and the last accepted value L, the candidate C is the smallest value
 *     > L whose low bits match (AUTOSAR's rule: L's high bits if the
 *     received low bits are greater than L's, else L's high bits + 1), so
 *     1 <= C - L <= 2^fv_bits. C is accepted only if C - L <= window
 *     (window < 2^fv_bits: at most window - 1 frames in a row may be lost)
 *     and the MAC over C matches; only then does L become C.
 *   Verdicts (enum dbw_can_secoc_result), in this order:
 *     1. C - L <= window and MAC(C) matches            -> OK (L = C)
 *     2. else, if the old reading O = C - 2^fv_bits exists (O <= L) and
 *        MAC(O) matches: an authentic frame that is not fresh, O being one
 *        of the 2^fv_bits values L - 2^fv_bits + 1 .. L (a replay, the last
 *        accepted frame's included, or a frame delayed that long)
 *                                                       -> REPLAY
 *     3. else, C - L <= window                          -> BAD_MAC
 *     4. else                                           -> OUT_OF_WINDOW
 *   (a forgery or a frame older than one wrap of the low bits: BAD_MAC or
 *   OUT_OF_WINDOW; a genuine sender that lost window or more frames in a row:
 *   OUT_OF_WINDOW until resynchronised, dbw_can_secoc_rx_sync). A rejected
 *   frame costs at most two CMACs, an accepted one one. Each verdict is
 *   counted in the receiver's stats; L never moves on a rejection.
 *
 * Key file (dbw_can_secoc_key_load): exactly 32 hex digits (upper or lower
 * case: the 16 key bytes in order), optionally followed by one newline, and
 * nothing else; a regular file that neither group nor others may write and
 * others may not read (like ssh with a private key: 0400 as systemd
 * credentials are, 0600, 0440 pass; 0644 is refused). Every error names the
 * file and never shows key material; every buffer that held key material is
 * wiped with OPENSSL_cleanse.
 *
 * Allocation: dbw_can_secoc_init allocates (OpenSSL's contexts); every
 * per-frame function (dbw_can_secoc_cmac, _mac, _tx_protect, _rx_check)
 * reinitialises the preallocated CMAC context with the same key
 * (EVP_MAC_init with a NULL key) and allocates nothing (measured:
 * tests/test_can_secoc.c). A context is not thread-safe: one per thread. */
#ifndef DBW_CAN_SECOC_H
#define DBW_CAN_SECOC_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "common/dbw_status.h"

#define DBW_CAN_SECOC_KEY_BYTES 16   /* AES-128 */
#define DBW_CAN_SECOC_CMAC_BYTES 16  /* full AES-CMAC tag */
#define DBW_CAN_SECOC_PAYLOAD_MAX 64 /* CAN FD's largest frame */
#define DBW_CAN_SECOC_MAC_BITS_MIN 8
#define DBW_CAN_SECOC_MAC_BITS_MAX 32
#define DBW_CAN_SECOC_FV_BITS_MIN 1
#define DBW_CAN_SECOC_FV_BITS_MAX 32

/* The profile: truncated MAC and freshness lengths, receive window. */
struct dbw_can_secoc_cfg {
    unsigned mac_bits; /* DBW_CAN_SECOC_MAC_BITS_MIN .. _MAX, e.g. 24 or 28 */
    unsigned fv_bits;  /* freshness low bits in the frame, _FV_BITS_MIN .. _MAX */
    uint32_t window;   /* largest accepted jump C - L: 1 .. 2^fv_bits - 1 */
};

/* A key, a profile and a preallocated CMAC context (OpenSSL's EVP_MAC_CTX,
 * holding the key schedule; the raw key is not kept). Zero-initialised = not
 * made; dbw_can_secoc_fini on it is a no-op. */
struct evp_mac_ctx_st;
struct dbw_can_secoc {
    struct evp_mac_ctx_st *mac;
    struct dbw_can_secoc_cfg cfg;
};

/* Receiver verdicts (see the header comment); the stats index by them. */
enum dbw_can_secoc_result {
    DBW_CAN_SECOC_OK = 0,
    DBW_CAN_SECOC_BAD_MAC,
    DBW_CAN_SECOC_REPLAY,        /* replayed or old (authentic, not fresh) */
    DBW_CAN_SECOC_OUT_OF_WINDOW, /* neither fresh within the window nor a known replay */
    DBW_CAN_SECOC_RESULT_COUNT
};

/* "ok", "bad-mac", "replay", "out-of-window"; never NULL. */
const char *dbw_can_secoc_result_name(enum dbw_can_secoc_result r);

/* Sender freshness: values next .. limit - 1 may be used (limit persisted). */
struct dbw_can_secoc_tx {
    uint64_t next;  /* the value the next frame carries (>= 1) */
    uint64_t limit; /* exclusive; 0 = nothing allowed yet */
};

/* Receiver freshness and counts. */
struct dbw_can_secoc_rx {
    uint64_t last;                              /* last accepted value L */
    uint32_t count[DBW_CAN_SECOC_RESULT_COUNT]; /* frames per verdict */
};

/* What the sender puts on the bus for one frame. */
struct dbw_can_secoc_auth {
    uint64_t fv;     /* the full freshness value authenticated */
    uint32_t fv_low; /* its fv_bits low bits (in the frame) */
    uint32_t mac;    /* the truncated MAC, right-aligned (in the frame) */
};

/* Check a profile: mac_bits and fv_bits within their ranges, 1 <= window <
 * 2^fv_bits. DBW_E_RANGE naming the field otherwise, DBW_E_INVALID_ARG for
 * NULL. */
dbw_status_t dbw_can_secoc_cfg_check(const struct dbw_can_secoc_cfg *cfg, struct dbw_error *err);

/* Read the key file at path (format and permissions in the header comment)
 * into key. Errors, each naming path, never the key: DBW_E_IO (cannot open,
 * not a regular file, read failed, errno's text), DBW_E_PERM (group- or
 * world-writable, world-readable: the mode in octal), DBW_E_PARSE (wrong
 * length: the number of characters; a character that is not a hex digit: its
 * position). On any error key is zeroed. Start-up only. */
dbw_status_t dbw_can_secoc_key_load(const char *path, uint8_t key[DBW_CAN_SECOC_KEY_BYTES],
                                    struct dbw_error *err);

/* Make s: fetch OpenSSL's CMAC, make its context with cipher AES-128-CBC and
 * key, keep cfg (checked: dbw_can_secoc_cfg_check). The caller still owns
 * (and should wipe) key. DBW_E_NOMEM / DBW_E_INTERNAL with OpenSSL's error
 * text if OpenSSL fails; s is then left not made. Start-up only (allocates). */
dbw_status_t dbw_can_secoc_init(struct dbw_can_secoc *s, const uint8_t key[DBW_CAN_SECOC_KEY_BYTES],
                                const struct dbw_can_secoc_cfg *cfg, struct dbw_error *err);

/* dbw_can_secoc_key_load + dbw_can_secoc_init, the key wiped in between
 * whatever happens. Errors as those two (naming path). */
dbw_status_t dbw_can_secoc_init_from_file(struct dbw_can_secoc *s, const char *path,
                                          const struct dbw_can_secoc_cfg *cfg,
                                          struct dbw_error *err);

/* Free s's OpenSSL context (it wipes the key schedule); s becomes not made.
 * NULL or not made: no-op. */
void dbw_can_secoc_fini(struct dbw_can_secoc *s);

/* The full 16-byte AES-CMAC of data[0..len-1] (data may be NULL if len is 0)
 * into out. DBW_E_INVALID_ARG if s is not made or an argument is NULL,
 * DBW_E_INTERNAL if OpenSSL fails. No allocation. */
dbw_status_t dbw_can_secoc_cmac(struct dbw_can_secoc *s, const void *data, size_t len,
                                uint8_t out[DBW_CAN_SECOC_CMAC_BYTES], struct dbw_error *err);

/* The authenticator of one frame: the first cfg.mac_bits bits of the CMAC
 * over id (4 bytes big-endian) || payload[0..len-1] || fv (8 bytes
 * big-endian), right-aligned into *mac. len <= DBW_CAN_SECOC_PAYLOAD_MAX
 * (payload may be NULL if len is 0), else DBW_E_INVALID_ARG. No allocation. */
dbw_status_t dbw_can_secoc_mac(struct dbw_can_secoc *s, uint32_t id, const uint8_t *payload,
                               size_t len, uint64_t fv, uint32_t *mac, struct dbw_error *err);

/* Sender freshness: nothing allowed (next = 1, limit = 0). */
void dbw_can_secoc_tx_init(struct dbw_can_secoc_tx *tx);

/* After a restart: the next value is at least floor (the high-water mark
 * persisted by the previous run; never lowers next). DBW_E_RANGE if floor is
 * UINT64_MAX (the counter is spent), DBW_E_INVALID_ARG for NULL. */
dbw_status_t dbw_can_secoc_tx_resume(struct dbw_can_secoc_tx *tx, uint64_t floor,
                                     struct dbw_error *err);

/* The caller has durably persisted limit as the new high-water mark (a
 * restart will resume from at least limit): values below it may now be used.
 * DBW_E_RANGE if limit is below the current limit (a limit never goes
 * back); the current limit again is a no-op. UINT64_MAX itself is never sent
 * (next < limit). */
dbw_status_t dbw_can_secoc_tx_allow(struct dbw_can_secoc_tx *tx, uint64_t limit,
                                    struct dbw_error *err);

/* How many values may still be used before a new limit is needed. */
uint64_t dbw_can_secoc_tx_remaining(const struct dbw_can_secoc_tx *tx);

/* Protect one frame: take the next freshness value (DBW_E_STATE, nothing
 * used, if it is not below the persisted limit: persist and allow a new
 * block first), compute its authenticator over id, payload and that value
 * into *out (fv, fv_low, mac). DBW_E_INVALID_ARG as dbw_can_secoc_mac (the
 * value is then not used). No allocation. */
dbw_status_t dbw_can_secoc_tx_protect(struct dbw_can_secoc *s, struct dbw_can_secoc_tx *tx,
                                      uint32_t id, const uint8_t *payload, size_t len,
                                      struct dbw_can_secoc_auth *out, struct dbw_error *err);

/* Receiver freshness: last accepted = last (values <= last are refused),
 * counts zeroed. A receiver with nothing known starts at 0. */
void dbw_can_secoc_rx_init(struct dbw_can_secoc_rx *rx, uint64_t last);

/* Resynchronise: last accepted = fv (from an authenticated freshness-sync
 * message, the integration's). Never goes back: DBW_E_RANGE if fv < last. */
dbw_status_t dbw_can_secoc_rx_sync(struct dbw_can_secoc_rx *rx, uint64_t fv, struct dbw_error *err);

/* Check one received frame: id, payload[0..len-1] (as the sender
 * authenticated them), fv_low (the freshness bits of the frame, only the low
 * cfg.fv_bits are read) and mac (the truncated MAC of the frame,
 * right-aligned; only the low cfg.mac_bits are read). Runs the verdicts of
 * the header comment, counts the verdict in rx->count, sets *result (if not
 * NULL) and *fv (if not NULL: the value the verdict is about, C or O).
 * DBW_OK (verdict OK, rx->last = C) or DBW_E_PERM for a rejection, err naming
 * the ID, the verdict and the freshness values (never key material);
 * DBW_E_INVALID_ARG (nothing counted) for NULL or len too long. No
 * allocation; at most two CMACs. */
dbw_status_t dbw_can_secoc_rx_check(struct dbw_can_secoc *s, struct dbw_can_secoc_rx *rx,
                                    uint32_t id, const uint8_t *payload, size_t len,
                                    uint32_t fv_low, uint32_t mac,
                                    enum dbw_can_secoc_result *result, uint64_t *fv,
                                    struct dbw_error *err);

#endif
