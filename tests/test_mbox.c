/* test_mbox.c: seqlock latest-value mailbox and SPSC FIFO. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>

#include <cmocka.h>

#include "dbw_test_assert.h"
#include <pthread.h>
#include <stdatomic.h>
#include <stdbool.h>

#include "common/dbw_mbox.h"

/* payload of 61 bytes: 7 full words + a 5-byte tail, every byte derived from n */
struct payload {
    uint64_t n[7];
    unsigned char tail[5];
};

static void fill(struct payload *p, uint64_t n)
{
    for (int i = 0; i < 7; i++)
        p->n[i] = n * 0x9E3779B97F4A7C15ull + (uint64_t)i;
    for (int i = 0; i < 5; i++)
        p->tail[i] = (unsigned char)(n + (uint64_t)i);
}

/* the n the payload was made from, or UINT64_MAX when it is torn */
static uint64_t decode(const struct payload *p)
{
    struct payload ref;
    uint64_t n = (p->n[0]) * 0xF1DE83E19937733Dull; /* inverse of the odd multiplier mod 2^64 */
    fill(&ref, n);
    return memcmp(&ref, p, 61) == 0 ? n : UINT64_MAX;
}

static void latest_roundtrip_and_empty(void **state)
{
    (void)state;
    struct dbw_mbox_latest mb;
    struct dbw_error e;
    assert_status_err(dbw_mbox_latest_init(&mb, 0, &e), DBW_E_INVALID_ARG, &e);
    assert_status_err(dbw_mbox_latest_init(&mb, 61, &e), DBW_OK, &e);
    struct payload in, out;
    dbw_time_ns st = -1;
    uint32_t ver = 99;
    assert_status(dbw_mbox_latest_read(&mb, &out, &st, &ver), DBW_E_AGAIN);
    fill(&in, 42);
    assert_int_equal(decode(&in), 42);
    assert_status(dbw_mbox_latest_write(&mb, &in, 1234), DBW_OK);
    memset(&out, 0, sizeof out);
    assert_status(dbw_mbox_latest_read(&mb, &out, &st, &ver), DBW_OK);
    assert_int_equal(decode(&out), 42);
    assert_int_equal(st, 1234);
    assert_int_equal(ver, 1);
    fill(&in, 43);
    assert_status(dbw_mbox_latest_write(&mb, &in, 1300), DBW_OK);
    assert_status(dbw_mbox_latest_read(&mb, &out, &st, &ver), DBW_OK);
    assert_int_equal(decode(&out), 43);
    assert_int_equal(ver, 2);
    /* a write while another is in progress (odd sequence) is refused */
    atomic_fetch_add(&mb.seq, 1);
    assert_status(dbw_mbox_latest_write(&mb, &in, 1), DBW_E_INTERNAL);
    /* and readers give up after the bounded retries instead of spinning */
    assert_status(dbw_mbox_latest_read(&mb, &out, &st, &ver), DBW_E_AGAIN);
    atomic_fetch_add(&mb.seq, 1);
    assert_status(dbw_mbox_latest_read(&mb, &out, &st, &ver), DBW_OK);
    dbw_mbox_latest_destroy(&mb);
}

#define WRITES 300000u

struct race {
    struct dbw_mbox_latest mb;
    atomic_bool done;
};

static void *writer_main(void *arg)
{
    struct race *r = arg;
    struct payload p;
    uint32_t lcg = 12345;
    for (uint64_t n = 1; n <= WRITES; n++) {
        fill(&p, n);
        if (dbw_mbox_latest_write(&r->mb, &p, (dbw_time_ns)n) != DBW_OK)
            break;
        /* a short random pause: some reads overlap a write, some do not */
        lcg = lcg * 1103515245u + 12345u;
        for (volatile uint32_t spin = 0; spin < (lcg >> 24); spin++) {
        }
    }
    atomic_store(&r->done, true);
    return NULL;
}

