/* test_sched_runtime.c: periodic releases, the background server, PP mutex
 * ceilings, lock faults, statistics and the hard-miss policy.
 *
 * Timing on the test machine is noisy: no absolute time is asserted. Release
 * counts are checked against the periods elapsed on the test's own clock with
 * a stated slack (RELEASE_SLACK), every release is accounted for exactly (run
 * or counted as skipped), and properties that hold by construction (a job
 * never starts before its release, releases lie on the t0 + offset + k*period
 * grid) are checked exactly. Tests that need RT
 * scheduling report a cmocka skip when it is not permitted. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>

#include <cmocka.h>

#include "ctl_alloc_count.h"
#include "dbw_test_assert.h"
#include <pthread.h>
#include <sched.h>
#include <stdatomic.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "dbw_task_table.h"
#include "sched/dbw_sched.h"
#include "sched/dbw_sched_pp.h"

#define MS (1000000LL)

/* a small table: two periodic tasks, one sporadic, two aperiodic jobs */
enum { T_FAST, T_SLOW, T_SPOR, T_JOB, T_STOPJOB, T_N };
enum { R_A, R_B, R_N };
static const struct dbw_res_desc test_res[R_N] = {
    {.name = "ra", .description = "used by fast, slow, job", .ceiling = 30},
    {.name = "rb", .description = "used by slow only", .ceiling = 20},
};
static const struct dbw_task_desc test_tasks[T_N] = {
    [T_FAST] = {.name = "fast",
                .kind = DBW_TASK_PERIODIC,
                .period_ns = 5 * MS,
                .offset_ns = 1 * MS,
                .deadline_ns = 5 * MS,
                .priority = 30,
                .budget_ns = 1 * MS,
                .hard = true,
                .n_uses = 1,
                .uses = {{R_A, 200000}}},
    [T_SLOW] = {.name = "slow",
                .kind = DBW_TASK_PERIODIC,
                .period_ns = 20 * MS,
                .offset_ns = 0,
                .deadline_ns = 20 * MS,
                .priority = 20,
                .budget_ns = 2 * MS,
                .hard = false,
                .n_uses = 2,
                .uses = {{R_A, 200000}, {R_B, 200000}}},
    [T_SPOR] = {.name = "spor",
                .kind = DBW_TASK_SPORADIC,
                .period_ns = 10 * MS,
                .deadline_ns = 10 * MS,
                .priority = 40,
                .budget_ns = 1 * MS,
                .hard = true},
    [T_JOB] = {.name = "job",
               .kind = DBW_TASK_APERIODIC,
               .deadline_ns = 500 * MS,
               .priority = 1,
               .budget_ns = 50 * MS,
               .n_uses = 1,
               .uses = {{R_A, 200000}}},
    [T_STOPJOB] = {.name = "stopjob",
                   .kind = DBW_TASK_APERIODIC,
                   .deadline_ns = 500 * MS,
                   .priority = 1,
                   .budget_ns = 1 * MS,
                   .stopped_only = true},
};
static const struct dbw_task_table test_table = {
    .tasks = test_tasks,
    .n_tasks = T_N,
    .resources = test_res,
    .n_resources = R_N,
    .server_priority = 1,
    .utilisation_ppm = 0,
};

#define MAXREC 512
struct rec {
    atomic_uint n;
    int64_t release[MAXREC], start[MAXREC], end[MAXREC];
    int policy[MAXREC];
};

struct ctx {
    struct dbw_sched *s;
    struct rec fast, slow;
    /* PP observations */
    atomic_int base_prio, held_prio, after_prio, pthread_prio_held, job_held_prio;
    atomic_int lock_st, relock_st, undeclared_st, above_st;
    atomic_bool do_pp, do_errors, errors_done, pp_done;
    /* aperiodic */
    atomic_int job_runs, stopjob_runs;
    atomic_long job_lock_allocs; /* heap allocations of the first job's lock and unlock */
    atomic_bool job_hold;        /* job spins while set */
    atomic_bool job_busy;        /* job burns CPU for job_busy_ns */
    int64_t job_busy_ns;
    _Atomic int64_t job_start, job_end;
    atomic_int faults;
    atomic_int lock_faults; /* faults of kind LOCK (timing faults excluded) */
    struct dbw_sched_fault last_fault;
};

static int kernel_prio(void)
{
    struct sched_param sp;
    return sched_getparam(0, &sp) == 0 ? sp.sched_priority : -1;
}

static void note(struct rec *r, const struct dbw_sched_activation *a)
{
    unsigned i = atomic_load(&r->n);
    if (i < MAXREC) {
        r->release[i] = a->release_ns;
        r->start[i] = a->start_ns;
        r->end[i] = dbw_sched_now();
        r->policy[i] = sched_getscheduler(0);
    }
    atomic_store(&r->n, i + 1);
}

static void fast_body(void *p, const struct dbw_sched_activation *a)
{
    struct ctx *c = p;
    note(&c->fast, a);
    if (atomic_load(&c->do_errors) && !atomic_load(&c->errors_done)) {
        struct dbw_error e;
        /* rb is not declared by fast */
        atomic_store(&c->undeclared_st, dbw_sched_lock(c->s, R_B, &e));
        /* relock by the holder */
        if (dbw_sched_lock(c->s, R_A, &e) == DBW_OK) {
            atomic_store(&c->relock_st, dbw_sched_lock(c->s, R_A, &e));
            dbw_sched_unlock(c->s, R_A, &e);
        }
        /* a caller above the ceiling (30): glibc refuses with EINVAL in RT mode */
        if (dbw_sched_is_rt(c->s)) {
            struct sched_param sp = {.sched_priority = 35};
            pthread_setschedparam(pthread_self(), SCHED_FIFO, &sp);
            dbw_status_t st = dbw_sched_lock(c->s, R_A, &e);
            if (st == DBW_OK)
                dbw_sched_unlock(c->s, R_A, &e);
            atomic_store(&c->above_st, st);
            sp.sched_priority = 30;
            pthread_setschedparam(pthread_self(), SCHED_FIFO, &sp);
        }
        atomic_store(&c->errors_done, true);
    }
}

