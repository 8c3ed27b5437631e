/* dbw_sched.c: periodic SCHED_FIFO threads, the background server, degraded
 * mode, statistics publishing and the fault latch. */
#include "sched/dbw_sched.h"

#include <errno.h>
#include <pthread.h>
#include <sched.h>
#include <semaphore.h>
#include <stdatomic.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/mman.h>
#include <time.h>
#include <unistd.h>

#include "common/dbw_mbox.h"
#include "dbw_task_table.h"
#include "sched/dbw_sched_pp.h"

#define SERVER_SLOT DBW_SCHED_MAX_TASKS /* thread slot of the server */

struct thread_slot {
    struct dbw_sched *s;
    int task; /* table index, or -1 for the server */
    pthread_t th;
    bool created;
    void *map; /* stack mapping (guard page + stack) */
    size_t map_len;
};

struct task_rt {
    dbw_sched_body_fn fn;
    void *ctx;
    struct dbw_task_stats stats;    /* written by the task's thread only */
    struct dbw_mbox_latest summary; /* struct dbw_task_stats_summary */
    bool summary_ok;
    /* aperiodic job state: 0 idle, 1 being posted, 2 pending */
    _Atomic int job_state;
    _Atomic uint64_t job_seq;
    _Atomic int64_t job_post_ns;
    _Atomic uint64_t refused_posts; /* posts refused (state) from any thread */
};

struct dbw_sched {
    struct dbw_sched_config cfg;
    const struct dbw_task_table *t;
    struct task_rt task[DBW_SCHED_MAX_TASKS];
    struct dbw_pp_mutex res[DBW_SCHED_MAX_RES];
    struct thread_slot slot[DBW_SCHED_MAX_TASKS + 1];
    unsigned n_threads_wanted;

    bool started, started_once, rt, mem_locked, mutexes_ready;
    int cpu; /* pinned CPU or -1 */
    char reason[240];
    int64_t t0;

    /* start gate (start-up only: a mutex and condvar are fine here) */
    pthread_mutex_t gate_m;
    pthread_cond_t gate_c;
    unsigned ready_count;
    bool go, abort_start;

    _Atomic bool stop;
    _Atomic bool vehicle_stopped;
    _Atomic uint64_t post_seq;
    sem_t jobs_sem;
    bool sem_ready;

    _Atomic int fault_state; /* 0 none, 1 being written, 2 valid */
    struct dbw_sched_fault first_fault;
};

dbw_time_ns dbw_sched_now(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (int64_t)ts.tv_sec * DBW_NS_PER_S + ts.tv_nsec;
}

static int64_t thread_cpu_ns(void)
{
    struct timespec ts;
    if (clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts) != 0)
        return 0;
    return (int64_t)ts.tv_sec * DBW_NS_PER_S + ts.tv_nsec;
}

static struct timespec to_ts(int64_t ns)
{
    struct timespec ts = {.tv_sec = ns / DBW_NS_PER_S, .tv_nsec = ns % DBW_NS_PER_S};
    return ts;
}

void dbw_sched_config_default(struct dbw_sched_config *c)
{
    memset(c, 0, sizeof *c);
    c->table = &dbw_task_table;
    c->rt = DBW_SCHED_RT_AUTO;
    c->cpu = DBW_SCHED_CPU_LAST;
    c->stack_bytes = DBW_SCHED_STACK_DEFAULT;
    c->hard_miss_limit = 3;
    c->start_delay_ns = 10 * DBW_NS_PER_MS;
}

const struct dbw_task_table *dbw_sched_table(const struct dbw_sched *s)
{
    return s ? s->t : NULL;
}

/* ---- faults ----------------------------------------------------------------- */

static void raise_fault(struct dbw_sched *s, const struct dbw_sched_fault *f)
{
    int expected = 0;
    if (atomic_compare_exchange_strong(&s->fault_state, &expected, 1)) {
        s->first_fault = *f;
        atomic_store_explicit(&s->fault_state, 2, memory_order_release);
    }
    if (s->cfg.on_fault)
        s->cfg.on_fault(s->cfg.fault_ctx, f);
}

bool dbw_sched_fault(const struct dbw_sched *s, struct dbw_sched_fault *out)
{
    if (!s)
        return false;
    struct dbw_sched *m = (struct dbw_sched *)s;
    if (atomic_load_explicit(&m->fault_state, memory_order_acquire) != 2)
        return false;
    if (out)
        *out = s->first_fault;
    return true;
}