static void seqlock_never_returns_a_torn_value(void **state)
{
    (void)state;
    struct race r;
    assert_status(dbw_mbox_latest_init(&r.mb, 61, NULL), DBW_OK);
    atomic_init(&r.done, false);
    pthread_t w;
    assert_int_equal(pthread_create(&w, NULL, writer_main, &r), 0);
    uint64_t ok = 0, again = 0, torn = 0, backwards = 0, last = 0, reads = 0;
    while (reads < 5u * WRITES) {
        bool finished = atomic_load(&r.done);
        struct payload out;
        dbw_time_ns st;
        dbw_status_t s = dbw_mbox_latest_read(&r.mb, &out, &st, NULL);
        reads++;
        if (s == DBW_OK) {
            uint64_t n = decode(&out);
            if (n == UINT64_MAX || (dbw_time_ns)n != st)
                torn++;
            else if (n < last)
                backwards++;
            else
                last = n;
            ok++;
        } else {
            again++;
        }
        if (finished)
            break;
    }
    pthread_join(w, NULL);
    print_message("# seqlock: %llu reads ok, %llu busy/empty, %llu torn, last value %llu of %u\n",
                  (unsigned long long)ok, (unsigned long long)again, (unsigned long long)torn,
                  (unsigned long long)last, WRITES);
    assert_int_equal(torn, 0);
    assert_int_equal(backwards, 0);
    assert_true(ok > 1000); /* many complete reads were checked */
    /* after the writer finished, the last value is what a reader gets */
    struct payload out;
    assert_status(dbw_mbox_latest_read(&r.mb, &out, NULL, NULL), DBW_OK);
    assert_int_equal(decode(&out), WRITES);
    dbw_mbox_latest_destroy(&r.mb);
}

static void fifo_full_returns_error_and_keeps_order(void **state)
{
    (void)state;
    struct dbw_mbox_fifo q;
    struct dbw_error e;
    assert_status_err(dbw_mbox_fifo_init(&q, 0, 4, &e), DBW_E_INVALID_ARG, &e);
    assert_status_err(dbw_mbox_fifo_init(&q, sizeof(uint32_t), 0, &e), DBW_E_INVALID_ARG, &e);
    assert_status_err(dbw_mbox_fifo_init(&q, sizeof(uint32_t), 4, &e), DBW_OK, &e);
    uint32_t v, out;
    assert_status(dbw_mbox_fifo_pop(&q, &out), DBW_E_AGAIN);
    for (uint32_t round = 0; round < 3; round++) { /* wraps around the ring */
        for (v = 0; v < 4; v++)
            assert_status(dbw_mbox_fifo_push(&q, &(uint32_t){round * 10 + v}), DBW_OK);
        assert_int_equal(dbw_mbox_fifo_count(&q), 4);
        v = 99;
        assert_status(dbw_mbox_fifo_push(&q, &v), DBW_E_NOBUFS);
        assert_int_equal(dbw_mbox_fifo_count(&q), 4);
        for (v = 0; v < 4; v++) {
            assert_status(dbw_mbox_fifo_pop(&q, &out), DBW_OK);
            assert_int_equal(out, round * 10 + v);
        }
        assert_status(dbw_mbox_fifo_pop(&q, &out), DBW_E_AGAIN);
    }
    assert_int_equal(atomic_load(&q.rejected_full), 3);
    dbw_mbox_fifo_destroy(&q);
}

#define ITEMS 200000u

static void *producer_main(void *arg)
{
    struct dbw_mbox_fifo *q = arg;
    uint64_t full = 0;
    for (uint32_t i = 0; i < ITEMS;) {
        if (dbw_mbox_fifo_push(q, &i) == DBW_OK)
            i++;
        else
            full++;
    }
    return (void *)(uintptr_t)full;
}

static void fifo_spsc_concurrent_in_order(void **state)
{
    (void)state;
    struct dbw_mbox_fifo q;
    assert_status(dbw_mbox_fifo_init(&q, sizeof(uint32_t), 16, NULL), DBW_OK);
    pthread_t p;
    assert_int_equal(pthread_create(&p, NULL, producer_main, &q), 0);
    uint32_t expect = 0, out, bad = 0;
    while (expect < ITEMS) {
        if (dbw_mbox_fifo_pop(&q, &out) == DBW_OK) {
            if (out != expect)
                bad++;
            expect++;
        }
    }
    void *full;
    pthread_join(p, &full);
    print_message("# fifo: %u items in order, producer saw full %llu times\n", expect,
                  (unsigned long long)(uintptr_t)full);
    assert_int_equal(bad, 0);
    assert_status(dbw_mbox_fifo_pop(&q, &out), DBW_E_AGAIN);
    assert_int_equal(atomic_load(&q.rejected_full), (uint64_t)(uintptr_t)full);
    dbw_mbox_fifo_destroy(&q);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(latest_roundtrip_and_empty),
        cmocka_unit_test(seqlock_never_returns_a_torn_value),
        cmocka_unit_test(fifo_full_returns_error_and_keeps_order),
        cmocka_unit_test(fifo_spsc_concurrent_in_order),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