static void slow_body(void *p, const struct dbw_sched_activation *a)
{
    struct ctx *c = p;
    note(&c->slow, a);
    if (atomic_load(&c->do_pp) && !atomic_load(&c->pp_done)) {
        struct dbw_error e;
        atomic_store(&c->base_prio, kernel_prio());
        dbw_status_t st = dbw_sched_lock(c->s, R_A, &e);
        atomic_store(&c->lock_st, st);
        if (st == DBW_OK) {
            atomic_store(&c->held_prio, kernel_prio());
            struct sched_param sp;
            int pol;
            pthread_getschedparam(pthread_self(), &pol, &sp);
            atomic_store(&c->pthread_prio_held, sp.sched_priority);
            dbw_sched_unlock(c->s, R_A, &e);
        }
        atomic_store(&c->after_prio, kernel_prio());
        atomic_store(&c->pp_done, true);
    }
}

static void job_body(void *p, const struct dbw_sched_activation *a)
{
    struct ctx *c = p;
    (void)a;
    struct dbw_error e;
    size_t a0 = ctl_alloc_count();
    if (dbw_sched_lock(c->s, R_A, &e) == DBW_OK) {
        int prio = kernel_prio();
        dbw_sched_unlock(c->s, R_A, &e);
        atomic_store(&c->job_held_prio, prio);
    }
    if (atomic_load(&c->job_runs) == 0)
        atomic_store(&c->job_lock_allocs, (long)(ctl_alloc_count() - a0));
    c->job_start = dbw_sched_now();
    while (atomic_load(&c->job_hold)) {
        struct timespec ts = {0, 200000};
        nanosleep(&ts, NULL);
    }
    if (atomic_load(&c->job_busy)) {
        int64_t t0 = dbw_sched_now();
        volatile uint64_t x = 0;
        while (dbw_sched_now() - t0 < c->job_busy_ns)
            x = x + 1;
    }
    c->job_end = dbw_sched_now();
    atomic_fetch_add(&c->job_runs, 1);
}

static void stopjob_body(void *p, const struct dbw_sched_activation *a)
{
    struct ctx *c = p;
    (void)a;
    atomic_fetch_add(&c->stopjob_runs, 1);
}

static void on_fault(void *p, const struct dbw_sched_fault *f)
{
    struct ctx *c = p;
    c->last_fault = *f;
    atomic_fetch_add(&c->faults, 1);
    if (f->kind == DBW_SCHED_FAULT_LOCK)
        atomic_fetch_add(&c->lock_faults, 1);
}

static struct ctx C;

static void sleep_ms(int ms)
{
    struct timespec ts = {ms / 1000, (long)(ms % 1000) * 1000000L};
    while (nanosleep(&ts, &ts) != 0) {
    }
}

/* Under a sanitizer with its own allocator runtime (ASan, TSan, MSan, LSan:
 * ctl_alloc_count.h's CTL_ALLOC_COUNT_HOOK) every test runs the scheduler
 * degraded (SCHED_OTHER) and the real-time-only checks skip: those runtimes
 * guard their allocator with spin locks that are not priority-safe, and two
 * SCHED_FIFO threads on one CPU can livelock in them. Measured: the ASan+UBSan
 * build of this test took 845 s once instead of about 1 s, its FIFO 30 task
 * thread spinning at exit (AsanThread::Destroy, Quarantine::Drain,
 * StaticSpinMutex::LockSlow with sched_yield) on a lock held by the preempted
 * FIFO 1 server thread on the same CPU. The plain build tests the RT paths. */
#ifdef CTL_ALLOC_COUNT_HOOK
#define TEST_RT DBW_SCHED_RT_OFF
#define TEST_RT_WHY "a sanitizer runtime's allocator locks are not priority-safe: RT off"
#else
#define TEST_RT DBW_SCHED_RT_AUTO
#endif

/* Create and start the test table with every body bound. */
static struct dbw_sched *start_test(enum dbw_sched_rt rt, unsigned hard_limit)
{
    memset(&C, 0, sizeof C);
    struct dbw_sched_config cfg;
    dbw_sched_config_default(&cfg);
    cfg.table = &test_table;
    cfg.rt = rt;
    cfg.hard_miss_limit = hard_limit;
    cfg.on_fault = on_fault;
    cfg.fault_ctx = &C;
    struct dbw_error e = {0};
    struct dbw_sched *s = NULL;
    assert_status_err(dbw_sched_create(&s, &cfg, &e), DBW_OK, &e);
    C.s = s;
    assert_status_err(dbw_sched_bind(s, T_FAST, fast_body, &C, &e), DBW_OK, &e);
    assert_status_err(dbw_sched_bind(s, T_SLOW, slow_body, &C, &e), DBW_OK, &e);
    assert_status_err(dbw_sched_bind(s, T_JOB, job_body, &C, &e), DBW_OK, &e);
    assert_status_err(dbw_sched_bind(s, T_STOPJOB, stopjob_body, &C, &e), DBW_OK, &e);
    assert_status_err(dbw_sched_bind(s, T_SPOR, fast_body, &C, &e), DBW_E_INVALID_ARG, &e);
    dbw_status_t st = dbw_sched_start(s, &e);
    if (st != DBW_OK)
        fail_msg("start: %s", e.msg);
    if (dbw_sched_is_rt(s))
        print_message("# RT mode, CPU %d\n", dbw_sched_cpu(s));
    else
        print_message("# %s\n", dbw_sched_degraded_reason(s));
    return s;
}

