/* dbw_sched_table.c: pure checks of a task table (ceilings re-derived). */
#include "sched/dbw_sched_table.h"

#include <stdio.h>
#include <string.h>

int dbw_sched_table_ceiling(const struct dbw_task_table *t, unsigned res)
{
    int c = 0;
    if (!t || res >= t->n_resources)
        return 0;
    for (unsigned i = 0; i < t->n_tasks; i++) {
        const struct dbw_task_desc *d = &t->tasks[i];
        for (unsigned u = 0; u < d->n_uses && u < DBW_SCHED_MAX_USES; u++)
            if (d->uses[u].res == res && d->priority > c)
                c = d->priority;
    }
    return c;
}

int dbw_sched_table_find(const struct dbw_task_table *t, const char *name)
{
    if (!t || !name)
        return -1;
    for (unsigned i = 0; i < t->n_tasks; i++)
        if (t->tasks[i].name && strcmp(t->tasks[i].name, name) == 0)
            return (int)i;
    return -1;
}

dbw_status_t dbw_sched_table_validate(const struct dbw_task_table *t, struct dbw_error *err)
{
    if (!t || !t->tasks || t->n_tasks == 0)
        return dbw_error_set(err, DBW_E_INVALID_ARG, "task table: no tasks");
    if (t->n_tasks > DBW_SCHED_MAX_TASKS)
        return dbw_error_set(err, DBW_E_RANGE, "task table: %u tasks, at most %d", t->n_tasks,
                             DBW_SCHED_MAX_TASKS);
    if (t->n_resources > DBW_SCHED_MAX_RES || (t->n_resources && !t->resources))
        return dbw_error_set(err, DBW_E_RANGE, "task table: %u resources, at most %d",
                             t->n_resources, DBW_SCHED_MAX_RES);
    bool any_aperiodic = false;
    for (unsigned i = 0; i < t->n_tasks; i++) {
        const struct dbw_task_desc *d = &t->tasks[i];
        const char *n = d->name ? d->name : "(unnamed)";
        if (!d->name)
            return dbw_error_set(err, DBW_E_INVALID_ARG, "task %u has no name", i);
        if (d->kind != DBW_TASK_PERIODIC && d->kind != DBW_TASK_SPORADIC &&
            d->kind != DBW_TASK_APERIODIC)
            return dbw_error_set(err, DBW_E_INVALID_ARG, "task %s: unknown kind %d", n,
                                 (int)d->kind);
        if (d->priority < DBW_SCHED_PRIO_MIN || d->priority > DBW_SCHED_PRIO_MAX)
            return dbw_error_set(err, DBW_E_RANGE, "task %s: priority %d outside %d..%d", n,
                                 d->priority, DBW_SCHED_PRIO_MIN, DBW_SCHED_PRIO_MAX);
        if (d->budget_ns <= 0)
            return dbw_error_set(err, DBW_E_RANGE, "task %s: budget must be > 0", n);
        if (d->kind == DBW_TASK_APERIODIC) {
            any_aperiodic = true;
            if (d->priority != t->server_priority)
                return dbw_error_set(err, DBW_E_INVALID_ARG,
                                     "task %s: aperiodic job at priority %d, server at %d", n,
                                     d->priority, t->server_priority);
        } else {
            if (d->period_ns <= 0)
                return dbw_error_set(err, DBW_E_RANGE, "task %s: period must be > 0", n);
            if (d->deadline_ns <= 0 || d->deadline_ns > d->period_ns)
                return dbw_error_set(err, DBW_E_RANGE, "task %s: deadline must be in (0, period]",
                                     n);
            if (d->offset_ns < 0 || d->offset_ns >= d->period_ns)
                return dbw_error_set(err, DBW_E_RANGE, "task %s: offset must be in [0, period)", n);
            for (unsigned j = 0; j < i; j++)
                if (t->tasks[j].kind != DBW_TASK_APERIODIC && t->tasks[j].priority == d->priority)
                    return dbw_error_set(err, DBW_E_INVALID_ARG,
                                         "tasks %s and %s share priority %d", t->tasks[j].name, n,
                                         d->priority);
        }
        if (d->response_bound_ns > 0 && d->deadline_ns > 0 && d->response_bound_ns > d->deadline_ns)
            return dbw_error_set(err, DBW_E_UNSCHEDULABLE,
                                 "task %s: response bound %lld us beyond its deadline %lld us", n,
                                 (long long)(d->response_bound_ns / 1000),
                                 (long long)(d->deadline_ns / 1000));
        if (d->n_uses > DBW_SCHED_MAX_USES)
            return dbw_error_set(err, DBW_E_RANGE, "task %s: %u resource uses, at most %d", n,
                                 d->n_uses, DBW_SCHED_MAX_USES);
        for (unsigned u = 0; u < d->n_uses; u++) {
            if (d->uses[u].res >= t->n_resources)
                return dbw_error_set(err, DBW_E_RANGE, "task %s: resource index %u out of range", n,
                                     d->uses[u].res);
            if (d->uses[u].cs_ns <= 0 || d->uses[u].cs_ns > d->budget_ns)
                return dbw_error_set(err, DBW_E_RANGE,
                                     "task %s: critical section on %s must be in (0, budget]", n,
                                     t->resources[d->uses[u].res].name);
        }
    }
    if (any_aperiodic) {
        if (t->server_priority < DBW_SCHED_PRIO_MIN || t->server_priority > DBW_SCHED_PRIO_MAX)
            return dbw_error_set(err, DBW_E_RANGE, "server priority %d outside %d..%d",
                                 t->server_priority, DBW_SCHED_PRIO_MIN, DBW_SCHED_PRIO_MAX);
        for (unsigned i = 0; i < t->n_tasks; i++)
            if (t->tasks[i].kind != DBW_TASK_APERIODIC &&
                t->tasks[i].priority <= t->server_priority)
                return dbw_error_set(err, DBW_E_INVALID_ARG,
                                     "task %s: priority %d not above the background server's %d",
                                     t->tasks[i].name, t->tasks[i].priority, t->server_priority);
    }
    for (unsigned r = 0; r < t->n_resources; r++) {
        int c = dbw_sched_table_ceiling(t, r);
        const char *rn = t->resources[r].name ? t->resources[r].name : "(unnamed)";
        if (c == 0)
            return dbw_error_set(err, DBW_E_INVALID_ARG, "resource %s has no user", rn);
        if (t->resources[r].ceiling != c)
            return dbw_error_set(err, DBW_E_INVALID_ARG,
                                 "resource %s: stored ceiling %d, but its users give %d", rn,
                                 t->resources[r].ceiling, c);
    }
    return DBW_OK;
}

