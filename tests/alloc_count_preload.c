/* alloc_count_preload.c: an LD_PRELOAD heap-allocation counter per thread, for
 * `make bench` (tools/bench-rt.sh): which threads of a running dbw-gatewayd
 * allocate after it told systemd READY=1.
 *
 *   LD_PRELOAD=build/lib/dbw-alloc-count.so DBW_ALLOC_OUT=FILE dbw-gatewayd ...
 *
 * It defines malloc, calloc, realloc, free and the aligned forms (forwarding
 * to glibc's __libc_* entry points; C++ operator new calls malloc, so it is
 * seen too) and sd_notify (forwarded to libsystemd's through dlsym). Counting
 * starts at the first sd_notify whose state contains "READY=1"; from then on
 * every allocation (malloc, calloc, the aligned forms, and a realloc) counts
 * one, with its size, for the calling thread, which is named by its kernel
 * name (pthread_setname_np: the daemon's threads are "dbw-TASK") and its
 * scheduling policy and priority at its first allocation after READY.
 * Counting stops at the first sd_notify with "STOPPING=1" (the daemon's
 * SIGTERM: the shutdown's own work is not the hot path). free is not
 * counted. mmap is not seen (the schedule's stacks are mapped before READY).
 * DBW_ALLOC_TRACE=NAME[,NAME...]: each counted allocation of the threads so named
 * also writes a backtrace (backtrace_symbols_fd) to stderr, to find it.
 *
 * At exit (a destructor; the daemon's normal exit after SIGTERM) it writes to
 * DBW_ALLOC_OUT (stderr when unset):
 *     # dbw-alloc-count: heap allocations after READY=1, per thread
 *     ready 1                     (0: READY=1 never came: nothing counted)
 *     thread TID NAME POLICY PRIO allocs N bytes B   (POLICY: fifo, rr, other)
 *     total allocs N bytes B threads T overflow O
 * Up to 256 threads are told apart; an allocation of a further thread counts
 * in `overflow` only. Not a test of its own: tools/bench-rt.sh prints the
 * table and names every real-time thread that allocated. */
#include <dlfcn.h>
#include <execinfo.h>
#include <sched.h>
#include <stdatomic.h>
#include <stddef.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/prctl.h>
#include <sys/syscall.h>
#include <unistd.h>

extern void *__libc_malloc(size_t n);
extern void *__libc_calloc(size_t k, size_t n);
extern void *__libc_realloc(void *p, size_t n);
extern void *__libc_memalign(size_t a, size_t n);
extern void __libc_free(void *p);

enum { ALLOC_MAX_THREADS = 256 };

struct alloc_slot {
    long tid;
    char name[16];
    int policy;
    int prio;
    int trace;
    atomic_ulong n;
    atomic_ulong bytes;
};

static struct alloc_slot alloc_slots[ALLOC_MAX_THREADS];
static atomic_int alloc_next;
static atomic_int alloc_armed;
static atomic_int alloc_ready_seen;
static atomic_ulong alloc_overflow;
static __thread int alloc_my_slot = -1;

/* NAME is one of DBW_ALLOC_TRACE's comma-separated names */
static int traced(const char *name)
{
    const char *tr = getenv("DBW_ALLOC_TRACE");
    size_t len = strlen(name);
    for (const char *p = tr; p && *p; p = strchr(p, ',') ? strchr(p, ',') + 1 : NULL)
        if (strncmp(p, name, len) == 0 && (p[len] == ',' || p[len] == 0))
            return 1;
    return 0;
}

static void alloc_count(size_t n)
{
    if (!atomic_load_explicit(&alloc_armed, memory_order_relaxed))
        return;
    if (alloc_my_slot < 0) {
        int i = atomic_fetch_add(&alloc_next, 1);
        if (i >= ALLOC_MAX_THREADS) {
            atomic_fetch_add(&alloc_overflow, 1);
            return;
        }
        alloc_slots[i].tid = syscall(SYS_gettid);
        (void)prctl(PR_GET_NAME, alloc_slots[i].name, 0, 0, 0);
        struct sched_param sp = {0};
        alloc_slots[i].policy = sched_getscheduler(0);
        (void)sched_getparam(0, &sp);
        alloc_slots[i].prio = sp.sched_priority;
        alloc_slots[i].trace = traced(alloc_slots[i].name);
        alloc_my_slot = i;
    }
    if (alloc_slots[alloc_my_slot].trace) {
        void *bt[24];
        int k = backtrace(bt, 24); /* libgcc_s is loaded by the constructor */
        char line[64];
        int len = snprintf(line, sizeof line, "dbw-alloc-count: %s: %zu bytes at\n",
                           alloc_slots[alloc_my_slot].name, n);
        if (len > 0 && write(2, line, (size_t)len) == (ssize_t)len)
            backtrace_symbols_fd(bt, k, 2);
    }
    atomic_fetch_add_explicit(&alloc_slots[alloc_my_slot].n, 1, memory_order_relaxed);
    atomic_fetch_add_explicit(&alloc_slots[alloc_my_slot].bytes, n, memory_order_relaxed);
}

