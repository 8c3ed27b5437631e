/* bench_ctl_main.c: dbw-bench-ctl, per-step timing of the control laws
 * (not a test: timings on this machine are noisy and never asserted).
 *
 *   dbw-bench-ctl [--reps N] [--json FILE] [--rows FILE]
 *   dbw-bench-ctl --only lgpc-unc|lgpc-con|essp-unc|essp-con|dyn [--reps N] [--json FILE]
 *   dbw-bench-ctl --j3 DIR [--reps N]
 *
 * --rows FILE: also append one row per timing of the table to FILE in the row
 * format of tools/bench_table.py (tab-separated: figure, ours, peer,
 * peer_value, ratio, goal, verdict, command; the header first when FILE is
 * new or empty), each with the command that measures it alone (--only NAME
 * where there is one).
 * --only NAME: one kind of step, reps times and nothing else (for callgrind,
 * tools/bench.sh); prints "median_us M p99_us P flops F [active A]". With
 * --json (lgpc-con only): that step's QP as below, for tools/bench_osqp.py.
 *
 * --j3: J3's work at the path limits (src/config/dbw_cfg_path.h): the worst
 * path files are written into DIR, then each is read and built as J3 does on
 * a SIGHUP (dbw_cfg_path_load_into the buffer made at start-up +
 * dbw_cfg_path_rebuild of a spare path of full capacity: no allocation),
 * CPU time per job (CLOCK_THREAD_CPUTIME_ID, what the daemon's job statistics
 * count against the budget), median and max over N jobs, and the ratio of the
 * max to J3's budget in src/sched/tasks.tbl.
 *
 * Run from the repo root (tools/bench.sh does): the vehicle is the shipped
 * src/control/params/minibaja.ini (tests/ctl_test_support.h).
 * Prints a table (median and p99 over N repetitions of each call, the
 * operations each step counted) and writes the constrained LGPC QP at
 * N2 = Nu = 30 with tight limits (H, g, bounds, A, our solution and our
 * times) to FILE for tools/bench_osqp.py, which solves the same QP with
 * OSQP and prints the comparison. */
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "config/dbw_cfg_path.h"
#include "common/dbw_version.h"
#include "control/ctl.h"
#include "ctl_test_support.h"
#include "dbw_task_table.h"

struct stat {
    double med_us, p99_us;
};

static struct stat stats(double *t, int n)
{
    qsort(t, (size_t)n, sizeof *t, ctl_bench_cmp_double);
    struct stat s = {t[n / 2] / 1e3, t[(int)floor(0.99 * (n - 1))] / 1e3};
    return s;
}

static void row(const char *what, struct stat s, uint64_t flops, const char *note)
{
    printf("| %-52s | %10.3f | %10.3f | %9llu | %s\n", what, s.med_us, s.p99_us,
           (unsigned long long)flops, note);
}

/* --rows: the row file (NULL: none), the program's name and the repetitions
 * for the command column. */
static FILE *rows_f;
static const char *rows_argv0;
static int rows_reps;

/* A time in us as tools/bench_table.py's fmt_us prints it. */
static void fmt_us(char *buf, size_t len, double us)
{
    const char *f = us < 1 ? "%.3f us" : us < 10 ? "%.2f us" : us < 100 ? "%.1f us" : "%.0f us";
    snprintf(buf, len, f, us);
}

/* One row of the bench table: what (median of reps, p99 in the text), the
 * goal and its verdict ("-" for none), measured alone by --only only_name
 * (NULL: the whole table), both with the run's --reps. */
static void table_row(const char *what, struct stat s, int reps, const char *only_name,
                      const char *goal, const char *verdict)
{
    if (!rows_f)
        return;
    char med[32], p99[32], cmd[256];
    fmt_us(med, sizeof med, s.med_us);
    fmt_us(p99, sizeof p99, s.p99_us);
    if (only_name)
        snprintf(cmd, sizeof cmd, "%s --only %s --reps %d", rows_argv0, only_name, rows_reps);
    else
        snprintf(cmd, sizeof cmd, "%s --reps %d", rows_argv0, rows_reps);
    fprintf(rows_f, "%s: median of %d (p99 %s)\t%s\t-\t-\t-\t%s\t%s\t%s\n", what, reps, p99, med,
            goal, verdict, cmd);
}

