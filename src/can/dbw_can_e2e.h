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
 *   3. counter, unless the receiver is unsynchronised (see below), against the
 *      reference (the sequence being followed) and a candidate (the counter of
 *      the last out-of-sequence frame that passed the CRC, if any):
 *        (received - reference) mod 16 == 1: in sequence, accepted;
 *        (received - candidate) mod 16 == 1: the candidate's sequence goes on
 *            (e.g. after a lost frame): accepted, it becomes the reference
 *            (counted in switches), unless a frame in sequence with the
 *            reference came after the candidate (two sequences go on side by
 *            side: rejected as skipped, a conflict event, never followed);
 *        == 0: repeated -> DBW_E_COUNTER (DBW_CAN_REJ_COUNTER_REPEATED), the
 *            reference stays;
 *        otherwise: skipped -> DBW_E_COUNTER (DBW_CAN_REJ_COUNTER_SKIPPED), the
 *            frame is rejected and becomes the candidate; the reference stays,
 *            unless the previous frame was an uncontested candidate too (two
 *            skips in a row, the reference quiet: it moves to that candidate,
 *            so a stream that keeps skipping is rejected as skips, never
 *            wraps onto the reference by chance).
 *      So a frame that passes the CRC by chance (1 in 256 random frames)
 *      costs the genuine sender nothing: its next frame is still in sequence
 *      with the reference. After a real loss the frame after the skip is
 *      accepted (one frame lost to the check, as before).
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
 * Bad-frame alarms (what a receiver acts on instead of a single bad frame;
 * dbw_can_e2e_alarm() reports the verdict of the frame checked last):
 *   BURST: a strike score like panda's: +1 per rejected frame (DLC, CRC,
 *     repeated counter, range; a skipped counter is not a strike: it says
 *     frames were lost, e.g. by an overloaded receiver, not that this one is
 *     bad, and a stream that only skips goes stale instead), -1 per
 *     delivered frame, clamped to [0, LIMIT], and
 *     forgotten (0) when no frame was rejected for the message's DbwTimeoutMs.
 *     A rejected frame that brings it to DBW_CAN_E2E_STRIKE_LIMIT (4) raises
 *     BURST. Why 4: 4 invalid frames in a row replacing a 20 ms stream span
 *     80 ms, so the burst is named before the 100 ms command watchdog fires
 *     (5 would tie with it); with 1 % of the frames invalid at random, 4 net
 *     strikes need about 4 invalid frames in a row (p ~ 1e-8 per frame: one
 *     false alarm in ~23 days of a 50 Hz stream), while 3 would give one
 *     every ~6 h. A flood of invalid frames faster than the genuine stream
 *     raises it within 4 of its frames.
 *   AUTH: authentication failures (DBW_CAN_REJ_AUTH, dbw_can_auth.h) are
 *     strikes of the score above, and the AUTH alarm is raised instead of
 *     BURST when one brings it to the limit; they also have a budget of
 *     their own that valid frames do not forgive: the
 *     DBW_CAN_E2E_AUTH_BUDGET-th (4th) failure within
 *     DBW_CAN_E2E_AUTH_WINDOW_MS (10 s) raises AUTH. Why: the strike score
 *     forgives one strike per valid frame, so a forger who slips one guess
 *     between two genuine frames would never reach it and could guess at the
 *     genuine rate for hours; the budget caps the guesses at 3 per 10 s per
 *     message (a genuine sender fails authentication only when frames are
 *     corrupted past CAN's own CRC or after a long loss, README "Message
 *     authentication"). The receiver then disengages with reason AUTH. A
 *     frame that arrives before the first freshness sync
 *     (DBW_CAN_REJ_AUTH_UNSYNCED) is dropped and counted without a strike,
 *     like a skipped counter.
 *   CONFLICT: two senders on one ID (a second sender, a replayer). Conflict
 *     events: (a) a frame in sequence with the reference right after a
 *     skipped one (a lost frame gives a switch, not this); (b) a repeated
 *     counter right after an in-sequence frame (two frames claim one counter
 *     value; a sender stuck on one value gives one event, then only repeats,
 *     i.e. strikes); (c) a frame continuing the candidate's sequence after
 *     the reference went on (refused); (d) a second switch within 2 cycles
 *     of the previous one (two sequences taking turns; single lost frames
 *     put at least 3 cycles between two switches).
 *     DBW_CAN_E2E_CONFLICT_EVENTS (3) events within
 *     DBW_CAN_E2E_CONFLICT_WINDOW_MS (1000) raise CONFLICT on the third. One
 *     sender never makes 3 in 1 s (it would take 3 duplicated receptions or
 *     double losses, or 3 chance-CRC frames among ~770 random ones); a
 *     second sender interleaved at the genuine 50 Hz makes about one event
 *     per frame (CONFLICT about 40 ms after it starts) and none of its frames
 *     is followed while the genuine sequence goes on. A random flood raises
 *     BURST first.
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
    DBW_CAN_REJ_UNKNOWN_ID,       /* DBW_E_UNKNOWN_ID (counted per rx set) */
    DBW_CAN_REJ_DLC,              /* DBW_E_DLC */
    DBW_CAN_REJ_CRC,              /* DBW_E_CRC */
    DBW_CAN_REJ_COUNTER_REPEATED, /* DBW_E_COUNTER */
    DBW_CAN_REJ_COUNTER_SKIPPED,  /* DBW_E_COUNTER */
    DBW_CAN_REJ_RANGE,            /* DBW_E_RANGE */
    DBW_CAN_REJ_AUTH,             /* DBW_E_AUTH: bad MAC, replayed or old freshness, a
                                   * bad sync, or unauthenticated where a key is required */
    DBW_CAN_REJ_AUTH_UNSYNCED,    /* DBW_E_AUTH: authenticated frame before any freshness
                                   * sync (no strike: not evidence of a bad frame) */
    DBW_CAN_REJ_COUNT
};

