/* dbw_sched.h: the run-time scheduler of dbw-gatewayd.
 *
 * Runs a checked task table (by default the generated dbw_task_table of
 * src/sched/tasks.tbl):
 *  - one thread per periodic task at its SCHED_FIFO priority (<= 49),
 *    released at t0 + offset + k * period by clock_nanosleep(TIMER_ABSTIME)
 *    on CLOCK_MONOTONIC; a job that ends more than a period late skips the
 *    releases it missed (each one counted as a deadline miss) and runs the
 *    latest one at once;
 *  - one background server thread (SCHED_FIFO at the table's server priority,
 *    below every periodic task) running the posted aperiodic jobs one at a
 *    time in posting order; each job is at most once pending (a post of a
 *    pending job is coalesced), which is what bounds their response in the
 *    offline analysis; every periodic task preempts it, so J2 spreads over
 *    as many periods as it needs;
 *  - sporadic tasks (CAN rx/tx) are threads of the daemon that adopt their
 *    priority with dbw_sched_adopt_thread();
 *  - all these threads are pinned to one CPU (the analysis is uniprocessor),
 *    memory is locked (mlockall MCL_CURRENT|MCL_FUTURE) and every stack is a
 *    fixed-size mapping touched page by page before READY;
 *  - the shared resources are PTHREAD_PRIO_PROTECT mutexes with the table's
 *    ceilings (dbw_sched_pp.h);
 *  - per-task timing statistics and the hard-miss policy (dbw_sched_stats.h),
 *    published through seqlock mailboxes.
 *
 * Degraded mode: when RT scheduling is not permitted (pthread_create with
 * SCHED_FIFO or sched_setscheduler fails with EPERM) or memory cannot be
 * locked (mlockall ENOMEM/EPERM), the scheduler says so in one line
 * (dbw_sched_degraded_reason) and runs every thread SCHED_OTHER with the same
 * release times and PTHREAD_PRIO_NONE mutexes; no timing guarantee holds.
 *
 * Threads: create/bind/start/stop/destroy from one control thread. post,
 * set_stopped, stats_read and fault are safe from any thread and never
 * block. lock/unlock only from the scheduler's threads. */
#ifndef DBW_SCHED_H
#define DBW_SCHED_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "common/dbw_status.h"
#include "common/dbw_time.h"
#include "sched/dbw_sched_stats.h"
#include "sched/dbw_sched_table.h"

enum dbw_sched_rt {
    DBW_SCHED_RT_AUTO = 0, /* try RT, fall back to degraded with a reason */
    DBW_SCHED_RT_OFF,      /* degraded on purpose (reason says so) */
    DBW_SCHED_RT_REQUIRE,  /* RT or dbw_sched_start fails with DBW_E_PERM */
};

#define DBW_SCHED_CPU_ANY (-1)  /* no pinning (the uniprocessor analysis then does not hold) */
#define DBW_SCHED_CPU_LAST (-2) /* the highest-numbered CPU the process may use */

#ifndef DBW_SCHED_STACK_DEFAULT /* overridable for sanitizer builds, which need more */
#define DBW_SCHED_STACK_DEFAULT ((size_t)256 * 1024)
#endif

/* One release of a task, handed to its body. */
struct dbw_sched_activation {
    uint64_t k;              /* release index (periodic) or job count (aperiodic) */
    dbw_time_ns release_ns;  /* nominal release (periodic) or post time (aperiodic) */
    dbw_time_ns start_ns;    /* when the body was entered */
    dbw_time_ns deadline_ns; /* absolute deadline (0 = none) */
};

/* A task body: runs one job and returns. ctx is what was bound. */
typedef void (*dbw_sched_body_fn)(void *ctx, const struct dbw_sched_activation *a);

enum dbw_sched_fault_kind {
    DBW_SCHED_FAULT_NONE = 0,
    DBW_SCHED_FAULT_HARD_MISS, /* a hard task reached hard_miss_limit consecutive misses */
    DBW_SCHED_FAULT_LOCK,      /* a resource lock/unlock failed or was refused */
};

struct dbw_sched_fault {
    enum dbw_sched_fault_kind kind;
    int task;             /* table index */
    uint32_t consecutive; /* misses in the streak (HARD_MISS) */
    dbw_status_t status;  /* LOCK: the lock's status */
    dbw_time_ns when_ns;
    char msg[200];
};

/* Called from the thread that saw the fault (an RT thread: must not block;
 * set a flag or write a mailbox, the daemon acts on it). */
typedef void (*dbw_sched_fault_fn)(void *ctx, const struct dbw_sched_fault *f);

struct dbw_sched_config {
    const struct dbw_task_table *table; /* default: &dbw_task_table */
    enum dbw_sched_rt rt;               /* default AUTO */
    int cpu;                            /* default DBW_SCHED_CPU_LAST */
    size_t stack_bytes;                 /* per thread, default 256 KiB */
    unsigned hard_miss_limit; /* N consecutive misses of a hard task; 0 = off; default 3 */
    int64_t start_delay_ns;   /* t0 = READY + this; default 10 ms */
    bool allow_unbound;       /* start with periodic tasks that have no body (no thread) */
    dbw_sched_fault_fn on_fault;
    void *fault_ctx;
};

struct dbw_sched;