void *malloc(size_t n)
{
    alloc_count(n);
    return __libc_malloc(n);
}

void *calloc(size_t k, size_t n)
{
    alloc_count(k * n);
    return __libc_calloc(k, n);
}

void *realloc(void *p, size_t n)
{
    alloc_count(n);
    return __libc_realloc(p, n);
}

void free(void *p)
{
    __libc_free(p);
}

void *memalign(size_t a, size_t n)
{
    alloc_count(n);
    return __libc_memalign(a, n);
}

void *aligned_alloc(size_t a, size_t n)
{
    alloc_count(n);
    return __libc_memalign(a, n);
}

int posix_memalign(void **out, size_t a, size_t n)
{
    if (a < sizeof(void *) || (a & (a - 1)) != 0)
        return 22; /* EINVAL */
    alloc_count(n);
    void *p = __libc_memalign(a, n);
    if (!p)
        return 12; /* ENOMEM */
    *out = p;
    return 0;
}

void *valloc(size_t n)
{
    alloc_count(n);
    return __libc_memalign((size_t)sysconf(_SC_PAGESIZE), n);
}

int sd_notify(int unset_environment, const char *state)
{
    if (state && strstr(state, "READY=1")) {
        atomic_store(&alloc_ready_seen, 1);
        atomic_store(&alloc_armed, 1);
    }
    if (state && strstr(state, "STOPPING=1"))
        atomic_store(&alloc_armed, 0);
    /* looked up once (dlsym may allocate): the daemon's first call is its
     * main thread's READY=1, before the supervisor's WATCHDOG=1 calls */
    static int (*_Atomic next)(int, const char *);
    int (*f)(int, const char *) = atomic_load(&next);
    if (!f) {
        f = (int (*)(int, const char *))dlsym(RTLD_NEXT, "sd_notify");
        atomic_store(&next, f);
    }
    return f ? f(unset_environment, state) : 0;
}

/* backtrace's first call loads libgcc_s (and allocates): done here, before READY */
__attribute__((constructor)) static void alloc_init(void)
{
    void *bt[2];
    if (getenv("DBW_ALLOC_TRACE"))
        (void)backtrace(bt, 2);
}

__attribute__((destructor)) static void alloc_report(void)
{
    atomic_store(&alloc_armed, 0); /* the report's own stdio allocations are not counted */
    const char *path = getenv("DBW_ALLOC_OUT");
    FILE *f = path && *path ? fopen(path, "w") : stderr;
    if (!f)
        f = stderr;
    int used = atomic_load(&alloc_next);
    if (used > ALLOC_MAX_THREADS)
        used = ALLOC_MAX_THREADS;
    unsigned long tn = 0, tb = 0;
    fprintf(f, "# dbw-alloc-count: heap allocations after READY=1, per thread\n");
    fprintf(f, "ready %d\n", atomic_load(&alloc_ready_seen));
    for (int i = 0; i < used; i++) {
        unsigned long n = atomic_load(&alloc_slots[i].n), b = atomic_load(&alloc_slots[i].bytes);
        int po = alloc_slots[i].policy;
        fprintf(f, "thread %ld %s %s %d allocs %lu bytes %lu\n", alloc_slots[i].tid,
                alloc_slots[i].name[0] ? alloc_slots[i].name : "-",
                po == SCHED_FIFO ? "fifo"
                : po == SCHED_RR ? "rr"
                                 : "other",
                alloc_slots[i].prio, n, b);
        tn += n;
        tb += b;
    }
    fprintf(f, "total allocs %lu bytes %lu threads %d overflow %lu\n", tn, tb, used,
            atomic_load(&alloc_overflow));
    if (f != stderr)
        fclose(f);
}
