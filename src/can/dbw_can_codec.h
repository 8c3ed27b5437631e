/* dbw_can_codec.h: the typed CAN codec the rest of the product uses.
 *
 * Messages are the generated structs of build/gen/minibaja.h (struct
 * minibaja_<msg>_t, fields in raw units; fill them with the signal
 * descriptors' set() or the generated minibaja_<msg>_<sig>_encode()), described
 * by the generated table build/gen/minibaja_table.h (MINIBAJA_IDX_<MSG>).
 *
 * Transmit: dbw_can_encode() range-checks every signal against its DBC
 * [min, max] (and value table), packs, then sets the alive counter and CRC.
 * Receive: dbw_can_decode() looks the ID up, runs the E2E checks of
 * dbw_can_e2e.h (DLC, CRC, counter), range-checks every signal, and only then
 * copies the struct out; a rejected frame never reaches the caller's struct
 * and is counted per message and reason. Freshness: a message is fresh at t
 * when its last delivered frame is no older than its DbwTimeoutMs (every
 * signal of a message shares its message's freshness).
 *
 * Authenticated messages (DbwSecOC, dbw_can_desc.h): the codec has no
 * crypto; it calls the hooks a node attaches (dbw_can_tx_set_auth,
 * dbw_can_rx_set_auth; dbw_can_auth.h provides them). Encode packs the
 * message, gives the hook the authentic payload (bytes 0..3) to get FRESHNESS
 * and MAC, and packs again with them. Decode checks the DLC, then the hook
 * (before any range check or delivery). Without a hook, an authenticated
 * message is never encoded (DBW_E_STATE) and every one received is rejected
 * (DBW_CAN_REJ_AUTH). dbw_can_rx_refuse marks a message a keyed receiver
 * must refuse (its unauthenticated twin), rejected as DBW_CAN_REJ_AUTH.
 *
 * No I/O, no clocks (times are parameters), no allocation. */
#ifndef DBW_CAN_CODEC_H
#define DBW_CAN_CODEC_H

#include <linux/can.h>
#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "can/dbw_can_desc.h"
#include "can/dbw_can_e2e.h"
#include "common/dbw_status.h"
#include "common/dbw_time.h"
#include "minibaja_table.h"

#define DBW_CAN_N_MESSAGES MINIBAJA_TABLE_N_MESSAGES

/* Any generated message struct fits in this. */
typedef union minibaja_table_any_msg dbw_can_any_msg;

/* Sender hook of authenticated messages: from the authentic payload
 * (payload[0..3] of the packed frame) and the caller's message struct msg, the
 * FRESHNESS and MAC raw values of the frame (taking a freshness value). No
 * allocation. An error leaves no freshness value used. */
typedef dbw_status_t (*dbw_can_auth_tag_fn)(void *ctx, const struct dbw_can_msg_desc *desc,
                                            const void *msg, const uint8_t payload[4],
                                            uint32_t *freshness, uint32_t *mac,
                                            struct dbw_error *err);

/* Receiver hook: DBW_OK when the frame (authentic payload, message struct,
 * its FRESHNESS and MAC raw values) is authentic and fresh (the hook's
 * freshness state then advances), else DBW_E_AUTH with *why =
 * DBW_CAN_REJ_AUTH or DBW_CAN_REJ_AUTH_UNSYNCED and the reason in err. */
typedef dbw_status_t (*dbw_can_auth_check_fn)(void *ctx, const struct dbw_can_msg_desc *desc,
                                              const void *msg, const uint8_t payload[4],
                                              uint32_t freshness, uint32_t mac,
                                              enum dbw_can_reject *why, struct dbw_error *err);

/* Transmit state of a node: one alive counter per message, and the
 * authentication hook (NULL: none). */
struct dbw_can_tx {
    struct dbw_can_e2e_tx msg[DBW_CAN_N_MESSAGES];
    dbw_can_auth_tag_fn auth_tag;
    void *auth;
};

/* Receive state of a node: E2E state, counters and freshness per message,
 * the authentication hook (NULL: none) and the messages it refuses. */
struct dbw_can_rx {
    struct dbw_can_e2e_rx msg[DBW_CAN_N_MESSAGES];
    uint32_t unknown_id; /* frames with an ID not in the contract */
    dbw_can_auth_check_fn auth_check;
    void *auth;
    bool refuse[DBW_CAN_N_MESSAGES]; /* rejected as DBW_CAN_REJ_AUTH (dbw_can_rx_refuse) */
};

/* What dbw_can_decode() saw, filled on success and on rejection. */
struct dbw_can_rx_info {
    const struct dbw_can_msg_desc *desc; /* NULL for an unknown ID */
    enum dbw_can_reject reject;          /* DBW_CAN_REJ_NONE when delivered */
    int signal;                          /* index of the out-of-range signal, or -1 */
    enum dbw_can_e2e_alarm alarm;        /* the E2E alarm this frame raised (dbw_can_e2e.h):
                                          * BURST or CONFLICT, on delivery or rejection */
};

/* Number of messages in the contract, and the i-th (sorted by ID; NULL if
 * i is out of range). */
size_t dbw_can_msg_count(void);
const struct dbw_can_msg_desc *dbw_can_msg_at(size_t i);

/* Descriptor of frame ID id (11-bit), NULL if the contract has none.
 * Binary search, O(log n). */
const struct dbw_can_msg_desc *dbw_can_msg_by_id(uint32_t id);

/* Descriptor by DBC name ("GW_STEERING_CMD"), NULL if none (start-up use). */
const struct dbw_can_msg_desc *dbw_can_msg_by_name(const char *name);