/* The constrained LGPC QP p, our step's and ctl_qp_solve's solutions and our
 * times (qp, unc: NULL when not measured) as JSON for tools/bench_osqp.py;
 * 0 on success. */
static int write_json(const char *json, const struct ctl_qp_problem *p, const double *x_step,
                      const double *x_qp, int active, struct stat con, const struct stat *qp,
                      const struct stat *unc)
{
    FILE *f = fopen(json, "w");
    if (!f) {
        perror(json);
        return 1;
    }
    int n = p->n, m = p->m;
    fprintf(f, "{\n \"n\": %d, \"m\": %d,\n", n, m);
    fprintf(f, " \"ours_step_median_us\": %.6f, \"ours_step_p99_us\": %.6f,\n", con.med_us,
            con.p99_us);
    if (qp)
        fprintf(f, " \"ours_qp_solve_median_us\": %.6f,\n", qp->med_us);
    if (unc)
        fprintf(f, " \"ours_unconstrained_median_us\": %.6f,\n", unc->med_us);
    fprintf(f, " \"active\": %d,\n", active);
#define ARR(name, ptr, len)                                                                        \
    do {                                                                                           \
        fprintf(f, " \"%s\": [", name);                                                            \
        for (int i_ = 0; i_ < (len); i_++)                                                         \
            fprintf(f, "%s%.17g", i_ ? ", " : "", (ptr)[i_]);                                      \
        fprintf(f, "],\n");                                                                        \
    } while (0)
    ARR("H", p->H, n * n);
    ARR("g", p->g, n);
    ARR("lb", p->lb, n);
    ARR("ub", p->ub, n);
    ARR("A", p->A, m * n);
    ARR("lbA", p->lbA, m);
    ARR("ubA", p->ubA, m);
    ARR("x_step", x_step, n);
#undef ARR
    fprintf(f, " \"x_qp\": [");
    for (int i = 0; i < n; i++)
        fprintf(f, "%s%.17g", i ? ", " : "", x_qp[i]);
    fprintf(f, "]\n}\n");
    if (fclose(f) != 0) {
        perror(json);
        return 1;
    }
    printf("# constrained LGPC QP written to %s\n", json);
    return 0;
}

static void die(const char *what, const struct dbw_error *e)
{
    fprintf(stderr, "dbw-bench-ctl: %s: %s\n", what, e ? e->msg : "failed");
    exit(1);
}

static struct ctl_qp_buffers qb;

/* Prints the median and p99 of the n times t (ns) for --only. */
static void only_times(double *t, int n)
{
    struct stat s = stats(t, n);
    printf("median_us %.3f p99_us %.3f ", s.med_us, s.p99_us);
}

/* --only NAME: run one kind of step reps times with nothing else, for an
 * instruction count under callgrind (tools/bench.sh divides Ir by reps;
 * the design calls and the clock reads are outside the collected function),
 * each step timed into t (reps entries); json (lgpc-con, else NULL): the QP. */