/* Fill c with the defaults above (table = the generated dbw_task_table). */
void dbw_sched_config_default(struct dbw_sched_config *c);

/* Validate cfg and its table (ceilings re-derived, dbw_sched_table_validate)
 * and allocate a scheduler (start-up only). Nothing runs yet. */
dbw_status_t dbw_sched_create(struct dbw_sched **out, const struct dbw_sched_config *cfg,
                              struct dbw_error *err);

/* Bind the body of periodic or aperiodic task `task`, before start. */
dbw_status_t dbw_sched_bind(struct dbw_sched *s, unsigned task, dbw_sched_body_fn fn, void *ctx,
                            struct dbw_error *err);

/* Lock memory, decide RT or degraded, create the mutexes, the stacks and the
 * threads, wait until every thread is tagged and waiting: on DBW_OK the task
 * set is READY and the first releases follow at t0 + offset. Fails on an
 * unbound periodic task (unless allow_unbound), with DBW_E_PERM under
 * RT_REQUIRE when RT is not permitted, or when a thread cannot be created
 * (nothing is left running then). */
dbw_status_t dbw_sched_start(struct dbw_sched *s, struct dbw_error *err);

/* true when running (or, after stop, when the last run ran) SCHED_FIFO with
 * locked memory and PP mutexes. */
bool dbw_sched_is_rt(const struct dbw_sched *s);

/* The one-line reason for degraded mode ("" in RT mode or before the first
 * start; kept after stop). */
const char *dbw_sched_degraded_reason(const struct dbw_sched *s);

/* t0 of the releases (0 before the first start; kept after stop), and the
 * CPU the threads are pinned to (-1 when not pinned). */
dbw_time_ns dbw_sched_t0(const struct dbw_sched *s);
int dbw_sched_cpu(const struct dbw_sched *s);

/* Post aperiodic job `task` to the server. Never blocks, any thread.
 * DBW_E_AGAIN: already pending (coalesced, it will run once);
 * DBW_E_STATE: a stopped-only job while the vehicle is not stopped, the job
 * has no body, or the scheduler is not running; DBW_E_INVALID_ARG: not an
 * aperiodic task. */
dbw_status_t dbw_sched_post(struct dbw_sched *s, unsigned task, struct dbw_error *err);

/* Tell the scheduler whether the vehicle is stopped (gates stopped-only
 * jobs at post and again when the server takes them). Initially stopped. */
void dbw_sched_set_stopped(struct dbw_sched *s, bool stopped);

/* Lock / unlock resource res from a scheduler thread (see dbw_sched_pp.h for
 * the checks and statuses). */
dbw_status_t dbw_sched_lock(struct dbw_sched *s, unsigned res, struct dbw_error *err);
dbw_status_t dbw_sched_unlock(struct dbw_sched *s, unsigned res, struct dbw_error *err);

/* From a daemon thread that runs sporadic task `task` (CAN rx/tx): give it
 * the task's priority (SCHED_FIFO in RT mode), pin it, and tag it so it may
 * take the resources its task declares and record its jobs. After start. */
dbw_status_t dbw_sched_adopt_thread(struct dbw_sched *s, unsigned task, struct dbw_error *err);

/* Remove the calling thread's tag (an adopted thread that stops serving). */
void dbw_sched_release_thread(void);

/* Account one job of `task` (release, start and end on CLOCK_MONOTONIC,
 * exec_ns of CPU time): statistics, published summary, hard-miss policy.
 * The runtime calls it after every job it runs; an adopted sporadic thread
 * calls it for its own jobs; tests call it with injected times. Single
 * writer per task: only from the task's own thread, or for a task without a
 * running thread. Returns the DBW_STATS_* flags of the job. */
unsigned dbw_sched_record_job(struct dbw_sched *s, unsigned task, dbw_time_ns release_ns,
                              dbw_time_ns start_ns, dbw_time_ns end_ns, int64_t exec_ns);

/* The last published summary of `task` (lock-free; DBW_E_AGAIN before its
 * first job or when the writer kept it busy for every retry). */
dbw_status_t dbw_sched_stats_read(const struct dbw_sched *s, unsigned task,
                                  struct dbw_task_stats_summary *out, struct dbw_error *err);

/* A copy of the response-time histogram of `task`. Only while no writer runs
 * (before dbw_sched_start, or after dbw_sched_stop with every thread that
 * records jobs of its own joined): DBW_E_STATE while started. */
dbw_status_t dbw_sched_resp_hist(const struct dbw_sched *s, unsigned task, struct dbw_hist *out,
                                 struct dbw_error *err);

/* The first fault since start (sticky): true and *out filled when one was
 * raised. Any thread, lock-free. */
bool dbw_sched_fault(const struct dbw_sched *s, struct dbw_sched_fault *out);

/* Stop every thread after its current job and join them (a thread sleeping
 * until its next release wakes first: at most one period). Unlocks memory
 * if start locked it. Idempotent. */
void dbw_sched_stop(struct dbw_sched *s);

/* Stop if needed and free everything. */
void dbw_sched_destroy(struct dbw_sched *s);

/* CLOCK_MONOTONIC now, in ns. */
dbw_time_ns dbw_sched_now(void);

/* The table the scheduler runs. */
const struct dbw_task_table *dbw_sched_table(const struct dbw_sched *s);

#endif