/* hook of dbw_sched_pp: a lock fault seen by a tagged thread */
static void pp_fault_hook(void *ctx, int task, dbw_status_t st, const char *msg)
{
    struct dbw_sched *s = ctx;
    struct dbw_sched_fault f = {
        .kind = DBW_SCHED_FAULT_LOCK, .task = task, .status = st, .when_ns = dbw_sched_now()};
    snprintf(f.msg, sizeof f.msg, "%s", msg);
    raise_fault(s, &f);
}

/* ---- create / bind -------------------------------------------------------------- */

dbw_status_t dbw_sched_create(struct dbw_sched **out, const struct dbw_sched_config *cfg,
                              struct dbw_error *err)
{
    if (!out || !cfg)
        return dbw_error_set(err, DBW_E_INVALID_ARG, "sched: NULL argument");
    *out = NULL;
    dbw_status_t st = dbw_sched_table_validate(cfg->table, err);
    if (st != DBW_OK)
        return st;
    if (cfg->rt != DBW_SCHED_RT_AUTO && cfg->rt != DBW_SCHED_RT_OFF &&
        cfg->rt != DBW_SCHED_RT_REQUIRE)
        return dbw_error_set(err, DBW_E_INVALID_ARG, "sched: unknown rt mode %d", (int)cfg->rt);
    if (cfg->stack_bytes < (size_t)PTHREAD_STACK_MIN || cfg->stack_bytes > ((size_t)64 << 20))
        return dbw_error_set(err, DBW_E_RANGE, "sched: stack size %zu outside %zu..64 MiB",
                             cfg->stack_bytes, (size_t)PTHREAD_STACK_MIN);
    if (cfg->start_delay_ns < 0 || cfg->start_delay_ns > 10 * DBW_NS_PER_S)
        return dbw_error_set(err, DBW_E_RANGE, "sched: start delay outside 0..10 s");
    if (cfg->cpu < DBW_SCHED_CPU_LAST || cfg->cpu >= CPU_SETSIZE)
        return dbw_error_set(err, DBW_E_RANGE, "sched: cpu %d invalid", cfg->cpu);
    struct dbw_sched *s = calloc(1, sizeof *s);
    if (!s)
        return dbw_error_set(err, DBW_E_NOMEM, "sched: cannot allocate %zu bytes", sizeof *s);
    s->cfg = *cfg;
    s->t = cfg->table;
    s->cpu = -1;
    atomic_init(&s->stop, false);
    atomic_init(&s->vehicle_stopped, true);
    atomic_init(&s->post_seq, 1);
    atomic_init(&s->fault_state, 0);
    for (unsigned i = 0; i < s->t->n_tasks; i++) {
        struct task_rt *tr = &s->task[i];
        dbw_task_stats_reset(&tr->stats);
        atomic_init(&tr->job_state, 0);
        atomic_init(&tr->job_seq, 0);
        atomic_init(&tr->job_post_ns, 0);
        atomic_init(&tr->refused_posts, 0);
        st = dbw_mbox_latest_init(&tr->summary, sizeof(struct dbw_task_stats_summary), err);
        if (st != DBW_OK) {
            dbw_sched_destroy(s);
            return st;
        }
        tr->summary_ok = true;
    }
    if (pthread_mutex_init(&s->gate_m, NULL) != 0 || pthread_cond_init(&s->gate_c, NULL) != 0) {
        dbw_sched_destroy(s);
        return dbw_error_set(err, DBW_E_INTERNAL, "sched: start gate init failed");
    }
    if (sem_init(&s->jobs_sem, 0, 0) != 0) {
        dbw_sched_destroy(s);
        return dbw_error_set(err, DBW_E_INTERNAL, "sched: sem_init: %s", strerror(errno));
    }
    s->sem_ready = true;
    *out = s;
    return DBW_OK;
}

dbw_status_t dbw_sched_bind(struct dbw_sched *s, unsigned task, dbw_sched_body_fn fn, void *ctx,
                            struct dbw_error *err)
{
    if (!s || !fn)
        return dbw_error_set(err, DBW_E_INVALID_ARG, "sched bind: NULL argument");
    if (task >= s->t->n_tasks)
        return dbw_error_set(err, DBW_E_RANGE, "sched bind: task %u out of range", task);
    if (s->started)
        return dbw_error_set(err, DBW_E_STATE, "sched bind: %s: already started",
                             s->t->tasks[task].name);
    if (s->t->tasks[task].kind == DBW_TASK_SPORADIC)
        return dbw_error_set(
            err, DBW_E_INVALID_ARG,
            "sched bind: %s is sporadic (a daemon thread: use dbw_sched_adopt_thread)",
            s->t->tasks[task].name);
    s->task[task].fn = fn;
    s->task[task].ctx = ctx;
    return DBW_OK;
}