/* Releases of r: at most those due before t_after (when stop returned); in
 * RT mode at least half of those due before t_before (when stop was called);
 * in degraded mode (SCHED_OTHER, no guarantee) at least one. */
/* The releases of a periodic task between start and stop, from the test's
 * own clock (CLOCK_MONOTONIC read before and after dbw_sched_stop), without
 * asserting any absolute time:
 *  - the first job is release 0 (t0 + offset), every job lies on the grid
 *    t0 + offset + k * period, in increasing k, and never starts early;
 *  - none is lost silently: every release from the first to the last job's
 *    is either run or counted as skipped (jobs + skipped == k_last + 1),
 *    and every skipped one is a deadline miss;
 *  - the releases accounted for (run or skipped) reach the ones due when the
 *    test asked to stop, within a slack of RELEASE_SLACK periods in RT mode
 *    (the release a thread is waking for when stop is requested, plus one
 *    of wake-up latency) and RELEASE_SLACK plus 100 ms of periods in
 *    degraded mode (SCHED_OTHER threads on a loaded machine wake late);
 *  - never more releases than were due when stop returned. */
#define RELEASE_SLACK 2
static void check_releases(struct dbw_sched *s, const struct rec *r, const struct dbw_task_desc *d,
                           int64_t t_before, int64_t t_after)
{
    unsigned n = atomic_load(&r->n);
    int64_t t0 = dbw_sched_t0(s);
    int64_t due_lo = (t_before - t0 - d->offset_ns) / d->period_ns + 1;
    int64_t due_hi = (t_after - t0 - d->offset_ns) / d->period_ns + 1;
    struct dbw_task_stats_summary sum;
    assert_status(dbw_sched_stats_read(s, (unsigned)(d - test_tasks), &sum, NULL), DBW_OK);
    assert_true(n >= 1);
    assert_true(n <= MAXREC);
    int64_t k_last = (r->release[n - 1] - t0 - d->offset_ns) / d->period_ns;
    int64_t accounted = (int64_t)n + (int64_t)sum.skipped;
    int64_t slack = RELEASE_SLACK + (dbw_sched_is_rt(s) ? 0 : 100 * MS / d->period_ns);
    print_message(
        "# %s: %u run + %llu skipped = %lld releases accounted, last k %lld; %lld due when "
        "stopping, %lld when stopped (slack %lld, %s)\n",
        d->name, n, (unsigned long long)sum.skipped, (long long)accounted, (long long)k_last,
        (long long)due_lo, (long long)due_hi, (long long)slack,
        dbw_sched_is_rt(s) ? "RT" : "degraded");
    assert_int_equal(r->release[0], t0 + d->offset_ns); /* release 0 is the first job */
    assert_int_equal(accounted, k_last + 1);            /* none lost silently */
    assert_true(sum.misses >= sum.skipped);             /* a skipped release is a miss */
    assert_true(accounted >= due_lo - slack);
    assert_true(accounted <= due_hi);
    for (unsigned i = 0; i < n && i < MAXREC; i++) {
        int64_t k = (r->release[i] - t0 - d->offset_ns) / d->period_ns;
        assert_int_equal(r->release[i], t0 + d->offset_ns + k * d->period_ns); /* on the grid */
        assert_true(r->start[i] >= r->release[i]);                             /* never early */
        if (i > 0)
            assert_true(r->release[i] > r->release[i - 1]);
    }
    assert_int_equal(sum.jobs, n);
    assert_true(sum.resp_max_ns >= sum.resp_p99_ns && sum.resp_p99_ns >= sum.resp_p50_ns);
    assert_true(sum.resp_p50_ns > 0);
    /* the response histogram (read after stop) holds every job, its max the summary's */
    struct dbw_hist h;
    assert_status(dbw_sched_resp_hist(s, (unsigned)(d - test_tasks), &h, NULL), DBW_OK);
    assert_int_equal(h.count, n);
    uint64_t in_bins = 0;
    for (unsigned b = 0; b < DBW_HIST_BINS; b++)
        in_bins += h.bins[b];
    assert_int_equal(in_bins, n);
    assert_int_equal(h.max_ns, sum.resp_max_ns);
}

static void periodic_threads_release_on_schedule(void **state)
{
    (void)state;
    struct dbw_sched *s = start_test(TEST_RT, 3);
    sleep_ms(210);
    struct dbw_hist h; /* the writers run: no copy of a histogram being written */
    assert_status(dbw_sched_resp_hist(s, T_FAST, &h, NULL), DBW_E_STATE);
    int64_t t_before = dbw_sched_now();
    dbw_sched_stop(s);
    int64_t t_after = dbw_sched_now();
    check_releases(s, &C.fast, &test_tasks[T_FAST], t_before, t_after);
    check_releases(s, &C.slow, &test_tasks[T_SLOW], t_before, t_after);
    int want = dbw_sched_is_rt(s) ? SCHED_FIFO : SCHED_OTHER;
    assert_int_equal(C.fast.policy[0], want);
    assert_int_equal(C.slow.policy[0], want);
    dbw_sched_destroy(s);
}

