/* dbw_mbox.c: seqlock latest-value mailbox and SPSC bounded FIFO.
 *
 * The seqlock follows the C11 pattern of H.-J. Boehm ("Can seqlocks get along
 * with programming language memory models?", 2012): the payload is accessed
 * with relaxed atomics, the writer makes the sequence odd, issues a release
 * fence, writes, then stores the even sequence with release; the reader loads
 * the sequence with acquire, copies, issues an acquire fence and re-loads the
 * sequence. No data race, no torn value accepted. */
#include "common/dbw_mbox.h"

#include <stdlib.h>
#include <string.h>

#define MBOX_MAX_SIZE ((size_t)1 << 20)

static inline void cpu_relax(void)
{
#if defined(__x86_64__) || defined(__i386__)
    __builtin_ia32_pause();
#endif
}

dbw_status_t dbw_mbox_latest_init(struct dbw_mbox_latest *mb, size_t size, struct dbw_error *err)
{
    if (!mb)
        return dbw_error_set(err, DBW_E_INVALID_ARG, "mbox: NULL mailbox");
    if (size == 0 || size > MBOX_MAX_SIZE)
        return dbw_error_set(err, DBW_E_INVALID_ARG, "mbox: payload size %zu outside 1..%zu", size,
                             MBOX_MAX_SIZE);
    size_t n = (size + sizeof(uint64_t) - 1) / sizeof(uint64_t);
    _Atomic uint64_t *w = calloc(n, sizeof *w);
    if (!w)
        return dbw_error_set(err, DBW_E_NOMEM, "mbox: cannot allocate %zu bytes", n * sizeof *w);
    for (size_t i = 0; i < n; i++)
        atomic_init(&w[i], 0);
    atomic_init(&mb->seq, 0);
    atomic_init(&mb->stamp_ns, 0);
    mb->words = w;
    mb->size = size;
    mb->n_words = n;
    mb->max_retries = DBW_MBOX_READ_RETRIES;
    return DBW_OK;
}

void dbw_mbox_latest_destroy(struct dbw_mbox_latest *mb)
{
    if (!mb)
        return;
    free((void *)mb->words);
    mb->words = NULL;
    mb->size = mb->n_words = 0;
}

dbw_status_t dbw_mbox_latest_write(struct dbw_mbox_latest *mb, const void *value,
                                   dbw_time_ns stamp_ns)
{
    if (!mb || !mb->words || !value)
        return DBW_E_INVALID_ARG;
    uint32_t s = atomic_load_explicit(&mb->seq, memory_order_relaxed);
    /* single writer: an odd sequence or a lost exchange means another writer */
    if ((s & 1u) || !atomic_compare_exchange_strong_explicit(
                        &mb->seq, &s, s + 1, memory_order_relaxed, memory_order_relaxed))
        return DBW_E_INTERNAL;
    atomic_thread_fence(memory_order_release);
    const unsigned char *src = value;
    size_t full = mb->size / sizeof(uint64_t);
    for (size_t i = 0; i < full; i++) {
        uint64_t w;
        memcpy(&w, src + i * sizeof w, sizeof w);
        atomic_store_explicit(&mb->words[i], w, memory_order_relaxed);
    }
    if (full < mb->n_words) {
        uint64_t w = 0;
        memcpy(&w, src + full * sizeof w, mb->size - full * sizeof w);
        atomic_store_explicit(&mb->words[full], w, memory_order_relaxed);
    }
    atomic_store_explicit(&mb->stamp_ns, stamp_ns, memory_order_relaxed);
    atomic_store_explicit(&mb->seq, s + 2, memory_order_release);
    return DBW_OK;
}

