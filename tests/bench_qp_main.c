/* bench_qp_main.c: dbw-bench-qp, the QP solver on a sequence of QPs recorded
 * from a closed loop (dbw-sim --dump-qp), cold against warm-started (not a
 * test: timings on this machine are noisy and never asserted).
 *
 *   dbw-bench-qp DUMP --json OUT [--passes P] [--warm same|shift]
 *
 * Reads every block of DUMP (the format of dbw_sim_run_dump, src/sim/dbw_sim.h),
 * solves the whole sequence in order P times (default 15) with ctl_qp_solve
 * from a cold start (CTL_QP_WARM_OFF) and warm-started (the LGPC's default
 * mode, ctl_lgpc_config_default, or --warm), each solve timed alone (CLOCK_MONOTONIC). At each
 * new Hessian (a new law) both solvers are given it first with ctl_qp_prepare, as the daemon's
 * J2 factors a new law and builds its warm-start cache: that time is the step's "prepare_us",
 * not part of its solve (DAQP's setup of a new H stays in its time, tools/bench_qp.py). Writes
 * per step the median time of each over the passes, the active set, how the warm solve started, and
 * the cold solution to OUT (JSON) for tools/bench_qp.py, which solves the same sequence with DAQP
 * and OSQP. Prints one summary line. Exits 1 when a solve fails or warm and cold solutions differ
 * by more than 1e-9 (a warm start must not change the answer). */
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "common/dbw_version.h"
#include "control/ctl.h"
#include "ctl_test_support.h"

#define NM CTL_HORIZON_MAX

struct block {
    long step;
    int n, m, h; /* h: index into the distinct Hessians */
    double g[NM], lb[NM], ub[NM], lbA[NM], ubA[NM];
};

struct seq {
    struct block *b;
    int nb, cap;
    double (*H)[NM * NM];
    int nh, caph;
};

/* Read "KEY v1 v2 ..." (exactly want values) from line into v; 0 on success. */
static int read_vec(const char *line, const char *key, double *v, int want)
{
    size_t kl = strlen(key);
    if (strncmp(line, key, kl) != 0 || (line[kl] != ' ' && line[kl] != '\n'))
        return -1;
    const char *s = line + kl;
    for (int i = 0; i < want; i++) {
        char *end;
        v[i] = strtod(s, &end);
        if (end == s)
            return -1;
        s = end;
    }
    return 0;
}

static int load(const char *file, struct seq *q)
{
    FILE *f = fopen(file, "r");
    if (!f) {
        perror(file);
        return -1;
    }
    char *line = NULL;
    size_t cap = 0;
    long ln = 0;
    int rc = 0, part = 0;
    struct block *cur = NULL;
    while (getline(&line, &cap, f) > 0) {
        ln++;
        if (line[0] == '#')
            continue;
        if (!strncmp(line, "qp ", 3)) {
            if (cur && part != 7)
                goto bad;
            if (q->nb == q->cap) {
                q->cap = q->cap ? 2 * q->cap : 256;
                q->b = realloc(q->b, sizeof *q->b * (size_t)q->cap);
                if (!q->b)
                    goto bad;
            }
            cur = &q->b[q->nb++];
            double t;
            if (sscanf(line + 3, "%ld %lf %d %d", &cur->step, &t, &cur->n, &cur->m) != 4 ||
                cur->n < 1 || cur->n > NM || cur->m != cur->n)
                goto bad;
            part = 0;
            continue;
        }
        if (!cur)
            goto bad;
        const int n = cur->n;
        switch (part) {
        case 0:
            if (!strcmp(line, "H =\n")) {
                if (q->nh == 0)
                    goto bad;
                cur->h = q->nh - 1;
            } else {
                if (q->nh == q->caph) {
                    q->caph = q->caph ? 2 * q->caph : 8;
                    q->H = realloc(q->H, sizeof *q->H * (size_t)q->caph);
                    if (!q->H)
                        goto bad;
                }
                if (read_vec(line, "H", q->H[q->nh], n * n))
                    goto bad;
                cur->h = q->nh++;
            }
            break;
        case 1: rc = read_vec(line, "g", cur->g, n); break;
        case 2: rc = read_vec(line, "lb", cur->lb, n); break;
        case 3: rc = read_vec(line, "ub", cur->ub, n); break;
        case 4: rc = strcmp(line, "A cumsum\n") ? -1 : 0; break;
        case 5: rc = read_vec(line, "lbA", cur->lbA, n); break;
        case 6: rc = read_vec(line, "ubA", cur->ubA, n); break;
        default: rc = -1;
        }
        if (rc)
            goto bad;
        part++;
    }
    if (!cur || part != 7)
        goto bad;
    free(line);
    fclose(f);
    return 0;
bad:
    fprintf(stderr, "dbw-bench-qp: %s:%ld: not the dbw-sim --dump-qp format (v1)\n", file, ln);
    free(line);
    fclose(f);
    return -1;
}

