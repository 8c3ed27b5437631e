/* truth_metrics_main.c: dbw-truth-metrics, lateral error of a HIL run from
 * dbw-plant's ground truth against the path, with the control library's own
 * projection (the same as dbw-sim's metrics: ctl_path_project with a tracker
 * started at the path's beginning).
 *
 *   dbw-truth-metrics --path PATH.csv --truth TRUTH.csv [--end-margin M]
 *
 * Samples: every truth row from the first one with both PLCs enabled until
 * the projection reaches the path's end minus the margin (default 0.5 m, as
 * exp2's [scenario] end_margin_m) or the PLCs disengage. Prints key=value
 * lines: lateral_rms_m lateral_max_m heading_rms_rad samples completed
 * t_engaged_s t_end_s speed_mean_m_s, and over the whole file: speed_final_m_s
 * speed_max_m_s t_disengaged_s (first disengage after engaging, -1 if none)
 * steer_reason_final trac_reason_final. Exit 0, or 2 on bad input. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "common/dbw_version.h"
#include "config/dbw_cfg_path.h"
#include "control/ctl.h"

#define MAXCOL 64

static int col(char **names, int n, const char *want)
{
    for (int i = 0; i < n; i++)
        if (!strcmp(names[i], want))
            return i;
    return -1;
}

static int split(char *line, char **f, int max)
{
    int n = 0;
    char *save = NULL;
    for (char *t = strtok_r(line, ",\n", &save); t && n < max; t = strtok_r(NULL, ",\n", &save))
        f[n++] = t;
    return n;
}

static double wrap(double a)
{
    while (a > M_PI)
        a -= 2 * M_PI;
    while (a <= -M_PI)
        a += 2 * M_PI;
    return a;
}

int main(int argc, char **argv)
{
    if (dbw_version_arg(argc, argv, "dbw-truth-metrics"))
        return 0;
    const char *pathf = NULL, *truthf = NULL;
    double margin = 0.5;
    for (int i = 1; i + 1 < argc; i += 2) {
        if (!strcmp(argv[i], "--path"))
            pathf = argv[i + 1];
        else if (!strcmp(argv[i], "--truth"))
            truthf = argv[i + 1];
        else if (!strcmp(argv[i], "--end-margin"))
            margin = atof(argv[i + 1]);
        else {
            fprintf(stderr, "dbw-truth-metrics: unknown argument %s\n", argv[i]);
            return 2;
        }
    }
    if (!pathf || !truthf) {
        fprintf(stderr,
                "usage: dbw-truth-metrics --path PATH.csv --truth TRUTH.csv [--end-margin M]\n");
        return 2;
    }
    static struct ctl_waypoint wp[20000];
    size_t n = 0;
    int hs = 0;
    struct dbw_error e;
    struct ctl_path *path = NULL;
    if (dbw_cfg_path_load(pathf, wp, 20000, &n, &hs, &e) != DBW_OK ||
        ctl_path_create(wp, n, hs, NULL, &path, &e) != DBW_OK) {
        fprintf(stderr, "dbw-truth-metrics: %s\n", e.msg);
        return 2;
    }
    FILE *f = fopen(truthf, "r");
    if (!f) {
        perror(truthf);
        return 2;
    }
    char line[4096], hdr[4096];
    if (!fgets(hdr, sizeof hdr, f)) {
        fprintf(stderr, "dbw-truth-metrics: %s: empty\n", truthf);
        return 2;
    }
    char *names[MAXCOL];
    int nc = split(hdr, names, MAXCOL);
    int ct = col(names, nc, "t_s"), cx = col(names, nc, "x_m"), cy = col(names, nc, "y_m"),
        cth = col(names, nc, "theta_rad"), cv = col(names, nc, "speed_m_s"),
        cse = col(names, nc, "steer_enabled"), cte = col(names, nc, "trac_enabled"),
        csr = col(names, nc, "steer_reason"), ctr = col(names, nc, "trac_reason");
    if (ct < 0 || cx < 0 || cy < 0 || cth < 0 || cv < 0 || cse < 0 || cte < 0 || csr < 0 ||
        ctr < 0) {
        fprintf(stderr, "dbw-truth-metrics: %s: missing columns\n", truthf);
        return 2;
    }
    const double plen = ctl_path_length_m(path);
    struct ctl_path_tracker tr = {0.0, 1};
    double sum2 = 0, maxl = 0, h2 = 0, vsum = 0, t_eng = -1, t_end = -1, t_dis = -1, vfin = 0,
           vmax = 0;
    long ns = 0;
    int engaged = 0, done = 0, completed = 0, sr = 0, trr = 0;
    while (fgets(line, sizeof line, f)) {
        char *v[MAXCOL];
        if (split(line, v, MAXCOL) < nc)
            continue;
        double t = atof(v[ct]), x = atof(v[cx]), y = atof(v[cy]), th = atof(v[cth]),
               sp = atof(v[cv]);
        int en = atoi(v[cse]) && atoi(v[cte]);
        sr = atoi(v[csr]);
        trr = atoi(v[ctr]);
        vfin = sp;
        if (sp > vmax)
            vmax = sp;
        if (!engaged && en) {
            engaged = 1;
            t_eng = t;
        }
        if (engaged && !en && t_dis < 0)
            t_dis = t;
        if (!engaged || done)
            continue;
        if (!en) {
            done = 1;
            t_end = t;
            continue;
        }
        struct ctl_path_proj pr;
        if (ctl_path_project(path, &tr, x, y, &pr) != DBW_OK)
            continue;
        if (pr.pt.s_m >= plen - margin || pr.at_end) {
            done = completed = 1;
            t_end = t;
            continue;
        }
        sum2 += pr.lateral_m * pr.lateral_m;
        h2 += wrap(th - pr.pt.heading_rad) * wrap(th - pr.pt.heading_rad);
        if (fabs(pr.lateral_m) > maxl)
            maxl = fabs(pr.lateral_m);
        vsum += sp;
        ns++;
    }
    fclose(f);
    printf(
        "lateral_rms_m=%.4f\nlateral_max_m=%.4f\nheading_rms_rad=%.4f\nsamples=%ld\ncompleted=%d\n"
        "t_engaged_s=%.3f\nt_end_s=%.3f\nspeed_mean_m_s=%.4f\nspeed_final_m_s=%.4f\n"
        "speed_max_m_s=%.4f\nt_disengaged_s=%.3f\nsteer_reason_final=%d\ntrac_reason_final=%d\n"
        "path_length_m=%.3f\n",
        ns ? sqrt(sum2 / ns) : 0.0, maxl, ns ? sqrt(h2 / ns) : 0.0, ns, completed, t_eng, t_end,
        ns ? vsum / ns : 0.0, vfin, vmax, t_dis, sr, trr, plen);
    ctl_path_destroy(path);
    return 0;
}
