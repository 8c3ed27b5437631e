/* dbw_sched_stats.h: timing protection of one task, without allocation.
 *
 * Per task: histograms of execution time (CPU time of a job) and response
 * time (release -> end) with fixed log-linear bins (16 per power of two,
 * values in ns, so a percentile is exact to within 1/16 = 6.25% of its value);
 * counters of jobs, overruns (execution > budget), deadline misses
 * (response > deadline, skipped releases included), consecutive misses, lock
 * faults and the longest critical section measured per resource. A task's
 * statistics have one writer: the thread running the task. A summary is
 * published through a dbw_mbox_latest (seqlock) for readers on other threads.
 *
 * Hard-miss policy: for a hard task, when the consecutive misses reach
 * hard_miss_limit (N > 0), dbw_task_stats_record() reports DBW_STATS_HARD_TRIP
 * once for that streak; the runtime raises a sticky fault and calls the
 * daemon's callback (which brings a controlled stop). */
#ifndef DBW_SCHED_STATS_H
#define DBW_SCHED_STATS_H

#include <stdbool.h>
#include <stdint.h>

#include "common/dbw_time.h"
#include "sched/dbw_sched_table.h"

#define DBW_HIST_SUB_BITS 4
#define DBW_HIST_BINS 512 /* covers 0 .. 2^35 ns (34 s); larger values land in the last bin */

struct dbw_hist {
    uint32_t bins[DBW_HIST_BINS];
    uint64_t count;
    int64_t max_ns;
    int64_t min_ns;
    int64_t sum_ns;
};

/* Empty the histogram. */
void dbw_hist_reset(struct dbw_hist *h);

/* Add one sample (negative values count as 0). O(1), no allocation. */
void dbw_hist_add(struct dbw_hist *h, int64_t v_ns);

/* Bin index of v_ns and the largest value that falls in bin i (both pure). */
unsigned dbw_hist_bin(int64_t v_ns);
int64_t dbw_hist_bin_upper(unsigned i);

/* The p-quantile (0 < p <= 1) as the upper edge of the bin holding the
 * ceil(p * count)-th smallest sample, clamped to the exact maximum: never
 * below the true quantile, at most 6.25% above it. 0 when empty. */
int64_t dbw_hist_quantile(const struct dbw_hist *h, double p);

enum {
    DBW_STATS_OVERRUN = 1u << 0,   /* execution > budget */
    DBW_STATS_MISS = 1u << 1,      /* response > deadline */
    DBW_STATS_HARD_TRIP = 1u << 2, /* hard task reached hard_miss_limit consecutive misses */
};

struct dbw_task_stats {
    struct dbw_hist exec, resp;
    struct dbw_hist rel; /* release latency: job start - release (the scheduler's jitter) */
    dbw_time_ns
        resp_max_release_ns; /* CLOCK_MONOTONIC release of the job with the longest response */
    uint64_t jobs;
    uint64_t overruns;
    uint64_t misses;
    uint64_t skipped; /* releases skipped because the task was more than a period late */
    uint32_t consecutive_misses;
    uint32_t max_consecutive_misses;
    uint64_t hard_trips;
    uint64_t lock_faults;
    uint64_t cs_overruns;                 /* critical sections longer than declared */
    int64_t cs_max_ns[DBW_SCHED_MAX_RES]; /* longest measured critical section per resource */
    uint64_t refused;                     /* aperiodic: posts refused (state) or dropped */
};

/* What readers see (a copy published after every job). */
struct dbw_task_stats_summary {
    uint64_t jobs, overruns, misses, skipped, hard_trips, lock_faults, cs_overruns, refused;
    uint32_t consecutive_misses, max_consecutive_misses;
    int64_t exec_p50_ns, exec_p99_ns, exec_max_ns;
    int64_t resp_p50_ns, resp_p99_ns, resp_max_ns;
    int64_t rel_p50_ns, rel_p99_ns, rel_max_ns; /* release latency (start - release) */
    dbw_time_ns resp_max_release_ns; /* release of the worst response (CLOCK_MONOTONIC) */
    int64_t budget_ns, deadline_ns;
    int64_t cs_max_ns[DBW_SCHED_MAX_RES];
    int64_t last_end_ns; /* CLOCK_MONOTONIC end of the last job (progress for the supervisor) */
};

/* Zero every counter and histogram. */
void dbw_task_stats_reset(struct dbw_task_stats *st);

/* Account one job of task d released at release_ns (CLOCK_MONOTONIC): exec_ns
 * of CPU time, response resp_ns from its release, release latency rel_ns
 * (start - release: how late the thread began, which the job cannot help).
 * The release of the longest response is kept (to find it in a bus capture).
 * hard_miss_limit: N consecutive misses of a hard task trip the policy (0
 * disables). Returns a mask of DBW_STATS_* flags. Pure apart from *st; no
 * allocation. */
unsigned dbw_task_stats_record(struct dbw_task_stats *st, const struct dbw_task_desc *d,
                               unsigned hard_miss_limit, int64_t exec_ns, int64_t resp_ns,
                               int64_t rel_ns, dbw_time_ns release_ns);

/* Account n releases that were skipped (each is a deadline miss). Same
 * return value and policy as dbw_task_stats_record. */
unsigned dbw_task_stats_skip(struct dbw_task_stats *st, const struct dbw_task_desc *d,
                             unsigned hard_miss_limit, uint64_t n);

/* Fill a summary (percentiles computed here: O(bins)). */
void dbw_task_stats_summarise(const struct dbw_task_stats *st, const struct dbw_task_desc *d,
                              int64_t last_end_ns, struct dbw_task_stats_summary *out);

#endif