static int run_only(const char *name, int reps, double *t, const char *json,
                    const struct ctl_vehicle_params *vp, const double *yr, const double *tr)
{
    if (json && strcmp(name, "lgpc-con") != 0) {
        fprintf(stderr, "dbw-bench-ctl: --json with --only is for lgpc-con\n");
        return 2;
    }
    struct dbw_error err = {0};
    const int N = 30;
    if (!strncmp(name, "lgpc", 4)) {
        struct ctl_lgpc_config cfg;
        ctl_lgpc_config_default(&cfg, vp, 0.1);
        ctl_bench_lgpc_limits(&cfg, !strcmp(name, "lgpc-con"));
        struct ctl_lgpc_law *law = ctl_lgpc_law_create();
        if (ctl_lgpc_law_design(law, &cfg, 1.0, &err) != DBW_OK)
            die("design", &err);
        struct ctl_lgpc *c = ctl_lgpc_create();
        struct ctl_lgpc_input in = {.y_ref_m = yr, .theta_ref_rad = tr};
        struct ctl_lgpc_output out;
        for (int r = 0; r < reps; r++) {
            ctl_lgpc_reset(c, 0.0);
            double t0 = ctl_bench_now_ns();
            dbw_status_t st = ctl_lgpc_step(c, law, &in, &out, &err);
            t[r] = ctl_bench_now_ns() - t0;
            if (st != DBW_OK)
                die("step", &err);
        }
        struct stat s = stats(t, reps);
        only_times(t, reps);
        printf("flops %llu active %d\n", (unsigned long long)out.flops, out.qp.active_set_size);
        if (json) { /* the QP of this step, and ctl_qp_solve's answer to it */
            double xs[CTL_HORIZON_MAX], xq[CTL_HORIZON_MAX];
            for (int i = 0; i < N; i++)
                xs[i] = out.steer_plan_rad[i] - (i ? out.steer_plan_rad[i - 1] : 0.0);
            struct ctl_qp_problem p;
            struct ctl_qp_info qi;
            struct ctl_qp *qp = ctl_qp_create();
            ctl_lgpc_reset(c, 0.0);
            if (ctl_lgpc_qp(c, law, &in, &qb, &p, &err) != DBW_OK ||
                ctl_qp_solve(qp, &p, xq, NULL, NULL, &qi, &err) != DBW_OK)
                die("lgpc qp export", &err);
            int rc = write_json(json, &p, xs, xq, out.qp.active_set_size, s, NULL, NULL);
            ctl_qp_destroy(qp);
            return rc;
        }
        return 0;
    }
    if (!strncmp(name, "essp", 4)) {
        struct ctl_pose ref[CTL_HORIZON_MAX + 1];
        double drf[CTL_HORIZON_MAX];
        ctl_bench_circle(N, ref, drf);
        struct ctl_essp_config ec = ctl_bench_essp_config(N, !strcmp(name, "essp-con"));
        struct ctl_essp *e;
        if (ctl_essp_create(&ec, vp, &e, &err) != DBW_OK)
            die("essp", &err);
        struct ctl_essp_input ei = {
            .vf_m_s = 1.0, .vehicle = {0.0, -1.0, 0.0}, .ref = ref, .ref_steer_rad = drf};
        struct ctl_essp_output eo;
        for (int r = 0; r < reps; r++) {
            ctl_essp_reset(e, 0.0);
            double t0 = ctl_bench_now_ns();
            dbw_status_t st = ctl_essp_step(e, &ei, &eo, &err);
            t[r] = ctl_bench_now_ns() - t0;
            if (st != DBW_OK)
                die("essp step", &err);
        }
        only_times(t, reps);
        printf("flops %llu active %d\n", (unsigned long long)eo.flops, eo.qp.active_set_size);
        return 0;
    }
    if (!strcmp(name, "dyn")) {
        struct ctl_dyn_config dc;
        ctl_dyn_config_default(&dc, vp, 0.02);
        struct ctl_dyn_schedule *ds = ctl_dyn_schedule_create();
        if (ctl_dyn_schedule_design(ds, &dc, vp, &err) != DBW_OK)
            die("dyn design", &err);
        struct ctl_dyn *dy = ctl_dyn_create();
        double br[10], yw[10];
        for (int j = 0; j < 10; j++) {
            br[j] = 0.01;
            yw[j] = 0.3;
        }
        struct ctl_dyn_input di = {
            .speed_m_s = 9.0, .yaw_rate_rad_s = 0.1, .beta_ref_rad = br, .yaw_ref_rad_s = yw};
        struct ctl_dyn_output dout;
        for (int r = 0; r < reps; r++) {
            double t0 = ctl_bench_now_ns();
            dbw_status_t st = ctl_dyn_step(dy, ds, &di, &dout, &err);
            t[r] = ctl_bench_now_ns() - t0;
            if (st != DBW_OK)
                die("dyn step", &err);
        }
        only_times(t, reps);
        printf("flops %llu\n", (unsigned long long)dout.flops);
        return 0;
    }
    fprintf(stderr, "dbw-bench-ctl: unknown --only %s\n", name);
    return 2;
}

