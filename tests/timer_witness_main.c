/* timer_witness_main.c: dbw-timer-witness, a HIL instrument (not installed on
 * a vehicle). It measures whether a CPU of the TCG VM delivers timers on time,
 * from a thread no program of this project can hold off: one thread pinned to
 * --cpu at SCHED_FIFO --priority (above every task of the daemon's table and
 * of dbw-plant) sleeps to absolute releases every --period-ms and writes one
 * line for each wake-up later than --gap-ms:
 *
 *   late CPU T_RELEASE_S T_WAKE_S LATE_MS
 *
 * (T_* in CLOCK_REALTIME seconds, the clock of a `candump -L` capture). A
 * wake-up that late means the CPU ran nothing of user space at or above that
 * priority for that long: the guest kernel or the VM stopped it. The HIL
 * scripts tie a daemon-side watchdog trip to such a line (tests/hil/stall.sh).
 * On SIGTERM or SIGINT it writes "end CPU WAKEUPS MAX_LATE_MS" and exits 0.
 *
 * Usage: dbw-timer-witness --cpu N --out FILE [--priority P] [--period-ms MS]
 *        [--gap-ms MS]   (defaults: priority 48, period 5 ms, gap 50 ms)
 */
#include <errno.h>
#include <pthread.h>
#include <sched.h>
#include <signal.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/mman.h>
#include <time.h>

#include "common/dbw_version.h"

static volatile sig_atomic_t stop_flag;

static void on_signal(int sig)
{
    (void)sig;
    stop_flag = 1;
}

static int64_t now_ns(clockid_t c)
{
    struct timespec ts;
    clock_gettime(c, &ts);
    return (int64_t)ts.tv_sec * 1000000000 + ts.tv_nsec;
}

/* Parse a positive integer option value no larger than max; exit 2 naming the
 * option otherwise. */
static long opt_long(const char *name, const char *v, long max)
{
    char *end = NULL;
    errno = 0;
    long x = v ? strtol(v, &end, 10) : -1;
    if (!v || errno || end == v || *end || x < 0 || x > max) {
        fprintf(stderr, "dbw-timer-witness: %s needs an integer 0..%ld (got '%s')\n", name, max,
                v ? v : "");
        exit(2);
    }
    return x;
}

int main(int argc, char **argv)
{
    if (dbw_version_arg(argc, argv, "dbw-timer-witness"))
        return 0;
    long cpu = -1, prio = 48, period_ms = 5, gap_ms = 50;
    const char *out = NULL;
    for (int i = 1; i < argc; i += 2) { /* every option takes a value */
        const char *a = argv[i], *v = i + 1 < argc ? argv[i + 1] : NULL;
        if (!strcmp(a, "--cpu"))
            cpu = opt_long(a, v, CPU_SETSIZE - 1);
        else if (!strcmp(a, "--priority"))
            prio = opt_long(a, v, 99);
        else if (!strcmp(a, "--period-ms"))
            period_ms = opt_long(a, v, 1000);
        else if (!strcmp(a, "--gap-ms"))
            gap_ms = opt_long(a, v, 100000);
        else if (!strcmp(a, "--out"))
            out = v;
        else {
            fprintf(stderr,
                    "dbw-timer-witness: unknown option '%s' (usage: --cpu N --out FILE "
                    "[--priority P] [--period-ms MS] [--gap-ms MS])\n",
                    a);
            return 2;
        }
    }
    if (cpu < 0 || !out || period_ms < 1 || prio < 1) {
        fprintf(stderr, "dbw-timer-witness: --cpu N and --out FILE are required; period and "
                        "priority at least 1\n");
        return 2;
    }
    FILE *f = fopen(out, "w");
    if (!f) {
        fprintf(stderr, "dbw-timer-witness: %s: %s\n", out, strerror(errno));
        return 2;
    }
    setvbuf(f, NULL, _IOLBF, 0);
    cpu_set_t set;
    CPU_ZERO(&set);
    CPU_SET((int)cpu, &set);
    if (sched_setaffinity(0, sizeof set, &set) != 0) {
        fprintf(stderr, "dbw-timer-witness: CPU %ld: %s\n", cpu, strerror(errno));
        return 2;
    }
    struct sched_param sp = {.sched_priority = (int)prio};
    if (sched_setscheduler(0, SCHED_FIFO, &sp) != 0) {
        fprintf(stderr, "dbw-timer-witness: SCHED_FIFO %ld: %s\n", prio, strerror(errno));
        return 2;
    }
    if (mlockall(MCL_CURRENT | MCL_FUTURE) != 0) {
        fprintf(stderr, "dbw-timer-witness: mlockall: %s\n", strerror(errno));
        return 2;
    }
    struct sigaction sa;
    memset(&sa, 0, sizeof sa);
    sa.sa_handler = on_signal;
    sigaction(SIGTERM, &sa, NULL);
    sigaction(SIGINT, &sa, NULL);

    const int64_t period_ns = (int64_t)period_ms * 1000000, gap_ns = (int64_t)gap_ms * 1000000;
    int64_t next = now_ns(CLOCK_MONOTONIC) + period_ns;
    unsigned long long wakeups = 0;
    int64_t max_late = 0;
    while (!stop_flag) {
        struct timespec ts = {.tv_sec = next / 1000000000, .tv_nsec = next % 1000000000};
        int rc = clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, NULL);
        if (rc == EINTR)
            continue;
        int64_t mono = now_ns(CLOCK_MONOTONIC), real = now_ns(CLOCK_REALTIME);
        int64_t late = mono - next;
        wakeups++;
        if (late > max_late)
            max_late = late;
        if (late > gap_ns)
            fprintf(f, "late %ld %.6f %.6f %.1f\n", cpu, (double)(real - late) / 1e9,
                    (double)real / 1e9, (double)late / 1e6);
        next += period_ns;
        if (next < mono) /* skip the releases a stall swallowed */
            next += ((mono - next) / period_ns + 1) * period_ns;
    }
    fprintf(f, "end %ld %llu %.1f\n", cpu, wakeups, (double)max_late / 1e6);
    fclose(f);
    return 0;
}
