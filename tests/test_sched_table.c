/* test_sched_table.c: the shipped task table and the offline checker
 * (tools/schedgen.py, run as a subprocess from the repository root). */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>

#include <cmocka.h>
#include "dbw_test_tmpdir.h"

#include "dbw_test_assert.h"
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include "dbw_task_table.h"
#include "sched/dbw_sched_table.h"

static const struct dbw_task_table *T = &dbw_task_table;

static int prio_of(const char *name)
{
    int i = dbw_sched_table_find(T, name);
    assert_true(i >= 0);
    return T->tasks[i].priority;
}

static void shipped_table_has_the_paper_task_set(void **state)
{
    (void)state;
    static const char *const paper[] = {"tau1", "J2", "J3",   "tau4", "J5",
                                        "J6",   "J7", "tau8", "tau9"};
    for (unsigned i = 0; i < 9; i++)
        assert_true(dbw_sched_table_find(T, paper[i]) >= 0);
    const struct dbw_task_desc *d;
    d = &T->tasks[DBW_TASK_TAU1];
    assert_int_equal(d->kind, DBW_TASK_PERIODIC);
    assert_true(d->hard);
    assert_int_equal(d->period_ns, 50 * 1000000LL); /* MPC triggered every 50 ms (VI-D) */
    assert_true(T->tasks[DBW_TASK_TAU8].hard && T->tasks[DBW_TASK_TAU9].hard);
    assert_false(T->tasks[DBW_TASK_TAU4].hard);
    assert_int_equal(T->tasks[DBW_TASK_J2].kind, DBW_TASK_APERIODIC);
    assert_true(T->tasks[DBW_TASK_J3].stopped_only && T->tasks[DBW_TASK_J5].stopped_only);
    assert_false(T->tasks[DBW_TASK_J6].stopped_only || T->tasks[DBW_TASK_J7].stopped_only);
    /* periodic deadlines equal periods (Section VI) */
    for (unsigned i = 0; i < T->n_tasks; i++)
        if (T->tasks[i].kind == DBW_TASK_PERIODIC)
            assert_int_equal(T->tasks[i].deadline_ns, T->tasks[i].period_ns);
}

static void shipped_table_is_schedulable_and_valid(void **state)
{
    (void)state;
    struct dbw_error e = {0};
    assert_status_err(dbw_sched_table_validate(T, &e), DBW_OK, &e);
    for (unsigned i = 0; i < T->n_tasks; i++) {
        const struct dbw_task_desc *d = &T->tasks[i];
        assert_true(d->priority >= 1 && d->priority <= 49);
        if (d->deadline_ns > 0) {
            assert_true(d->response_bound_ns > 0);
            assert_true(d->response_bound_ns <= d->deadline_ns);
        }
        assert_true(d->response_bound_ns >= d->budget_ns + d->blocking_ns);
    }
    assert_true(T->utilisation_ppm < 1000000);
}

/* Expected values derived by hand from src/sched/tasks.tbl (re-derive them
 * when the table changes), not recomputed with the code under test:
 *   priorities: auto_top 45, deadline monotonic, ties hard before soft:
 *     canrx D 1 ms -> 45, cantx D 5 ms -> 44, tau8 D 10 ms -> 43,
 *     tau9 D 20 ms hard -> 42, tau4 D 20 ms soft -> 41, tau1 D 50 ms -> 40,
 *     supervisor D 100 ms -> 39; J2..J7 run in the server at priority 1.
 *   ceilings = max priority of the users (the "uses" column):
 *     model   tau8 43, tau9 42, tau1 40, J2 1 -> 43
 *     integ   tau4 41, tau1 40              -> 41
 *     horizon tau8 43, tau1 40              -> 43 */