static void degraded_mode_says_so_and_keeps_releasing(void **state)
{
    (void)state;
    struct dbw_sched *s = start_test(DBW_SCHED_RT_OFF, 3);
    assert_false(dbw_sched_is_rt(s));
    const char *why = dbw_sched_degraded_reason(s);
    assert_non_null(strstr(why, "degraded: "));
    assert_non_null(strstr(why, "RT disabled by configuration"));
    assert_null(strchr(why, '\n')); /* one line */
    /* PRIO_NONE mutexes: a tagged thread locks without ceiling boosts */
    atomic_store(&C.do_pp, true);
    sleep_ms(120);
    for (int i = 0; i < 200 && !atomic_load(&C.pp_done); i++)
        sleep_ms(10);
    int64_t t_before = dbw_sched_now();
    dbw_sched_stop(s);
    int64_t t_after = dbw_sched_now();
    check_releases(s, &C.fast, &test_tasks[T_FAST], t_before, t_after);
    assert_true(atomic_load(&C.pp_done));
    assert_status(atomic_load(&C.lock_st), DBW_OK);
    assert_int_equal(atomic_load(&C.held_prio), 0);
    assert_int_equal(C.fast.policy[0], SCHED_OTHER);
    dbw_sched_destroy(s);
}

static void pp_mutex_holder_runs_at_its_ceiling(void **state)
{
    (void)state;
    struct dbw_sched *s = start_test(TEST_RT, 3);
    if (!dbw_sched_is_rt(s)) {
        print_message("# SKIP: %s\n", dbw_sched_degraded_reason(s));
        dbw_sched_destroy(s);
        skip();
    }
    atomic_store(&C.do_pp, true);
    atomic_store(&C.job_hold, false);
    struct dbw_error e;
    assert_status_err(dbw_sched_post(s, T_JOB, &e), DBW_OK, &e);
    for (int i = 0; i < 400 && (!atomic_load(&C.pp_done) || atomic_load(&C.job_runs) == 0); i++)
        sleep_ms(5);
    dbw_sched_stop(s);
    assert_true(atomic_load(&C.pp_done));
    assert_status(atomic_load(&C.lock_st), DBW_OK);
    print_message(
        "# slow: base %d, holding ra %d (pthread_getschedparam %d), after %d; job holding %d\n",
        atomic_load(&C.base_prio), atomic_load(&C.held_prio), atomic_load(&C.pthread_prio_held),
        atomic_load(&C.after_prio), atomic_load(&C.job_held_prio));
    assert_int_equal(atomic_load(&C.base_prio), test_tasks[T_SLOW].priority);
    assert_int_equal(atomic_load(&C.held_prio), test_res[R_A].ceiling);
    assert_int_equal(atomic_load(&C.after_prio), test_tasks[T_SLOW].priority);
    /* the server's job (priority 1) also runs at the ceiling inside */
    assert_int_equal(atomic_load(&C.job_runs), 1);
    assert_int_equal(atomic_load(&C.job_held_prio), test_res[R_A].ceiling);
    /* the server thread's first ceiling lock allocates nothing: glibc's
     * priority-protection record was made at the thread's start
     * (dbw_pp_thread_warm), not in the job */
    assert_int_equal(atomic_load(&C.job_lock_allocs), 0);
    assert_int_equal(C.slow.policy[0], SCHED_FIFO);
    /* no lock fault; deadline misses depend on the machine (a TCG VM misses) */
    assert_int_equal(atomic_load(&C.lock_faults), 0);
    dbw_sched_destroy(s);
}

static void lock_errors_are_reported(void **state)
{
    (void)state;
    struct dbw_sched *s = start_test(TEST_RT, 3);
    struct dbw_error e = {0};
    /* from this (untagged) thread: refused, counted, latched */
    assert_status_err(dbw_sched_lock(s, R_A, &e), DBW_E_PERM, &e);
    assert_non_null(strstr(e.msg, "not a scheduler thread"));
    print_message("# %s\n", e.msg);
    atomic_store(&C.do_errors, true);
    for (int i = 0; i < 400 && !atomic_load(&C.errors_done); i++)
        sleep_ms(5);
    assert_true(atomic_load(&C.errors_done));
    assert_status(atomic_load(&C.undeclared_st), DBW_E_PERM);
    assert_status(atomic_load(&C.relock_st), DBW_E_STATE);
    unsigned expect_faults = 2;
    if (dbw_sched_is_rt(s)) {
        assert_status(atomic_load(&C.above_st), DBW_E_INVALID_ARG);
        expect_faults = 3;
    }
    dbw_sched_stop(s); /* fast has published the job that saw the errors */
    struct dbw_task_stats_summary sum;
    assert_status(dbw_sched_stats_read(s, T_FAST, &sum, NULL), DBW_OK);
    assert_int_equal(sum.lock_faults, expect_faults);
    /* the untagged caller has no task: its fault is latched but its callback is
     * not called (no tag); every task lock fault called on_fault (other faults,
     * deadline misses of a slowed run such as a TSan build's, are not these) */
    if (atomic_load(&C.faults) != atomic_load(&C.lock_faults))
        print_message("# %d faults besides the lock faults, the last: %s\n",
                      atomic_load(&C.faults) - atomic_load(&C.lock_faults), C.last_fault.msg);
    assert_int_equal(atomic_load(&C.lock_faults), (int)expect_faults);
    struct dbw_sched_fault f;
    assert_true(dbw_sched_fault(s, &f));
    assert_int_equal(f.kind, DBW_SCHED_FAULT_LOCK);
    assert_int_equal(f.task, T_FAST);
    print_message("# first fault: %s\n", f.msg);
    dbw_sched_destroy(s);
}

