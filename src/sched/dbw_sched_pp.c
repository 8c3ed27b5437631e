/* dbw_sched_pp.c: PTHREAD_PRIO_PROTECT mutexes with checked results. */
#include "sched/dbw_sched_pp.h"

#include <errno.h>
#include <string.h>
#include <time.h>

/* The calling thread's tag: per-thread state, not a shared global. */
static _Thread_local struct dbw_pp_thread_tag thread_tag;

static int64_t mono_ns(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (int64_t)ts.tv_sec * 1000000000 + ts.tv_nsec;
}

dbw_status_t dbw_pp_init(struct dbw_pp_mutex *m, const char *name, unsigned id, int ceiling,
                         bool protect, struct dbw_error *err)
{
    pthread_mutexattr_t a;
    int rc;
    if (!m || !name || id >= DBW_SCHED_MAX_RES)
        return dbw_error_set(err, DBW_E_INVALID_ARG, "pp mutex: bad arguments");
    memset(m, 0, sizeof *m);
    if ((rc = pthread_mutexattr_init(&a)) != 0)
        return dbw_error_set(err, DBW_E_INTERNAL, "resource %s: pthread_mutexattr_init: %s", name,
                             strerror(rc));
    if ((rc = pthread_mutexattr_settype(&a, PTHREAD_MUTEX_ERRORCHECK)) != 0) {
        pthread_mutexattr_destroy(&a);
        return dbw_error_set(err, DBW_E_INTERNAL, "resource %s: settype ERRORCHECK: %s", name,
                             strerror(rc));
    }
    if ((rc = pthread_mutexattr_setprotocol(&a, protect ? PTHREAD_PRIO_PROTECT
                                                        : PTHREAD_PRIO_NONE)) != 0) {
        pthread_mutexattr_destroy(&a);
        return dbw_error_set(err, DBW_E_INTERNAL, "resource %s: setprotocol %s: %s", name,
                             protect ? "PTHREAD_PRIO_PROTECT" : "PTHREAD_PRIO_NONE", strerror(rc));
    }
    if (protect && (rc = pthread_mutexattr_setprioceiling(&a, ceiling)) != 0) {
        pthread_mutexattr_destroy(&a);
        return dbw_error_set(err, DBW_E_RANGE, "resource %s: setprioceiling %d: %s", name, ceiling,
                             strerror(rc));
    }
    rc = pthread_mutex_init(&m->m, &a);
    pthread_mutexattr_destroy(&a);
    if (rc != 0)
        return dbw_error_set(err, DBW_E_INTERNAL, "resource %s: pthread_mutex_init: %s", name,
                             strerror(rc));
    m->name = name;
    m->id = id;
    m->ceiling = ceiling;
    m->protect = protect;
    m->inited = true;
    atomic_init(&m->faults, 0);
    return DBW_OK;
}

void dbw_pp_destroy(struct dbw_pp_mutex *m)
{
    if (m && m->inited) {
        pthread_mutex_destroy(&m->m);
        m->inited = false;
    }
}

void dbw_pp_thread_tag(const struct dbw_pp_thread_tag *tag)
{
    if (tag) {
        thread_tag = *tag;
        thread_tag.tagged = true;
    }
}

int dbw_pp_thread_warm(int prio)
{
    if (prio < 1)
        return 0;
    pthread_mutexattr_t a;
    pthread_mutex_t m;
    int rc = pthread_mutexattr_init(&a);
    if (rc)
        return rc;
    if ((rc = pthread_mutexattr_setprotocol(&a, PTHREAD_PRIO_PROTECT)) == 0 &&
        (rc = pthread_mutexattr_setprioceiling(&a, prio)) == 0 &&
        (rc = pthread_mutex_init(&m, &a)) == 0) {
        if ((rc = pthread_mutex_lock(&m)) == 0)
            rc = pthread_mutex_unlock(&m);
        (void)pthread_mutex_destroy(&m);
    }
    (void)pthread_mutexattr_destroy(&a);
    return rc;
}

