/* dbw_sched_pp.h: priority-ceiling (PTHREAD_PRIO_PROTECT) mutexes of the
 * shared resources, and the per-thread tag that says who may take them.
 *
 * In RT mode every resource mutex is PTHREAD_PRIO_PROTECT with the ceiling
 * computed offline (immediate priority ceiling: the holder runs at the
 * ceiling while it holds the lock, so a task is blocked at most once, by one
 * critical section of a lower-priority task). In degraded mode (no RT
 * scheduling) the mutexes are PTHREAD_PRIO_NONE. Both are ERRORCHECK mutexes:
 * a relock by the holder or an unlock by another thread is an error, never a
 * deadlock or silent corruption.
 *
 * Every lock and unlock result is checked. A failure (glibc returns EINVAL
 * when the caller's priority is above the ceiling or the caller is not
 * SCHED_FIFO) is returned with its reason, counted in the calling task's
 * statistics and reported through the thread's fault hook.
 *
 * Who may lock: only threads tagged by src/sched (its periodic threads, its
 * server, and sporadic threads adopted with dbw_sched_adopt_thread), and only
 * the resources their task declares in the table. In RT mode the tag must
 * also say RT. Anything else (a DDS thread, main) gets DBW_E_PERM: such
 * threads hand data over through dbw_mbox mailboxes. */
#ifndef DBW_SCHED_PP_H
#define DBW_SCHED_PP_H

#include <pthread.h>
#include <stdatomic.h>
#include <stdbool.h>
#include <stdint.h>

#include "common/dbw_status.h"
#include "sched/dbw_sched_stats.h"
#include "sched/dbw_sched_table.h"

struct dbw_pp_mutex {
    pthread_mutex_t m;
    const char *name;
    unsigned id; /* resource index (bit in the tag's uses mask) */
    int ceiling;
    bool protect; /* PTHREAD_PRIO_PROTECT (RT mode) or PTHREAD_PRIO_NONE */
    bool inited;
    _Atomic uint64_t faults;
};

/* Called on a lock/unlock fault from the failing thread (must not block). */
typedef void (*dbw_pp_fault_fn)(void *ctx, int task, dbw_status_t st, const char *msg);

/* Per-thread tag, set by src/sched on the threads it runs or adopts. */
struct dbw_pp_thread_tag {
    bool tagged;
    bool rt;
    int task;           /* table index */
    int priority;       /* base SCHED_FIFO priority (0 in degraded mode) */
    uint32_t uses_mask; /* resources the task declares */
    const struct dbw_task_desc *desc;
    struct dbw_task_stats *stats; /* the task's statistics (this thread writes them) */
    dbw_pp_fault_fn on_fault;
    void *fault_ctx;
    int64_t lock_start_ns[DBW_SCHED_MAX_RES];
};

/* Initialise m: PTHREAD_PRIO_PROTECT with ceiling when protect, else
 * PTHREAD_PRIO_NONE; ERRORCHECK in both. Start-up only. Every pthread call is
 * checked; the reason names the resource. */
dbw_status_t dbw_pp_init(struct dbw_pp_mutex *m, const char *name, unsigned id, int ceiling,
                         bool protect, struct dbw_error *err);

/* Destroy an initialised, unlocked mutex. */
void dbw_pp_destroy(struct dbw_pp_mutex *m);

/* Tag the calling thread (copied). Call from the thread itself. */
void dbw_pp_thread_tag(const struct dbw_pp_thread_tag *tag);

/* Calling thread, at its start (before the schedule's gate opens): one lock
 * and unlock of a private PTHREAD_PRIO_PROTECT mutex with ceiling prio, so
 * that glibc allocates its per-thread priority-protection record
 * (__pthread_tpp_change_priority callocs it at a thread's first such lock)
 * now and no later lock allocates. A no-op when prio < 1 (not SCHED_FIFO).
 * Returns the first pthread error (0: done). */
int dbw_pp_thread_warm(int prio);

/* Remove the calling thread's tag. */
void dbw_pp_thread_untag(void);

/* The calling thread's tag, or NULL when untagged. */
const struct dbw_pp_thread_tag *dbw_pp_thread_current(void);

/* Lock m. DBW_E_PERM: untagged thread, non-RT thread in RT mode, or a task
 * that does not declare this resource (nothing locked). DBW_E_INVALID_ARG
 * (EINVAL: caller above the ceiling or not SCHED_FIFO), DBW_E_STATE
 * (EDEADLK: already held by the caller), DBW_E_INTERNAL otherwise. Every
 * failure is counted (m->faults, the task's lock_faults) and reported to the
 * tag's fault hook. The critical section is timed from here. */
dbw_status_t dbw_pp_lock(struct dbw_pp_mutex *m, struct dbw_error *err);

/* Unlock m (held by the caller). The critical section's length is compared
 * with the task's declared one (cs_overruns, cs_max_ns). Failures as above. */
dbw_status_t dbw_pp_unlock(struct dbw_pp_mutex *m, struct dbw_error *err);

#endif