static void server_coalesces_gates_and_is_preempted(void **state)
{
    (void)state;
    struct dbw_sched *s = start_test(TEST_RT, 3);
    struct dbw_error e;
    atomic_store(&C.job_hold, true);
    assert_status_err(dbw_sched_post(s, T_JOB, &e), DBW_OK, &e);
    for (int i = 0; i < 200 && C.job_start == 0; i++)
        sleep_ms(1);
    /* running: a post queues one more instance; further posts coalesce */
    assert_status_err(dbw_sched_post(s, T_JOB, &e), DBW_OK, &e);
    assert_status_err(dbw_sched_post(s, T_JOB, &e), DBW_E_AGAIN, &e);
    assert_non_null(strstr(e.msg, "already pending"));
    /* stopped-only job */
    dbw_sched_set_stopped(s, false);
    assert_status_err(dbw_sched_post(s, T_STOPJOB, &e), DBW_E_STATE, &e);
    dbw_sched_set_stopped(s, true);
    assert_status_err(dbw_sched_post(s, T_STOPJOB, &e), DBW_OK, &e);
    assert_status_err(dbw_sched_post(s, T_FAST, &e), DBW_E_INVALID_ARG, &e);
    /* second run burns 40 ms of CPU: periodic tasks must run in between */
    C.job_busy_ns = 40 * MS;
    atomic_store(&C.job_busy, true);
    atomic_store(&C.job_hold, false);
    for (int i = 0; i < 400 && (atomic_load(&C.job_runs) < 2 || atomic_load(&C.stopjob_runs) < 1);
         i++)
        sleep_ms(2);
    dbw_sched_stop(s);
    assert_int_equal(atomic_load(&C.job_runs), 2);
    assert_int_equal(atomic_load(&C.stopjob_runs), 1);
    unsigned inside = 0, n = atomic_load(&C.fast.n);
    for (unsigned i = 0; i < n && i < MAXREC; i++)
        if (C.fast.start[i] > C.job_start && C.fast.end[i] < C.job_end)
            inside++;
    print_message("# fast ran %u times inside the last %lld ms job (%s)\n", inside,
                  (long long)((C.job_end - C.job_start) / MS),
                  dbw_sched_is_rt(s) ? "RT" : "degraded");
    if (dbw_sched_is_rt(s))
        assert_true(inside >= 2); /* preempted: 40 ms of job, fast every 5 ms */
    struct dbw_task_stats_summary sum;
    assert_status(dbw_sched_stats_read(s, T_JOB, &sum, NULL), DBW_OK);
    assert_int_equal(sum.jobs, 2);
    assert_status(dbw_sched_stats_read(s, T_STOPJOB, &sum, NULL), DBW_OK);
    assert_int_equal(sum.refused, 1);
    dbw_sched_destroy(s);
}

static void stats_percentiles_on_synthetic_samples(void **state)
{
    (void)state;
    static struct dbw_hist h;
    dbw_hist_reset(&h);
    assert_int_equal(dbw_hist_quantile(&h, 0.5), 0);
    /* small values have exact bins */
    for (int64_t v = 0; v < 16; v++) {
        assert_int_equal(dbw_hist_bin(v), (unsigned)v);
        assert_int_equal(dbw_hist_bin_upper((unsigned)v), v);
    }
    /* every value lies within its bin, bins are contiguous and 1/16 wide */
    for (int64_t v = 16; v < 5000000; v = v * 17 / 16 + 1) {
        unsigned b = dbw_hist_bin(v);
        assert_true(v <= dbw_hist_bin_upper(b));
        assert_true(b == 0 || v > dbw_hist_bin_upper(b - 1));
        assert_true(dbw_hist_bin_upper(b) - dbw_hist_bin_upper(b - 1) <= v / 16 + 1);
    }
    /* 1 .. 1000 us, shuffled order */
    for (int i = 0; i < 1000; i++)
        dbw_hist_add(&h, (int64_t)((i * 379) % 1000 + 1) * 1000);
    assert_int_equal(h.count, 1000);
    assert_int_equal(h.max_ns, 1000000);
    assert_int_equal(h.min_ns, 1000);
    int64_t p50 = dbw_hist_quantile(&h, 0.50), p99 = dbw_hist_quantile(&h, 0.99);
    print_message("# p50 %lld ns (true 500000), p99 %lld ns (true 990000)\n", (long long)p50,
                  (long long)p99);
    assert_true(p50 >= 500000 && p50 <= 500000 + 500000 / 16);
    assert_true(p99 >= 990000 && p99 <= 990000 + 990000 / 16);
    assert_int_equal(dbw_hist_quantile(&h, 1.0), 1000000);
    /* the summary of a task's statistics carries them */
    static struct dbw_task_stats st;
    dbw_task_stats_reset(&st);
    for (int i = 1; i <= 100; i++)
        dbw_task_stats_record(&st, &test_tasks[T_SLOW], 0, i * 10000, i * 20000, i * 1000,
                              1000000000 + i * 50000000LL);
    struct dbw_task_stats_summary sum;
    dbw_task_stats_summarise(&st, &test_tasks[T_SLOW], 7, &sum);
    assert_int_equal(sum.jobs, 100);
    assert_int_equal(sum.exec_max_ns, 1000000);
    assert_true(sum.exec_p50_ns >= 500000 && sum.exec_p50_ns <= 500000 * 17 / 16);
    assert_true(sum.resp_p99_ns >= 1980000 && sum.resp_p99_ns <= 2000000);
    assert_int_equal(sum.overruns, 0); /* budget 2 ms */
    assert_int_equal(sum.misses, 0);   /* deadline 20 ms */
    assert_int_equal(sum.last_end_ns, 7);
    /* release latency (start - release) and the release of the worst response */
    assert_int_equal(sum.rel_max_ns, 100000);
    assert_true(sum.rel_p50_ns >= 50000 && sum.rel_p50_ns <= 50000 * 17 / 16);
    assert_int_equal(sum.resp_max_release_ns, 1000000000 + 100 * 50000000LL);
    /* a later, shorter response keeps the worst one's release */
    dbw_task_stats_record(&st, &test_tasks[T_SLOW], 0, 10000, 20000, 0, 99);
    dbw_task_stats_summarise(&st, &test_tasks[T_SLOW], 7, &sum);
    assert_int_equal(sum.resp_max_release_ns, 1000000000 + 100 * 50000000LL);
}