/* Short stable name ("crc", "counter-repeated", ...); never NULL. */
const char *dbw_can_reject_name(enum dbw_can_reject r);

/* Status code of a rejection reason (DBW_OK for DBW_CAN_REJ_NONE). */
dbw_status_t dbw_can_reject_status(enum dbw_can_reject r);

/* The alarm policy's numbers (see the policy above). */
#define DBW_CAN_E2E_STRIKE_LIMIT 4
#define DBW_CAN_E2E_CONFLICT_EVENTS 3
#define DBW_CAN_E2E_CONFLICT_WINDOW_MS 1000
#define DBW_CAN_E2E_AUTH_BUDGET 4
#define DBW_CAN_E2E_AUTH_WINDOW_MS 10000

/* Verdict of the frame checked last (dbw_can_e2e_alarm). */
enum dbw_can_e2e_alarm {
    DBW_CAN_E2E_ALARM_NONE = 0,
    DBW_CAN_E2E_ALARM_BURST,    /* the strike score reached its limit */
    DBW_CAN_E2E_ALARM_CONFLICT, /* a second sequence (sender) on the ID */
    DBW_CAN_E2E_ALARM_AUTH,     /* the strike score reached its limit on an
                                 * authentication failure (DBW_CAN_REJ_AUTH) */
};

/* "none", "burst", "conflict"; never NULL. */
const char *dbw_can_e2e_alarm_name(enum dbw_can_e2e_alarm a);

/* Transmit state of one message: the counter the next frame carries. */
struct dbw_can_e2e_tx {
    uint8_t next_counter; /* 0..15 */
};

/* Receive state of one message. Zero-initialised = unsynchronised, nothing
 * received (dbw_can_e2e_rx_init does exactly that). */
struct dbw_can_e2e_rx {
    bool synced;                /* a counter reference exists */
    uint8_t ref_counter;        /* last counter accepted or resynchronised to */
    bool cand;                  /* an out-of-sequence counter was seen */
    uint8_t cand_counter;       /* the last one (its successor is accepted) */
    bool cand_contested;        /* the reference went on after it: its successor is refused */
    dbw_time_ns last_switch_ns; /* the last switch to a candidate */
    bool last_in_seq;           /* the last counter-checked frame passed */
    bool last_skip;             /* the last counter-checked frame was a skip */
    bool seen;                  /* a frame passed DLC+CRC at least once */
    dbw_time_ns last_seen_ns;   /* last frame that passed DLC+CRC */
    bool valid;                 /* a frame was delivered to the application */
    dbw_time_ns last_valid_ns;  /* last frame delivered to the application */
    uint32_t accepted;          /* frames delivered */
    uint32_t resyncs;           /* accepted whatever the counter (start, gap) */
    uint32_t lost;              /* frames missing according to skipped counters */
    uint32_t rejected[DBW_CAN_REJ_COUNT]; /* per reason */
    uint32_t switches;                    /* accepted in sequence with the candidate */
    /* alarms */
    dbw_time_ns last_check_ns;  /* the frame checked last */
    uint8_t strikes;            /* 0 .. DBW_CAN_E2E_STRIKE_LIMIT */
    dbw_time_ns last_strike_ns; /* the last rejection */
    uint8_t conflict_n;         /* events kept in conflict_ns (ring, newest at conflict_head) */
    uint8_t conflict_head;
    dbw_time_ns conflict_ns[DBW_CAN_E2E_CONFLICT_EVENTS];
    uint32_t conflict_events;  /* conflict events so far */
    uint8_t auth_n, auth_head; /* authentication failures kept in auth_ns (ring) */
    dbw_time_ns auth_ns[DBW_CAN_E2E_AUTH_BUDGET];
    enum dbw_can_e2e_alarm alarm; /* verdict of the frame checked last */
    uint32_t bursts, conflicts;   /* alarms raised so far */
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
 * rx_ns (updates last_valid_ns and accepted; forgives one strike). */
void dbw_can_e2e_deliver(struct dbw_can_e2e_rx *rx, dbw_time_ns rx_ns);

/* Count a rejection the caller decided on (e.g. DBW_CAN_REJ_RANGE) of the
 * frame checked last: a strike (may raise BURST, see the policy). */
void dbw_can_e2e_count_reject(struct dbw_can_e2e_rx *rx, enum dbw_can_reject r);

/* Verdict of the frame checked last (dbw_can_e2e_check, then
 * dbw_can_e2e_count_reject): NONE, BURST or CONFLICT. NONE for NULL. */
enum dbw_can_e2e_alarm dbw_can_e2e_alarm(const struct dbw_can_e2e_rx *rx);

/* Counter of desc in data (0..15), -1 if desc has no E2E counter. */
int dbw_can_e2e_counter_of(const struct dbw_can_msg_desc *desc, const uint8_t *data);

#endif