int main(int argc, char **argv)
{
    if (dbw_version_arg(argc, argv, "dbw-bench-qp"))
        return 0;
    const char *dump = NULL, *json = NULL;
    int passes = 15;
    struct ctl_lgpc_config lgpc_default;
    ctl_lgpc_config_default(&lgpc_default, NULL, 0.1);
    enum ctl_qp_warm mode = lgpc_default.qp_warm; /* as the LGPC starts its QPs */
    for (int i = 1; i < argc; i++) {
        if (!strcmp(argv[i], "--json") && i + 1 < argc)
            json = argv[++i];
        else if (!strcmp(argv[i], "--warm") && i + 1 < argc)
            mode = !strcmp(argv[++i], "shift") ? CTL_QP_WARM_SHIFT : CTL_QP_WARM_SAME;
        else if (!strcmp(argv[i], "--passes") && i + 1 < argc)
            passes = atoi(argv[++i]);
        else if (argv[i][0] != '-' && !dump)
            dump = argv[i];
        else
            dump = NULL, i = argc;
    }
    if (!dump || !json || passes < 1 || passes > 1000) {
        fprintf(stderr,
                "usage: dbw-bench-qp DUMP --json OUT [--passes 1..1000] [--warm same|shift]\n");
        return 2;
    }
    struct seq q = {0};
    if (load(dump, &q))
        return 1;
    const int nb = q.nb;
    double *tc = malloc(sizeof *tc * (size_t)nb * (size_t)passes);
    double *tw = malloc(sizeof *tw * (size_t)nb * (size_t)passes);
    double *tp = calloc((size_t)nb * (size_t)passes, sizeof *tp);
    double(*xc)[NM] = malloc(sizeof *xc * (size_t)nb);
    int *act = malloc(sizeof *act * (size_t)nb), *start = malloc(sizeof *start * (size_t)nb),
        *rounds = malloc(sizeof *rounds * (size_t)nb);
    uint64_t(*fl)[2] = malloc(sizeof *fl * (size_t)nb);
    struct ctl_qp *cold = ctl_qp_create(), *warm = ctl_qp_create();
    if (!tc || !tw || !tp || !xc || !act || !start || !rounds || !fl || !cold || !warm)
        return 1;
    static double A[NM * NM];
    double worst = 0.0;
    for (int pass = 0; pass < passes; pass++) {
        ctl_qp_set_warm(warm, mode); /* forgets: each pass starts like a run */
        int h_prev = -1;
        for (int k = 0; k < nb; k++) {
            const struct block *b = &q.b[k];
            const int n = b->n;
            for (int j = 0; j < n; j++)
                for (int i = 0; i < n; i++)
                    A[j * n + i] = i <= j ? 1.0 : 0.0;
            struct ctl_qp_problem p = {n, b->m, q.H[b->h], b->g, b->lb, b->ub, A, b->lbA, b->ubA};
            double x[NM], xw[NM];
            struct ctl_qp_info ic, iw;
            struct dbw_error e = {0};
            if (b->h != h_prev) {
                /* a new law: its factor and warm-start cache are J2's work in
                 * the daemon (ctl_lgpc_law_design), done ahead and timed apart */
                double tp0 = ctl_bench_now_ns();
                if (ctl_qp_prepare(warm, &p, NULL, &e) != DBW_OK) {
                    fprintf(stderr, "dbw-bench-qp: %s: step %ld: %s\n", dump, b->step, e.msg);
                    return 1;
                }
                tp[(size_t)k * (size_t)passes + (size_t)pass] = ctl_bench_now_ns() - tp0;
                if (ctl_qp_prepare(cold, &p, NULL, &e) != DBW_OK) {
                    fprintf(stderr, "dbw-bench-qp: %s: step %ld: %s\n", dump, b->step, e.msg);
                    return 1;
                }
                h_prev = b->h;
            }
            double t0 = ctl_bench_now_ns();
            dbw_status_t sc = ctl_qp_solve(cold, &p, x, NULL, NULL, &ic, &e);
            double t1 = ctl_bench_now_ns();
            dbw_status_t sw = ctl_qp_solve(warm, &p, xw, NULL, NULL, &iw, &e);
            double t2 = ctl_bench_now_ns();
            if (sc != DBW_OK || sw != DBW_OK) {
                fprintf(stderr, "dbw-bench-qp: %s: step %ld: %s\n", dump, b->step, e.msg);
                return 1;
            }
            tc[(size_t)k * (size_t)passes + (size_t)pass] = t1 - t0;
            tw[(size_t)k * (size_t)passes + (size_t)pass] = t2 - t1;
            for (int i = 0; i < n; i++)
                worst = fmax(worst, fabs(x[i] - xw[i]));
            if (pass == 0) {
                memcpy(xc[k], x, sizeof(double) * (size_t)n);
                act[k] = ic.active_set_size;
                start[k] = (int)iw.warm_start;
                rounds[k] = iw.warm_rounds;
                fl[k][0] = ic.flops;
                fl[k][1] = iw.flops;
            }
        }
    }
    if (worst > 1e-9) {
        fprintf(stderr, "dbw-bench-qp: %s: warm and cold solutions differ by %.3g\n", dump, worst);
        return 1;
    }
    FILE *f = fopen(json, "w");
    if (!f) {
        perror(json);
        return 1;
    }
    fprintf(f,
            "{\"dump\": \"%s\", \"passes\": %d, \"warm\": \"%s\", \"max_warm_cold_diff\": %.3e, "
            "\"steps\": [\n",
            dump, passes, mode == CTL_QP_WARM_SHIFT ? "shift" : "same", worst);
    int n_con = 0, n_guess = 0, n_rej = 0;
    for (int k = 0; k < nb; k++) {
        qsort(&tc[(size_t)k * (size_t)passes], (size_t)passes, sizeof *tc, ctl_bench_cmp_double);
        qsort(&tw[(size_t)k * (size_t)passes], (size_t)passes, sizeof *tw, ctl_bench_cmp_double);
        qsort(&tp[(size_t)k * (size_t)passes], (size_t)passes, sizeof *tp, ctl_bench_cmp_double);
        n_con += act[k] > 0;
        n_guess += start[k] == CTL_QP_START_GUESS;
        n_rej += start[k] == CTL_QP_START_GUESS_REJECTED;
        fprintf(f,
                " {\"step\": %ld, \"n\": %d, \"active\": %d, \"warm_start\": %d, \"rounds\": %d, "
                "\"cold_us\": %.4f, \"warm_us\": %.4f, \"prepare_us\": %.4f, \"cold_flops\": %llu, "
                "\"warm_flops\": %llu, "
                "\"x\": [",
                q.b[k].step, q.b[k].n, act[k], start[k], rounds[k],
                tc[(size_t)k * (size_t)passes + (size_t)passes / 2] / 1e3,
                tw[(size_t)k * (size_t)passes + (size_t)passes / 2] / 1e3,
                tp[(size_t)k * (size_t)passes + (size_t)passes / 2] / 1e3,
                (unsigned long long)fl[k][0], (unsigned long long)fl[k][1]);
        for (int i = 0; i < q.b[k].n; i++)
            fprintf(f, "%s%.17g", i ? ", " : "", xc[k][i]);
        fprintf(f, "]}%s\n", k + 1 < nb ? "," : "");
    }
    fprintf(f, "]}\n");
    if (fclose(f) != 0) {
        fprintf(stderr, "dbw-bench-qp: %s: write failed\n", json);
        return 1;
    }
    printf("# dbw-bench-qp %s: %d QPs (%d with active constraints, %d distinct H), %d passes: "
           "warm start solved %d from the guess, %d guesses rejected; warm = cold to %.1e\n",
           dump, nb, n_con, q.nh, passes, n_guess, n_rej, worst);
    ctl_qp_destroy(cold);
    ctl_qp_destroy(warm);
    free(tc);
    free(tw);
    free(tp);
    free(xc);
    free(act);
    free(start);
    free(rounds);
    free(fl);
    free(q.b);
    free(q.H);
    return 0;
}
