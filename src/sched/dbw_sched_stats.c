/* dbw_sched_stats.c: fixed-bin histograms, counters and the hard-miss policy. */
#include "sched/dbw_sched_stats.h"

#include <math.h>
#include <string.h>

#define SUB (1u << DBW_HIST_SUB_BITS)

unsigned dbw_hist_bin(int64_t v_ns)
{
    if (v_ns < (int64_t)SUB)
        return v_ns < 0 ? 0u : (unsigned)v_ns;
    uint64_t v = (uint64_t)v_ns;
    unsigned msb = 63u - (unsigned)__builtin_clzll(v);
    unsigned shift = msb - DBW_HIST_SUB_BITS;
    /* octave (msb - SUB_BITS + 1), sub-bucket from the SUB_BITS bits below the msb */
    uint64_t idx = (uint64_t)(msb - DBW_HIST_SUB_BITS + 1) * SUB + ((v >> shift) - SUB);
    return idx >= DBW_HIST_BINS ? DBW_HIST_BINS - 1 : (unsigned)idx;
}

int64_t dbw_hist_bin_upper(unsigned i)
{
    if (i < SUB)
        return (int64_t)i;
    if (i >= DBW_HIST_BINS - 1)
        return INT64_MAX;
    unsigned octave = i / SUB; /* >= 1 */
    unsigned sub = i % SUB;
    unsigned shift = octave - 1; /* msb - SUB_BITS */
    uint64_t lo = ((uint64_t)(SUB + sub)) << shift;
    return (int64_t)(lo + ((uint64_t)1 << shift) - 1);
}

void dbw_hist_reset(struct dbw_hist *h)
{
    memset(h, 0, sizeof *h);
}

void dbw_hist_add(struct dbw_hist *h, int64_t v_ns)
{
    if (v_ns < 0)
        v_ns = 0;
    h->bins[dbw_hist_bin(v_ns)]++;
    if (h->count == 0 || v_ns < h->min_ns)
        h->min_ns = v_ns;
    if (v_ns > h->max_ns)
        h->max_ns = v_ns;
    h->count++;
    h->sum_ns += v_ns;
}

int64_t dbw_hist_quantile(const struct dbw_hist *h, double p)
{
    if (!h || h->count == 0 || !(p > 0.0))
        return 0;
    if (p > 1.0)
        p = 1.0;
    uint64_t rank = (uint64_t)ceil(p * (double)h->count);
    if (rank < 1)
        rank = 1;
    uint64_t acc = 0;
    for (unsigned i = 0; i < DBW_HIST_BINS; i++) {
        acc += h->bins[i];
        if (acc >= rank) {
            int64_t u = dbw_hist_bin_upper(i);
            return u > h->max_ns ? h->max_ns : u;
        }
    }
    return h->max_ns;
}

void dbw_task_stats_reset(struct dbw_task_stats *st)
{
    memset(st, 0, sizeof *st);
}

static unsigned note_miss(struct dbw_task_stats *st, const struct dbw_task_desc *d, unsigned limit)
{
    unsigned f = DBW_STATS_MISS;
    st->misses++;
    st->consecutive_misses++;
    if (st->consecutive_misses > st->max_consecutive_misses)
        st->max_consecutive_misses = st->consecutive_misses;
    if (d->hard && limit > 0 && st->consecutive_misses == limit) {
        st->hard_trips++;
        f |= DBW_STATS_HARD_TRIP;
    }
    return f;
}

unsigned dbw_task_stats_record(struct dbw_task_stats *st, const struct dbw_task_desc *d,
                               unsigned hard_miss_limit, int64_t exec_ns, int64_t resp_ns,
                               int64_t rel_ns, dbw_time_ns release_ns)
{
    unsigned f = 0;
    st->jobs++;
    dbw_hist_add(&st->exec, exec_ns);
    if (st->resp.count == 0 || resp_ns > st->resp.max_ns)
        st->resp_max_release_ns = release_ns;
    dbw_hist_add(&st->resp, resp_ns);
    dbw_hist_add(&st->rel, rel_ns);
    if (exec_ns > d->budget_ns) {
        st->overruns++;
        f |= DBW_STATS_OVERRUN;
    }
    if (d->deadline_ns > 0 && resp_ns > d->deadline_ns)
        f |= note_miss(st, d, hard_miss_limit);
    else
        st->consecutive_misses = 0;
    return f;
}

unsigned dbw_task_stats_skip(struct dbw_task_stats *st, const struct dbw_task_desc *d,
                             unsigned hard_miss_limit, uint64_t n)
{
    unsigned f = 0;
    st->skipped += n;
    for (uint64_t i = 0; i < n; i++)
        f |= note_miss(st, d, hard_miss_limit);
    return f;
}

void dbw_task_stats_summarise(const struct dbw_task_stats *st, const struct dbw_task_desc *d,
                              int64_t last_end_ns, struct dbw_task_stats_summary *o)
{
    memset(o, 0, sizeof *o);
    o->jobs = st->jobs;
    o->overruns = st->overruns;
    o->misses = st->misses;
    o->skipped = st->skipped;
    o->hard_trips = st->hard_trips;
    o->lock_faults = st->lock_faults;
    o->cs_overruns = st->cs_overruns;
    o->refused = st->refused;
    o->consecutive_misses = st->consecutive_misses;
    o->max_consecutive_misses = st->max_consecutive_misses;
    o->exec_p50_ns = dbw_hist_quantile(&st->exec, 0.50);
    o->exec_p99_ns = dbw_hist_quantile(&st->exec, 0.99);
    o->exec_max_ns = st->exec.max_ns;
    o->resp_p50_ns = dbw_hist_quantile(&st->resp, 0.50);
    o->resp_p99_ns = dbw_hist_quantile(&st->resp, 0.99);
    o->resp_max_ns = st->resp.max_ns;
    o->rel_p50_ns = dbw_hist_quantile(&st->rel, 0.50);
    o->rel_p99_ns = dbw_hist_quantile(&st->rel, 0.99);
    o->rel_max_ns = st->rel.max_ns;
    o->resp_max_release_ns = st->resp_max_release_ns;
    o->budget_ns = d->budget_ns;
    o->deadline_ns = d->deadline_ns;
    memcpy(o->cs_max_ns, st->cs_max_ns, sizeof o->cs_max_ns);
    o->last_end_ns = last_end_ns;
}