/* ---- accounting ----------------------------------------------------------------- */

static void publish(struct dbw_sched *s, unsigned task, int64_t end_ns)
{
    struct task_rt *tr = &s->task[task];
    struct dbw_task_stats_summary sum;
    tr->stats.refused = atomic_load_explicit(&tr->refused_posts, memory_order_relaxed);
    dbw_task_stats_summarise(&tr->stats, &s->t->tasks[task], end_ns, &sum);
    (void)dbw_mbox_latest_write(&tr->summary, &sum, end_ns);
}

static void apply_flags(struct dbw_sched *s, unsigned task, unsigned flags, int64_t now)
{
    if (flags & DBW_STATS_HARD_TRIP) {
        const struct dbw_task_desc *d = &s->t->tasks[task];
        struct dbw_sched_fault f = {.kind = DBW_SCHED_FAULT_HARD_MISS,
                                    .task = (int)task,
                                    .consecutive = s->task[task].stats.consecutive_misses,
                                    .status = DBW_E_TIMEOUT,
                                    .when_ns = now};
        snprintf(f.msg, sizeof f.msg, "hard task %s missed %u consecutive deadlines (%lld us)",
                 d->name, f.consecutive, (long long)(d->deadline_ns / 1000));
        raise_fault(s, &f);
    }
}

unsigned dbw_sched_record_job(struct dbw_sched *s, unsigned task, dbw_time_ns release_ns,
                              dbw_time_ns start_ns, dbw_time_ns end_ns, int64_t exec_ns)
{
    if (!s || task >= s->t->n_tasks)
        return 0;
    unsigned f =
        dbw_task_stats_record(&s->task[task].stats, &s->t->tasks[task], s->cfg.hard_miss_limit,
                              exec_ns, end_ns - release_ns, start_ns - release_ns, release_ns);
    publish(s, task, end_ns);
    apply_flags(s, task, f, end_ns);
    return f;
}

dbw_status_t dbw_sched_stats_read(const struct dbw_sched *s, unsigned task,
                                  struct dbw_task_stats_summary *out, struct dbw_error *err)
{
    if (!s || !out)
        return dbw_error_set(err, DBW_E_INVALID_ARG, "sched stats: NULL argument");
    if (task >= s->t->n_tasks)
        return dbw_error_set(err, DBW_E_RANGE, "sched stats: task %u out of range", task);
    dbw_status_t st = dbw_mbox_latest_read(&s->task[task].summary, out, NULL, NULL);
    if (st != DBW_OK)
        return dbw_error_set(err, st, "sched stats: %s: no summary yet", s->t->tasks[task].name);
    return DBW_OK;
}

dbw_status_t dbw_sched_resp_hist(const struct dbw_sched *s, unsigned task, struct dbw_hist *out,
                                 struct dbw_error *err)
{
    if (!s || !out)
        return dbw_error_set(err, DBW_E_INVALID_ARG, "sched hist: NULL argument");
    if (task >= s->t->n_tasks)
        return dbw_error_set(err, DBW_E_RANGE, "sched hist: task %u out of range", task);
    if (s->started)
        return dbw_error_set(err, DBW_E_STATE, "sched hist: %s: only while stopped",
                             s->t->tasks[task].name);
    *out = s->task[task].stats.resp;
    return DBW_OK;
}

/* ---- thread tagging and pinning --------------------------------------------------- */

static void tag_thread(struct dbw_sched *s, int task, int prio)
{
    struct dbw_pp_thread_tag tag;
    memset(&tag, 0, sizeof tag);
    tag.rt = s->rt;
    tag.task = task;
    tag.priority = s->rt ? prio : 0;
    tag.on_fault = pp_fault_hook;
    tag.fault_ctx = s;
    if (task >= 0) {
        const struct dbw_task_desc *d = &s->t->tasks[task];
        for (unsigned u = 0; u < d->n_uses; u++)
            tag.uses_mask |= 1u << d->uses[u].res;
        tag.desc = d;
        tag.stats = &s->task[task].stats;
    }
    dbw_pp_thread_tag(&tag);
}

/* A scheduler thread's start: its tag, and glibc's priority-protection record
 * allocated now, not at its first ceiling lock (a server job's, after READY:
 * make bench's allocation table). A failure shows at the real lock instead. */