static double cpu_ns(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
    return (double)ts.tv_sec * 1e9 + (double)ts.tv_nsec;
}

/* One worst-case path file: n points over len_m metres (a gentle S, speeds
 * given), each data line padded with blanks to pad characters. */
static int j3_write(const char *file, size_t n, double len_m, int pad)
{
    FILE *f = fopen(file, "w");
    if (!f)
        return -1;
    fprintf(f, "# dbw-bench-ctl --j3: %zu points, %.0f m\nx,y,speed\n", n, len_m);
    if (pad < 0) { /* the file limit filled with comment lines after the points */
        long room = (long)DBW_CFG_PATH_FILE_MAX - 48L * (long)n - 64;
        for (; room > 1024; room -= 1024)
            fprintf(f, "#%1022d\n", 0);
        pad = 0;
    }
    /* along x with a 2 m sine: the polyline is a little longer than x, so x
     * stops short of len_m by the factor measured on the first pass */
    double scale = 1.0;
    for (int pass = 0; pass < 2; pass++) {
        double L = 0, px = 0, py = 0;
        for (size_t i = 0; i < n; i++) {
            double x = scale * len_m * (double)i / (double)(n - 1), y = 2.0 * sin(x / 15.0);
            if (i > 0)
                L += hypot(x - px, y - py);
            px = x;
            py = y;
            if (pass == 1) {
                char line[DBW_CFG_PATH_LINE_MAX + 1];
                int w =
                    snprintf(line, sizeof line, "%.6f,%.6f,%.6f", x, y, 1.0 + 0.5 * sin(x / 40.0));
                fprintf(f, "%*s%s\n", pad > w ? pad - w : 0, "", line);
            }
        }
        scale *= (len_m - 1e-6) / L;
    }
    return fclose(f);
}