static void hard_miss_policy_trips_after_n_consecutive_misses(void **state)
{
    (void)state;
    memset(&C, 0, sizeof C);
    struct dbw_sched_config cfg;
    dbw_sched_config_default(&cfg);
    cfg.table = &test_table;
    cfg.hard_miss_limit = 3;
    cfg.on_fault = on_fault;
    cfg.fault_ctx = &C;
    struct dbw_sched *s = NULL;
    assert_status(dbw_sched_create(&s, &cfg, NULL), DBW_OK);
    const int64_t D = test_tasks[T_FAST].deadline_ns, B = test_tasks[T_FAST].budget_ns;
    int64_t r = 1000 * MS;
    /* injected: miss, miss, met (resets), then three misses trip once */
    unsigned f;
    f = dbw_sched_record_job(s, T_FAST, r, r, r + D + 1, B / 2);
    assert_int_equal(f, DBW_STATS_MISS);
    f = dbw_sched_record_job(s, T_FAST, r, r, r + D + 1, B + 1);
    assert_int_equal(f, DBW_STATS_MISS | DBW_STATS_OVERRUN);
    f = dbw_sched_record_job(s, T_FAST, r, r, r + D, B); /* exactly on time, exactly the budget */
    assert_int_equal(f, 0);
    assert_false(dbw_sched_fault(s, NULL));
    f = dbw_sched_record_job(s, T_FAST, r, r, r + 2 * D, 1);
    f |= dbw_sched_record_job(s, T_FAST, r, r, r + 2 * D, 1);
    assert_int_equal(f & DBW_STATS_HARD_TRIP, 0);
    assert_int_equal(atomic_load(&C.faults), 0);
    f = dbw_sched_record_job(s, T_FAST, r, r, r + 2 * D, 1);
    assert_true(f & DBW_STATS_HARD_TRIP);
    assert_int_equal(atomic_load(&C.faults), 1);
    assert_int_equal(C.last_fault.kind, DBW_SCHED_FAULT_HARD_MISS);
    assert_int_equal(C.last_fault.task, T_FAST);
    assert_int_equal(C.last_fault.consecutive, 3);
    /* the streak goes on: no second trip for the same streak */
    f = dbw_sched_record_job(s, T_FAST, r, r, r + 2 * D, 1);
    assert_int_equal(f & DBW_STATS_HARD_TRIP, 0);
    assert_int_equal(atomic_load(&C.faults), 1);
    struct dbw_sched_fault lf;
    assert_true(dbw_sched_fault(s, &lf));
    assert_int_equal(lf.kind, DBW_SCHED_FAULT_HARD_MISS);
    print_message("# %s\n", lf.msg);
    struct dbw_task_stats_summary sum;
    assert_status(dbw_sched_stats_read(s, T_FAST, &sum, NULL), DBW_OK);
    assert_int_equal(sum.jobs, 7);
    assert_int_equal(sum.misses, 6);
    assert_int_equal(sum.overruns, 1);
    assert_int_equal(sum.consecutive_misses, 4);
    assert_int_equal(sum.max_consecutive_misses, 4);
    assert_int_equal(sum.hard_trips, 1);
    /* a soft task never trips */
    for (int i = 0; i < 10; i++)
        f = dbw_sched_record_job(s, T_SLOW, r, r, r + 100 * MS, 1);
    assert_int_equal(f, DBW_STATS_MISS);
    assert_int_equal(atomic_load(&C.faults), 1);
    dbw_sched_destroy(s);
}

static void skipped_releases_count_as_misses(void **state)
{
    (void)state;
    static struct dbw_task_stats st;
    dbw_task_stats_reset(&st);
    unsigned f = dbw_task_stats_skip(&st, &test_tasks[T_FAST], 2, 1);
    assert_int_equal(f, DBW_STATS_MISS);
    f = dbw_task_stats_skip(&st, &test_tasks[T_FAST], 2, 3);
    assert_true(f & DBW_STATS_HARD_TRIP);
    assert_int_equal(st.skipped, 4);
    assert_int_equal(st.misses, 4);
    assert_int_equal(st.consecutive_misses, 4);
}