static void start_thread(struct dbw_sched *s, int task, int prio)
{
    tag_thread(s, task, prio);
    (void)dbw_pp_thread_warm(s->rt ? prio : 0);
}

/* The server runs several jobs: switch the tag to the job being run. */
static void tag_server_job(struct dbw_sched *s, int task)
{
    tag_thread(s, task, s->t->server_priority);
}

static int pick_last_cpu(void)
{
    cpu_set_t set;
    CPU_ZERO(&set);
    if (sched_getaffinity(0, sizeof set, &set) != 0)
        return -1;
    for (int c = CPU_SETSIZE - 1; c >= 0; c--)
        if (CPU_ISSET(c, &set))
            return c;
    return -1;
}

/* ---- threads -------------------------------------------------------------------- */

static bool gate_wait(struct dbw_sched *s)
{
    pthread_mutex_lock(&s->gate_m);
    s->ready_count++;
    pthread_cond_broadcast(&s->gate_c);
    while (!s->go && !s->abort_start)
        pthread_cond_wait(&s->gate_c, &s->gate_m);
    bool go = s->go && !s->abort_start;
    pthread_mutex_unlock(&s->gate_m);
    return go;
}

static void sleep_until(int64_t t_ns)
{
    struct timespec ts = to_ts(t_ns);
    while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, NULL) == EINTR) {
    }
}

static void *periodic_main(void *arg)
{
    struct thread_slot *sl = arg;
    struct dbw_sched *s = sl->s;
    unsigned task = (unsigned)sl->task;
    const struct dbw_task_desc *d = &s->t->tasks[task];
    struct task_rt *tr = &s->task[task];
    start_thread(s, sl->task, d->priority);
    if (!gate_wait(s))
        return NULL;
    int64_t base = s->t0 + d->offset_ns;
    uint64_t k = 0;
    while (!atomic_load_explicit(&s->stop, memory_order_relaxed)) {
        int64_t release = base + (int64_t)k * d->period_ns;
        sleep_until(release);
        if (atomic_load_explicit(&s->stop, memory_order_relaxed))
            break;
        struct dbw_sched_activation a = {.k = k,
                                         .release_ns = release,
                                         .start_ns = dbw_sched_now(),
                                         .deadline_ns = release + d->deadline_ns};
        int64_t c0 = thread_cpu_ns();
        tr->fn(tr->ctx, &a);
        int64_t c1 = thread_cpu_ns();
        int64_t end = dbw_sched_now();
        dbw_sched_record_job(s, task, release, a.start_ns, end, c1 - c0);
        /* next release; a job that ended past the one after next skips the
         * releases in between (each a deadline miss) and runs the latest now */
        uint64_t next = k + 1;
        int64_t rn = base + (int64_t)next * d->period_ns;
        if (end >= rn + d->period_ns) {
            uint64_t m = next + (uint64_t)((end - rn) / d->period_ns);
            unsigned f = dbw_task_stats_skip(&tr->stats, d, s->cfg.hard_miss_limit, m - next);
            publish(s, task, end);
            apply_flags(s, task, f, end);
            next = m;
        }
        k = next;
    }
    dbw_pp_thread_untag();
    return NULL;
}

/* Take the pending job with the smallest posting sequence; -1 if none. */
static int take_job(struct dbw_sched *s)
{
    int best = -1;
    uint64_t best_seq = UINT64_MAX;
    for (unsigned i = 0; i < s->t->n_tasks; i++) {
        if (s->t->tasks[i].kind != DBW_TASK_APERIODIC)
            continue;
        if (atomic_load_explicit(&s->task[i].job_state, memory_order_acquire) != 2)
            continue;
        uint64_t q = atomic_load_explicit(&s->task[i].job_seq, memory_order_relaxed);
        if (q < best_seq) {
            best_seq = q;
            best = (int)i;
        }
    }
    if (best >= 0) {
        int two = 2;
        if (!atomic_compare_exchange_strong(&s->task[best].job_state, &two, 0))
            return -1; /* cannot happen: only the server clears a pending job */
    }
    return best;
}

