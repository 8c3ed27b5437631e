/* dbw_can_desc.h: the types of the message descriptor table.
 *
 * The table itself (minibaja_table[] in build/gen/minibaja_table.{c,h}) is
 * generated from can_dbc/minibaja.dbc at build time by tools/gen_can_table.py;
 * never write one by hand. Each entry describes one frame of the bus contract
 * and points at generic wrappers around the cantools-generated
 * minibaja_<msg>_pack/unpack and minibaja_<msg>_<sig>_encode/decode, so code
 * can walk every message and signal without naming them.
 *
 * The generator guarantees (and fails the build otherwise): standard 11-bit
 * IDs; Intel (little-endian) signals; for E2E messages a 4-bit unsigned
 * COUNTER inside one byte and an 8-bit unsigned CRC that is the last byte;
 * timeout_ms > cycle_ms and, for E2E messages, timeout_ms < 15 * cycle_ms (so
 * a gap that wraps the 4-bit counter is always seen as a timeout); for
 * authenticated messages (DbwSecOC 1 or 2, never with E2E) DLC 8, every
 * signal inside bytes 0..3 (the authentic payload), FRESHNESS at bits 32..35
 * and MAC at bits 36..63, unsigned raw. */
#ifndef DBW_CAN_DESC_H
#define DBW_CAN_DESC_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "common/dbw_status.h"

struct dbw_can_signal_desc {
    const char *name;   /* DBC name, e.g. "ANGLE" */
    const char *unit;   /* DBC unit, "" if none */
    uint16_t start_bit; /* DBC start bit (Intel) */
    uint8_t length;     /* bits */
    bool is_signed;
    double scale, offset;            /* physical = raw * scale + offset */
    double min, max;                 /* DBC physical range */
    int64_t raw_min, raw_max;        /* the same range in raw units (rounded inwards) */
    const int64_t *choices;          /* raw values of the value table, ascending; NULL if none */
    const char *const *choice_names; /* names of choices[i] */
    size_t n_choices;
    /* Physical value of this signal in the generated struct msg. */
    double (*get)(const void *msg);
    /* Store physical value v into msg (rounded to the nearest raw step).
     * DBW_E_RANGE, msg untouched, if v is NaN or outside [min, max] by more
     * than half a step. */
    dbw_status_t (*set)(void *msg, double v);
    /* Raw integer of this signal in msg. */
    int64_t (*get_raw)(const void *msg);
    /* Store a raw integer (truncated to the field's C type) into msg. */
    void (*set_raw)(void *msg, int64_t raw);
};

struct dbw_can_msg_desc {
    size_t index;        /* position in minibaja_table[] (sorted by id) */
    uint32_t id;         /* 11-bit frame ID */
    const char *name;    /* DBC name, e.g. "GW_STEERING_CMD" */
    uint8_t dlc;         /* the only accepted data length */
    const char *sender;  /* DBC transmitter node */
    uint32_t cycle_ms;   /* GenMsgCycleTime */
    uint32_t timeout_ms; /* DbwTimeoutMs: receiver's staleness limit */
    bool e2e;            /* DbwE2E: counter + CRC-8 protected */
    int counter_sig;     /* index into signals of COUNTER, -1 if none */
    int crc_sig;         /* index into signals of CRC, -1 if none */
    uint8_t secoc;       /* DbwSecOC: 0 none, 1 authenticated (FRESHNESS + MAC,
                          * dbw_can_auth.h), 2 the freshness sync */
    int fresh_sig;       /* index into signals of FRESHNESS, -1 if none */
    int mac_sig;         /* index into signals of MAC, -1 if none */
    /* cantools pack into dst[0..size-1]: returns the DLC or a negative errno. */
    int (*pack)(uint8_t *dst, const void *msg, size_t size);
    /* cantools unpack from src[0..size-1]: 0 or a negative errno. */
    int (*unpack)(void *msg, const uint8_t *src, size_t size);
    size_t struct_size; /* sizeof(struct minibaja_<msg>_t) */
    const struct dbw_can_signal_desc *signals;
    size_t n_signals;
};

#endif
