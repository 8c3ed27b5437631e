/* dbw_can_auth.h: the authenticated command frames of the bus contract
 * (issue 16): SecOC profile 3 (a 28-bit truncated AES-128-CMAC and 4 bits of
 * freshness per frame, dbw_can_secoc.h) on every message with DbwSecOC = 1,
 * and the freshness sync GW_AUTH_SYNC (DbwSecOC = 2), as the codec's hooks
 * (dbw_can_codec.h: dbw_can_tx_set_auth, dbw_can_rx_set_auth).
 *
 * Freshness value of a frame (64 bits): FV = 16 * E + n.
 *   E, the epoch: a counter of the sender. Each GW_AUTH_SYNC starts a new
 *     one (E + 1) and carries its low 32 bits (EPOCH); the sync itself is
 *     authenticated with FV = 16 * E (FRESHNESS 0). The sender persists a
 *     limit before using epochs below it (dbw_can_auth_open_tx: one durable
 *     write per start, a block of 2^24 epochs, 38.8 days of running at the
 *     gateway's 5 syncs/s; then no new epoch is made and the commands stop:
 *     restart the sender), so no epoch repeats across restarts while the
 *     state file survives. The block is small against the receiver's
 *     reconstruction range (the sync carries 32 bits): a receiver follows
 *     the sender across up to 255 starts it did not see (2^32 / 2^24 - 1).
 *   n: the frames of that message since the sync, 1 .. 15 (FRESHNESS = n).
 *     A 16th frame in one epoch is refused (DBW_E_STATE): send a sync first.
 * The MAC covers ID (4 bytes big-endian) || bytes 0..3 of the frame (the
 * authentic payload: every signal but FRESHNESS and MAC) || FV (8 bytes
 * big-endian), dbw_can_secoc_mac.
 *
 * Receiver:
 *   - unsynchronised at start: every authenticated frame is dropped
 *     (DBW_CAN_REJ_AUTH_UNSYNCED, no strike) until a sync with an epoch above
 *     the stored one (the state file's, kept across power cycles; 0 without
 *     one) is accepted;
 *   - a sync: E = the smallest value above the last accepted epoch whose low
 *     32 bits are EPOCH; accepted if its MAC over FV = 16 * E matches and
 *     FRESHNESS is 0; then every message's last accepted FV becomes 16 * E.
 *     With a state file, when E reaches the stored epoch, E +
 *     DBW_CAN_AUTH_RX_AHEAD (16) is written to it durably before E is
 *     accepted (if the write fails the sync is not taken, counted in
 *     state_write_errors: a PLC that cannot keep its state obeys nothing
 *     newer; DBW_CAN_REJ_AUTH_UNSYNCED, no strike) (one write per 16
 *     syncs, 3.2 s: a PLC's non-volatile memory is not written 5 times a
 *     second), so after a power cycle the receiver refuses every epoch it
 *     may have accepted before, and waits at most 16 syncs for a newer one
 *     (the genuine syncs it refuses meanwhile, authentic and within those 16
 *     epochs, are DBW_CAN_REJ_AUTH_UNSYNCED: dropped without a strike).
 *     Otherwise DBW_CAN_REJ_AUTH (a forged sync, or a replayed old one: both
 *     fail the MAC at the reconstructed E);
 *   - a frame: dbw_can_secoc_rx_check with window 15 against that message's
 *     last accepted FV: OK, or DBW_CAN_REJ_AUTH naming bad-mac, replay or
 *     out-of-window.
 * So a replayed frame or sync, a frame from an earlier run and any frame not
 * made with the key are rejected and counted; the codec's strike score turns
 * a burst of them into the AUTH alarm.
 *
 * Threads: a context is used by one thread at a time (the CMAC context is
 * not thread-safe). Allocation: only dbw_can_auth_open_*; the hooks allocate
 * nothing. Files: only dbw_can_auth_open_* and, for a receiver with a state
 * file, one accepted sync in 16 (a temporary file, fsync, rename, fsync of
 * the folder). */
#ifndef DBW_CAN_AUTH_H
#define DBW_CAN_AUTH_H

#include <stdbool.h>
#include <stdint.h>

#include "can/dbw_can_codec.h"
#include "can/dbw_can_secoc.h"
#include "common/dbw_status.h"