static void *server_main(void *arg)
{
    struct thread_slot *sl = arg;
    struct dbw_sched *s = sl->s;
    start_thread(s, -1, s->t->server_priority);
    if (!gate_wait(s))
        return NULL;
    uint64_t jobs = 0;
    for (;;) {
        while (sem_wait(&s->jobs_sem) != 0 && errno == EINTR) {
        }
        if (atomic_load_explicit(&s->stop, memory_order_relaxed))
            break;
        int j = take_job(s);
        if (j < 0)
            continue;
        const struct dbw_task_desc *d = &s->t->tasks[j];
        struct task_rt *tr = &s->task[j];
        int64_t posted = atomic_load_explicit(&tr->job_post_ns, memory_order_relaxed);
        if (d->stopped_only && !atomic_load(&s->vehicle_stopped)) {
            atomic_fetch_add(&tr->refused_posts, 1); /* the vehicle moved since the post */
            continue;
        }
        tag_server_job(s, j);
        struct dbw_sched_activation a = {.k = jobs++,
                                         .release_ns = posted,
                                         .start_ns = dbw_sched_now(),
                                         .deadline_ns =
                                             d->deadline_ns ? posted + d->deadline_ns : 0};
        int64_t c0 = thread_cpu_ns();
        tr->fn(tr->ctx, &a);
        int64_t c1 = thread_cpu_ns();
        dbw_sched_record_job(s, (unsigned)j, posted, a.start_ns, dbw_sched_now(), c1 - c0);
        tag_server_job(s, -1);
    }
    dbw_pp_thread_untag();
    return NULL;
}

dbw_status_t dbw_sched_post(struct dbw_sched *s, unsigned task, struct dbw_error *err)
{
    if (!s || task >= s->t->n_tasks)
        return dbw_error_set(err, DBW_E_INVALID_ARG, "sched post: bad task");
    const struct dbw_task_desc *d = &s->t->tasks[task];
    struct task_rt *tr = &s->task[task];
    if (d->kind != DBW_TASK_APERIODIC)
        return dbw_error_set(err, DBW_E_INVALID_ARG, "sched post: %s is not aperiodic", d->name);
    if (!tr->fn)
        return dbw_error_set(err, DBW_E_STATE, "sched post: %s has no body", d->name);
    if (!s->started || atomic_load(&s->stop))
        return dbw_error_set(err, DBW_E_STATE, "sched post: %s: scheduler not running", d->name);
    if (d->stopped_only && !atomic_load(&s->vehicle_stopped)) {
        atomic_fetch_add(&tr->refused_posts, 1);
        return dbw_error_set(err, DBW_E_STATE,
                             "sched post: %s runs only while the vehicle is stopped", d->name);
    }
    int idle = 0;
    if (!atomic_compare_exchange_strong(&tr->job_state, &idle, 1))
        return dbw_error_set(err, DBW_E_AGAIN, "sched post: %s already pending (coalesced)",
                             d->name);
    atomic_store_explicit(&tr->job_post_ns, dbw_sched_now(), memory_order_relaxed);
    atomic_store_explicit(&tr->job_seq, atomic_fetch_add(&s->post_seq, 1), memory_order_relaxed);
    atomic_store_explicit(&tr->job_state, 2, memory_order_release);
    if (sem_post(&s->jobs_sem) != 0)
        return dbw_error_set(err, DBW_E_INTERNAL, "sched post: sem_post: %s", strerror(errno));
    return DBW_OK;
}

void dbw_sched_set_stopped(struct dbw_sched *s, bool stopped)
{
    if (s)
        atomic_store(&s->vehicle_stopped, stopped);
}

/* ---- start / stop ---------------------------------------------------------------- */

static int max_priority(const struct dbw_task_table *t)
{
    int p = t->server_priority;
    for (unsigned i = 0; i < t->n_tasks; i++)
        if (t->tasks[i].priority > p)
            p = t->tasks[i].priority;
    return p;
}

static void *probe_main(void *arg)
{
    (void)arg;
    return NULL;
}

/* Create a thread with explicit scheduling; returns the pthread error. */
static int create_thread(struct dbw_sched *s, struct thread_slot *sl, void *(*fn)(void *), int prio,
                         bool use_stack)
{
    pthread_attr_t a;
    int rc = pthread_attr_init(&a);
    if (rc)
        return rc;
    struct sched_param sp = {.sched_priority = s->rt ? prio : 0};
    if ((rc = pthread_attr_setinheritsched(&a, PTHREAD_EXPLICIT_SCHED)) == 0 &&
        (rc = pthread_attr_setschedpolicy(&a, s->rt ? SCHED_FIFO : SCHED_OTHER)) == 0 &&
        (rc = pthread_attr_setschedparam(&a, &sp)) == 0) {
        if (use_stack) {
            size_t guard = (size_t)sysconf(_SC_PAGESIZE);
            rc = pthread_attr_setstack(&a, (char *)sl->map + guard, sl->map_len - guard);
        } else {
            rc = pthread_attr_setstacksize(&a, (size_t)PTHREAD_STACK_MIN + 64 * 1024);
        }
        if (rc == 0 && s->cpu >= 0) {
            cpu_set_t set;
            CPU_ZERO(&set);
            CPU_SET(s->cpu, &set);
            rc = pthread_attr_setaffinity_np(&a, sizeof set, &set);
        }
        if (rc == 0)
            rc = pthread_create(&sl->th, &a, fn, sl);
    }
    pthread_attr_destroy(&a);
    return rc;
}