static void bad_tables_and_calls_are_refused(void **state)
{
    (void)state;
    struct dbw_res_desc res[R_N];
    memcpy(res, test_res, sizeof res);
    res[R_A].ceiling = 25; /* hand-written and wrong */
    struct dbw_task_table bad = test_table;
    bad.resources = res;
    struct dbw_sched_config cfg;
    dbw_sched_config_default(&cfg);
    cfg.table = &bad;
    struct dbw_sched *s = NULL;
    struct dbw_error e = {0};
    assert_status_err(dbw_sched_create(&s, &cfg, &e), DBW_E_INVALID_ARG, &e);
    assert_non_null(strstr(e.msg, "ra"));
    assert_null(s);
    /* a periodic task without a body: refused at start */
    cfg.table = &test_table;
    assert_status_err(dbw_sched_create(&s, &cfg, &e), DBW_OK, &e);
    assert_status_err(dbw_sched_start(s, &e), DBW_E_STATE, &e);
    assert_non_null(strstr(e.msg, "fast"));
    assert_status_err(dbw_sched_post(s, T_JOB, &e), DBW_E_STATE, &e);
    assert_status_err(dbw_sched_lock(s, R_A, &e), DBW_E_STATE, &e);
    dbw_sched_destroy(s);
}

static atomic_int noop_runs;
static void noop_body(void *p, const struct dbw_sched_activation *a)
{
    (void)p;
    (void)a;
    atomic_fetch_add(&noop_runs, 1);
}

struct adopt_result {
    struct dbw_sched *s;
    dbw_status_t adopt, lock;
    int policy, prio;
};

static void *adopted_main(void *p)
{
    struct adopt_result *r = p;
    struct dbw_error e;
    r->adopt = dbw_sched_adopt_thread(r->s, DBW_TASK_CANRX, &e);
    r->policy = sched_getscheduler(0);
    r->prio = kernel_prio();
    r->lock = dbw_sched_lock(r->s, DBW_RES_MODEL, &e); /* canrx declares no resource */
    int64_t t = dbw_sched_now();
    dbw_sched_record_job(r->s, DBW_TASK_CANRX, t, t, t + 1000, 1000);
    dbw_sched_release_thread();
    return NULL;
}

static void shipped_table_runs(void **state)
{
    (void)state;
    struct dbw_sched_config cfg;
    dbw_sched_config_default(&cfg);
    cfg.rt = TEST_RT;
    cfg.allow_unbound = true;
    struct dbw_sched *s = NULL;
    struct dbw_error e = {0};
    assert_status_err(dbw_sched_create(&s, &cfg, &e), DBW_OK, &e);
    unsigned periodic = 0;
    for (unsigned i = 0; i < DBW_TASK_COUNT; i++)
        if (dbw_task_table.tasks[i].kind == DBW_TASK_PERIODIC) {
            assert_status_err(dbw_sched_bind(s, i, noop_body, NULL, &e), DBW_OK, &e);
            periodic++;
        }
    assert_true(periodic >= 4);
    atomic_store(&noop_runs, 0);
    assert_status_err(dbw_sched_start(s, &e), DBW_OK, &e);
    print_message("# shipped table: %s\n",
                  dbw_sched_is_rt(s) ? "RT" : dbw_sched_degraded_reason(s));
    struct adopt_result ar = {.s = s};
    pthread_t th;
    assert_int_equal(pthread_create(&th, NULL, adopted_main, &ar), 0);
    pthread_join(th, NULL);
    assert_status(ar.adopt, DBW_OK);
    assert_status(ar.lock, DBW_E_PERM);
    if (dbw_sched_is_rt(s)) {
        assert_int_equal(ar.policy, SCHED_FIFO);
        assert_int_equal(ar.prio, dbw_task_table.tasks[DBW_TASK_CANRX].priority);
    }
    sleep_ms(150);
    for (int k = 0; k < 200;
         k++) { /* every periodic task ran at least once (loaded machines: wait) */
        unsigned ran = 0;
        for (unsigned i = 0; i < DBW_TASK_COUNT; i++) {
            struct dbw_task_stats_summary sum;
            if (dbw_task_table.tasks[i].kind == DBW_TASK_PERIODIC &&
                dbw_sched_stats_read(s, i, &sum, NULL) == DBW_OK)
                ran++;
        }
        if (ran == periodic)
            break;
        sleep_ms(10);
    }
    dbw_sched_stop(s);
    assert_true(atomic_load(&noop_runs) >= (int)periodic);
    for (unsigned i = 0; i < DBW_TASK_COUNT; i++) {
        struct dbw_task_stats_summary sum;
        if (dbw_task_table.tasks[i].kind != DBW_TASK_PERIODIC)
            continue;
        assert_status_err(dbw_sched_stats_read(s, i, &sum, &e), DBW_OK, &e);
        print_message(
            "# %-10s jobs %3llu  exec p50 %6lld ns max %7lld ns  resp p99 %7lld ns  misses %llu\n",
            dbw_task_table.tasks[i].name, (unsigned long long)sum.jobs, (long long)sum.exec_p50_ns,
            (long long)sum.exec_max_ns, (long long)sum.resp_p99_ns, (unsigned long long)sum.misses);
        assert_true(sum.jobs >= 1);
    }
    dbw_sched_destroy(s);
}

/* For every shipped resource, its lowest-priority periodic user (and J2 on
 * the model memory, from the server) locks it: the holder runs at the
 * resource's ceiling (kernel view, sched_getparam), and returns to its own
 * priority after unlocking. */
struct holder {
    struct dbw_sched *s;
    int task;
    unsigned n;
    int res[DBW_SCHED_MAX_RES];
    atomic_int held[DBW_SCHED_MAX_RES], after[DBW_SCHED_MAX_RES], st[DBW_SCHED_MAX_RES];
    atomic_int base;
    atomic_bool done;
};