dbw_status_t dbw_mbox_latest_read(const struct dbw_mbox_latest *mb, void *out,
                                  dbw_time_ns *stamp_ns, uint32_t *version)
{
    if (!mb || !mb->words || !out)
        return DBW_E_INVALID_ARG;
    struct dbw_mbox_latest *m = (struct dbw_mbox_latest *)mb; /* atomics need non-const */
    unsigned char *dst = out;
    size_t full = m->size / sizeof(uint64_t);
    for (unsigned attempt = 0; attempt < m->max_retries; attempt++) {
        uint32_t s1 = atomic_load_explicit(&m->seq, memory_order_acquire);
        if (s1 == 0)
            return DBW_E_AGAIN; /* never written */
        if (s1 & 1u) {
            cpu_relax();
            continue;
        }
        for (size_t i = 0; i < full; i++) {
            uint64_t w = atomic_load_explicit(&m->words[i], memory_order_relaxed);
            memcpy(dst + i * sizeof w, &w, sizeof w);
        }
        if (full < m->n_words) {
            uint64_t w = atomic_load_explicit(&m->words[full], memory_order_relaxed);
            memcpy(dst + full * sizeof w, &w, m->size - full * sizeof w);
        }
        int64_t st = atomic_load_explicit(&m->stamp_ns, memory_order_relaxed);
        atomic_thread_fence(memory_order_acquire);
        uint32_t s2 = atomic_load_explicit(&m->seq, memory_order_relaxed);
        if (s1 == s2) {
            if (stamp_ns)
                *stamp_ns = st;
            if (version)
                *version = s1 / 2;
            return DBW_OK;
        }
        cpu_relax();
    }
    return DBW_E_AGAIN;
}

dbw_status_t dbw_mbox_fifo_init(struct dbw_mbox_fifo *q, size_t elem_size, size_t capacity,
                                struct dbw_error *err)
{
    if (!q)
        return dbw_error_set(err, DBW_E_INVALID_ARG, "fifo: NULL queue");
    if (elem_size == 0 || elem_size > 65536)
        return dbw_error_set(err, DBW_E_INVALID_ARG, "fifo: element size %zu outside 1..65536",
                             elem_size);
    if (capacity == 0 || capacity > 65536)
        return dbw_error_set(err, DBW_E_INVALID_ARG, "fifo: capacity %zu outside 1..65536",
                             capacity);
    /* one spare slot distinguishes full from empty */
    unsigned char *s = calloc(capacity + 1, elem_size);
    if (!s)
        return dbw_error_set(err, DBW_E_NOMEM, "fifo: cannot allocate %zu x %zu bytes",
                             capacity + 1, elem_size);
    atomic_init(&q->head, 0);
    atomic_init(&q->tail, 0);
    atomic_init(&q->rejected_full, 0);
    q->slots = s;
    q->elem_size = elem_size;
    q->capacity = capacity;
    return DBW_OK;
}

void dbw_mbox_fifo_destroy(struct dbw_mbox_fifo *q)
{
    if (!q)
        return;
    free(q->slots);
    q->slots = NULL;
    q->capacity = 0;
}

dbw_status_t dbw_mbox_fifo_push(struct dbw_mbox_fifo *q, const void *elem)
{
    if (!q || !q->slots || !elem)
        return DBW_E_INVALID_ARG;
    size_t h = atomic_load_explicit(&q->head, memory_order_relaxed);
    size_t next = h + 1 == q->capacity + 1 ? 0 : h + 1;
    if (next == atomic_load_explicit(&q->tail, memory_order_acquire)) {
        atomic_fetch_add_explicit(&q->rejected_full, 1, memory_order_relaxed);
        return DBW_E_NOBUFS;
    }
    memcpy(q->slots + h * q->elem_size, elem, q->elem_size);
    atomic_store_explicit(&q->head, next, memory_order_release);
    return DBW_OK;
}

dbw_status_t dbw_mbox_fifo_pop(struct dbw_mbox_fifo *q, void *out)
{
    if (!q || !q->slots || !out)
        return DBW_E_INVALID_ARG;
    size_t t = atomic_load_explicit(&q->tail, memory_order_relaxed);
    if (t == atomic_load_explicit(&q->head, memory_order_acquire))
        return DBW_E_AGAIN;
    memcpy(out, q->slots + t * q->elem_size, q->elem_size);
    atomic_store_explicit(&q->tail, t + 1 == q->capacity + 1 ? 0 : t + 1, memory_order_release);
    return DBW_OK;
}

size_t dbw_mbox_fifo_count(const struct dbw_mbox_fifo *q)
{
    if (!q || !q->slots)
        return 0;
    struct dbw_mbox_fifo *m = (struct dbw_mbox_fifo *)q;
    size_t h = atomic_load_explicit(&m->head, memory_order_acquire);
    size_t t = atomic_load_explicit(&m->tail, memory_order_acquire);
    return h >= t ? h - t : h + q->capacity + 1 - t;
}