static void ceilings_are_the_max_priority_of_the_users(void **state)
{
    (void)state;
    static const struct {
        const char *name;
        int prio;
    } want[] = {{"canrx", 45}, {"cantx", 44}, {"tau8", 43},       {"tau9", 42},
                {"tau4", 41},  {"tau1", 40},  {"supervisor", 39}, {"J2", 1},
                {"J3", 1},     {"J5", 1},     {"J6", 1},          {"J7", 1}};
    assert_int_equal(T->n_tasks, sizeof want / sizeof want[0]);
    for (unsigned i = 0; i < sizeof want / sizeof want[0]; i++)
        assert_int_equal(prio_of(want[i].name), want[i].prio);
    assert_int_equal(T->server_priority, 1);
    assert_int_equal(T->n_resources, 3);
    assert_int_equal(T->resources[DBW_RES_MODEL].ceiling, 43);
    assert_int_equal(T->resources[DBW_RES_INTEG].ceiling, 41);
    assert_int_equal(T->resources[DBW_RES_HORIZON].ceiling, 43);
    assert_int_equal(dbw_sched_table_ceiling(T, DBW_RES_MODEL), 43);
    assert_int_equal(dbw_sched_table_ceiling(T, DBW_RES_INTEG), 41);
    assert_int_equal(dbw_sched_table_ceiling(T, DBW_RES_HORIZON), 43);
    assert_int_equal(dbw_sched_table_ceiling(T, DBW_RES_COUNT), 0); /* out of range */
    assert_int_equal(dbw_sched_table_ceiling(NULL, 0), 0);
}

/* dbw_sched_table_ceiling on a small hand-written table: r0 used by the
 * priority-30 and priority-10 tasks -> 30 (the highest user, not the first
 * or the last); r1 used only by the aperiodic job -> the server's 2; r2 used
 * by nobody -> 0 (and validate refuses it); the highest user holding r3 as
 * its second use -> 20; an entry past n_tasks is no user. */
static void ceiling_of_a_hand_written_table(void **state)
{
    (void)state;
    static const struct dbw_res_desc res[4] = {
        {"r0", "", 30}, {"r1", "", 2}, {"r2", "", 0}, {"r3", "", 20}};
    /* five entries, but the table holds the first four: the fifth (a
     * priority-45 user of r0) is not a user */
    static const struct dbw_task_desc tasks[5] = {
        {.name = "lo",
         .kind = DBW_TASK_PERIODIC,
         .period_ns = 20000000,
         .deadline_ns = 20000000,
         .priority = 10,
         .budget_ns = 1000000,
         .n_uses = 1,
         .uses = {{0, 100000}}},
        {.name = "hi",
         .kind = DBW_TASK_PERIODIC,
         .period_ns = 7000000,
         .deadline_ns = 7000000,
         .priority = 30,
         .budget_ns = 1000000,
         .n_uses = 1,
         .uses = {{0, 100000}}},
        {.name = "mid",
         .kind = DBW_TASK_PERIODIC,
         .period_ns = 12000000,
         .deadline_ns = 12000000,
         .priority = 20,
         .budget_ns = 1000000,
         .n_uses = 2,
         .uses = {{0, 100000}, {3, 100000}}},
        {.name = "job",
         .kind = DBW_TASK_APERIODIC,
         .priority = 2,
         .budget_ns = 1000000,
         .n_uses = 1,
         .uses = {{1, 100000}}},
        {.name = "ghost",
         .kind = DBW_TASK_PERIODIC,
         .period_ns = 5000000,
         .deadline_ns = 5000000,
         .priority = 45,
         .budget_ns = 1000000,
         .n_uses = 1,
         .uses = {{0, 100000}}},
    };
    struct dbw_task_table t = {tasks, 4, res, 4, 2, 0};
    assert_int_equal(dbw_sched_table_ceiling(&t, 0), 30);
    assert_int_equal(dbw_sched_table_ceiling(&t, 1), 2);
    assert_int_equal(dbw_sched_table_ceiling(&t, 2), 0);
    assert_int_equal(dbw_sched_table_ceiling(&t, 3), 20);
    assert_int_equal(dbw_sched_table_ceiling(&t, 4), 0);
    struct dbw_error e = {0};
    assert_status_err(dbw_sched_table_validate(&t, &e), DBW_E_INVALID_ARG, &e);
    assert_non_null(strstr(e.msg, "r2 has no user"));
    /* without r2 and r3 (mid keeps only its use of r0): valid */
    struct dbw_task_desc tk[5];
    memcpy(tk, tasks, sizeof tk);
    tk[2].n_uses = 1;
    t.tasks = tk;
    t.n_resources = 2;
    assert_status_err(dbw_sched_table_validate(&t, &e), DBW_OK, &e);
    /* a periodic task not above the background server's priority is refused */
    t.server_priority = 15; /* lo (10) is below it */
    tk[3].priority = 15;
    assert_status_err(dbw_sched_table_validate(&t, &e), DBW_E_INVALID_ARG, &e);
    assert_non_null(strstr(e.msg, "task lo: priority 10 not above the background server's 15"));
    t.server_priority = 2;
    tk[3].priority = 2;
    assert_status_err(dbw_sched_table_validate(&t, &e), DBW_OK, &e);
    /* more tasks than DBW_SCHED_MAX_TASKS is refused before anything is read */
    struct dbw_task_table big = t;
    big.n_tasks = DBW_SCHED_MAX_TASKS + 1;
    assert_status_err(dbw_sched_table_validate(&big, &e), DBW_E_RANGE, &e);
    assert_non_null(strstr(e.msg, "33 tasks, at most 32"));
    /* a zero budget is refused */
    tk[0].budget_ns = 0;
    assert_status_err(dbw_sched_table_validate(&t, &e), DBW_E_RANGE, &e);
    assert_non_null(strstr(e.msg, "task lo: budget must be > 0"));
    tk[0].budget_ns = 1000000;
    /* a stored ceiling one below the users' maximum is refused like one above */
    struct dbw_res_desc low[2] = {{"r0", "", 29}, {"r1", "", 2}};
    t.resources = low;
    assert_status_err(dbw_sched_table_validate(&t, &e), DBW_E_INVALID_ARG, &e);
    assert_non_null(strstr(e.msg, "r0: stored ceiling 29, but its users give 30"));
}