/* ThreadSanitizer keeps its per-thread state in static TLS (about 800 KiB with
 * gcc 12), which glibc carves out of a stack given by pthread_attr_setstack:
 * a TSan build maps that much more per thread, so the configured stack_bytes
 * stay usable (without it pthread_create fails with EINVAL: "Sanitizer:
 * pre-allocated stack size is insufficient"). 0 in every other build. */
#if defined(__SANITIZE_THREAD__)
#define DBW_SCHED_STACK_SAN_EXTRA ((size_t)1 << 20)
#elif defined(__has_feature)
#if __has_feature(thread_sanitizer)
#define DBW_SCHED_STACK_SAN_EXTRA ((size_t)1 << 20)
#endif
#endif
#ifndef DBW_SCHED_STACK_SAN_EXTRA
#define DBW_SCHED_STACK_SAN_EXTRA ((size_t)0)
#endif

/* Map a fixed-size stack with a guard page below it and touch every page. */
static dbw_status_t map_stack(struct dbw_sched *s, struct thread_slot *sl, struct dbw_error *err)
{
    size_t page = (size_t)sysconf(_SC_PAGESIZE);
    size_t len = (s->cfg.stack_bytes + DBW_SCHED_STACK_SAN_EXTRA + page - 1) / page * page + page;
    void *p =
        mmap(NULL, len, PROT_READ | PROT_WRITE, MAP_PRIVATE | MAP_ANONYMOUS | MAP_STACK, -1, 0);
    if (p == MAP_FAILED)
        return dbw_error_set(err, DBW_E_NOMEM, "sched: stack of %zu bytes: mmap: %s", len,
                             strerror(errno));
    if (mprotect(p, page, PROT_NONE) != 0) {
        int e = errno;
        munmap(p, len);
        return dbw_error_set(err, DBW_E_INTERNAL, "sched: stack guard: mprotect: %s", strerror(e));
    }
    volatile unsigned char *q = (unsigned char *)p;
    for (size_t off = page; off < len; off += page)
        q[off] = 0; /* pre-fault (and, with MCL_FUTURE, lock) every page */
    sl->map = p;
    sl->map_len = len;
    return DBW_OK;
}

static void join_all(struct dbw_sched *s)
{
    for (unsigned i = 0; i <= SERVER_SLOT; i++) {
        struct thread_slot *sl = &s->slot[i];
        if (sl->created) {
            pthread_join(sl->th, NULL);
            sl->created = false;
        }
        if (sl->map) {
            munmap(sl->map, sl->map_len);
            sl->map = NULL;
        }
    }
}

static void abort_threads(struct dbw_sched *s)
{
    pthread_mutex_lock(&s->gate_m);
    s->abort_start = true;
    pthread_cond_broadcast(&s->gate_c);
    pthread_mutex_unlock(&s->gate_m);
    join_all(s);
}