/* Signal index of desc by DBC name ("ANGLE"), -1 if none. */
int dbw_can_signal_index(const struct dbw_can_msg_desc *desc, const char *name);

/* Zero all counters: tx counters start at 0, rx is unsynchronised; no
 * authentication hook, nothing refused. */
void dbw_can_tx_init(struct dbw_can_tx *tx);
void dbw_can_rx_init(struct dbw_can_rx *rx);

/* Attach (or with NULL detach) the authentication hook and its context. */
void dbw_can_tx_set_auth(struct dbw_can_tx *tx, dbw_can_auth_tag_fn fn, void *ctx);
void dbw_can_rx_set_auth(struct dbw_can_rx *rx, dbw_can_auth_check_fn fn, void *ctx);

/* Hooks for a node without a key that must still make or read the bytes of
 * authenticated frames (test peers, loggers, the byte-layout vectors):
 * dbw_can_auth_tag_as_given tags a frame with the FRESHNESS and MAC values of
 * the caller's message itself (what a sender without the key, a forger, can
 * do); dbw_can_auth_unverified accepts every frame without checking (what
 * candump and cantools do). Never attach dbw_can_auth_unverified to a
 * receiver that acts on commands. ctx is unused. */
dbw_status_t dbw_can_auth_tag_as_given(void *ctx, const struct dbw_can_msg_desc *desc,
                                       const void *msg, const uint8_t payload[4],
                                       uint32_t *freshness, uint32_t *mac, struct dbw_error *err);
dbw_status_t dbw_can_auth_unverified(void *ctx, const struct dbw_can_msg_desc *desc,
                                     const void *msg, const uint8_t payload[4], uint32_t freshness,
                                     uint32_t mac, enum dbw_can_reject *why, struct dbw_error *err);

/* Refuse every frame of desc from now on: each one is rejected as
 * DBW_CAN_REJ_AUTH (a strike), naming its authenticated twin when there is
 * one (desc's name + "_AUTH"). For a keyed receiver: its unauthenticated
 * commands. DBW_E_INVALID_ARG for NULL or a descriptor not from the table. */
dbw_status_t dbw_can_rx_refuse(struct dbw_can_rx *rx, const struct dbw_can_msg_desc *desc,
                               struct dbw_error *err);

/* Check every signal of msg (a struct minibaja_<desc>_t) against its raw
 * range and value table, except COUNTER, CRC, FRESHNESS and MAC (the E2E and
 * authentication layers own them).
 * DBW_OK, or DBW_E_RANGE with *bad_signal (if not NULL) = the first bad one. */
dbw_status_t dbw_can_check_ranges(const struct dbw_can_msg_desc *desc, const void *msg,
                                  int *bad_signal, struct dbw_error *err);

/* Encode msg (struct minibaja_<desc>_t) into *out: range check, cantools
 * pack, then counter and CRC from tx (whose counter of this message then
 * advances), or for an authenticated message FRESHNESS and MAC from tx's hook
 * (their values in msg are ignored). On any error *out and tx are untouched:
 * DBW_E_INVALID_ARG (NULL, desc not from the table), DBW_E_RANGE (a signal
 * outside its DBC range; the message names it), DBW_E_INTERNAL (the
 * generated pack failed), DBW_E_STATE (an authenticated message and no hook),
 * or the hook's error. */
dbw_status_t dbw_can_encode(const struct dbw_can_msg_desc *desc, const void *msg,
                            struct dbw_can_tx *tx, struct can_frame *out, struct dbw_error *err);

/* Decode frame in, received at rx_ns (kernel timestamp), into msg_out
 * (msg_out_size bytes, at least the message's struct_size: a
 * dbw_can_any_msg always fits). Rejections, each counted in rx (per
 * message and reason; unknown IDs in rx->unknown_id) and leaving msg_out
 * untouched:
 *   DBW_E_UNKNOWN_ID  ID not in the contract, or an extended / remote / error frame
 *   DBW_E_DLC         data length differs from the DBC
 *   DBW_E_CRC         CRC-8 mismatch
 *   DBW_E_COUNTER     alive counter repeated or skipped (info->reject tells which)
 *   DBW_E_RANGE       a signal outside its DBC [min, max] or value table
 *   DBW_E_AUTH        an authenticated message that failed its hook (or no
 *                     hook), or a message refused (dbw_can_rx_refuse)
 * DBW_E_INVALID_ARG (NULL, msg_out too small) is not counted.
 * info (if not NULL) tells which message and why, and the bad-frame alarm the
 * frame raised (info->alarm: the receiver acts on BURST / CONFLICT, never on
 * a single rejected frame). */
dbw_status_t dbw_can_decode(struct dbw_can_rx *rx, const struct can_frame *in, dbw_time_ns rx_ns,
                            void *msg_out, size_t msg_out_size, struct dbw_can_rx_info *info,
                            struct dbw_error *err);

/* True when a frame of desc has been delivered and the last one is no older
 * than desc->timeout_ms at time t (a delivery time after t counts as fresh). */
bool dbw_can_fresh(const struct dbw_can_rx *rx, const struct dbw_can_msg_desc *desc, dbw_time_ns t);

/* Receive time of the last delivered frame of desc; false if none yet. */
bool dbw_can_last_valid(const struct dbw_can_rx *rx, const struct dbw_can_msg_desc *desc,
                        dbw_time_ns *when);

/* Rejections of desc for reason r so far (unknown IDs: desc NULL). */
uint32_t dbw_can_rejects(const struct dbw_can_rx *rx, const struct dbw_can_msg_desc *desc,
                         enum dbw_can_reject r);

#endif