static void holder_body(void *p, const struct dbw_sched_activation *a)
{
    struct holder *h = p;
    (void)a;
    if (atomic_load(&h->done))
        return;
    struct dbw_error e;
    atomic_store(&h->base, kernel_prio());
    for (unsigned i = 0; i < h->n; i++) {
        dbw_status_t st = dbw_sched_lock(h->s, (unsigned)h->res[i], &e);
        if (st == DBW_OK) {
            atomic_store(&h->held[i], kernel_prio());
            st = dbw_sched_unlock(h->s, (unsigned)h->res[i], &e);
        }
        atomic_store(&h->after[i], kernel_prio());
        atomic_store(&h->st[i], st);
    }
    atomic_store(&h->done, true);
}

static void each_shipped_mutex_holder_runs_at_its_ceiling(void **state)
{
    (void)state;
    const struct dbw_task_table *t = &dbw_task_table;
    struct dbw_sched_config cfg;
    dbw_sched_config_default(&cfg);
    cfg.rt = TEST_RT;
    cfg.allow_unbound = true;
    struct dbw_sched *s = NULL;
    struct dbw_error e = {0};
    assert_status_err(dbw_sched_create(&s, &cfg, &e), DBW_OK, &e);
    static struct holder h[DBW_SCHED_MAX_TASKS];
    memset(h, 0, sizeof h);
    for (unsigned i = 0; i < t->n_tasks; i++) {
        h[i].s = s;
        h[i].task = (int)i;
    }
    /* each resource: its lowest-priority periodic user, and J2 on the model */
    for (unsigned r = 0; r < t->n_resources; r++) {
        int best = -1;
        for (unsigned i = 0; i < t->n_tasks; i++) {
            if (t->tasks[i].kind != DBW_TASK_PERIODIC)
                continue;
            for (unsigned u = 0; u < t->tasks[i].n_uses; u++)
                if (t->tasks[i].uses[u].res == r &&
                    (best < 0 || t->tasks[i].priority < t->tasks[best].priority))
                    best = (int)i;
        }
        assert_true(best >= 0);
        h[best].res[h[best].n++] = (int)r;
    }
    h[DBW_TASK_J2].res[h[DBW_TASK_J2].n++] = DBW_RES_MODEL;
    for (unsigned i = 0; i < t->n_tasks; i++) {
        if (h[i].n > 0)
            assert_status_err(dbw_sched_bind(s, i, holder_body, &h[i], &e), DBW_OK, &e);
        else if (t->tasks[i].kind == DBW_TASK_PERIODIC)
            assert_status_err(dbw_sched_bind(s, i, noop_body, NULL, &e), DBW_OK, &e);
    }
    assert_status_err(dbw_sched_start(s, &e), DBW_OK, &e);
    if (!dbw_sched_is_rt(s)) {
        print_message("# SKIP: %s\n", dbw_sched_degraded_reason(s));
        dbw_sched_destroy(s);
        skip();
    }
    assert_status_err(dbw_sched_post(s, DBW_TASK_J2, &e), DBW_OK, &e);
    for (int k = 0; k < 400; k++) {
        bool all = true;
        for (unsigned i = 0; i < t->n_tasks; i++)
            all = all && (h[i].n == 0 || atomic_load(&h[i].done));
        if (all)
            break;
        sleep_ms(5);
    }
    dbw_sched_stop(s);
    unsigned checked = 0;
    for (unsigned i = 0; i < t->n_tasks; i++) {
        const struct dbw_task_desc *d = &t->tasks[i];
        if (h[i].n == 0)
            continue;
        assert_true(atomic_load(&h[i].done));
        assert_int_equal(atomic_load(&h[i].base), d->priority);
        for (unsigned k = 0; k < h[i].n; k++) {
            int ceiling = t->resources[h[i].res[k]].ceiling;
            print_message("# %-5s holding %-8s: priority %d -> %d (ceiling %d) -> %d\n", d->name,
                          t->resources[h[i].res[k]].name, atomic_load(&h[i].base),
                          atomic_load(&h[i].held[k]), ceiling, atomic_load(&h[i].after[k]));
            assert_status(atomic_load(&h[i].st[k]), DBW_OK);
            assert_int_equal(atomic_load(&h[i].held[k]), ceiling);
            assert_int_equal(atomic_load(&h[i].after[k]), d->priority);
            checked++;
        }
    }
    assert_int_equal(checked, t->n_resources + 1);
    assert_false(dbw_sched_fault(s, NULL));
    dbw_sched_destroy(s);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(periodic_threads_release_on_schedule),
        cmocka_unit_test(degraded_mode_says_so_and_keeps_releasing),
        cmocka_unit_test(pp_mutex_holder_runs_at_its_ceiling),
        cmocka_unit_test(lock_errors_are_reported),
        cmocka_unit_test(server_coalesces_gates_and_is_preempted),
        cmocka_unit_test(stats_percentiles_on_synthetic_samples),
        cmocka_unit_test(hard_miss_policy_trips_after_n_consecutive_misses),
        cmocka_unit_test(skipped_releases_count_as_misses),
        cmocka_unit_test(bad_tables_and_calls_are_refused),
        cmocka_unit_test(shipped_table_runs),
        cmocka_unit_test(each_shipped_mutex_holder_runs_at_its_ceiling),
    };
#ifdef CTL_ALLOC_COUNT_HOOK
    printf("# %s (the RT-only checks skip here; the plain build runs them)\n", TEST_RT_WHY);
#endif
    /* DBW_TEST_FILTER="*ceiling*" runs a subset (tests/hil/test_sched.sh) */
    const char *filter = getenv("DBW_TEST_FILTER");
    if (filter && *filter)
        cmocka_set_test_filter(filter);
    return cmocka_run_group_tests(tests, NULL, NULL);
}