dbw_status_t dbw_sched_start(struct dbw_sched *s, struct dbw_error *err)
{
    if (!s)
        return dbw_error_set(err, DBW_E_INVALID_ARG, "sched start: NULL");
    if (s->started)
        return dbw_error_set(err, DBW_E_STATE, "sched start: already started");
    const struct dbw_task_table *t = s->t;
    bool need_server = false;
    s->n_threads_wanted = 0;
    for (unsigned i = 0; i < t->n_tasks; i++) {
        if (t->tasks[i].kind == DBW_TASK_PERIODIC) {
            if (!s->task[i].fn && !s->cfg.allow_unbound)
                return dbw_error_set(err, DBW_E_STATE, "sched start: periodic task %s has no body",
                                     t->tasks[i].name);
        }
        if (t->tasks[i].kind == DBW_TASK_APERIODIC && s->task[i].fn)
            need_server = true;
    }

    /* CPU for every RT thread: the analysis is uniprocessor */
    s->cpu = s->cfg.cpu == DBW_SCHED_CPU_LAST ? pick_last_cpu() : s->cfg.cpu;

    /* RT or degraded */
    char why[160] = "";
    s->rt = false;
    s->mem_locked = false;
    if (s->cfg.rt == DBW_SCHED_RT_OFF) {
        snprintf(why, sizeof why, "RT disabled by configuration");
    } else {
        /* probe SCHED_FIFO at the highest priority of the table (small stack,
         * before memory is locked, so a memlock limit is not mistaken for a
         * scheduling refusal) */
        struct thread_slot probe = {.s = s, .task = -1};
        s->rt = true;
        int rc = create_thread(s, &probe, probe_main, max_priority(t), false);
        s->rt = false;
        if (rc == 0) {
            pthread_join(probe.th, NULL);
            if (mlockall(MCL_CURRENT | MCL_FUTURE) != 0) {
                snprintf(why, sizeof why, "mlockall(MCL_CURRENT|MCL_FUTURE): %s", strerror(errno));
            } else {
                s->mem_locked = true;
                s->rt = true;
            }
        } else {
            snprintf(why, sizeof why, "SCHED_FIFO %d %s (pthread_create: %s)", max_priority(t),
                     rc == EPERM ? "not permitted" : "refused", strerror(rc));
        }
    }
    if (!s->rt) {
        if (s->cfg.rt == DBW_SCHED_RT_REQUIRE) {
            if (s->mem_locked)
                munlockall();
            s->mem_locked = false;
            return dbw_error_set(err, DBW_E_PERM, "sched start: RT required but %s", why);
        }
        /* why is cut to 100 characters so the consequences always fit */
        snprintf(s->reason, sizeof s->reason,
                 "degraded: %.100s; running SCHED_OTHER threads with the same release times, "
                 "PTHREAD_PRIO_NONE mutexes, memory not locked, no timing guarantee",
                 why);
    } else {
        s->reason[0] = 0;
    }

    /* the resource mutexes */
    for (unsigned r = 0; r < t->n_resources; r++) {
        dbw_status_t st =
            dbw_pp_init(&s->res[r], t->resources[r].name, r, t->resources[r].ceiling, s->rt, err);
        if (st != DBW_OK) {
            for (unsigned q = 0; q < r; q++)
                dbw_pp_destroy(&s->res[q]);
            if (s->mem_locked)
                munlockall();
            s->mem_locked = false;
            return st;
        }
    }
    s->mutexes_ready = true;

    /* stacks first (pre-faulted), then threads waiting at the gate */
    s->ready_count = 0;
    s->go = s->abort_start = false;
    atomic_store(&s->stop, false);
    dbw_status_t st = DBW_OK;
    unsigned created = 0;
    for (unsigned i = 0; i <= SERVER_SLOT && st == DBW_OK; i++) {
        bool server = i == SERVER_SLOT;
        if (server ? !need_server
                   : (i >= t->n_tasks || t->tasks[i].kind != DBW_TASK_PERIODIC || !s->task[i].fn))
            continue;
        struct thread_slot *sl = &s->slot[i];
        sl->s = s;
        sl->task = server ? -1 : (int)i;
        st = map_stack(s, sl, err);
        if (st != DBW_OK)
            break;
        int prio = server ? t->server_priority : t->tasks[i].priority;
        int rc = create_thread(s, sl, server ? server_main : periodic_main, prio, true);
        if (rc != 0) {
            st = dbw_error_set(err, rc == EPERM ? DBW_E_PERM : DBW_E_INTERNAL,
                               "sched start: thread for %s: pthread_create: %s",
                               server ? "the server" : t->tasks[i].name, strerror(rc));
            break;
        }
        sl->created = true;
        created++;
        /* "dbw-TASK" in ps -L, top -H, /proc/PID/task/TID/comm and the bench's
         * per-thread allocation table; a name the kernel refuses (longer
         * than 15 bytes: truncated here first) changes nothing else */
        char tn[16];
        snprintf(tn, sizeof tn, "dbw-%s", server ? "server" : t->tasks[i].name);
        (void)pthread_setname_np(sl->th, tn);
    }
    if (st != DBW_OK) {
        abort_threads(s);
        for (unsigned r = 0; r < t->n_resources; r++)
            dbw_pp_destroy(&s->res[r]);
        s->mutexes_ready = false;
        if (s->mem_locked)
            munlockall();
        s->mem_locked = false;
        return st;
    }
    pthread_mutex_lock(&s->gate_m);
    while (s->ready_count < created)
        pthread_cond_wait(&s->gate_c, &s->gate_m);
    s->t0 = dbw_sched_now() + s->cfg.start_delay_ns;
    s->go = true;
    s->started = true;
    s->started_once = true;
    pthread_cond_broadcast(&s->gate_c);
    pthread_mutex_unlock(&s->gate_m);
    return DBW_OK;
}

