/* dbw_mbox.h: bounded, non-blocking hand-over between threads.
 *
 * Two kinds, both allocated once at init and never after:
 *
 *  - dbw_mbox_latest: single-writer latest-value mailbox (seqlock). The writer
 *    never blocks and never waits for readers; a reader gets the last complete
 *    value with its timestamp, or DBW_E_AGAIN after a bounded number of
 *    retries (a writer kept overwriting) or when nothing was written yet. Any
 *    number of readers. Used for sensor values (CAN rx -> tasks) and for
 *    snapshots published by the RT side (telemetry, task statistics).
 *
 *  - dbw_mbox_fifo: single-producer single-consumer bounded FIFO of
 *    fixed-size elements (commands from DDS to the RT side). push on a full
 *    FIFO returns DBW_E_NOBUFS to the producer; pop on an empty one returns
 *    DBW_E_AGAIN. Neither ever blocks.
 *
 * Payloads are copied in and out; the payload size is fixed at init. */
#ifndef DBW_MBOX_H
#define DBW_MBOX_H

#include <stdatomic.h>
#include <stddef.h>
#include <stdint.h>

#include "common/dbw_status.h"
#include "common/dbw_time.h"

/* Default bound on reader retries of dbw_mbox_latest_read. */
#define DBW_MBOX_READ_RETRIES 64

struct dbw_mbox_latest {
    _Atomic uint32_t seq;     /* even: stable; odd: write in progress */
    _Atomic int64_t stamp_ns; /* timestamp of the value (inside the seqlock) */
    _Atomic uint64_t *words;  /* payload, as words so copies are race-free */
    size_t size;              /* payload bytes */
    size_t n_words;
    unsigned max_retries;
};

/* Allocate a latest-value mailbox for payloads of size bytes (1 .. 1 MiB).
 * Start-up only (allocates). Returns DBW_E_INVALID_ARG for a bad size,
 * DBW_E_NOMEM when allocation fails. */
dbw_status_t dbw_mbox_latest_init(struct dbw_mbox_latest *mb, size_t size, struct dbw_error *err);

/* Free the storage of an initialised mailbox (no thread may use it). */
void dbw_mbox_latest_destroy(struct dbw_mbox_latest *mb);

/* Publish value (mb->size bytes) with timestamp stamp_ns. Only one thread may
 * write a given mailbox; a second writer caught in the act is refused with
 * DBW_E_INTERNAL (nothing written). Never blocks; O(size). */
dbw_status_t dbw_mbox_latest_write(struct dbw_mbox_latest *mb, const void *value,
                                   dbw_time_ns stamp_ns);

/* Copy the last complete value into out (mb->size bytes) and its timestamp
 * into *stamp_ns (may be NULL); *version (may be NULL) gets a counter that
 * grows with every write (so a reader can tell a new value from an old one).
 * Returns DBW_E_AGAIN when nothing was written yet or when max_retries reads
 * were all overlapped by a write (out is then unspecified). Never blocks. */
dbw_status_t dbw_mbox_latest_read(const struct dbw_mbox_latest *mb, void *out,
                                  dbw_time_ns *stamp_ns, uint32_t *version);

struct dbw_mbox_fifo {
    _Atomic size_t head; /* next slot to write (producer owns) */
    _Atomic size_t tail; /* next slot to read (consumer owns) */
    unsigned char *slots;
    size_t elem_size;
    size_t capacity;                /* elements */
    _Atomic uint64_t rejected_full; /* pushes refused because full */
};

/* Allocate a FIFO of capacity (1 .. 65536) elements of elem_size
 * (1 .. 64 KiB) bytes. Start-up only. */
dbw_status_t dbw_mbox_fifo_init(struct dbw_mbox_fifo *q, size_t elem_size, size_t capacity,
                                struct dbw_error *err);

void dbw_mbox_fifo_destroy(struct dbw_mbox_fifo *q);

/* Producer side: copy elem into the FIFO. DBW_E_NOBUFS when full (counted in
 * rejected_full; nothing queued). Never blocks. */
dbw_status_t dbw_mbox_fifo_push(struct dbw_mbox_fifo *q, const void *elem);

/* Consumer side: copy the oldest element to out and remove it. DBW_E_AGAIN
 * when empty. Never blocks. */
dbw_status_t dbw_mbox_fifo_pop(struct dbw_mbox_fifo *q, void *out);

/* Elements currently queued (a snapshot; exact when called by either end). */
size_t dbw_mbox_fifo_count(const struct dbw_mbox_fifo *q);

#endif