static int run_j3(const char *dir, int reps)
{
    static struct ctl_waypoint wp[DBW_CFG_PATH_POINTS_MAX];
    const double budget_ns = (double)dbw_task_table.tasks[DBW_TASK_J3].budget_ns;
    const struct {
        const char *name;
        size_t n;
        double len_m;
        int pad;
    } cases[] = {
        {"2 points, 1000 m (length limit)", 2, DBW_CFG_PATH_LENGTH_MAX_M, 0},
        {"4096 points, 1000 m (point and length limits)", DBW_CFG_PATH_POINTS_MAX,
         DBW_CFG_PATH_LENGTH_MAX_M, 0},
        {"4096 points, 1000 m, lines of 128 characters", DBW_CFG_PATH_POINTS_MAX,
         DBW_CFG_PATH_LENGTH_MAX_M, DBW_CFG_PATH_LINE_MAX},
        {"4096 points, 1000 m, 1 MiB with comments", DBW_CFG_PATH_POINTS_MAX,
         DBW_CFG_PATH_LENGTH_MAX_M, -1},
        {"146 m track (mixed_a: 584 points)", 584, 146.0, 0},
    };
    char *buf = malloc(DBW_CFG_PATH_LOAD_BUF);
    struct ctl_path *p = NULL;
    struct dbw_error e;
    if (!buf ||
        ctl_path_create_capacity(DBW_CFG_PATH_POINTS_MAX, CTL_PATH_SAMPLES_MAX, &p, &e) != DBW_OK) {
        fprintf(stderr, "dbw-bench-ctl: no memory for J3's buffers\n");
        free(buf);
        return 1;
    }
    int rc = 0;
    printf("# J3 at the path limits: CPU time of one job (load + rebuild in place), %d jobs;"
           " J3 budget %.1f ms\n",
           reps, budget_ns / 1e6);
    printf("| %-48s | %8s | %10s | %10s | %9s |\n", "path file", "samples", "median ms", "max ms",
           "max/budget");
    for (size_t c = 0; c < sizeof cases / sizeof cases[0]; c++) {
        char file[512];
        snprintf(file, sizeof file, "%s/j3-%zu.csv", dir, c);
        double *t = NULL;
        if (j3_write(file, cases[c].n, cases[c].len_m, cases[c].pad) != 0 ||
            !(t = malloc(sizeof(double) * (size_t)reps))) {
            fprintf(stderr, "dbw-bench-ctl: cannot write %s\n", file);
            rc = 1;
            break;
        }
        double samples = 0;
        dbw_status_t st = DBW_OK;
        for (int r = 0; r < reps && st == DBW_OK; r++) {
            size_t n = 0;
            int hs = 0;
            double t0 = cpu_ns();
            st = dbw_cfg_path_load_into(file, buf, DBW_CFG_PATH_LOAD_BUF, wp,
                                        DBW_CFG_PATH_POINTS_MAX, &n, &hs, &e);
            if (st == DBW_OK)
                st = dbw_cfg_path_rebuild(p, wp, n, hs, &e);
            t[r] = cpu_ns() - t0;
            if (r == 0 && st == DBW_OK) {
                struct dbw_cfg_path_acc a;
                dbw_cfg_path_begin(&a);
                for (size_t i = 0; i < n; i++)
                    dbw_cfg_path_add(&a, wp[i].x_m, wp[i].y_m, hs, wp[i].speed_m_s, &e);
                samples = a.samples;
            }
        }
        if (st != DBW_OK) {
            fprintf(stderr, "dbw-bench-ctl: %s\n", e.msg);
            free(t);
            rc = 1;
            break;
        }
        qsort(t, (size_t)reps, sizeof *t, ctl_bench_cmp_double);
        printf("| %-48s | %8.0f | %10.3f | %10.3f | %9.2f |\n", cases[c].name, samples,
               t[reps / 2] / 1e6, t[reps - 1] / 1e6, t[reps - 1] / budget_ns);
        free(t);
    }
    ctl_path_destroy(p);
    free(buf);
    return rc;
}

