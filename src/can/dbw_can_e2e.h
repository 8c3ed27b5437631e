/* dbw_can_e2e.h: end-to-end protection of the bus contract: 4-bit alive
 * counter and CRC-8 SAE J1850 on transmit, their check on receive.
 *
 * CRC: CRC-8 SAE J1850 (poly 0x1D, init 0xFF, xorout 0xFF, not reflected;
 * check("123456789") = 0x4B), computed over the 11-bit frame ID as two bytes
 * big-endian (id >> 8, id & 0xFF) followed by payload bytes 0 .. DLC-2; the
 * result is payload byte DLC-1. Where the counter sits comes from the message
 * descriptor (generated from the DBC).
 *
 * Receive policy, per message (struct dbw_can_e2e_rx), checks in this order:
 *   1. DLC must equal the DBC length           -> DBW_E_DLC     (DBW_CAN_REJ_DLC)
 *   2. CRC must match                          -> DBW_E_CRC     (DBW_CAN_REJ_CRC)
 *   3. counter, unless the receiver is unsynchronised (see below):
 *      delta = (received - reference) mod 16
 *        delta == 1: in sequence, accepted;
 *        delta == 0: repeated -> DBW_E_COUNTER (DBW_CAN_REJ_COUNTER_REPEATED),
 *                    the reference stays;
 *        delta >= 2: delta-1 frames skipped -> DBW_E_COUNTER
 *                    (DBW_CAN_REJ_COUNTER_SKIPPED), the frame is rejected but
 *                    the reference resynchronises to the received value, so
 *                    the next in-sequence frame is accepted again.
 * The receiver is unsynchronised at start and whenever the last frame that
 * passed the CRC check (any counter, repeats included) is older than the
 * message's DbwTimeoutMs: the first frame with a valid DLC and CRC is then
 * accepted whatever its counter and becomes the reference (counted in
 * resyncs, not an error). A sender that keeps repeating one counter value
 * therefore never resynchronises: it stays rejected until it advances.
 * The generator guarantees timeout < 15 cycles, so a loss long enough to wrap
 * the counter always counts as a timeout, never as a plausible delta.
 * Messages without E2E only get the DLC check.
 *
 * Time is a parameter (kernel receive timestamp), no clock is read. No
 * allocation; all functions run in time bounded by the DLC. */
#ifndef DBW_CAN_E2E_H
#define DBW_CAN_E2E_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "can/dbw_can_desc.h"
#include "common/dbw_status.h"
#include "common/dbw_time.h"

/* Why a received frame was rejected; the per-message counters index by it. */
enum dbw_can_reject {
    DBW_CAN_REJ_NONE = 0,
    DBW_CAN_REJ_UNKNOWN_ID,        /* DBW_E_UNKNOWN_ID (counted per rx set) */
    DBW_CAN_REJ_DLC,               /* DBW_E_DLC */
    DBW_CAN_REJ_CRC,               /* DBW_E_CRC */
    DBW_CAN_REJ_COUNTER_REPEATED,  /* DBW_E_COUNTER */
    DBW_CAN_REJ_COUNTER_SKIPPED,   /* DBW_E_COUNTER */
    DBW_CAN_REJ_RANGE,             /* DBW_E_RANGE */
    DBW_CAN_REJ_COUNT
};

/* Short stable name ("crc", "counter-repeated", ...); never NULL. */
const char *dbw_can_reject_name(enum dbw_can_reject r);

/* Status code of a rejection reason (DBW_OK for DBW_CAN_REJ_NONE). */
dbw_status_t dbw_can_reject_status(enum dbw_can_reject r);

/* Transmit state of one message: the counter the next frame carries. */
struct dbw_can_e2e_tx {
    uint8_t next_counter; /* 0..15 */
};

/* Receive state of one message. Zero-initialised = unsynchronised, nothing
 * received (dbw_can_e2e_rx_init does exactly that). */
struct dbw_can_e2e_rx {
    bool synced;              /* a counter reference exists */
    uint8_t ref_counter;      /* last counter accepted or resynchronised to */
    bool seen;                /* a frame passed DLC+CRC at least once */
    dbw_time_ns last_seen_ns; /* last frame that passed DLC+CRC */
    bool valid;               /* a frame was delivered to the application */
    dbw_time_ns last_valid_ns;/* last frame delivered to the application */
    uint32_t accepted;        /* frames delivered */
    uint32_t resyncs;         /* accepted whatever the counter (start, gap) */
    uint32_t lost;            /* frames missing according to skipped counters */
    uint32_t rejected[DBW_CAN_REJ_COUNT]; /* per reason */
};

/* CRC-8 SAE J1850 of data[0..len-1] (init 0xFF, xorout 0xFF). data may be
 * NULL when len is 0. Table-driven, constant time per byte. */
uint8_t dbw_can_crc8_j1850(const uint8_t *data, size_t len);

/* The contract's E2E CRC: CRC-8 SAE J1850 over (id >> 8) & 0xFF, id & 0xFF,
 * payload[0..n-1]. n is the DLC minus one (the CRC byte itself). */
uint8_t dbw_can_e2e_crc(uint32_t id, const uint8_t *payload, size_t n);

void dbw_can_e2e_tx_init(struct dbw_can_e2e_tx *tx);
void dbw_can_e2e_rx_init(struct dbw_can_e2e_rx *rx);

/* Transmit side: write tx's counter into the COUNTER bits of data (a frame of
 * desc packed by cantools, dlc bytes) and the CRC into its last byte, then
 * advance the counter (15 wraps to 0). A message without E2E is left as is.
 * DBW_E_INVALID_ARG (nothing changed) if an argument is NULL or dlc is not
 * the message's DLC. */
dbw_status_t dbw_can_e2e_protect(const struct dbw_can_msg_desc *desc, struct dbw_can_e2e_tx *tx,
                                 uint8_t *data, size_t dlc, struct dbw_error *err);

/* Receive side: run checks 1-3 of the policy above on a frame of desc
 * received at rx_ns. On DBW_OK the counter reference has advanced (and
 * last_seen_ns); the caller then range-checks the content and calls
 * dbw_can_e2e_deliver() or dbw_can_e2e_count_reject(.., DBW_CAN_REJ_RANGE).
 * On a rejection the reason's counter is incremented, *why (if not NULL) set,
 * err filled with the frame ID, message and the numbers involved. */
dbw_status_t dbw_can_e2e_check(const struct dbw_can_msg_desc *desc, struct dbw_can_e2e_rx *rx,
                               const uint8_t *data, size_t dlc, dbw_time_ns rx_ns,
                               enum dbw_can_reject *why, struct dbw_error *err);

/* Record that the frame checked last was delivered to the application at
 * rx_ns (updates last_valid_ns and accepted). */
void dbw_can_e2e_deliver(struct dbw_can_e2e_rx *rx, dbw_time_ns rx_ns);

/* Count a rejection the caller decided on (e.g. DBW_CAN_REJ_RANGE). */
void dbw_can_e2e_count_reject(struct dbw_can_e2e_rx *rx, enum dbw_can_reject r);

/* Counter of desc in data (0..15), -1 if desc has no E2E counter. */
int dbw_can_e2e_counter_of(const struct dbw_can_msg_desc *desc, const uint8_t *data);

#endif