static void validate_rejects_a_hand_written_ceiling(void **state)
{
    (void)state;
    struct dbw_res_desc res[DBW_RES_COUNT];
    memcpy(res, T->resources, sizeof res);
    res[DBW_RES_INTEG].ceiling += 1;
    struct dbw_task_table bad = *T;
    bad.resources = res;
    struct dbw_error e = {0};
    assert_status_err(dbw_sched_table_validate(&bad, &e), DBW_E_INVALID_ARG, &e);
    assert_non_null(strstr(e.msg, "integ"));
    print_message("# rejected: %s\n", e.msg);
}

static void validate_rejects_a_response_beyond_the_deadline(void **state)
{
    (void)state;
    struct dbw_task_desc tasks[DBW_TASK_COUNT];
    memcpy(tasks, T->tasks, sizeof tasks);
    tasks[DBW_TASK_TAU8].response_bound_ns = tasks[DBW_TASK_TAU8].deadline_ns + 1;
    struct dbw_task_table bad = *T;
    bad.tasks = tasks;
    struct dbw_error e = {0};
    assert_status_err(dbw_sched_table_validate(&bad, &e), DBW_E_UNSCHEDULABLE, &e);
    assert_non_null(strstr(e.msg, "tau8"));
    /* tau8: D = 10 ms, R = D + 1 ns, both printed in us */
    assert_non_null(strstr(e.msg, "response bound 10000 us beyond its deadline 10000 us"));
}

static void embedded_report_and_printout(void **state)
{
    (void)state;
    assert_non_null(strstr(dbw_task_table_report, "verdict: SCHEDULABLE"));
    assert_non_null(strstr(dbw_task_table_report, "tau1"));
    char *buf = NULL;
    size_t len = 0;
    FILE *f = open_memstream(&buf, &len);
    assert_non_null(f);
    dbw_sched_table_print(T, f);
    fclose(f);
    assert_non_null(strstr(buf, "tau8"));
    char want[64];
    snprintf(want, sizeof want, "resource model    ceiling %2d",
             T->resources[DBW_RES_MODEL].ceiling);
    assert_non_null(strstr(buf, want));
    free(buf);
}

/* ---- the generator as a subprocess -------------------------------------------------- */

static char tmpdir[64];

static int setup_tmp(void **state)
{
    (void)state;
    return dbw_test_tmpdir_make(tmpdir, sizeof tmpdir, "test_sched_table");
}

static int teardown_tmp(void **state)
{
    (void)state;
    return dbw_test_tmpdir_remove(tmpdir);
}

static const char *python(void)
{
    const char *p = getenv("PYTHON");
    return p && *p ? p : "python3";
}

/* Write text to tmpdir/name; returns the path (static buffer per call site). */
static void write_table(const char *name, const char *text, char *path, size_t n)
{
    snprintf(path, n, "%s/%s", tmpdir, name);
    FILE *f = fopen(path, "w");
    assert_non_null(f);
    fputs(text, f);
    fclose(f);
}