#define DBW_CAN_AUTH_MAC_BITS 28
#define DBW_CAN_AUTH_FV_BITS 4
#define DBW_CAN_AUTH_WINDOW 15           /* largest accepted FV step */
#define DBW_CAN_AUTH_FRAMES_PER_EPOCH 15 /* per message, between two syncs */
#define DBW_CAN_AUTH_EPOCH_BLOCK (UINT64_C(1) << 24)
#define DBW_CAN_AUTH_EPOCH_MAX ((UINT64_C(1) << 59) - 1) /* 16 * E fits in 63 bits */
#define DBW_CAN_AUTH_PATH_MAX 256
#define DBW_CAN_AUTH_RX_AHEAD 16 /* epochs a receiver persists ahead (3.2 s of syncs) */

struct dbw_can_auth {
    struct dbw_can_secoc secoc;
    bool sender;
    uint64_t epoch; /* sender: of the last sync made; receiver: last accepted (stored) */
    /* sender */
    uint64_t epoch_limit;             /* exclusive; persisted */
    uint8_t sent[DBW_CAN_N_MESSAGES]; /* frames per message in this epoch */
    /* receiver */
    bool synced; /* a sync was accepted since open */
    struct dbw_can_secoc_rx rx[DBW_CAN_N_MESSAGES];
    char state_path[DBW_CAN_AUTH_PATH_MAX]; /* "" = none */
    uint64_t stored; /* receiver with a state file: the epoch it holds (>= epoch) */
    uint32_t syncs_ok, syncs_rejected, unsynced, state_write_errors;
    uint32_t syncs_early; /* authentic syncs at or below the stored epoch after a power cycle */
};

/* Open a sender: key from key_path (dbw_can_secoc_key_load's format and
 * permission rules), the state file at state_path (required: one line
 * "dbw-auth-epoch N", N the first epoch this start may use; a missing file
 * means a first start, N = 1). Writes N + DBW_CAN_AUTH_EPOCH_BLOCK to it
 * durably (a temporary file, fsync, rename, fsync of the folder) before
 * returning, and leaves epoch = N - 1 (the first sync made is N). Errors
 * name the file: DBW_E_IO, DBW_E_PERM, DBW_E_PARSE (malformed state: the
 * line), DBW_E_RANGE (the epochs are spent). Start-up only. */
dbw_status_t dbw_can_auth_open_tx(struct dbw_can_auth *a, const char *key_path,
                                  const char *state_path, struct dbw_error *err);

/* Open a receiver: key from key_path; state_path NULL or "" for none (the
 * stored epoch is then 0: after a power cycle any authentic sync is taken,
 * including a replayed old one, README "Message authentication"), else the
 * stored epoch is read from it ("dbw-auth-epoch N"; missing = 0: only syncs
 * above it are taken) and accepted syncs keep it ahead (header comment).
 * Unsynchronised. Start-up only. */
dbw_status_t dbw_can_auth_open_rx(struct dbw_can_auth *a, const char *key_path,
                                  const char *state_path, struct dbw_error *err);

/* Free the CMAC context (wipes the key schedule). NULL: no-op. */
void dbw_can_auth_close(struct dbw_can_auth *a);

/* Sender: start the next epoch (every message's count back to 0) and give the
 * EPOCH value of the GW_AUTH_SYNC to send now (its low 32 bits).
 * DBW_E_STATE if the persisted block is spent (restart the sender), nothing
 * changed. No allocation. */
dbw_status_t dbw_can_auth_next_epoch(struct dbw_can_auth *a, uint32_t *epoch_low,
                                     struct dbw_error *err);

/* The codec hooks (dbw_can_codec.h), ctx = a struct dbw_can_auth. */
dbw_status_t dbw_can_auth_tag(void *ctx, const struct dbw_can_msg_desc *desc, const void *msg,
                              const uint8_t payload[4], uint32_t *freshness, uint32_t *mac,
                              struct dbw_error *err);
dbw_status_t dbw_can_auth_check(void *ctx, const struct dbw_can_msg_desc *desc, const void *msg,
                                const uint8_t payload[4], uint32_t freshness, uint32_t mac,
                                enum dbw_can_reject *why, struct dbw_error *err);

/* Frames of desc rejected with verdict r so far (receiver), 0 for NULL. */
uint32_t dbw_can_auth_count(const struct dbw_can_auth *a, const struct dbw_can_msg_desc *desc,
                            enum dbw_can_secoc_result r);

#endif