void dbw_pp_thread_untag(void)
{
    memset(&thread_tag, 0, sizeof thread_tag);
}

const struct dbw_pp_thread_tag *dbw_pp_thread_current(void)
{
    return thread_tag.tagged ? &thread_tag : NULL;
}

/* Count and report a fault of the calling thread. */
static dbw_status_t fault(struct dbw_pp_mutex *m, struct dbw_error *err, dbw_status_t st,
                          const char *fmt, const char *what, int rc)
{
    struct dbw_error local;
    struct dbw_pp_thread_tag *t = &thread_tag;
    const char *task = t->tagged && t->desc ? t->desc->name : "untagged thread";
    dbw_error_set(&local, st, fmt, m->name, task, what, rc ? strerror(rc) : "");
    if (m->inited)
        atomic_fetch_add_explicit(&m->faults, 1, memory_order_relaxed);
    if (t->tagged && t->stats)
        t->stats->lock_faults++;
    if (t->tagged && t->on_fault)
        t->on_fault(t->fault_ctx, t->task, st, local.msg);
    if (err)
        *err = local;
    return st;
}

static dbw_status_t map_rc(int rc)
{
    switch (rc) {
    case EINVAL: return DBW_E_INVALID_ARG;
    case EDEADLK: return DBW_E_STATE;
    case EPERM: return DBW_E_PERM;
    default: return DBW_E_INTERNAL;
    }
}

static const char *rc_hint(int rc)
{
    switch (rc) {
    case EINVAL: return "caller priority above the ceiling or not SCHED_FIFO";
    case EDEADLK: return "already held by this thread";
    case EPERM: return "not held by this thread";
    default: return "unexpected";
    }
}

dbw_status_t dbw_pp_lock(struct dbw_pp_mutex *m, struct dbw_error *err)
{
    if (!m || !m->inited)
        return dbw_error_set(err, DBW_E_INVALID_ARG, "pp lock: resource not initialised");
    struct dbw_pp_thread_tag *t = &thread_tag;
    if (!t->tagged)
        return fault(m, err, DBW_E_PERM, "lock of %s refused: %s is not a scheduler thread%s%s", "",
                     0);
    if (m->protect && !t->rt)
        return fault(m, err, DBW_E_PERM,
                     "lock of %s refused: %s is not an RT thread in RT mode%s%s", "", 0);
    if (!(t->uses_mask & (1u << m->id)))
        return fault(m, err, DBW_E_PERM,
                     "lock of %s refused: task %s does not declare it in the table%s%s", "", 0);
    int rc = pthread_mutex_lock(&m->m);
    if (rc != 0)
        return fault(m, err, map_rc(rc), "lock of %s by %s failed: %s: %s", rc_hint(rc), rc);
    t->lock_start_ns[m->id] = mono_ns();
    return DBW_OK;
}

dbw_status_t dbw_pp_unlock(struct dbw_pp_mutex *m, struct dbw_error *err)
{
    if (!m || !m->inited)
        return dbw_error_set(err, DBW_E_INVALID_ARG, "pp unlock: resource not initialised");
    struct dbw_pp_thread_tag *t = &thread_tag;
    int64_t t1 = mono_ns();
    int rc = pthread_mutex_unlock(&m->m);
    if (rc != 0)
        return fault(m, err, map_rc(rc), "unlock of %s by %s failed: %s: %s", rc_hint(rc), rc);
    if (t->tagged && t->stats && t->desc) {
        int64_t len = t1 - t->lock_start_ns[m->id];
        if (len > t->stats->cs_max_ns[m->id])
            t->stats->cs_max_ns[m->id] = len;
        for (unsigned u = 0; u < t->desc->n_uses; u++)
            if (t->desc->uses[u].res == m->id && len > t->desc->uses[u].cs_ns)
                t->stats->cs_overruns++;
    }
    return DBW_OK;
}