/* Run schedgen with args; capture stdout+stderr into out; return exit status. */
static int run_schedgen(const char *args, char *out, size_t n)
{
    if (access("tools/schedgen.py", R_OK) != 0)
        fail_msg("tools/schedgen.py not found: run the tests from the repository root");
    char cmd[1024];
    snprintf(cmd, sizeof cmd, "%s tools/schedgen.py %s 2>&1", python(), args);
    FILE *p = popen(cmd, "r");
    assert_non_null(p);
    size_t len = fread(out, 1, n - 1, p);
    out[len] = 0;
    int st = pclose(p);
    assert_true(WIFEXITED(st));
    return WEXITSTATUS(st);
}

/* Find "task NAME ..." in the machine lines and parse B, R. */
static void machine_values(const char *out, const char *name, long *b, long *r)
{
    char key[64];
    snprintf(key, sizeof key, "\ntask %s prio=", name);
    const char *p = strstr(out, key);
    if (!p)
        fail_msg("no machine line for %s in:\n%s", name, out);
    const char *bp = strstr(p, " B=");
    const char *rp = strstr(p, " R=");
    assert_non_null(bp);
    assert_non_null(rp);
    *b = strtol(bp + 3, NULL, 10);
    *r = strtol(rp + 3, NULL, 10);
}

static void checker_accepts_the_shipped_table(void **state)
{
    (void)state;
    static char out[16384];
    int rc = run_schedgen("--table src/sched/tasks.tbl --check", out, sizeof out);
    assert_int_equal(rc, 0);
    assert_non_null(strstr(out, "verdict: SCHEDULABLE"));
    assert_null(strstr(out, "  MISS ")); /* no task row with a MISS verdict */
}

/* Burns & Wellings' three-task example (C,T) = (3,7), (3,12), (5,20) with one
 * resource shared by a (1 ms) and c (2 ms), and a background job of 4 ms.
 * By hand: ceiling(s) = prio(a) = 30; B_a = B_b = 2 (c's section), B_c = 0;
 * R_a = 3 + 2 = 5; R_b = 3 + 2 + ceil(11/7)*3 = 11; R_c = 5 + ceil(20/7)*3 +
 * ceil(20/12)*3 = 20 (= D). Background job: W = 4, R = 4 + ceil(95/7)*3 +
 * ceil(95/12)*3 + ceil(95/20)*5 = 4 + 42 + 24 + 25 = 95. */
static const char textbook[] = "resource s \"shared\"\n"
                               "server bg background 1\n"
                               "task a periodic 7ms  0ms = 30 3ms hard any s:1ms\n"
                               "task b periodic 12ms 0ms = 20 3ms hard any -\n"
                               "task c periodic 20ms 0ms = 10 5ms hard any s:2ms\n"
                               "task j aperiodic - - 100ms - 4ms soft any -\n";

static void rta_matches_hand_computed_textbook_values(void **state)
{
    (void)state;
    char path[128], args[256];
    static char out[16384];
    write_table("textbook.tbl", textbook, path, sizeof path);
    snprintf(args, sizeof args, "--table %s --check --machine", path);
    assert_int_equal(run_schedgen(args, out, sizeof out), 0);
    long b, r;
    machine_values(out, "a", &b, &r);
    assert_int_equal(b, 2000);
    assert_int_equal(r, 5000);
    machine_values(out, "b", &b, &r);
    assert_int_equal(b, 2000);
    assert_int_equal(r, 11000);
    machine_values(out, "c", &b, &r);
    assert_int_equal(b, 0);
    assert_int_equal(r, 20000);
    machine_values(out, "j", &b, &r);
    assert_int_equal(r, 95000);
    assert_non_null(strstr(out, "resource s ceiling=30"));
    assert_non_null(strstr(out, "verdict: SCHEDULABLE"));
}

/* auto priorities skip an explicit one and break deadline ties hard before
 * soft. By hand: auto_top 30 is taken by a (explicit 30), so b (D 12 ms)
 * gets 29, then the two D = 20 ms tasks: d (hard) 28 before c (soft) 27,
 * although c comes first in the table. */
static void auto_priorities_skip_explicit_ones_and_order_ties(void **state)
{
    (void)state;
    static const char tbl[] = "auto_top 30\n"
                              "task a periodic 7ms  0ms = 30   1ms hard any -\n"
                              "task b periodic 12ms 0ms = auto 1ms hard any -\n"
                              "task c periodic 20ms 0ms = auto 1ms soft any -\n"
                              "task d periodic 20ms 0ms = auto 1ms hard any -\n";
    char path[128], args[256];
    static char out[16384];
    write_table("auto.tbl", tbl, path, sizeof path);
    snprintf(args, sizeof args, "--table %s --check --machine", path);
    assert_int_equal(run_schedgen(args, out, sizeof out), 0);
    assert_non_null(strstr(out, "\ntask a prio=30 "));
    assert_non_null(strstr(out, "\ntask b prio=29 "));
    assert_non_null(strstr(out, "\ntask d prio=28 "));
    assert_non_null(strstr(out, "\ntask c prio=27 "));
}