static const char *kind_name(enum dbw_task_kind k)
{
    switch (k) {
    case DBW_TASK_PERIODIC: return "periodic";
    case DBW_TASK_SPORADIC: return "sporadic";
    case DBW_TASK_APERIODIC: return "aperiodic";
    }
    return "?";
}

void dbw_sched_table_print(const struct dbw_task_table *t, FILE *out)
{
    if (!t || !out)
        return;
    fprintf(out, "%-11s %-9s %4s %4s %9s %9s %9s %9s %9s  resources\n", "task", "kind", "prio",
            "crit", "T_us", "D_us", "C_us", "B_us", "R_us");
    for (unsigned i = 0; i < t->n_tasks; i++) {
        const struct dbw_task_desc *d = &t->tasks[i];
        fprintf(out, "%-11s %-9s %4d %4s %9lld %9lld %9lld %9lld %9lld ", d->name,
                kind_name(d->kind), d->priority, d->hard ? "hard" : "soft",
                (long long)(d->period_ns / 1000), (long long)(d->deadline_ns / 1000),
                (long long)(d->budget_ns / 1000), (long long)(d->blocking_ns / 1000),
                (long long)(d->response_bound_ns / 1000));
        if (d->n_uses == 0)
            fprintf(out, " -");
        for (unsigned u = 0; u < d->n_uses && u < DBW_SCHED_MAX_USES; u++)
            if (d->uses[u].res < t->n_resources)
                fprintf(out, " %s:%lldus", t->resources[d->uses[u].res].name,
                        (long long)(d->uses[u].cs_ns / 1000));
        fprintf(out, "%s\n", d->stopped_only ? "  (only when stopped)" : "");
    }
    for (unsigned r = 0; r < t->n_resources; r++)
        fprintf(out, "resource %-8s ceiling %2d  %s\n", t->resources[r].name,
                t->resources[r].ceiling,
                t->resources[r].description ? t->resources[r].description : "");
    fprintf(out, "server priority %d, utilisation %.4f\n", t->server_priority,
            (double)t->utilisation_ppm / 1e6);
}