void dbw_sched_stop(struct dbw_sched *s)
{
    if (!s || !s->started)
        return;
    atomic_store(&s->stop, true);
    if (s->sem_ready)
        sem_post(&s->jobs_sem);
    join_all(s);
    for (unsigned r = 0; r < s->t->n_resources; r++)
        dbw_pp_destroy(&s->res[r]);
    s->mutexes_ready = false;
    if (s->mem_locked)
        munlockall();
    s->mem_locked = false;
    s->started = false;
}

void dbw_sched_destroy(struct dbw_sched *s)
{
    if (!s)
        return;
    dbw_sched_stop(s);
    for (unsigned i = 0; i < s->t->n_tasks; i++)
        if (s->task[i].summary_ok)
            dbw_mbox_latest_destroy(&s->task[i].summary);
    if (s->sem_ready)
        sem_destroy(&s->jobs_sem);
    pthread_cond_destroy(&s->gate_c);
    pthread_mutex_destroy(&s->gate_m);
    free(s);
}

bool dbw_sched_is_rt(const struct dbw_sched *s)
{
    return s && s->started_once && s->rt;
}

const char *dbw_sched_degraded_reason(const struct dbw_sched *s)
{
    return s && s->started_once ? s->reason : "";
}

dbw_time_ns dbw_sched_t0(const struct dbw_sched *s)
{
    return s && s->started_once ? s->t0 : 0;
}

int dbw_sched_cpu(const struct dbw_sched *s)
{
    return s && s->started_once ? s->cpu : -1;
}

/* ---- resources and adopted threads ---------------------------------------------- */

dbw_status_t dbw_sched_lock(struct dbw_sched *s, unsigned res, struct dbw_error *err)
{
    if (!s || res >= s->t->n_resources)
        return dbw_error_set(err, DBW_E_INVALID_ARG, "sched lock: bad resource %u", res);
    if (!s->mutexes_ready)
        return dbw_error_set(err, DBW_E_STATE, "sched lock: %s: scheduler not started",
                             s->t->resources[res].name);
    return dbw_pp_lock(&s->res[res], err);
}

dbw_status_t dbw_sched_unlock(struct dbw_sched *s, unsigned res, struct dbw_error *err)
{
    if (!s || res >= s->t->n_resources)
        return dbw_error_set(err, DBW_E_INVALID_ARG, "sched unlock: bad resource %u", res);
    if (!s->mutexes_ready)
        return dbw_error_set(err, DBW_E_STATE, "sched unlock: %s: scheduler not started",
                             s->t->resources[res].name);
    return dbw_pp_unlock(&s->res[res], err);
}

dbw_status_t dbw_sched_adopt_thread(struct dbw_sched *s, unsigned task, struct dbw_error *err)
{
    if (!s || task >= s->t->n_tasks)
        return dbw_error_set(err, DBW_E_INVALID_ARG, "sched adopt: bad task");
    const struct dbw_task_desc *d = &s->t->tasks[task];
    if (d->kind != DBW_TASK_SPORADIC)
        return dbw_error_set(err, DBW_E_INVALID_ARG, "sched adopt: %s is not sporadic", d->name);
    if (!s->started)
        return dbw_error_set(err, DBW_E_STATE, "sched adopt: %s: scheduler not started", d->name);
    if (s->cpu >= 0) {
        cpu_set_t set;
        CPU_ZERO(&set);
        CPU_SET(s->cpu, &set);
        int rc = pthread_setaffinity_np(pthread_self(), sizeof set, &set);
        if (rc)
            return dbw_error_set(err, DBW_E_INTERNAL, "sched adopt: %s: pin to CPU %d: %s", d->name,
                                 s->cpu, strerror(rc));
    }
    if (s->rt) {
        struct sched_param sp = {.sched_priority = d->priority};
        int rc = pthread_setschedparam(pthread_self(), SCHED_FIFO, &sp);
        if (rc)
            return dbw_error_set(err, rc == EPERM ? DBW_E_PERM : DBW_E_INTERNAL,
                                 "sched adopt: %s: SCHED_FIFO %d: %s", d->name, d->priority,
                                 strerror(rc));
    }
    tag_thread(s, (int)task, d->priority);
    return DBW_OK;
}

void dbw_sched_release_thread(void)
{
    dbw_pp_thread_untag();
}