static void unschedulable_table_is_rejected_with_its_report(void **state)
{
    (void)state;
    /* c needs 6 ms: R_c = 6 + ceil(21/7)*3 + ceil(21/12)*3 = 21 > 20 */
    static const char bad[] = "resource s \"shared\"\n"
                              "task a periodic 7ms  0ms = 30 3ms hard any s:1ms\n"
                              "task b periodic 12ms 0ms = 20 3ms hard any -\n"
                              "task c periodic 20ms 0ms = 10 6ms hard any s:2ms\n";
    char path[128], args[1024], outc[160], outh[160], rep[160];
    static char out[16384];
    write_table("bad.tbl", bad, path, sizeof path);
    snprintf(args, sizeof args, "--table %s --check --machine", path);
    assert_int_equal(run_schedgen(args, out, sizeof out), 1);
    assert_non_null(strstr(out, "verdict: UNSCHEDULABLE (c)"));
    long b, r;
    machine_values(out, "c", &b, &r);
    assert_int_equal(r, 21000);
    /* generation mode: the report is written, nothing is generated, exit 1 */
    snprintf(outc, sizeof outc, "%s/gen.c", tmpdir);
    snprintf(outh, sizeof outh, "%s/gen.h", tmpdir);
    snprintf(rep, sizeof rep, "%s/report.txt", tmpdir);
    snprintf(args, sizeof args, "--table %s --out-c %s --out-h %s --report %s", path, outc, outh,
             rep);
    assert_int_equal(run_schedgen(args, out, sizeof out), 1);
    assert_non_null(strstr(out, "UNSCHEDULABLE"));
    struct stat sb;
    assert_int_equal(stat(outc, &sb), -1);
    assert_int_equal(stat(outh, &sb), -1);
    assert_int_equal(stat(rep, &sb), 0);
    assert_true(sb.st_size > 100);
}

static void malformed_table_is_refused_with_file_line(void **state)
{
    (void)state;
    static const char bad[] = "# a comment\n"
                              "task a periodic 7ms 0ms = 30 3ms hard any nosuch:1ms\n";
    char path[128], args[256], want[192];
    static char out[4096];
    write_table("malformed.tbl", bad, path, sizeof path);
    snprintf(args, sizeof args, "--table %s --check", path);
    assert_int_equal(run_schedgen(args, out, sizeof out), 2);
    snprintf(want, sizeof want, "%s:2: a: resource 'nosuch' is not declared", path);
    assert_non_null(strstr(out, want));
    static const char dup[] = "task a periodic 7ms 0ms = 30 3ms hard any -\n"
                              "task b periodic 9ms 0ms = 30 3ms hard any -\n";
    write_table("dup.tbl", dup, path, sizeof path);
    snprintf(args, sizeof args, "--table %s --check", path);
    assert_int_equal(run_schedgen(args, out, sizeof out), 2);
    assert_non_null(strstr(out, "priority 30 already taken by a"));
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(shipped_table_has_the_paper_task_set),
        cmocka_unit_test(shipped_table_is_schedulable_and_valid),
        cmocka_unit_test(ceilings_are_the_max_priority_of_the_users),
        cmocka_unit_test(ceiling_of_a_hand_written_table),
        cmocka_unit_test(validate_rejects_a_hand_written_ceiling),
        cmocka_unit_test(validate_rejects_a_response_beyond_the_deadline),
        cmocka_unit_test(embedded_report_and_printout),
        cmocka_unit_test_setup_teardown(checker_accepts_the_shipped_table, setup_tmp, teardown_tmp),
        cmocka_unit_test_setup_teardown(rta_matches_hand_computed_textbook_values, setup_tmp,
                                        teardown_tmp),
        cmocka_unit_test_setup_teardown(auto_priorities_skip_explicit_ones_and_order_ties,
                                        setup_tmp, teardown_tmp),
        cmocka_unit_test_setup_teardown(unschedulable_table_is_rejected_with_its_report, setup_tmp,
                                        teardown_tmp),
        cmocka_unit_test_setup_teardown(malformed_table_is_refused_with_file_line, setup_tmp,
                                        teardown_tmp),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