int main(int argc, char **argv)
{
    if (dbw_version_arg(argc, argv, "dbw-bench-ctl"))
        return 0;
    int reps = 20000;
    const char *json = NULL, *only = NULL, *j3 = NULL, *rows = NULL;
    for (int i = 1; i < argc; i++) {
        if (!strcmp(argv[i], "--reps") && i + 1 < argc)
            reps = atoi(argv[++i]);
        else if (!strcmp(argv[i], "--json") && i + 1 < argc)
            json = argv[++i];
        else if (!strcmp(argv[i], "--rows") && i + 1 < argc)
            rows = argv[++i];
        else if (!strcmp(argv[i], "--only") && i + 1 < argc)
            only = argv[++i];
        else if (!strcmp(argv[i], "--j3") && i + 1 < argc)
            j3 = argv[++i];
        else {
            fprintf(stderr,
                    "usage: dbw-bench-ctl [--reps N] [--json FILE] [--rows FILE] | "
                    "--only lgpc-unc|lgpc-con|essp-unc|essp-con|dyn [--reps N] [--json FILE] | "
                    "--j3 DIR [--reps N]\n");
            return 2;
        }
    }
    if (j3)
        return run_j3(j3, reps < 5 ? 5 : reps > 1000 ? 1000 : reps);
    if (reps < 100)
        reps = 100;
    double *t = malloc(sizeof(double) * (size_t)reps);
    if (!t)
        return 1;
    struct ctl_vehicle_params vp;
    if (ctl_test_load_minibaja(&vp) != 0) {
        free(t);
        return 1;
    }
    struct dbw_error err = {0};
    const int N = 30;
    double yr[CTL_HORIZON_MAX], tr[CTL_HORIZON_MAX];
    /* the paper's exp2 situation: approach path curving toward an offset of 1.5 m */
    ctl_bench_approach(N, yr, tr);
    if (only) {
        int rc = run_only(only, reps, t, json, &vp, yr, tr);
        free(t);
        return rc;
    }
    if (rows) {
        FILE *rf = fopen(rows, "a");
        if (!rf) {
            perror(rows);
            free(t);
            return 1;
        }
        if (ftell(rf) == 0)
            fprintf(rf, "figure\tours\tpeer\tpeer_value\tratio\tgoal\tverdict\tcommand\n");
        rows_f = rf;
        rows_argv0 = argv[0];
        rows_reps = reps;
    }
    printf("# dbw-bench-ctl: %d repetitions per row, N2 = Nu = %d unless stated (times in us)\n",
           reps, N);
    printf("| %-52s | %10s | %10s | %9s | %s\n", "step", "median", "p99", "flops", "note");
    printf("|%s|------------|------------|-----------|------\n",
           "------------------------------------------------------");

    /* LGPC unconstrained */
    struct ctl_lgpc_config cfg;
    ctl_lgpc_config_default(&cfg, &vp, 0.1);
    cfg.constrained = 0;
    struct ctl_lgpc_law *lu = ctl_lgpc_law_create(), *lc = ctl_lgpc_law_create();
    if (ctl_lgpc_law_design(lu, &cfg, 1.0, &err) != DBW_OK)
        die("design", &err);
    struct ctl_lgpc *c = ctl_lgpc_create();
    struct ctl_lgpc_input in = {.y_ref_m = yr, .theta_ref_rad = tr};
    struct ctl_lgpc_output out;
    for (int r = 0; r < reps; r++) {
        ctl_lgpc_reset(c, 0.0);
        double t0 = ctl_bench_now_ns();
        dbw_status_t st = ctl_lgpc_step(c, lu, &in, &out, &err);
        t[r] = ctl_bench_now_ns() - t0;
        if (st != DBW_OK)
            die("lgpc step", &err);
    }
    struct stat s_unc = stats(t, reps);
    row("LGPC unconstrained (21)", s_unc, out.flops, "k (yr - f)");
    table_row("LGPC step, unconstrained, N2 = Nu = 30", s_unc, reps, "lgpc-unc", "< 1 us",
              s_unc.med_us < 1.0 ? "met" : "not met");

    /* LGPC constrained, tight limits: constraints active */
    ctl_bench_lgpc_limits(&cfg, 1);
    if (ctl_lgpc_law_design(lc, &cfg, 1.0, &err) != DBW_OK)
        die("design", &err);
    int active = 0, iters = 0;
    for (int r = 0; r < reps; r++) {
        ctl_lgpc_reset(c, 0.0);
        double t0 = ctl_bench_now_ns();
        dbw_status_t st = ctl_lgpc_step(c, lc, &in, &out, &err);
        t[r] = ctl_bench_now_ns() - t0;
        if (st != DBW_OK)
            die("lgpc constrained step", &err);
        active = out.qp.active_set_size;
        iters = out.qp.iterations;
    }
    struct stat s_con = stats(t, reps);
    char note[128];
    snprintf(note, sizeof note, "|delta|<=0.1, |d_delta|<=0.01: %d active, %d iterations%s", active,
             iters, out.qp.unconstrained_feasible ? " (unconstrained feasible!)" : "");
    row("LGPC constrained (exact QP, dual active set)", s_con, out.flops, note);
    snprintf(note, sizeof note,
             "LGPC step, constrained, N2 = Nu = 30, bench limits (%d active, %d iterations)",
             active, iters);
    table_row(note, s_con, reps, "lgpc-con", "-", "-");
    double ours_x[CTL_HORIZON_MAX];
    for (int i = 0; i < N; i++)
        ours_x[i] = out.steer_plan_rad[i] - (i ? out.steer_plan_rad[i - 1] : 0.0);

    /* the generic solver on the same problem (factorises H every call) */
    struct ctl_qp_problem p;
    ctl_lgpc_reset(c, 0.0);
    if (ctl_lgpc_qp(c, lc, &in, &qb, &p, &err) != DBW_OK)
        die("lgpc qp export", &err);
    struct ctl_qp *qp = ctl_qp_create();
    double x[CTL_HORIZON_MAX];
    struct ctl_qp_info qi;
    for (int r = 0; r < reps; r++) {
        double t0 = ctl_bench_now_ns();
        dbw_status_t st = ctl_qp_solve(qp, &p, x, NULL, NULL, &qi, &err);
        t[r] = ctl_bench_now_ns() - t0;
        if (st != DBW_OK)
            die("qp solve", &err);
    }
    struct stat s_qp = stats(t, reps);
    row("same QP by ctl_qp_solve (incl. Cholesky of H)", s_qp, qi.flops, "generic dense rows");
    table_row("the same QP by ctl_qp_solve (incl. the Cholesky factor of H)", s_qp, reps, NULL, "-",
              "-");

    /* LGPC with delay compensation, constrained */
    cfg.delay_comp = 1;
    cfg.steer_delay_s = 0.2;
    cfg.steer_lag_s = 0.25;
    struct ctl_lgpc_law *ld = ctl_lgpc_law_create();
    if (ctl_lgpc_law_design(ld, &cfg, 1.0, &err) != DBW_OK)
        die("design", &err);
    for (int r = 0; r < reps; r++) {
        ctl_lgpc_reset(c, 0.0);
        double t0 = ctl_bench_now_ns();
        dbw_status_t st = ctl_lgpc_step(c, ld, &in, &out, &err);
        t[r] = ctl_bench_now_ns() - t0;
        if (st != DBW_OK)
            die("lgpc delay step", &err);
    }
    struct stat s_del = stats(t, reps);
    row("LGPC constrained + delay compensation", s_del, out.flops, "delay 2 samples, lag 0.25 s");
    table_row("LGPC step, constrained + delay compensation (2 samples, lag 0.25 s)", s_del, reps,
              NULL, "-", "-");

    /* E-SSPC */
    struct ctl_pose ref[CTL_HORIZON_MAX + 1];
    double drf[CTL_HORIZON_MAX];
    ctl_bench_circle(N, ref, drf);
    for (int cons = 0; cons < 2; cons++) {
        struct ctl_essp_config ec = ctl_bench_essp_config(N, cons);
        struct ctl_essp *e;
        if (ctl_essp_create(&ec, &vp, &e, &err) != DBW_OK)
            die("essp", &err);
        struct ctl_essp_input ei = {
            .vf_m_s = 1.0, .vehicle = {0.0, -1.0, 0.0}, .ref = ref, .ref_steer_rad = drf};
        struct ctl_essp_output eo;
        for (int r = 0; r < reps; r++) {
            ctl_essp_reset(e, 0.0);
            double t0 = ctl_bench_now_ns();
            dbw_status_t st = ctl_essp_step(e, &ei, &eo, &err);
            t[r] = ctl_bench_now_ns() - t0;
            if (st != DBW_OK)
                die("essp step", &err);
        }
        snprintf(note, sizeof note, "relinearised each sample%s",
                 cons ? ", |d_delta|<=0.01 active" : "");
        struct stat s_e = stats(t, reps);
        row(cons ? "E-SSPC constrained" : "E-SSPC unconstrained (14)", s_e, eo.flops, note);
        table_row(cons ? "E-SSPC step, constrained (|d_delta| <= 0.01 active), N = 30"
                       : "E-SSPC step, unconstrained, N = 30",
                  s_e, reps, cons ? "essp-con" : "essp-unc", "-", "-");
        ctl_essp_destroy(e);
    }

    /* dynamic GPC, paper tuning */
    struct ctl_dyn_config dc;
    ctl_dyn_config_default(&dc, &vp, 0.02);
    struct ctl_dyn_schedule *ds = ctl_dyn_schedule_create();
    if (ctl_dyn_schedule_design(ds, &dc, &vp, &err) != DBW_OK)
        die("dyn design", &err);
    struct ctl_dyn *dy = ctl_dyn_create();
    double br[10], yw[10];
    for (int j = 0; j < 10; j++) {
        br[j] = 0.01;
        yw[j] = 0.3;
    }
    struct ctl_dyn_input di = {.speed_m_s = 9.0,
                               .beta_rad = 0.0,
                               .yaw_rate_rad_s = 0.1,
                               .beta_ref_rad = br,
                               .yaw_ref_rad_s = yw};
    struct ctl_dyn_output dout;
    for (int r = 0; r < reps; r++) {
        double t0 = ctl_bench_now_ns();
        dbw_status_t st = ctl_dyn_step(dy, ds, &di, &dout, &err);
        t[r] = ctl_bench_now_ns() - t0;
        if (st != DBW_OK)
            die("dyn step", &err);
    }
    struct stat s_dyn = stats(t, reps);
    row("dynamic GPC [beta; yaw rate], N2 = [10 10], Nu = 10", s_dyn, dout.flops,
        "9 m/s grid point");
    table_row("dynamic GPC step [beta; yaw rate], N2 = [10 10], Nu = 10, 9 m/s", s_dyn, reps, "dyn",
              "-", "-");

    /* J2 designs */
    int dreps = reps / 20 < 50 ? 50 : reps / 20;
    struct ctl_lgpc_law *lw = ctl_lgpc_law_create();
    cfg.delay_comp = 0;
    for (int r = 0; r < dreps; r++) {
        double t0 = ctl_bench_now_ns();
        dbw_status_t st = ctl_lgpc_law_design(lw, &cfg, 1.0 + 0.001 * r, &err);
        t[r] = ctl_bench_now_ns() - t0;
        if (st != DBW_OK)
            die("design", &err);
    }
    snprintf(note, sizeof note, "%d repetitions; G, K, G'Q, inverse Cholesky", dreps);
    struct stat s_j2 = stats(t, dreps);
    row("J2: LGPC law design (N2 = [30 30], Nu = 30)", s_j2, 0, note);
    table_row("J2: LGPC law design, N2 = [30 30], Nu = 30", s_j2, dreps, NULL, "-", "-");
    int sreps = 20;
    for (int r = 0; r < sreps; r++) {
        double t0 = ctl_bench_now_ns();
        dbw_status_t st = ctl_dyn_schedule_design(ds, &dc, &vp, &err);
        t[r] = ctl_bench_now_ns() - t0;
        if (st != DBW_OK)
            die("dyn design", &err);
    }
    snprintf(note, sizeof note, "%d repetitions; %d grid points 1..16 m/s", sreps, dc.grid_n);
    struct stat s_sch = stats(t, sreps);
    row("J2: dynamic GPC gain schedule design", s_sch, 0, note);
    table_row("J2: dynamic GPC gain schedule design (31 grid points)", s_sch, sreps, NULL, "-",
              "-");
    for (int r = 0; r < reps; r++) {
        double t0 = ctl_bench_now_ns();
        ctl_lgpc_law_copy(lw, lc);
        t[r] = ctl_bench_now_ns() - t0;
    }
    struct stat s_cp = stats(t, reps);
    row("law publication: ctl_lgpc_law_copy (N = 30)", s_cp, 0, "into a preallocated slot");
    table_row("law publication: ctl_lgpc_law_copy, N = 30", s_cp, reps, NULL, "-", "-");

    int rc = 0;
    if (json && write_json(json, &p, ours_x, x, active, s_con, &s_qp, &s_unc) != 0)
        rc = 1;
    if (rows_f && fclose(rows_f) != 0) {
        perror(rows);
        rc = 1;
    }
    ctl_qp_destroy(qp);
    ctl_lgpc_destroy(c);
    ctl_lgpc_law_destroy(lu);
    ctl_lgpc_law_destroy(lc);
    ctl_lgpc_law_destroy(ld);
    ctl_lgpc_law_destroy(lw);
    ctl_dyn_destroy(dy);
    ctl_dyn_schedule_destroy(ds);
    free(t);
    return rc;
}
